"""Solver benchmark (issue 4): naive reduction vs generalized update vs pomdp-py on ChefWorld.

For each ChefWorld size the same coordination POMDP is solved by the naive reduction (decision rules
enumerated), by the generalized update, and by pomdp-py's exact value iteration (policy trees), each
in its own subprocess with a time limit, so nothing can hang the run: a method that is refused or
runs out of time is null in the JSON, with the reason under "notes". Also reported: the ChefWorld
4-ingredient, |Θ| = 4, horizon 6 exact solve, the largest spec solved exactly and point-based with
its gap to the full-information upper bound, and the office-supply game solved as a general game.

    .venv/bin/python scripts/bench_solvers.py [--json PATH] [--full]

The default run takes a few minutes; --full extends the |Θ| sweep and gives naive its 10 minutes.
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
MEMORY_LIMIT = 4 * 2**30


def worker(job: dict) -> dict:
    """Solve one game with one method in this process; returns value, seconds and stats."""
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    from cirl_mujoco.core import solve
    from cirl_mujoco.domains.chef_world_game import chef_world

    game = chef_world(job["recipes"], job["horizon"], first=job.get("first", "human")).game
    if job["method"] == "pomdp-py":
        import pomdp_py  # noqa: F401  (imported before the clock starts)

        from cirl_mujoco.core.solvers.pomdp_py_bridge import pomdp_py_value

        start = time.perf_counter()
        value = pomdp_py_value(game)
        return {"value": value, "seconds": time.perf_counter() - start, "stats": {}}
    # The pruning LPs import scipy on first use; import it before the clock starts, as for pomdp-py,
    # so no timed solve pays a one-off import that the others do not.
    import scipy.optimize  # noqa: F401

    result = solve(game, job["method"], **job.get("options", {}))
    return {"value": result.value, "seconds": result.stats["seconds"], "stats": result.stats}


def run_job(job: dict, limit: float) -> tuple[dict | None, str | None]:
    """(result, None) if the job finished within `limit` seconds, else (None, why not)."""
    try:
        done = subprocess.run(
            [sys.executable, __file__, "--worker", json.dumps(job)],
            capture_output=True,
            text=True,
            timeout=limit,
        )
    except subprocess.TimeoutExpired:
        return None, f"did not finish within {limit:g} s"
    if done.returncode != 0:
        lines = (done.stderr or done.stdout).strip().splitlines()
        return None, lines[-1] if lines else f"exit status {done.returncode}"
    return json.loads(done.stdout.strip().splitlines()[-1]), None


def measure(recipes, horizon: int, limits: dict, methods=("generalized", "naive", "pomdp-py")) -> dict:
    """One row of the benchmark: every method on ChefWorld(recipes, horizon)."""
    from cirl_mujoco.core.solvers.naive import DEFAULT_MAX_ACTIONS, coordinator_actions
    from cirl_mujoco.core.solvers.pomdp_py_bridge import policy_trees_log10
    from cirl_mujoco.domains.chef_world_game import chef_world

    game = chef_world(recipes, horizon).game
    row = {
        "theta": game.num_theta,
        "ingredients": len(recipes[0]),
        "horizon": horizon,
        "states": game.num_states,
        "recipes": [list(map(int, r)) for r in recipes],
        "coordinator_actions": coordinator_actions(game),
        "naive_s": None,
        "generalized_s": None,
        "pomdp_py_s": None,
        "values": {},
        "notes": {},
    }
    trees_log10 = policy_trees_log10(game)
    for method in methods:
        key = method.replace("-", "_")
        if method == "pomdp-py" and trees_log10 > POMDP_PY_MAX_TREES_LOG10:
            row["notes"][key] = f"not run: pomdp-py would enumerate 10^{trees_log10:.3g} policy trees"
            continue
        if method == "naive" and row["coordinator_actions"] > DEFAULT_MAX_ACTIONS:
            row["notes"][key] = f"not run: {row['coordinator_actions']} coordinator actions"
            continue
        job = {"method": method, "recipes": row["recipes"], "horizon": horizon}
        result, why = run_job(job, limits[method])
        if result is None:
            row["notes"][key] = why
            continue
        row[f"{key}_s"] = result["seconds"]
        row["values"][key] = result["value"]
    row["values_agree"] = _agree(row["values"])
    for key in ("naive", "pomdp_py"):
        if row[f"{key}_s"] is not None and row["generalized_s"]:
            row[f"{key}_over_generalized"] = row[f"{key}_s"] / row["generalized_s"]
    return row


def _agree(values: dict) -> bool | None:
    if len(values) < 2:
        return None
    reference = values.get("generalized", next(iter(values.values())))
    tol = AGREE_POMDP_PY if "pomdp_py" in values else AGREE_EXACT
    return all(abs(v - reference) <= tol for v in values.values())


def largest_exact_and_point_based(limit: float) -> dict:
    """The largest chef-world spec: generalized exact within `limit`, and point-based with its gap."""
    from cirl_mujoco.domains import registry

    task = registry.load("chef-world-large")
    cfg = task.config["game"]
    out = {
        "task": task.name,
        "theta": task.game.num_theta,
        "states": task.game.num_states,
        "horizon": cfg["horizon"],
        "ingredients": len(cfg["recipes"][0]),
    }
    for method in ("generalized", "point-based"):
        job = {"method": method, "recipes": cfg["recipes"], "horizon": cfg["horizon"]}
        result, why = run_job(job, limit)
        key = method.replace("-", "_")
        out[key] = (
            why
            if result is None
            else {
                "value": result["value"],
                "seconds": result["seconds"],
                **{k: result["stats"][k] for k in ("upper_bound", "gap") if k in result["stats"]},
            }
        )
    return out


def floors(rows: list[dict], chef_row: dict) -> dict:
    """The issue's three floors, each with the figures it is judged on."""
    out = {}
    for slow, name in (("naive", "naive_vs_generalized"), ("pomdp_py", "exact_vs_pomdp_py")):
        done = [r for r in rows if r[f"{slow}_s"] is not None and r["generalized_s"] is not None]
        if done:
            r = max(done, key=lambda r: r[f"{slow}_s"])  # the largest size the slower method finished
            ratio = r[f"{slow}_over_generalized"]
            out[name] = {
                "theta": r["theta"],
                "ingredients": r["ingredients"],
                "horizon": r["horizon"],
                "ratio": ratio,
                "values_agree": r["values_agree"],
                "met": ratio >= 100 and bool(r["values_agree"]),
            }
    seconds = chef_row["generalized_s"]
    out["chef_4x4_horizon6_exact"] = {"generalized_s": seconds, "met": seconds is not None and seconds < 10}
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", metavar="PATH", help="write the figures here")
    parser.add_argument("--full", action="store_true", help="|Θ| up to 7 and 10 minutes for naive")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(json.loads(args.worker))))
        return 0

    from cirl_mujoco.domains.chef_world import default_config
    from cirl_mujoco.domains.chef_world_game import random_recipes
    from cirl_mujoco.experiments.office_general import compare, format_table
    from cirl_mujoco.results import package_versions, write_json

    limits = {"generalized": 60.0, "naive": 600.0 if args.full else 120.0, "pomdp-py": 120.0}
    rows = []
    # |Θ| sweep: 3 ingredients, recipes of 3 units, horizon 6 (the naive action count grows as 4^|Θ|).
    for k in range(2, 8 if args.full else 6):
        rows.append(measure(random_recipes(3, k, 3, seed=0).tolist(), 6, limits))
        _print_row(rows[-1])
    # pomdp-py's reach: one-unit recipes (one per ingredient) at horizon 1; policy trees explode past it.
    for n in (2, 3, 4):
        rows.append(measure([[int(i == j) for i in range(n)] for j in range(n)], 1, limits))
        _print_row(rows[-1])
    chef = default_config()["game"]
    chef_row = measure(chef["recipes"], chef["horizon"], limits)
    rows.append(chef_row)
    _print_row(chef_row)

    large = largest_exact_and_point_based(limits["generalized"])
    print(
        f"{large['task']} (|Θ| = {large['theta']}, {large['states']} states, horizon {large['horizon']}): "
        f"generalized {large['generalized']}, point-based {large['point_based']}"
    )
    office = compare(101)
    print(format_table(office))
    result = {
        "sizes": rows,
        "floors": floors(rows, chef_row),
        "largest_spec": large,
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


def _print_row(row: dict) -> None:
    def fmt(x):
        return "   null" if x is None else f"{x:8.3f}s"

    ratios = "  ".join(
        f"{k.split('_over')[0]}/gen {row[k]:.0f}x" for k in row if k.endswith("_over_generalized")
    )
    print(
        f"|Θ|={row['theta']} n={row['ingredients']} H={row['horizon']} |S|={row['states']:4d}  "
        f"naive {fmt(row['naive_s'])}  generalized {fmt(row['generalized_s'])}  "
        f"pomdp-py {fmt(row['pomdp_py_s'])}  agree={row['values_agree']}  {ratios}",
        flush=True,
    )
    for method, why in row["notes"].items():
        print(f"    {method}: {why}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
