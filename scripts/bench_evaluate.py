"""How long the benchmark's everyday commands take: `list`, abstract `evaluate`, the abstract leaderboard.

Each command runs in a fresh process with a fresh output folder (nothing resumed), and so does the
baseline, `cirl-mujoco --version` (the cost of starting the interpreter and importing the package),
in the same run; each figure is the median wall time over `--repeats` runs and its ratio to the
baseline's. The issue's targets (2 cores, quiet machine): list < 1 s, office irl × best-response
100 episodes < 1.5 s, ChefWorld cirl-exact × expert 100 episodes < 3 s, leaderboard < 2 minutes.

    .venv/bin/python scripts/bench_evaluate.py [--repeats 3] [--leaderboard] [--json out/bench_evaluate.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

COMMANDS = {
    "list": ["list"],
    "evaluate office irl × best-response, 100 episodes": [
        "evaluate", "office-supplies", "--robot", "irl", "--human", "best-response", "--episodes", "100",
        "--abstract", "--workers", "2"],
    "evaluate chef-world cirl-exact × expert, 100 episodes": [
        "evaluate", "chef-world", "--robot", "cirl-exact", "--human", "expert", "--episodes", "100", "--abstract",
        "--workers", "2"],
}
LEADERBOARD = ["leaderboard", "--abstract", "--episodes", "20", "--workers", "2"]


def wall(argv: list[str], out: Path | None) -> float:
    code = "import sys; from cirl_mujoco.cli import main; sys.exit(main(sys.argv[1:]))"
    extra = ["--out", str(out)] if out is not None else []
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code, *argv, *extra], stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"bench_evaluate: {' '.join(argv)} failed: {done.stderr.strip()}")
    return seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--leaderboard", action="store_true", help="also time the default abstract leaderboard")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args()
    commands = dict(COMMANDS)
    if args.leaderboard:
        commands["leaderboard (default, abstract, 20 episodes a cell)"] = LEADERBOARD
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        baseline = statistics.median(wall(["--version"], None) for _ in range(args.repeats))
        figures["baseline: cirl-mujoco --version"] = {"seconds": baseline, "ratio": 1.0}
        for name, argv in commands.items():
            repeats = 1 if argv is LEADERBOARD else args.repeats
            runs = []
            for i in range(repeats):
                out = None if argv[0] == "list" else Path(tmp) / f"{len(figures)}-{i}"
                runs.append(wall(argv, out))
            seconds = statistics.median(runs)
            figures[name] = {"seconds": seconds, "ratio": seconds / baseline, "runs": runs}
    for name, f in figures.items():
        print(f"{name:<58} {f['seconds']:7.2f} s  ({f['ratio']:.1f}× the baseline)")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
