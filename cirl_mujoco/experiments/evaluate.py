"""`evaluate`: the benchmark's protocol for one robot against one human model on one task.

N seeded episodes of a split (`test` by default: episodes S, S+1, ... of it, each drawing its θ
from the game's prior and its scene's randomization from its root seed, splits.py; keyed, and so
unpredictable, where a test key is set) are played by the robot and, on the same seeds, by the
references every score is measured between: the floor, the best of the robots that never infer θ
(`random`, `prior` and, on finite games, the cell's best fixed plan: experiments/blind.py), scores
0, and `oracle` (knows θ) scores 1. The normalized score is (mean return − floor) / (oracle's −
floor), with a bootstrap 95% interval over the paired episodes; a robot that earns it has inferred
something, for doing nothing, acting on the prior or playing one plan blind earns at most 0.
Resumable like every experiment: rows go to the results store as they finish; a rerun on the same
folder (with more episodes, even) computes only what is missing.
"""

from __future__ import annotations

import functools
import hashlib
import json
import time
from pathlib import Path

from cirl_mujoco.experiments.episodes import (
    BLIND,
    REFERENCES,
    EpisodeUnit,
    agents_record,
    episode_row,
    isolation_of,
    summarize,
)
from cirl_mujoco.experiments.runner import run_stored
from cirl_mujoco.results import stamp, write_json
from cirl_mujoco.splits import split_record


def units_for(config: dict, robot: str, episodes: int, family: str, play: bool = False) -> list[EpisodeUnit]:
    """Episodes seed, seed+1, ... of the config's split, played by `robot` with the config's human
    (`play`: rows that carry the episode's play record)."""
    robot_args = config["robot_args"] if robot == config["robot"] else None
    agents = agents_record(robot, config["human"], family, robot_args, config["human_args"], config["agent_user"])
    return [
        EpisodeUnit(config["task"], robot, config["human"], config["seed"] + i, config["physics"], config["beta"],
                    json.dumps(config["overrides"], sort_keys=True), config["split"], config["key_fingerprint"],
                    agents, play)
        for i in range(episodes)
    ]


def default_out(config: dict) -> Path:
    digest = hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:10]
    return Path("out") / f"evaluate-{config['task']}-{config['robot'].replace(':', '_')}-{digest}"


def run(config: dict, episodes: int, out: Path, workers: int = 1, executor: str = "local", address=None,
        key: str | None = None, family: str = "finite", plays: list | None = None) -> dict:
    """config: task, robot, human, beta, physics, overrides, seed, split, key_fingerprint, robot_args,
    human_args, agent_user; `key` is the test key itself (never stored). Returns the result (also
    written to <out>/evaluate.json): per-episode rows of the robot, a summary, and how its outside
    agents were isolated (`isolation`, by role; empty where all are built in). With `plays` (a list), the
    robot's episodes' play records are appended to it in seed order (play/record.py)."""
    references = references_for(config, family)
    robots = list(dict.fromkeys([config["robot"], *references.values()]))
    plan = {robot: units_for(config, robot, episodes, family, plays is not None and robot == config["robot"])
            for robot in robots}
    units = [u for robot in robots for u in plan[robot]]
    start = time.perf_counter()
    run_info = {"experiment": "evaluate", "seed": config["seed"], "config": config}
    done = run_stored(out, run_info, units, functools.partial(episode_row, key=key),
                      f"evaluate {config['robot']} on {config['task']}", workers, executor, address, reuse_rows=True)
    rows = {name: [strip(done[u.uid][0]) for u in plan[robot]]
            for name, robot in (("robot", config["robot"]), *references.items())}
    if plays is not None:
        plays.extend(done[u.uid][0]["play"] for u in plan[config["robot"]])
    summary = summarize(rows, config["seed"])
    summary["blind_plan"] = references.get(BLIND)
    summary["wall_seconds"] = time.perf_counter() - start
    result = stamp({"experiment": "evaluate", **{k: config[k] for k in ("task", "robot", "human")},
                    "isolation": isolation_of(json.loads(plan[config["robot"]][0].agents)),
                    **split_record(config["split"], key), "episodes": rows["robot"], "summary": summary},
                   config, config["seed"])
    write_json(out / "evaluate.json", result)
    return result


def references_for(config: dict, family: str) -> dict[str, str]:
    """{reference: the robot that plays it} of a cell (config: task, overrides, human, beta): random,
    prior and the oracle, and on a finite game with one the best fixed plan (experiments/blind.py)
    under BLIND. evaluate and the leaderboard both measure a cell's score between these."""
    references = {ref: ref for ref in REFERENCES}
    if family == "finite":
        from cirl_mujoco.experiments.blind import best_plan, plan_name

        plan = best_plan(config["task"], json.dumps(config["overrides"], sort_keys=True), config["human"],
                         config["beta"])
        if plan is not None:
            references[BLIND] = plan_name(plan)
    return references


def strip(row: dict) -> dict:
    """A store row without the store's own bookkeeping."""
    return {k: v for k, v in row.items() if k not in ("unit", "unit_size", "play")}


def format_summary(result: dict) -> str:
    s = result["summary"]

    def interval(f) -> str:
        return "n/a" if f["mean"] is None else f"{f['mean']:.4f} [{f['low']:.4f}, {f['high']:.4f}]"

    return "\n".join([
        f"{result['robot']} robot with the {result['human']} human on {result['task']}, "
        f"{s['episodes']} episodes (bootstrap 95%):",
        f"  return            {interval(s['return'])}",
        f"  normalized score  {interval(s['normalized_score'])}   "
        "(" + ", ".join(f"{name} {interval(figure)}" for name, figure in s["references"].items())
        + f"; floor {s['floor']}" + (f", the fixed plan {s['blind_plan']}" if s.get("blind_plan") else "") + ")",
        f"  statuses          {s['statuses']}   wall {s['wall_seconds']:.1f} s",
    ])
