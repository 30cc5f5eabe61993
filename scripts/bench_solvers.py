"""Solver benchmark (issues 4 and 9): exact solvers against each other, pomdp-py and the LP envelope.

Sections, each timed solve in its own subprocess with a time limit (nothing can hang the run; a line
says when each starts, and another every 15 s while it runs):
  sweep       ChefWorld, 3 ingredients, recipes of 3 units, horizon 6, |Θ| = 2..10: the generalized
              update (best plan at every reachable belief) against the same update pruned to the whole
              LP upper envelope, the naive reduction and pomdp-py
  curve       4 ingredients, recipes of 3 units, horizon 6, |Θ| = 8..16: how the generalized update
              scales with |Θ| (the envelope baseline until it first runs out of time)
  pomdp-py    one-unit recipes at horizon 1, the only ChefWorld size pomdp-py finishes
  stochastic  random games with every transition stochastic (3 states, |A_H| = 2, |A_R| = 3, |Θ| = 4,
              horizon 4, γ = 0.9): generalized, naive, point-based and the envelope baseline
  specs       every chef-world task spec: naive, generalized, point-based, the full-information bound
  boltzmann   a Boltzmann human (β = 5): exact where it fits, point-based, both against the bound
  office      the office-supply game solved as a general game (|Θ| = 101: the envelope path)
Ratios are between solves of the same run; the machine and package versions go into the JSON.

    .venv/bin/python scripts/bench_solvers.py [--json PATH] [--full] [--sections curve,stochastic,...]

The default run takes about twenty minutes, most of it the slow baselines running out of time; --full
runs naive to |Θ| = 7, gives the slow baselines ten minutes each, and solves five stochastic games;
--sections runs only the sections named (the floors need them all).
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

AGREE_EXACT = 1e-9
AGREE_POMDP_PY = 1e-6  # pomdp-py keeps γ in single precision
POMDP_PY_MAX_TREES_LOG10 = 7.0
MEMORY_LIMIT = 8 * 2**30
HEARTBEAT_S = 15.0
STOCHASTIC = {"states": 3, "human_actions": 2, "robot_actions": 3, "theta": 4, "horizon": 4, "discount": 0.9}
# label: (method, options); "envelope" is the generalized update pruned to the whole upper envelope
SECTIONS = ("sweep", "curve", "pomdp-py", "stochastic", "specs", "boltzmann", "office")
METHODS = {
    "generalized": ("generalized", {}),
    "envelope": ("generalized", {"beliefs": "all"}),
    "naive": ("naive", {}),
    "point-based": ("point-based", {}),
    "pomdp-py": ("pomdp-py", {}),
}


def build_game(spec: dict):
    """The game a job names: a ChefWorld, a task spec's game or a random stochastic game."""
    if spec["kind"] == "chef":
        from cirl_mujoco.domains.kitchen.game import chef_world

        return chef_world(spec["recipes"], spec["horizon"], first=spec.get("first", "human")).game
    if spec["kind"] == "task":
        from cirl_mujoco.domains import registry

        return registry.load(spec["name"]).game
    from cirl_mujoco.core.random_games import stochastic_game

    return stochastic_game(spec["seed"], **STOCHASTIC)


def worker(job: dict) -> dict:
    """Solve one game with one method in this process; returns value, seconds and stats."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    from cirl_mujoco.core import solve

    game = build_game(job["game"])
    method, options = METHODS[job["label"]]
    if method == "pomdp-py":
        import pomdp_py  # noqa: F401  (imported before the clock starts)

        from cirl_mujoco.core.solvers.pomdp_py_bridge import pomdp_py_value

        start = time.perf_counter()
        value = pomdp_py_value(game)
        return {"value": value, "seconds": time.perf_counter() - start, "stats": {}}
    # The envelope's LPs import scipy on first use; import it before the clock starts, as for pomdp-py,
    # so no timed solve pays a one-off import that the others do not.
    import scipy.optimize  # noqa: F401

    result = solve(game, method, job.get("human", "rational"), job.get("beta"), **options)
    return {"value": result.value, "seconds": result.stats["seconds"], "stats": result.stats}


def run_job(job: dict, limit: float, what: str) -> tuple[dict | None, str | None]:
    """(result, None) if the job finished within `limit` seconds, else (None, why not); says what it
    runs, and that it still does every HEARTBEAT_S seconds."""
    print(f"    {what}: {job['label']} (limit {limit:g} s) ...", flush=True)
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, __file__, "--worker", json.dumps(job)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    while True:
        waited = time.perf_counter() - start
        try:
            out, err = proc.communicate(timeout=min(HEARTBEAT_S, max(0.1, limit - waited)))
            break
        except subprocess.TimeoutExpired:
            waited = time.perf_counter() - start
            if waited >= limit:
                proc.kill()
                proc.communicate()
                return None, f"did not finish within {limit:g} s"
            print(f"      ... {job['label']} still running after {waited:.0f} s", flush=True)
    if proc.returncode != 0:
        lines = (err or out).strip().splitlines()
        return None, lines[-1] if lines else f"exit status {proc.returncode}"
    return json.loads(out.strip().splitlines()[-1]), None


def measure(game_spec: dict, labels, limits: dict, what: str, human: str = "rational", beta=None) -> dict:
    """Every method of `labels` on one game: values, seconds, the bound, and why a method is missing."""
    from cirl_mujoco.core.solvers.bounds import full_information_bound
    from cirl_mujoco.core.solvers.naive import DEFAULT_MAX_ACTIONS, coordinator_actions
    from cirl_mujoco.core.solvers.pomdp_py_bridge import policy_trees_log10

    game = build_game(game_spec)
    row = {
        "game": game_spec,
        "states": game.num_states,
        "theta": game.num_theta,
        "horizon": game.horizon,
        "coordinator_actions": coordinator_actions(game),
        "upper_bound": full_information_bound(game),
        "seconds": {},
        "values": {},
        "notes": {},
    }
    for label in labels:
        if label == "pomdp-py" and policy_trees_log10(game) > POMDP_PY_MAX_TREES_LOG10:
            row["notes"][label] = f"not run: pomdp-py would enumerate 10^{policy_trees_log10(game):.3g} policy trees"
            continue
        if label == "naive" and row["coordinator_actions"] > DEFAULT_MAX_ACTIONS:
            row["notes"][label] = f"not run: {row['coordinator_actions']} coordinator actions"
            continue
        job = {"label": label, "game": game_spec, "human": human, "beta": beta}
        result, why = run_job(job, limits.get(label, limits["default"]), what)
        if result is None:
            row["notes"][label] = why
            continue
        row["seconds"][label] = result["seconds"]
        row["values"][label] = result["value"]
        if label == "generalized":
            row["max_alpha_per_state"] = result["stats"]["max_alpha_per_state"]
    exact = {k: v for k, v in row["values"].items() if k != "point-based"}
    row["values_agree"] = _agree(exact)
    if "generalized" in row["seconds"]:
        for label, seconds in row["seconds"].items():
            if label != "generalized":
                row.setdefault("over_generalized", {})[label] = seconds / row["seconds"]["generalized"]
    _print_row(what, row)
    return row


def _agree(values: dict) -> bool | None:
    if len(values) < 2:
        return None
    reference = values.get("generalized", next(iter(values.values())))
    tol = AGREE_POMDP_PY if "pomdp-py" in values else AGREE_EXACT
    return all(abs(v - reference) <= tol for v in values.values())


def _print_row(what: str, row: dict) -> None:
    times = "  ".join(f"{k} {v:.3f}s" for k, v in row["seconds"].items())
    values = "  ".join(f"{k} {v:.6f}" for k, v in row["values"].items())
    ratios = "  ".join(f"{k}/gen {v:.3g}x" for k, v in row.get("over_generalized", {}).items())
    print(f"  {what} |S|={row['states']} |Θ|={row['theta']} H={row['horizon']}: {times}", flush=True)
    print(f"      values {values}  bound {row['upper_bound']:.6f}  agree={row['values_agree']}  {ratios}", flush=True)
    for label, why in row["notes"].items():
        print(f"      {label}: {why}", flush=True)


def chef_spec(recipes, horizon: int, first: str = "human") -> dict:
    return {"kind": "chef", "recipes": [list(map(int, r)) for r in recipes], "horizon": horizon, "first": first}


def floors(sections: dict) -> dict:
    """The floors of issues 4 and 9, each with the figures it is judged on."""
    out = {}
    sweep = sections["sweep"]
    for slow, name in (("naive", "naive_vs_generalized"), ("pomdp-py", "exact_vs_pomdp_py")):
        rows = [r for r in sweep + sections["pomdp_py"] if slow in r["seconds"] and "generalized" in r["seconds"]]
        if rows:
            r = max(rows, key=lambda r: r["seconds"][slow])  # the largest size the slower method finished
            ratio = r["over_generalized"][slow]
            out[name] = {"theta": r["theta"], "horizon": r["horizon"], "ratio": ratio,
                         "values_agree": r["values_agree"], "met": ratio >= 100 and bool(r["values_agree"])}
    chef = sections["specs"]["chef-world"]["seconds"].get("generalized")
    out["chef_4x4_horizon6_exact"] = {"generalized_s": chef, "met": chef is not None and chef < 10}
    ten = next(r for r in sweep if r["theta"] == 10)["seconds"].get("generalized")
    out["theta10_3_ingredients_under_1s"] = {"generalized_s": ten, "met": ten is not None and ten < 1}
    stochastic = [r["seconds"].get("generalized") for r in sections["stochastic"]]
    out["stochastic_under_1s"] = {"generalized_s": stochastic,
                                  "met": all(s is not None and s < 1 for s in stochastic)}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write the figures here")
    parser.add_argument("--full", action="store_true", help="naive to |Θ| = 7, 10 minutes for slow baselines")
    parser.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated, of {', '.join(SECTIONS)}")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(json.loads(args.worker))))
        return 0
    run = args.sections.split(",")
    unknown = sorted(set(run) - set(SECTIONS))
    if unknown:
        parser.error(f"unknown section(s) {', '.join(unknown)} (known: {', '.join(SECTIONS)})")

    from cirl_mujoco.domains.kitchen.game import random_recipes
    from cirl_mujoco.experiments.office_general import compare, format_table
    from cirl_mujoco.results import package_versions, write_json

    slow = 600.0 if args.full else 120.0
    limits = {"default": 60.0, "naive": slow, "envelope": slow, "pomdp-py": 120.0}
    sections: dict = {"sweep": [], "curve": [], "pomdp_py": [], "stochastic": [], "specs": {}, "boltzmann": {}}

    if "sweep" in run:
        print("sweep: 3 ingredients, recipes of 3 units, horizon 6", flush=True)
    for k in range(2, 11) if "sweep" in run else ():
        labels = ["generalized", "envelope", "pomdp-py"] + (["naive"] if k <= (7 if args.full else 5) else [])
        sections["sweep"].append(measure(chef_spec(random_recipes(3, k, 3, seed=0), 6), labels, limits, f"|Θ|={k}"))

    if "curve" in run:
        print("curve: 4 ingredients, recipes of 3 units, horizon 6", flush=True)
    envelope_finishes = True
    for k in range(8, 17) if "curve" in run else ():
        labels = ["generalized"] + (["envelope"] if envelope_finishes else [])
        row = measure(chef_spec(random_recipes(4, k, 3, seed=0), 6), labels, limits, f"|Θ|={k}")
        envelope_finishes = "envelope" in row["seconds"]
        sections["curve"].append(row)

    if "pomdp-py" in run:
        print("pomdp-py's reach: one-unit recipes, horizon 1", flush=True)
    for n in (2, 3, 4) if "pomdp-py" in run else ():
        recipes = [[int(i == j) for i in range(n)] for j in range(n)]
        sections["pomdp_py"].append(
            measure(chef_spec(recipes, 1), ["generalized", "naive", "pomdp-py"], limits, f"{n} ingredients")
        )

    if "stochastic" in run:
        print("stochastic: 3 states, |A_H| = 2, |A_R| = 3, |Θ| = 4, horizon 4, γ = 0.9", flush=True)
    for seed in range(5 if args.full else 2) if "stochastic" in run else ():
        labels = ["generalized", "naive", "point-based", "envelope"]
        sections["stochastic"].append(measure({"kind": "stochastic", "seed": seed}, labels, limits, f"seed {seed}"))

    if "specs" in run:
        print("specs: every chef-world task", flush=True)
    for name in ("chef-world-small", "chef-world", "chef-world-large", "chef-world-shared", "chef-world-malik") \
            if "specs" in run else ():
        spec = {"kind": "task", "name": name}
        sections["specs"][name] = measure(spec, ["generalized", "point-based", "naive"], limits, name)

    if "boltzmann" in run:
        print("boltzmann: β = 5", flush=True)
    for name in ("chef-world-small", "chef-world", "chef-world-shared", "chef-world-malik") \
            if "boltzmann" in run else ():
        spec = {"kind": "task", "name": name}  # exact refuses all but the smallest, and says why
        sections["boltzmann"][name] = measure(spec, ["generalized", "point-based"], limits, name, "boltzmann", 5.0)

    office = compare(101) if "office" in run else None
    if office is not None:
        print(format_table(office))
    result = {
        **sections,
        "sections_run": run,
        "floors": floors(sections) if set(run) == set(SECTIONS) else {},
        "office": office,
        "limits_s": limits,
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine()},
        "versions": package_versions(),
    }
    for name, floor in result["floors"].items():
        print(f"floor {name}: {floor}")
    if args.json:
        write_json(args.json, result)
        print(f"results JSON: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
