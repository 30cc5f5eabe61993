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

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from cirl_mujoco import __version__
from cirl_mujoco.agents import population
from cirl_mujoco.domains import registry
from cirl_mujoco.errors import AgentFault, UserError
from cirl_mujoco.splits import agent_seed, episode_seed, fingerprint, split_record

_AGENTS: dict[tuple, tuple] = {}


def agents_for(task, robot: str, human: str, beta, robot_args: dict | None = None, human_args: dict | None = None,
               user: str | None = None):
    """One (robot, human) pair per task config, names, factory arguments and agent user per
    process, reused across episodes so a solver's policy is computed once (and an outside agent's
    process started once)."""
    key = (task.name, json.dumps(task.config, sort_keys=True), robot, human, beta,
           json.dumps(robot_args, sort_keys=True), json.dumps(human_args, sort_keys=True), user)
    if key not in _AGENTS:
        _AGENTS[key] = task.agents(robot, human, beta, robot_args=robot_args, human_args=human_args, user=user)
    return _AGENTS[key]


@dataclass(frozen=True)
class EpisodeUnit:
    """Episode `seed` of `split` (its index there: splits.episode_seed gives the root) played by
    `robot` with `human`. `key` is the test key's fingerprint (the key itself is bound into the
    executor, never into a unit or a row); `agents` is JSON of the outside agents' factory
    arguments, code fingerprints (agents/fingerprint.py) and isolation (agents/agent_user.py), so a
    changed agent is a new unit, and so is one run as another user; a worker runs the agents as the
    record says.
    `play`: the row also carries the episode's play record (play/record.py) under "play", a unit
    of its own (its uid ends in /play), so rows kept without one are never taken for it."""

    task: str
    robot: str
    human: str
    seed: int
    physics: bool = True
    beta: float | None = None
    overrides: str = "{}"  # JSON, so the unit stays hashable and its uid stable
    split: str = "test"
    key: str | None = None
    agents: str = "{}"
    play: bool = False

    @property
    def uid(self) -> str:
        where = "physics" if self.physics else "abstract"
        beta = "" if self.beta is None else f"/beta={self.beta!r}"
        extra = json.dumps([self.overrides, self.key, self.agents, __version__])  # new code, new rows
        digest = hashlib.sha256(extra.encode()).hexdigest()[:12]
        play = "/play" if self.play else ""
        return f"{self.task}/{self.human}{beta}/{self.robot}/{where}/{self.split}/{self.seed}/{digest}{play}"

    size = 1


def agents_record(robot: str, human: str, family: str, robot_args: dict | None, human_args: dict | None,
                  user: str | None = None) -> str:
    """EpisodeUnit.agents: the outside agents' factory arguments, code fingerprints and isolation
    (a process of their own, as the OS user `user` if given), and the fitted human models' file
    hashes (a population's joined ones too), as JSON. Built-in agents run in the runner's process:
    they have no record, and their rows are the same whatever `user` is."""
    from cirl_mujoco.agents import fitted
    from cirl_mujoco.agents.agent_user import isolation
    from cirl_mujoco.agents.fingerprint import agent_fingerprint
    from cirl_mujoco.agents.registry import HUMAN_GROUP, ROBOT_GROUP, is_outside

    record = {}
    for role, name, args, kind, group in (("robot", robot, robot_args, "robot", ROBOT_GROUP),
                                          ("human", human, human_args, "human model", HUMAN_GROUP)):
        joined = population.joined(name) if role == "human" else None
        if joined:
            record[role] = {"fitted": {f: fitted.fingerprint(f) for f in joined}}
        elif role == "human" and fitted.is_fitted(name):
            record[role] = {"fitted": {name: fitted.fingerprint(name)}}
        elif joined is None and not population.member(family, name) and is_outside(name, kind):
            record[role] = {"args": args or {}, "fingerprint": agent_fingerprint(name, group, args),
                            "isolation": isolation(user)}
    return json.dumps(record, sort_keys=True)


def isolation_of(record: dict) -> dict[str, str]:
    """{role: isolation} of the outside agents in a parsed agents record."""
    return {role: entry["isolation"] for role, entry in record.items() if "isolation" in entry}


def agent_user_of(record: dict) -> str | None:
    """The OS user a parsed agents record runs its outside agents as (None: the runner's); a record
    names one for all of them (agents_record)."""
    from cirl_mujoco.agents.agent_user import user_of

    labels = list(isolation_of(record).values())
    return user_of(labels[0]) if labels else None


def episode_row(unit: EpisodeUnit, key: str | None = None) -> list[dict]:
    """The row of one episode; `key` is the test key whose fingerprint the unit names."""
    if fingerprint(key) != unit.key and unit.split == "test":
        raise UserError("the test key given does not match the one this run's episodes were planned with")
    root = episode_seed(unit.split, unit.seed, key)
    task = registry.load(unit.task, seed=root, overrides=json.loads(unit.overrides))
    args = json.loads(unit.agents)
    human, beta, member = population.resolve(task.family, unit.human, unit.beta, agent_seed(root, "population"))
    agents = agents_for(task, unit.robot, human, beta, args.get("robot", {}).get("args"),
                        args.get("human", {}).get("args"), agent_user_of(args))
    capture = None
    if unit.play:
        from cirl_mujoco.play.record import PlayCapture

        capture = PlayCapture(unit.split, unit.seed, split_record(unit.split, key)["sealed"],
                              json.loads(unit.overrides), human, beta, member)
    try:
        result = task.run_episode(
            **task.episode_options(root), robot=unit.robot, human=human, beta=beta,
            physics=unit.physics, record=False, agents=agents, play=capture,
        )
    except AgentFault as fault:
        raise fault.at(f"{unit.split} seed {unit.seed}") from None
    statuses: dict[str, int] = {}
    for s in result["statuses"]:
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
    return [{
        "task": unit.task,
        "robot": unit.robot,
        "human": unit.human,
        "member": member,
        "beta": unit.beta,
        "physics": unit.physics,
        "split": unit.split,
        "seed": unit.seed,
        "theta": result[task.theta_option],
        "return": result["return"],
        "statuses": statuses,
        "failed_primitives": [p["kind"] for p in result.get("primitives", []) if not p["success"]],
        "stopped_early": result["stopped_early"],
        "sim_seconds": result.get("sim_seconds", 0.0),
        **({"play": capture.records[0]} if capture else {}),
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
    resamples = [rng.integers(0, n, size=n) for _ in range(draws)]  # one draw at a time: the same stream
    batched = _BATCHED.get(statistic)
    if batched is None:
        samples = np.array([statistic(values[index]) for index in resamples])
    else:  # every resample at once, the same arithmetic per resample (tests/test_benchmark.py)
        samples = batched(values[np.stack(resamples)])
    samples = samples[np.isfinite(samples)]
    if point is None or not np.isfinite(point) or samples.size == 0:
        return {"mean": None, "low": None, "high": None, "n": n}
    return {"mean": float(point), "low": float(np.quantile(samples, 0.025)),
            "high": float(np.quantile(samples, 0.975)), "n": n}


# The references a score is measured between, in a row's column order after the robot. The floor is
# the best of the robots that never infer θ on the cell's episodes: random, prior, and where the game
# has one the best fixed plan against the cell's human (BLIND, experiments/blind.py), so that no
# θ-blind policy of these scores above 0: a robot that only waits, only acts on the prior, or plays
# one plan whatever it sees earns the floor, not credit. The oracle (knows θ) is 1.
REFERENCES = ("random", "prior", "oracle")
FLOORS = ("random", "prior")
BLIND = "blind"


def normalized(paired: np.ndarray) -> float:
    """(mean return − floor) / (oracle's − floor) over rows [robot, floor references..., oracle], the
    floor being the largest of the floor references' mean returns; NaN when the oracle does not beat
    the floor (no room to score in)."""
    means = paired.mean(axis=0)
    robot, floor, oracle = means[0], means[1:-1].max(), means[-1]
    span = oracle - floor
    return float((robot - floor) / span) if span > 1e-12 * max(1.0, abs(oracle)) else float("nan")


def _normalized_each(resampled: np.ndarray) -> np.ndarray:
    """normalized() of each [n, m] resample in [draws, n, m]."""
    means = resampled.mean(axis=1)
    robot, floor, oracle = means[:, 0], means[:, 1:-1].max(axis=1), means[:, -1]
    span = oracle - floor
    room = span > 1e-12 * np.maximum(1.0, np.abs(oracle))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(room, (robot - floor) / span, np.nan)


# bootstrap's statistics that have a form over all resamples at once, [draws, n(, m)] -> [draws].
_BATCHED = {np.mean: lambda resampled: resampled.mean(axis=1), normalized: _normalized_each}


def summarize(rows: dict[str, list[dict]], seed: int = 0) -> dict:
    """rows: {"robot", "random", "prior", "oracle" and, where the game has a fixed-plan reference,
    "blind": [...]}, each one row per seed, same seeds. Mean return and normalized score with
    bootstrap 95% intervals (paired over the seeds: the floor is chosen anew in each resample), the
    references' own means, which of them is the floor, and failures by status."""
    floors = (*FLOORS, BLIND) if rows.get(BLIND) else FLOORS
    names = ("robot", *floors, "oracle")
    seeds = [r["seed"] for r in rows["robot"]]
    for name in names[1:]:
        if [r["seed"] for r in rows[name]] != seeds:
            raise ValueError(f"the {name} reference was not run on the robot's seeds")
    paired = np.array([[row["return"] for row in column] for column in zip(*(rows[n] for n in names), strict=True)],
                      dtype=float).reshape(len(seeds), len(names))
    means = dict(zip(names, paired.mean(axis=0), strict=True)) if len(seeds) else {}
    statuses: dict[str, int] = {}
    for row in rows["robot"]:
        for status, count in row["statuses"].items():
            statuses[status] = statuses.get(status, 0) + count
    return {
        "return": bootstrap(paired[:, 0], np.mean, seed),
        "normalized_score": bootstrap(paired, normalized, seed),
        "references": {name: bootstrap(paired[:, i + 1], np.mean, seed) for i, name in enumerate(names[1:])},
        "floor": max(floors, key=lambda name: means[name]) if means else None,
        "statuses": dict(sorted(statuses.items())),
        "stopped_early": sum(r["stopped_early"] is not None for r in rows["robot"]),
        "episodes": len(seeds),
    }
