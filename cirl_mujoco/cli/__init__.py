"""The `cirl-mujoco` command: argument parsing only; every command calls into the library.

Each subcommand lives in its own module here with a `register(subparsers)` function that adds its
parser and sets ``func`` (called with the parsed arguments, returning an exit code). Errors that are
the user's (bad task name, malformed spec, out-of-range value, missing asset, an output path that
cannot be written) arrive as one of USER_FACING below and are printed as one line with exit status 2,
never as a traceback; any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from cirl_mujoco.core.belief import ImpossibleObservationError
from cirl_mujoco.core.game import GameSpecError
from cirl_mujoco.errors import UserError
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.results import check_output_path

# Errors whose message is the whole story for the user: printed as one line, exit status 2.
USER_FACING = (UserError, GameSpecError, MissingAssetError, ImpossibleObservationError)

COMMAND_MODULES = (
    "cirl_mujoco.cli.list_cmd",
    "cirl_mujoco.cli.run_cmd",
    "cirl_mujoco.cli.reproduce_cmd",
    "cirl_mujoco.cli.solve_cmd",
    "cirl_mujoco.cli.experiment_cmd",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cirl-mujoco", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        for name in ("json", "rrd"):
            if getattr(args, name, None):
                check_output_path(getattr(args, name))
        if getattr(args, "out", None):
            check_output_path(args.out, directory=True)
        return int(args.func(args) or 0)
    except USER_FACING as err:
        print(f"cirl-mujoco: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
