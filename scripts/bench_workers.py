"""Does `--workers 2` beat `--workers 1` on every navigation experiment? Paired wall and CPU times.

Each pair runs one experiment twice, once per worker count, in fresh processes with fresh output
folders (nothing resumed, the η cache not involved), in alternating order so that a machine shared
with other jobs slows both sides alike. The figure is the median over pairs of the ratio
wall(workers 2) / wall(workers 1): below 1 means two workers are faster. CPU seconds are the
experiment process's and its workers' (user + system), summed.

    .venv/bin/python scripts/bench_workers.py [--pairs 3] [--json out/bench_workers.json]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Sizes that keep one pair within a minute or two here while every stage (η cross-validation,
# the η-independent units, the units at the chosen η) has more than one unit to spread.
EXPERIMENTS = {
    "instructive-vs-expert": ["--samples", "100", "--features", "3", "10"],
    "lambda-sweep": ["--samples", "50", "--lambdas", "0.01", "1", "10", "--set", "instructive.validation_samples=50"],
    "figure0": [],
}


def timed(argv: list[str]) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the process tree) of one CLI run; a failed run stops the bench."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    code = "import sys; from cirl_mujoco.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run(
        [sys.executable, "-c", code, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"bench_workers: {' '.join(argv)} failed:\n{done.stderr}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=3, help="paired runs per experiment")
    parser.add_argument("--experiments", nargs="+", default=list(EXPERIMENTS), choices=list(EXPERIMENTS))
    parser.add_argument("--json", metavar="PATH", help="also write the figures here")
    args = parser.parse_args()
    if args.pairs < 1:
        parser.error("--pairs must be ≥ 1")
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.experiments:
            runs = {1: [], 2: []}
            for pair in range(args.pairs):
                for workers in (1, 2) if pair % 2 == 0 else (2, 1):
                    out = Path(tmp) / f"{name}-{pair}-w{workers}"
                    runs[workers].append(timed(["experiment", name, *EXPERIMENTS[name], "--workers", str(workers),
                                                "--out", str(out)]))
                    print(f"{name} pair {pair} workers {workers}: {runs[workers][-1][0]:.1f} s wall, "
                          f"{runs[workers][-1][1]:.1f} CPU-s", file=sys.stderr)
            ratios = [w2 / w1 for (w1, _), (w2, _) in zip(runs[1], runs[2], strict=True)]
            figures[name] = {
                "args": EXPERIMENTS[name],
                "wall_seconds": {str(w): [r[0] for r in runs[w]] for w in runs},
                "cpu_seconds": {str(w): [r[1] for r in runs[w]] for w in runs},
                "paired_ratio_median": statistics.median(ratios),
            }
            cpu = {w: statistics.median(r[1] for r in runs[w]) for w in runs}
            wall = {w: statistics.median(r[0] for r in runs[w]) for w in runs}
            print(f"{name}: workers 2 / workers 1 = {statistics.median(ratios):.2f}× (paired median of "
                  f"{args.pairs}); wall {wall[2]:.1f} vs {wall[1]:.1f} s, {cpu[2]:.1f} vs {cpu[1]:.1f} CPU-s")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"cpus": os.cpu_count(), "experiments": figures}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
