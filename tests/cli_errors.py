"""The command line's contract for bad input, asserted the same way by every test file: exit 2 and
one line on stderr, `cirl-mujoco: error: ...`, holding each expected message."""

from cirl_mujoco import cli


def one_line_error(capsys, argv, *messages) -> str:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("cirl-mujoco: error: ") and err.count("\n") == 1, err
    for message in messages:
        assert message in err, err
    return err
