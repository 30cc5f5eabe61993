"""How many episodes a Boltzmann fit needs to give known β back (issue 15's check).

Participants are softmax humans of known β (play/synthetic.py) playing chef-world-shared on the
abstract game with the irl robot; for each number of episodes per participant, `--replicates`
disjoint datasets are fitted (play/models.fit_beta, what fit-human does per participant) and the
largest relative error |β̂ − β| / β over the replicates is reported, with how often β lay within
three standard errors of β̂.

    .venv/bin/python scripts/fit_human_recovery.py [--episodes 25 50 100 200 400] [--replicates 5] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from cirl_mujoco.play.decisions import decisions
from cirl_mujoco.play.models import fit_beta
from cirl_mujoco.play.synthetic import softmax_play

BETAS = {"beta-1": 1.0, "beta-4": 4.0, "beta-15": 15.0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="chef-world-shared")
    parser.add_argument("--episodes", type=int, nargs="+", default=[25, 50, 100, 200, 400])
    parser.add_argument("--replicates", type=int, default=5)
    parser.add_argument("--json")
    args = parser.parse_args()
    rows = []
    start = time.perf_counter()
    first = 0
    for n in args.episodes:
        errors = {p: [] for p in BETAS}
        covered = {p: 0 for p in BETAS}
        for _ in range(args.replicates):
            d = decisions(softmax_play(args.task, BETAS, n, first=first), references=())
            first += n * len(BETAS)
            for i, name in enumerate(d.participants):
                mask = d.participant == i
                fit = fit_beta(d.values[mask], d.action[mask])
                errors[name].append(abs(fit["beta"] - BETAS[name]) / BETAS[name])
                se = fit["beta_se"]
                covered[name] += se is not None and abs(fit["beta"] - BETAS[name]) <= 3 * se
        row = {"episodes": n, **{name: {"max_relative_error": max(e), "median_relative_error": float(np.median(e)),
                                        "within_3_se": covered[name]} for name, e in errors.items()}}
        rows.append(row)
        print(f"{n:>5} episodes/participant: " + "  ".join(
            f"{name} max {r['max_relative_error']:.1%} median {r['median_relative_error']:.1%} "
            f"({r['within_3_se']}/{args.replicates} within 3 SE)" for name, r in row.items() if name != "episodes"),
            flush=True)
    print(f"wall {time.perf_counter() - start:.1f} s")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"task": args.task, "betas": BETAS, "replicates": args.replicates, "rows": rows}, fh, indent=2)


if __name__ == "__main__":
    main()
