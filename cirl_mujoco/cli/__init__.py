"""The `cirl-mujoco` command: argument parsing only; every command calls into the library.

Each subcommand lives in its own module here with a `register(subparsers)` function that adds its
parser and sets ``func`` (called with the parsed arguments, returning an exit code). Errors that are
the user's (bad task name, malformed spec, out-of-range value, missing asset, an output path that
cannot be written or is in use by another run) arrive as one of USER_FACING below and are printed as
one line with exit status 2, never as a traceback; so are argument errors. Ctrl-C prints one line
saying what was kept and exits 130; SIGTERM (`kill`, a scheduler's stop) does the same (outputs of an
unfinished command removed, locks released, workers ended, the results store kept for a resume) and
exits 143, the shell's status for a process SIGTERM ended. Any other exception is a bug and keeps its
traceback.

Every output file a command writes is claimed on `args.outputs` (results.Outputs) before the work
starts: checked, locked against a concurrent run, and removed again if the command does not finish.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from contextlib import contextmanager

from cirl_mujoco import __version__
from cirl_mujoco.core.belief import ImpossibleObservationError
from cirl_mujoco.core.game import GameSpecError
from cirl_mujoco.errors import Interrupted, UserError
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.results import Outputs, check_output_path, command_line

# Errors whose message is the whole story for the user: printed as one line, exit status 2. An IRLError
# (NaN, failed line search, no convergence) names the demonstration and follows from the spec's
# σ, λ and irl settings, which the user chose.
USER_FACING = (UserError, GameSpecError, MissingAssetError, ImpossibleObservationError)
INTERRUPTED = 130  # the shell's status for a process ended by SIGINT
TERMINATED = 128 + signal.SIGTERM  # 143: the shell's status for a process ended by SIGTERM

COMMAND_MODULES = (
    "cirl_mujoco.cli.list_cmd",
    "cirl_mujoco.cli.run_cmd",
    "cirl_mujoco.cli.reproduce_cmd",
    "cirl_mujoco.cli.solve_cmd",
    "cirl_mujoco.cli.experiment_cmd",
    "cirl_mujoco.cli.evaluate_cmd",
    "cirl_mujoco.cli.leaderboard_cmd",
    "cirl_mujoco.cli.train_cmd",
    "cirl_mujoco.cli.fit_human_cmd",
    "cirl_mujoco.cli.play_cmd",
)


def _user_facing(err: BaseException) -> bool:
    """Whether `err` is the user's to fix (USER_FACING, or core.irl's IRLError, which is looked up
    only where core.irl was imported: importing it here would load torch with every command)."""
    irl = sys.modules.get("cirl_mujoco.core.irl")
    return isinstance(err, USER_FACING) or (irl is not None and isinstance(err, irl.IRLError))


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line like every other bad input (the usage is in --help)."""

    def error(self, message: str):
        self.exit(2, f"cirl-mujoco: error: {message} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cirl-mujoco", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"cirl-mujoco {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


@contextmanager
def _sigterm_as_interrupt(received: list):
    """Inside, SIGTERM raises KeyboardInterrupt, so it takes Ctrl-C's way out (noting it in
    `received`); the previous handler is restored on leaving. Only the main thread may set one."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        received.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    try:
        for token in argv:  # argparse (3.11) turns `--opt=--` into [] whatever the option's type
            name, sep, value = token.partition("=")
            if name.startswith("--") and sep and value == "--":
                parser.error(f"argument {name}: '--' is not a value")
        args = parser.parse_args(argv)
    except SystemExit as done:  # --help, --version, or a usage error already printed
        return done.code if isinstance(done.code, int) else 2
    terminated: list = []
    try:
        with _sigterm_as_interrupt(terminated), command_line(["cirl-mujoco", *argv]), Outputs() as outputs:
            args.outputs = outputs
            if getattr(args, "out", None):
                check_output_path(args.out, directory=True)
            for name in ("json", "rrd"):
                if getattr(args, name, None):
                    outputs.claim(getattr(args, name))
            return int(args.func(args) or 0)
    except Exception as err:
        if not _user_facing(err):
            raise
        message = " ".join(str(err).split())  # one line, whatever a library message held
        print(f"cirl-mujoco: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        kept = str(err) if isinstance(err, Interrupted) else "nothing written"
        print(f"cirl-mujoco: {'terminated' if terminated else 'interrupted'}: {kept}", file=sys.stderr)
        return TERMINATED if terminated else INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
