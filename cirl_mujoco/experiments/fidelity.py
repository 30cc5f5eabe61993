"""The fidelity experiment: how far physics is from the abstraction it is planned on, measured.

Each unit is one seeded episode of a finite-game task (office supplies, ChefWorld) at a given
randomization level: θ is drawn from the episode's seed out of the game's prior (uniform on the
office's θ grid, a uniform recipe in ChefWorld), the episode is played in physics and, with the same
seed and agents, on the abstract game. Its row records every primitive's outcome, every plan's
status with the counts it changed (read back) beside the counts it meant to change, both returns
and both outcomes. From the rows:
- success rate per primitive kind (pick, place, move) of the Jaco, and of the hand proxy;
- the Jaco's pick success by object class (box, cylinder, sphere, tall box: `scene.objects`,
  sim/objects.py), and by approach (top, side: sim/grasp_planner.py), and by both ("tall box/side");
- human success: the share of H's actions meant to move something (a wait is not counted) whose
  status is ok, the rate at which the hand proxy did what H chose (below 1 only where it can
  fail: `scene.human.fumble_rate`, docs/physics.md);
- outcome agreement: the share of episodes whose physical outcome (tray counts; pot contents and
  whether the dish is ruined) equals the abstract prediction;
- ok-but-wrong: the share of "ok" statuses whose read-back effect differs from the intended one
  (an honest executor keeps this at 0);
- the return gap, physical minus abstract, with a bootstrap 95% interval;
- the tool point's largest distance from its straight segments: the largest over the episodes and
  the median of each episode's largest;
each rate with its Wilson 95% interval and n. The result names the arm's controller
(`scene.controller`, e.g. `--set scene.controller=osc`) beside the level.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from cirl_mujoco.domains import registry
from cirl_mujoco.experiments.episodes import agents_for
from cirl_mujoco.experiments.runner import run_stored
from cirl_mujoco.results import stamp, write_json

KINDS = ("pick", "place", "move")


def wilson(successes: int, n: int, z: float = 1.959963984540054) -> dict:
    """Rate with its Wilson score interval (95% by default); n = 0 gives nulls."""
    if n == 0:
        return {"rate": None, "low": None, "high": None, "n": 0}
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"rate": p, "low": max(0.0, min(p, centre - half)), "high": min(1.0, max(p, centre + half)), "n": n}


def bootstrap_mean(values, seed: int = 0, draws: int = 2000) -> dict:
    """Mean with a percentile-bootstrap 95% interval (seeded, so reruns agree)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"mean": None, "low": None, "high": None, "n": 0}
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, size=(draws, values.size))].mean(axis=1)
    return {"mean": float(values.mean()), "low": float(np.quantile(means, 0.025)),
            "high": float(np.quantile(means, 0.975)), "n": int(values.size)}


def object_class(physical: dict, item: str | None) -> str | None:
    """The class ("box", "cylinder", "sphere", "tall box") of the item a primitive handled: as the object
    set drew it (the scene's recorded draws), else its template's, a box in every task; None for a
    primitive without an item (a move, home, settle)."""
    if item is None:
        return None
    drawn = physical.get("randomization", {}).get("draws", {}).get("objects", {})
    if item not in drawn:
        return "box"
    return drawn[item].get("class", drawn[item]["shape"])


def episode_row(task_name: str, overrides: dict, seed: int, robot: str, human: str, beta=None) -> dict:
    """One fidelity episode (physics and abstraction, same seed and agents) as a JSON-ready row."""
    task = registry.load(task_name, seed=seed, overrides=overrides)
    theta = task.theta_label(task.sample_theta(seed))
    agents = agents_for(task, robot, human, beta)
    common = {task.theta_option: theta, "robot": robot, "human": human, "beta": beta, "agents": agents}
    physical = task.run_episode(physics=True, record=False, **common)
    abstract = task.run_episode(physics=False, **common)
    keys = task.outcome_keys
    return {
        "seed": seed,
        "theta": theta,
        "return_physical": physical["return"],
        "return_abstract": abstract["return"],
        "outcome_physical": {k: physical[k] for k in keys},
        "outcome_abstract": {k: abstract[k] for k in keys},
        "agree": all(physical[k] == abstract[k] for k in keys),
        "primitives": [
            {"actor": p["actor"], "kind": p["kind"], "success": p["success"], "item": p["item"],
             "class": object_class(physical, p["item"]),
             "approach": p.get("approach", "top") if p["actor"] == "robot" and p["item"] is not None else None}
            for p in physical["primitives"]
        ],
        "actions": [{"actor": s["actor"], "status": s["status"], "effect": s["effect"], "intended": s["intended"]}
                    for s in physical["statuses"]],
        "stopped_early": physical["stopped_early"],
        "max_deviation_m": physical["max_deviation_m"],
        "sim_seconds": physical["sim_seconds"],
    }


def summarize(rows: list[dict], seed: int = 0) -> dict:
    """The experiment's figures from its rows (see the module docstring)."""
    by_actor: dict[str, dict[str, list[bool]]] = {}
    for row in rows:
        for p in row["primitives"]:
            by_actor.setdefault(p["actor"], {}).setdefault(p["kind"], []).append(p["success"])
    primitives = {actor: {kind: wilson(sum(v), len(v)) for kind, v in kinds.items() if kind in KINDS}
                  for actor, kinds in sorted(by_actor.items())}
    robot = by_actor.get("robot", {})
    picks_by_class: dict[str, list[bool]] = {}
    picks_by_approach: dict[str, list[bool]] = {}
    picks_by_both: dict[str, list[bool]] = {}
    for row in rows:
        for p in row["primitives"]:
            if p["actor"] == "robot" and p["kind"] == "pick":
                approach = p.get("approach") or "top"  # rows written before approaches were recorded
                picks_by_class.setdefault(p["class"], []).append(p["success"])
                picks_by_approach.setdefault(approach, []).append(p["success"])
                picks_by_both.setdefault(f"{p['class']}/{approach}", []).append(p["success"])
    actions = [a for row in rows for a in row["actions"]]
    ok = [a for a in actions if a["status"] == "ok"]
    statuses: dict[str, int] = {}
    for a in actions:
        statuses[a["status"]] = statuses.get(a["status"], 0) + 1
    gaps = [row["return_physical"] - row["return_abstract"] for row in rows]
    human = [a for a in actions if a["actor"] == "human" and a["intended"]]
    return {
        "episodes": len(rows),
        "pick_success": wilson(sum(robot.get("pick", [])), len(robot.get("pick", []))),
        "place_success": wilson(sum(robot.get("place", [])), len(robot.get("place", []))),
        "move_success": wilson(sum(robot.get("move", [])), len(robot.get("move", []))),
        "pick_success_by_class": {cls: wilson(sum(v), len(v)) for cls, v in sorted(picks_by_class.items())},
        "pick_success_by_approach": {a: wilson(sum(v), len(v)) for a, v in sorted(picks_by_approach.items())},
        "pick_success_by_class_and_approach": {k: wilson(sum(v), len(v)) for k, v in sorted(picks_by_both.items())},
        "primitives": primitives,
        "human_success": wilson(sum(a["status"] == "ok" for a in human), len(human)),
        "outcome_agreement": wilson(sum(row["agree"] for row in rows), len(rows)),
        "ok_but_wrong": wilson(sum(a["effect"] != a["intended"] for a in ok), len(ok)),
        "return_gap": {
            **bootstrap_mean(gaps, seed),
            "physical_mean": float(np.mean([r["return_physical"] for r in rows])) if rows else None,
            "abstract_mean": float(np.mean([r["return_abstract"] for r in rows])) if rows else None,
        },
        "statuses": dict(sorted(statuses.items())),
        "stopped_early": sum(row["stopped_early"] is not None for row in rows),
        "max_deviation_m": max((row["max_deviation_m"] for row in rows), default=0.0),
        "median_deviation_m": float(np.median([row["max_deviation_m"] for row in rows])) if rows else None,
    }


def plot(summary: dict, title: str, path) -> None:
    """Success rates with their Wilson 95% intervals, beside the return gap's bootstrap interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, rates, lows, highs = [], [], [], []
    for name in ("pick_success", "place_success", "move_success", "human_success", "outcome_agreement",
                 "ok_but_wrong"):
        figure = summary[name]
        if figure["n"]:
            labels.append(f"{name.replace('_', ' ')}\n(n={figure['n']})")
            rates.append(figure["rate"])
            lows.append(max(0.0, figure["rate"] - figure["low"]))
            highs.append(max(0.0, figure["high"] - figure["rate"]))
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [3, 1]})
    left.bar(range(len(rates)), rates, yerr=[lows, highs], capsize=4, color="#4c72b0")
    left.set_xticks(range(len(rates)), labels, fontsize=8)
    left.set_ylim(0, 1.05)
    left.set_ylabel("rate (error bars: Wilson 95% interval)")
    gap = summary["return_gap"]
    if gap["n"]:
        below, above = max(0.0, gap["mean"] - gap["low"]), max(0.0, gap["high"] - gap["mean"])
        right.errorbar([0], [gap["mean"]], yerr=[[below], [above]],
                       fmt="o", capsize=6, color="#c44e52")
    right.axhline(0.0, color="grey", lw=0.8)
    right.set_xticks([0], [f"return gap\n(n={gap['n']})"], fontsize=8)
    right.set_ylabel("physical − abstract return (bootstrap 95%)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclass(frozen=True)
class EpisodeUnit:
    """One fidelity episode, named by its seed."""

    seed: int

    @property
    def uid(self) -> str:
        return f"episode/{self.seed}"

    size = 1


def execute_unit(task_name: str, overrides: dict, robot: str, human: str, beta, unit: EpisodeUnit) -> list[dict]:
    return [episode_row(task_name, overrides, unit.seed, robot, human, beta)]


def default_out(config: dict) -> Path:
    """out/fidelity-<task>-<level>-<hash of the config>: the same config resumes."""
    digest = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:10]
    return Path("out") / f"fidelity-{config['task']}-{config['level']}-{digest}"


def run(config: dict, episodes: int, out: Path, workers: int = 1, executor: str = "local", address=None) -> dict:
    """Run (or resume) `episodes` episodes (seeds config.seed ...) into `out`; returns the result,
    also written to <out>/fidelity.json with the plot <out>/fidelity.png.

    config: task (a finite-game task's name), level, overrides (spec overrides, the level's
    included), robot, human, beta, seed. The number of episodes is not part of it, so a rerun with
    more episodes keeps the ones done."""
    units = [EpisodeUnit(config["seed"] + i) for i in range(episodes)]
    run_info = {"experiment": "fidelity", "seed": config["seed"], "config": config}
    execute = partial(execute_unit, config["task"], config["overrides"], config["robot"], config["human"],
                      config["beta"])
    rows = run_stored(out, run_info, units, execute, f"fidelity {config['task']} ({config['level']})",
                      workers, executor, address)
    ordered = [row for unit in units for row in rows[unit.uid]]
    figures = summarize(ordered, config["seed"])
    controller = registry.load(config["task"], overrides=config["overrides"]).config["scene"]["controller"]
    result = stamp({"experiment": "fidelity", "task": config["task"], "level": config["level"],
                    "controller": controller, **figures, "rows": f"{out}/trials.jsonl"}, config, config["seed"])
    write_json(out / "fidelity.json", result)
    plot(figures, f"fidelity of {config['task']} at level {config['level']}, {controller}: "
                  f"{config['robot']} robot, {config['human']} human, n = {len(ordered)} episodes",
         out / "fidelity.png")
    return result


def _rate(f: dict) -> str:
    return "n/a" if not f["n"] else f"{f['rate']:.3f} [{f['low']:.3f}, {f['high']:.3f}] (n={f['n']})"


def format_summary(result: dict) -> str:
    def rate(name: str) -> str:
        return _rate(result[name])

    gap = result["return_gap"]
    return "\n".join([
        f"fidelity of {result['task']} at level {result['level']}, controller {result['controller']}, "
        f"{result['episodes']} episodes (95% Wilson intervals):",
        f"  pick success (Jaco):   {rate('pick_success')}",
        *(f"    {cls + ':':<19}{_rate(f)}" for cls, f in result["pick_success_by_class"].items()),
        *(f"    {a + ' approach:':<19}{_rate(f)}" for a, f in result.get("pick_success_by_approach", {}).items()),
        *(f"    {k + ':':<19}{_rate(f)}" for k, f in result.get("pick_success_by_class_and_approach", {}).items()
          if len(result.get("pick_success_by_approach", {})) > 1),
        f"  place success (Jaco):  {rate('place_success')}",
        f"  human success (hand):  {rate('human_success')}",
        f"  outcome agreement:     {rate('outcome_agreement')}",
        f"  ok but wrong:          {rate('ok_but_wrong')}",
        f"  return gap (phys − abstract): {gap['mean']:+.4f} [{gap['low']:+.4f}, {gap['high']:+.4f}] "
        f"(bootstrap 95%); physical mean {gap['physical_mean']:.4f}, abstract {gap['abstract_mean']:.4f}",
        f"  tool off its segment:  largest {result['max_deviation_m'] * 1000:.1f} mm, "
        f"median of the episodes' largest {result['median_deviation_m'] * 1000:.1f} mm",
        f"  statuses: {result['statuses']}",
    ])
