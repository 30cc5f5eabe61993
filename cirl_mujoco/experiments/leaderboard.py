"""`leaderboard`: every built-in robot against every human model on every task, in one table.

For each task and human model, every robot that applies (an apprenticeship-only agent such as
`aware` or `best-response` does not apply to ChefWorld; an agent of another game family, such as
`cirl-exact` or `instructive` across finite games and goal reaching, does not apply; nor does a
solver that refuses the game's size: the table says n/a and why) plays the same N seeded episodes as the references
(`random`, `prior`, the cell's best fixed plan where its game has one, `oracle`), and is scored as
in `evaluate`. Everything goes through one results store in
the output folder, so an interrupted leaderboard resumes; the table is written as Markdown, JSON
and a PNG of the normalized scores.
"""

from __future__ import annotations

import functools
import json
import time
from pathlib import Path

from cirl_mujoco.agents import population
from cirl_mujoco.agents.registry import FAMILIES, HUMANS, ROBOTS, is_outside_name, is_privileged
from cirl_mujoco.domains import registry
from cirl_mujoco.errors import OtherFamilyError, UnknownNameError, UserError
from cirl_mujoco.experiments.episodes import (
    BLIND,
    EpisodeUnit,
    agents_for,
    agents_record,
    episode_row,
    isolation_of,
    summarize,
)
from cirl_mujoco.experiments.evaluate import references_for, strip
from cirl_mujoco.experiments.runner import run_stored
from cirl_mujoco.results import stamp, write_json
from cirl_mujoco.splits import split_record

DEFAULT_TASKS = ("office-supplies-rounds", "chef-world-shared", "chef-world-trio", "goal-reaching-k10")
# On the abstraction: the headline column, then each population member (finite games' teacher is
# `rational`, goal reaching's `instructive`; each is n/a on the other family).
DEFAULT_HUMANS = (population.NAME, "rational", "instructive",
                  *dict.fromkeys(m.name for m in population.members("finite")[1:]))
# In physics: the headline column only. Every member at 20 episodes a cell is ten times the work
# (about 45 minutes on 2 cores against the headline's 5); a member's cell in physics is one
# `--humans NAME` away.
DEFAULT_PHYSICS_HUMANS = (population.NAME,)


def applicable(task, robot: str, human: str, beta, robot_args=None, human_args=None, user=None) -> str | None:
    """None if the pair can play the task (outside agents run as the OS user `user` if given), else
    the one-line reason it cannot. Resetting the agents solves what they need, which the workers
    then reuse (forked) or redo (Ray)."""
    why = _inapplicable(task, robot, human, beta, robot_args, human_args, user)
    return None if why is None else why[0]


def _inapplicable(task, robot: str, human: str, beta, robot_args=None, human_args=None,
                  user=None) -> tuple[str, bool] | None:
    """(reason, whether an agent belongs to another game family), or None if the pair can play.
    The population applies where the robot plays with every member."""
    theta = task.sample_theta(0)
    try:
        if population.joined(human) is not None:
            humans = [(m.human, m.beta) for m in population.members(task.family, human)]
        else:
            humans = [population.resolve(task.family, human, beta, 0)[:2]]
        for human_name, human_beta in humans:
            robot_agent, human_agent = agents_for(task, robot, human_name, human_beta, robot_args, human_args, user)
            robot_agent.reset(task.human_info(0, theta) if is_privileged(robot) else task.info(0))
            human_agent.reset(task.human_info(0, theta))
    except UserError as err:
        return " ".join(str(err).split()), isinstance(err, OtherFamilyError)
    return None


def check_names(config: dict) -> None:
    """UnknownNameError for a robot or human model that no task of any family could play: a typo is
    refused before any work, not listed as n/a in every cell."""
    members = {m.name for family in FAMILIES for m in population.members(family)} | {population.NAME}
    for kind, names, known in (("robot", config["robots"], set(ROBOTS)),
                               ("human model", config["humans"], set(HUMANS) | members)):
        for name in names:
            if name not in known and not is_outside_name(name, kind):
                raise UnknownNameError(f"unknown {kind} '{name}' (known: {', '.join(sorted(known))}; "
                                       "or module:attr, or an installed plug-in's name)")


def plan(config: dict) -> tuple[list[dict], list[dict]]:
    """(entries, skipped): every (task, human, robot) that applies, and those that do not, with why.
    A leaderboard none of whose cells applies is refused (a UserError giving the first reason)."""
    check_names(config)
    entries, skipped = [], []
    for task_name in config["tasks"]:
        task = registry.load(task_name, seed=0)
        for human in config["humans"]:
            beta = config["beta"] if human == "boltzmann" else None
            for robot in config["robots"]:
                why = _inapplicable(task, robot, human, beta, user=config["agent_user"])
                row = {"task": task.name, "human": human, "beta": beta, "robot": robot}
                if why is None:
                    entries.append({**row, "family": task.family})
                else:
                    skipped.append({**row, "why": why[0], "other_family": why[1]})
    if not entries:
        first = skipped[0]
        raise UserError(f"no robot × human model × task of this leaderboard can be played ({len(skipped)} "
                        f"tried); {first['robot']} × {first['human']} on {first['task']}: {first['why']}")
    return entries, skipped


def run(config: dict, episodes: int, out: Path, workers: int = 1, executor: str = "local", address=None,
        key: str | None = None) -> dict:
    """config: tasks, humans, robots, beta, physics, seed, split, key_fingerprint, agent_user; `key`
    is the test key itself (never stored). Writes leaderboard.{json,md,png} in `out`; an entry
    where outside agents play says how they were isolated (`isolation`, by role)."""
    entries, skipped = plan(config)
    families = {e["task"]: e["family"] for e in entries}

    @functools.cache
    def agents(task, human, robot):  # an outside agent's code is fingerprinted once a cell, not an episode
        return agents_record(robot, human, families[task], None, None, config["agent_user"])

    def unit(task, human, beta, robot, i):
        return EpisodeUnit(task, robot, human, config["seed"] + i, config["physics"], beta, "{}", config["split"],
                           config["key_fingerprint"], agents(task, human, robot))

    references = {}  # (task, human, beta) -> {reference: its robot}, as evaluate measures a cell
    for e in entries:
        cell = (e["task"], e["human"], e["beta"])
        if cell not in references:
            references[cell] = references_for({"task": e["task"], "overrides": {}, "human": e["human"],
                                               "beta": e["beta"]}, families[e["task"]])
    wanted = {(e["task"], e["human"], e["beta"], robot) for e in entries
              for robot in (e["robot"], *references[(e["task"], e["human"], e["beta"])].values())}
    units = [unit(*cell, i) for cell in sorted(wanted, key=str) for i in range(episodes)]
    start = time.perf_counter()
    run_info = {"experiment": "leaderboard", "seed": config["seed"], "config": config}
    done = run_stored(out, run_info, units, functools.partial(episode_row, key=key), "leaderboard", workers,
                      executor, address, reuse_rows=True)

    def rows_of(task, human, beta, robot):
        return [strip(done[unit(task, human, beta, robot, i).uid][0]) for i in range(episodes)]

    table = []
    for e in entries:
        key_ = (e["task"], e["human"], e["beta"])
        refs = references[key_]
        summary = summarize({"robot": rows_of(*key_, e["robot"]),
                             **{name: rows_of(*key_, robot) for name, robot in refs.items()}}, config["seed"])
        summary["blind_plan"] = refs.get(BLIND)
        cell = {k: v for k, v in e.items() if k != "family"}
        figures = ("return", "normalized_score", "floor", "blind_plan", "statuses", "episodes")
        isolated = isolation_of(json.loads(agents(e["task"], e["human"], e["robot"])))
        table.append({**cell, **({"isolation": isolated} if isolated else {}), **{k: summary[k] for k in figures}})
    result = stamp({"experiment": "leaderboard", "episodes": episodes, "physics": config["physics"],
                    **split_record(config["split"], key), "entries": table, "not_applicable": skipped,
                    "wall_seconds": time.perf_counter() - start}, config, config["seed"])
    write_json(out / "leaderboard.json", result)
    (out / "leaderboard.md").write_text(markdown(result, config))
    plot(result, out / "leaderboard.png")
    return result


def _cell(figure) -> str:
    """mean [low, high]; ↑ where the mean passes 1: the robot earned more with this human than the
    oracle did (a teaching human is the best partner of a robot that reads teaching, not of one
    that knows θ)."""
    if figure["mean"] is None:
        return "n/a"
    above = " ↑" if figure["mean"] > 1.0 + 1e-9 else ""
    return f"{figure['mean']:.2f} [{figure['low']:.2f}, {figure['high']:.2f}]{above}"


def markdown(result: dict, config: dict) -> str:
    """One table per task: robots down, human models across, normalized score [95% interval]."""
    sealed = "sealed by a test key" if result.get("sealed") else "not sealed"
    lines = [
        f"Normalized score (0 = the floor, the best of the robots that never infer θ: random, prior and the "
        f"cell's best fixed plan; "
        f"1 = the oracle; mean and bootstrap 95% interval over {result['episodes']} "
        f"seeded episodes per cell, {'physics' if result['physics'] else 'abstract game'}; {result.get('split')} "
        f"split, {sealed}). The population column is the headline: one member drawn per episode. "
        "↑: above 1, the robot did better with this human than the oracle did.",
        "",
    ]
    by_task: dict[str, list[dict]] = {}
    for entry in result["entries"]:
        by_task.setdefault(entry["task"], []).append(entry)
    for task, entries in by_task.items():
        humans = list(dict.fromkeys(e["human"] for e in entries))
        robots = list(dict.fromkeys(e["robot"] for e in entries))
        cells = {(e["robot"], e["human"]): e for e in entries}
        lines += [f"### {task}", "", "| robot | " + " | ".join(humans) + " |", "|---|" + "---|" * len(humans)]
        for robot in robots:
            row = [_cell(cells[(robot, h)]["normalized_score"]) if (robot, h) in cells else "n/a" for h in humans]
            lines.append(f"| {robot}{' (knows θ)' if robot == 'oracle' else ''} | " + " | ".join(row) + " |")
        lines.append("")
    if any(e["normalized_score"]["mean"] is None for e in result["entries"]):
        lines += ["n/a in a cell: the oracle earned no more than the floor, so there is no room to score in "
                  "(a human model with whom no dish can be completed, say).", ""]
    lines += _not_applicable(result["not_applicable"])
    return "\n".join(lines) + "\n"


def _not_applicable(skipped: list[dict]) -> list[str]:
    """The n/a cells grouped by reason; pairs across game families are only counted (the JSON lists them)."""
    lines = []
    by_reason: dict[tuple[str, str], list[str]] = {}
    for s in skipped:
        if not s["other_family"]:
            by_reason.setdefault((s["task"], s["why"]), []).append(f"{s['robot']} × {s['human']}")
    if by_reason:
        lines += ["Not applicable (robot × human: reason):", ""]
        lines += [f"- {task}: {', '.join(pairs)}: {why}" for (task, why), pairs in by_reason.items()]
    across = sum(s["other_family"] for s in skipped)
    if across:
        lines += ["", f"Not applicable: {across} pairs whose robot or human model plays another game family "
                      "(finite CIRL or navigation) are left out; leaderboard.json lists them."]
    return lines


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    tasks = list(dict.fromkeys(e["task"] for e in result["entries"]))
    fig, axes = plt.subplots(1, len(tasks), figsize=(6 * len(tasks), 4), squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        entries = [e for e in result["entries"] if e["task"] == task]
        humans = list(dict.fromkeys(e["human"] for e in entries))
        robots = list(dict.fromkeys(e["robot"] for e in entries))
        width = 0.8 / len(humans)
        for j, human in enumerate(humans):
            xs, ys, errs = [], [], [[], []]
            for i, robot in enumerate(robots):
                e = next((e for e in entries if e["robot"] == robot and e["human"] == human), None)
                if e is None or e["normalized_score"]["mean"] is None:
                    continue
                f = e["normalized_score"]
                xs.append(i + (j - (len(humans) - 1) / 2) * width)
                ys.append(f["mean"])
                errs[0].append(max(0.0, f["mean"] - f["low"]))
                errs[1].append(max(0.0, f["high"] - f["mean"]))
            ax.bar(xs, ys, width, yerr=np.array(errs), capsize=2, label=human)
        ax.set_xticks(range(len(robots)), robots, rotation=30, fontsize=8)
        ax.axhline(0.0, color="grey", lw=0.8)
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_title(task, fontsize=10)
        ax.set_ylabel(f"normalized score (bootstrap 95%, n={result['episodes']} per bar)")
        ax.legend(title="human model", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def default_config(tasks=None, humans=None, robots=None, beta: float = 5.0, physics: bool = True, seed: int = 0,
                   split: str = "test", key_fingerprint: str | None = None, agent_user: str | None = None):
    return {
        "tasks": list(tasks or DEFAULT_TASKS),
        "humans": list(humans or (DEFAULT_PHYSICS_HUMANS if physics else DEFAULT_HUMANS)),
        "robots": list(robots or ROBOTS),
        "beta": float(beta),
        "physics": bool(physics),
        "seed": int(seed),
        "split": split,
        "key_fingerprint": key_fingerprint,
        "agent_user": agent_user,
    }


