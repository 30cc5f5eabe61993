"""Random values at every numeric option of every subcommand: exit 0 or 2, never a traceback, and a
failed run leaves nothing behind (a finished one leaves its outputs and no lock or partial file).

Each run goes through `cli.main` in-process. Sizes are drawn from a small range that finishes fast
and from past their limits (which must be refused up front); every other number is drawn from all
floats (nan, ±inf, subnormals, huge) or all integers, with a few strings that are not numbers.
"""

import json
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from cirl_mujoco import cli
from cirl_mujoco.core.solvers.pomdp import HUMANS, METHODS

NOT_NUMBERS = st.sampled_from(["", "x", "1e3", "0x10", "1_0", "--", "½"])
ANY_FLOAT = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers().map(str), NOT_NUMBERS)
ANY_INT = st.one_of(st.integers().map(str), st.floats().map(repr), NOT_NUMBERS)


def size(fast: tuple[int, int], limit: int):
    """A size option: fast valid values, values past the limit, or junk."""
    return st.one_of(
        st.integers(*fast), st.integers(min_value=limit + 1), st.integers(max_value=fast[0] - 1)
    ).map(str) | NOT_NUMBERS


def options(draw, table: dict) -> list[str]:
    """Some of `table`'s options (each at most once), as --name=value."""
    chosen = draw(st.lists(st.sampled_from(sorted(table)), unique=True, max_size=len(table)))
    return [f"{name}={draw(table[name])}" for name in chosen]


def _check(argv: list[str], folder: Path, capsys) -> int:
    code = cli.main(argv)
    captured = capsys.readouterr()
    event(f"{argv[0]} exit {code}")  # --hypothesis-show-statistics: how many were accepted
    assert code in (0, 2), (argv, code, captured.err)
    assert "Traceback" not in captured.err, (argv, captured.err)
    left = sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))
    if code == 2:
        assert captured.err.startswith("cirl-mujoco: error: ") and captured.err.count("\n") == 1, captured.err
        assert left == [], (argv, left)
    else:
        assert not [p for p in left if p.endswith((".lock", ".partial"))], (argv, left)
    return code


SOLVE = {
    "--beta": ANY_FLOAT,
    "--horizon": size((1, 6), 500),
    "--points": size((1, 20), 100_000),
    "--max-actions": size((1, 100), 10**9),
    "--seed": ANY_INT,
}


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_solve_reproduce_list(capsys, data):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        command = data.draw(st.sampled_from(["solve", "reproduce", "list"]))
        if command == "solve":
            argv = ["solve", data.draw(st.sampled_from(["chef-world-small", "office-supplies"])),
                    f"--solver={data.draw(st.sampled_from(METHODS))}", f"--human={data.draw(st.sampled_from(HUMANS))}",
                    *options(data.draw, SOLVE)]
        elif command == "reproduce":
            argv = ["reproduce", "office-supplies",
                    *options(data.draw, {"--resolution": size((2, 2000), 1_000_001), "--seed": ANY_INT})]
        else:
            argv = ["list", *options(data.draw, {"--seed": ANY_INT})]
        argv += ["--json", str(folder / "r.json")]
        if _check(argv, folder, capsys) == 0 and command != "list":
            result = json.loads((folder / "r.json").read_text())
            assert result["schema_version"] == 1 and result["command"] == ["cirl-mujoco", *argv]


SMALL = [
    "--set=instructive.validation_samples=2",
    "--set=instructive.eta_grid=[0.0, 1.0]",
]
EXPERIMENT = {
    "--samples": size((2, 3), 100_000),
    "--features": size((1, 3), 10_000),
    "--eta": ANY_FLOAT,
    "--workers": size((1, 1), 256),
    "--seed": ANY_INT,
}
# Spec keys an experiment takes through --set; the sizes among them stay small where valid.
SPEC = {
    "sigma": ANY_FLOAT,
    "rationality": ANY_FLOAT,
    "irl.tol": ANY_FLOAT,
    "irl.max_iters": size((1, 100), 100_000),
    "instructive.beam_width": size((1, 50), 100_000),
    "grid.width": size((2, 6), 10_000),
    "grid.height": size((2, 6), 10_000),
    "learning_steps": size((1, 6), 1_000),
    "horizon": size((2, 12), 1_000),
    "instructive.validation_samples": size((2, 3), 100_000),
}


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_experiment(capsys, data):
    name = data.draw(st.sampled_from(["figure0", "instructive-vs-expert", "lambda-sweep"]))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        argv = ["experiment", name, *SMALL, *options(data.draw, EXPERIMENT)]
        if name == "lambda-sweep":
            argv += ["--lambdas", *data.draw(st.lists(ANY_FLOAT, min_size=1, max_size=2))]
        for key in data.draw(st.lists(st.sampled_from(sorted(SPEC)), unique=True, max_size=3)):
            argv.append(f"--set={key}={data.draw(SPEC[key])}")
        argv += ["--out", str(folder / "o"), "--json", str(folder / "r.json")]
        if _check(argv, folder, capsys) == 0:
            result = json.loads((folder / "r.json").read_text())
            assert result == json.loads((folder / "o" / f"{name}.json").read_text())


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_run(capsys, data):
    """A few examples only: each accepted one is a physical episode (about a second)."""
    task, table = data.draw(st.sampled_from([
        ("office-supplies", {"--theta": ANY_FLOAT, "--seed": ANY_INT}),
        ("goal-reaching", {"--features": size((1, 3), 100), "--eta": ANY_FLOAT, "--seed": ANY_INT}),
        ("chef-world-small", {"--recipe": ANY_INT, "--beta": ANY_FLOAT, "--seed": ANY_INT}),
    ]))
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        human = ["--human=expert"] if task == "goal-reaching" else []  # instructive would cross-validate η
        argv = ["run", task, *human, *options(data.draw, table), "--out", str(folder / "o")]
        _check(argv, folder, capsys)


def _recipes(draw) -> str:
    """A recipes value: a few valid ones, too many, ragged, nested too deeply, or junk."""
    kind = draw(st.sampled_from(["valid", "many", "ragged", "deep", "junk"]))
    if kind == "valid":
        n = draw(st.integers(2, 3))
        row = st.lists(st.integers(0, 3), min_size=n, max_size=n).filter(any)
        return str(draw(st.lists(row, min_size=1, max_size=4, unique_by=tuple)))
    if kind == "many":
        return str([[i // 3, i % 3, 1] for i in range(draw(st.integers(17, 40)))])
    if kind == "ragged":
        return str(draw(st.lists(st.lists(st.integers(-2, 8), max_size=4), max_size=4)))
    if kind == "deep":
        depth = draw(st.integers(5, 3000))
        return "[" * depth + "1" + "]" * depth
    return draw(NOT_NUMBERS | st.text(max_size=8))


# ChefWorld's spec keys with values inside and outside their ranges (sizes past their limits too),
# a key that does not exist, a table where a value goes and a value where a table goes.
CHEF_SPEC = {
    "game.horizon": size((1, 4), 100),
    "game.discount": ANY_FLOAT,
    "game.first": st.sampled_from(["human", "robot", "both", "nobody", '"x"', "1"]),
    "episode.recipe": ANY_INT,
    "episode.beta": ANY_FLOAT,
    "episode.epsilon": ANY_FLOAT,
    "episode.fumble_rate": ANY_FLOAT,
    "episode.step_timeout": ANY_FLOAT,
    "scene.layout.units_per_bin": size((3, 6), 6),
    "game.nosuch": ANY_INT,
    "game": st.sampled_from(["1", "{horizon = 2}", "{nosuch = 1}"]),
    "episode.human.x": ANY_INT,
}
# Agent names: built-ins of both families, population members, names that cannot name an agent,
# module:attr factories that are not agents (they fail when built), and random text.
ROBOT_NAMES = st.sampled_from(["random", "oracle", "irl", "bayes", "prior", "cirl-exact", "point-based"])
HUMAN_NAMES = st.sampled_from(["rational", "expert", "boltzmann", "softmax", "noisy", "myopic", "fumbling"])
OTHER_NAMES = st.one_of(
    st.sampled_from(["aware", "instructive", "softmax-10", "population", "", " ", ":", "os:", ":x", "a b:c",
                     "os:system", "os:getcwd", "math:pi", "nosuch_mod:x"]),
    st.text(max_size=12).filter(lambda t: ":" not in t),
    st.from_regex(r"nosuch_[a-z]{1,5}(\.[a-z]{1,3})?:[a-z_]{0,4}", fullmatch=True),
)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_spec_keys_and_agent_names(capsys, data):
    """`evaluate` of one abstract ChefWorld episode with random --set keys and random robot and human
    names (the second sweep's classes): exit 0 or 2 and one line, never a traceback."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        argv = ["evaluate", "chef-world-small", "--abstract", "--episodes", "1",
                f"--robot={data.draw(ROBOT_NAMES | OTHER_NAMES)}"]
        if data.draw(st.booleans()):
            argv.append(f"--human={data.draw(HUMAN_NAMES | OTHER_NAMES)}")
        for key in data.draw(st.lists(st.sampled_from(sorted(CHEF_SPEC)), unique=True, max_size=2)):
            argv.append(f"--set={key}={data.draw(CHEF_SPEC[key])}")
        if data.draw(st.booleans()):
            argv.append(f"--set=game.recipes={_recipes(data.draw)}")
        argv += ["--out", str(folder / "o"), "--json", str(folder / "r.json")]
        if _check(argv, folder, capsys) == 0:
            assert json.loads((folder / "r.json").read_text())["config"]["robot"] == argv[5].split("=", 1)[1]
