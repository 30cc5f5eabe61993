"""The navigation experiments' work units: a fixed slice of trials played with one human model.

A unit is a fixed slice of trials played with one human model (and, for cross-validation, every η
of a grid); its rows depend on nothing but the unit and the config. Units are fixed before any
worker starts and every process computes with one torch thread, so a unit's rows are the same bits
whichever worker runs it, however many workers there are, and whether or not the run was resumed.
`executor(task_config, seed)` is the function the runner calls per unit; `prepare(task_config)`
builds, in the parent, what forked workers then share (the instructive candidate set).
"""

from __future__ import annotations

import importlib
import json
from dataclasses import dataclass
from functools import partial

from cirl_mujoco.domains.goal_reaching.navigation import NavigationGame
from cirl_mujoco.errors import UserError


@dataclass(frozen=True)
class Unit:
    """Trials [start, stop) of `stream` with k features under rationality λ, played by `human`.

    kind "play": the apprenticeship game (one row per trial and η; the expert has no η and one row
    per trial); kind "gap": the exact and the beam-search instructive objective of each trial at
    etas[0] (one row per trial). `executor` ("module:function" of a PathExecutor factory) runs the
    trials' paths in physics; None plays them on the abstraction.
    """

    kind: str
    stream: str
    human: str
    num_features: int
    rationality: float
    etas: tuple[float, ...]
    start: int
    stop: int
    executor: str | None = None

    @property
    def uid(self) -> str:
        etas = ",".join(repr(e) for e in self.etas)
        where = "" if self.executor is None else f"/executor={self.executor}"
        return (
            f"{self.kind}/{self.stream}/{self.human}/k={self.num_features}/lambda={self.rationality!r}/"
            f"eta={etas}/{self.start}-{self.stop}{where}"
        )

    @property
    def size(self) -> int:
        return (self.stop - self.start) * (max(1, len(self.etas)) if self.kind == "play" else 1)


def chunked(
    kind, stream, human, num_features, rationality, etas, count, chunk_size, executor=None
) -> list[Unit]:
    """Trials 0..count-1 split into units of `chunk_size` (the last may be shorter)."""
    return [
        Unit(
            kind,
            stream,
            human,
            num_features,
            float(rationality),
            tuple(float(e) for e in etas),
            i,
            min(i + chunk_size, count),
            executor,
        )
        for i in range(0, count, chunk_size)
    ]


_GAMES: dict[str, NavigationGame] = {}
_EXECUTORS: dict[str, object] = {}


def _game(task_config: dict, rationality: float) -> NavigationGame:
    """One game per (config, λ) per process (the candidate set they share is cached by the game)."""
    key = json.dumps([task_config, rationality], sort_keys=True)
    if key not in _GAMES:
        _GAMES[key] = NavigationGame.from_config(task_config, rationality=rationality)
    return _GAMES[key]


def load_executor_factory(spec: str):
    """The physics executor factory named "module:function"; a missing module is a UserError."""
    module_name, _, function = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as err:
        if err.name is not None and module_name.startswith(err.name):
            raise UserError(f"physics mode not available yet ({module_name} does not exist)") from None
        raise
    return getattr(module, function)


def _executor(spec: str | None, task_config: dict, seed: int):
    if spec is None:
        return None
    if spec not in _EXECUTORS:
        _EXECUTORS[spec] = load_executor_factory(spec)(task_config, seed)
    return _EXECUTORS[spec]


def execute_unit(task_config: dict, seed: int, unit: Unit) -> list[dict]:
    """The rows of one unit (runs in a worker process, or in the parent with one worker)."""
    game = _game(task_config, unit.rationality)
    trials = [
        game.sample_trial(unit.num_features, unit.stream, i, seed) for i in range(unit.start, unit.stop)
    ]
    if unit.kind == "play":
        return game.play(trials, unit.human, unit.etas, _executor(unit.executor, task_config, seed))
    return game.search_gap(trials, unit.etas[0])


def executor(task_config: dict, seed: int):
    """The runner's per-unit function for this config and seed (picklable: a partial)."""
    return partial(execute_unit, task_config, seed)


def prepare(task_config: dict) -> None:
    """Build the exact instructive search's candidate set once, before workers fork and share it."""
    if task_config["instructive"]["search"] == "exact":
        _ = _game(task_config, float(task_config["rationality"])).candidates
