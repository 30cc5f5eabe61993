"""One seeded benchmark episode as a work unit, and the statistics over many: what evaluate and the
leaderboard are made of.

An `EpisodeUnit` names everything its row depends on: the task spec and its overrides, the robot
and the human model (registry names), β, physics or abstraction, and the seed, from which θ is drawn
(out of a finite game's prior, or with goal reaching's trial) and the scene's randomization follows.
Its row holds the return (H's reward as the world paid it), θ, the statuses of the plans and the
primitives' outcomes; nothing that depends on the machine's speed, so rows are the same bits
whichever worker or Ray node ran them.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from cirl_mujoco.domains import registry

_AGENTS: dict[tuple, tuple] = {}


def agents_for(task, robot: str, human: str, beta):
    """One (robot, human) pair per task config and names per process, reused across episodes so a
    solver's policy is computed once."""
    key = (task.name, json.dumps(task.config, sort_keys=True), robot, human, beta)
    if key not in _AGENTS:
        _AGENTS[key] = task.agents(robot, human, beta)
    return _AGENTS[key]


@dataclass(frozen=True)
class EpisodeUnit:
    task: str
    robot: str
    human: str
    seed: int
    physics: bool = True
    beta: float | None = None
    overrides: str = "{}"  # JSON, so the unit stays hashable and its uid stable

    @property
    def uid(self) -> str:
        where = "physics" if self.physics else "abstract"
        beta = "" if self.beta is None else f"/beta={self.beta!r}"
        return f"{self.task}/{self.human}{beta}/{self.robot}/{where}/{self.seed}"

    size = 1


def episode_row(unit: EpisodeUnit) -> list[dict]:
    task = registry.load(unit.task, seed=unit.seed, overrides=json.loads(unit.overrides))
    agents = agents_for(task, unit.robot, unit.human, unit.beta)
    result = task.run_episode(
        **task.episode_options(unit.seed), robot=unit.robot, human=unit.human, beta=unit.beta,
        physics=unit.physics, record=False, agents=agents,
    )
    statuses: dict[str, int] = {}
    for s in result["statuses"]:
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
    return [{
        "task": unit.task,
        "robot": unit.robot,
        "human": unit.human,
        "beta": unit.beta,
        "physics": unit.physics,
        "seed": unit.seed,
        "theta": result[task.theta_option],
        "return": result["return"],
        "statuses": statuses,
        "failed_primitives": [p["kind"] for p in result.get("primitives", []) if not p["success"]],
        "stopped_early": result["stopped_early"],
        "sim_seconds": result.get("sim_seconds", 0.0),
    }]


def bootstrap(values, statistic, seed: int = 0, draws: int = 2000) -> dict:
    """statistic(values) with a percentile-bootstrap 95% interval over resampled episodes. `values`
    is [n] or [n, m] (rows resampled together, so paired references stay paired)."""
    values = np.asarray(values, dtype=float)
    n = len(values)
    if n == 0:
        return {"mean": None, "low": None, "high": None, "n": 0}
    point = statistic(values)
    rng = np.random.default_rng(seed)
    samples = np.array([statistic(values[rng.integers(0, n, size=n)]) for _ in range(draws)])
    samples = samples[np.isfinite(samples)]
    if point is None or not np.isfinite(point) or samples.size == 0:
        return {"mean": None, "low": None, "high": None, "n": n}
    return {"mean": float(point), "low": float(np.quantile(samples, 0.025)),
            "high": float(np.quantile(samples, 0.975)), "n": n}


def normalized(paired: np.ndarray) -> float:
    """(mean return − random's) / (oracle's − random's) over rows [robot, random, oracle]; NaN when the
    references tie (no room between them to score in)."""
    robot, random, oracle = paired.mean(axis=0)
    span = oracle - random
    return float((robot - random) / span) if abs(span) > 1e-12 * max(1.0, abs(oracle)) else float("nan")


def summarize(rows: dict[str, list[dict]], seed: int = 0) -> dict:
    """rows: {"robot": [...], "random": [...], "oracle": [...]}, each one row per seed, same seeds.
    Mean return and normalized score with bootstrap 95% intervals (paired over the seeds), the
    references' own means, and failures by status."""
    seeds = [r["seed"] for r in rows["robot"]]
    for name in ("random", "oracle"):
        if [r["seed"] for r in rows[name]] != seeds:
            raise ValueError(f"the {name} reference was not run on the robot's seeds")
    paired = np.array([[a["return"], b["return"], c["return"]]
                       for a, b, c in zip(rows["robot"], rows["random"], rows["oracle"], strict=True)])
    statuses: dict[str, int] = {}
    for row in rows["robot"]:
        for status, count in row["statuses"].items():
            statuses[status] = statuses.get(status, 0) + count
    return {
        "return": bootstrap(paired[:, 0], np.mean, seed),
        "normalized_score": bootstrap(paired, normalized, seed),
        "references": {
            "random": bootstrap(paired[:, 1], np.mean, seed),
            "oracle": bootstrap(paired[:, 2], np.mean, seed),
        },
        "statuses": dict(sorted(statuses.items())),
        "stopped_early": sum(r["stopped_early"] is not None for r in rows["robot"]),
        "episodes": len(seeds),
    }
