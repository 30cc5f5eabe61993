"""Runs navigation-game work units in local processes, skipping units a results store already has.

A unit is a fixed slice of trials played with one human model (and, for cross-validation, every η
of a grid); its rows depend on nothing but the unit and the config. Units are fixed before any
worker starts and every process computes with one torch thread, so a unit's rows are the same bits
whichever worker runs it, however many workers there are, and whether or not the run was resumed.
The parent process is the only writer of the store.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass

import torch
from tqdm import tqdm

from cirl_mujoco.bench.results_store import ResultsStore
from cirl_mujoco.domains.navigation_game import NavigationGame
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
    """One game per (config, λ) per process, so the instructive candidate set is built once."""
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


@contextmanager
def _single_thread() -> Iterator[None]:
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def _init_worker() -> None:
    torch.set_num_threads(1)


def run_units(
    units: list[Unit],
    task_config: dict,
    seed: int,
    store: ResultsStore,
    workers: int = 1,
    desc: str = "trials",
) -> dict[str, list[dict]]:
    """Every unit's rows (from the store where done, else computed and stored), by unit id."""
    pending = [u for u in units if u.uid not in store.done]
    with tqdm(total=sum(u.size for u in units), desc=desc, unit="row", dynamic_ncols=True) as bar:
        bar.update(sum(u.size for u in units) - sum(u.size for u in pending))
        if workers <= 1 or len(pending) <= 1:
            with _single_thread():
                for unit in pending:
                    store.append(unit.uid, execute_unit(task_config, seed, unit))
                    bar.update(unit.size)
        else:
            context = multiprocessing.get_context("spawn")
            with ProcessPoolExecutor(min(workers, len(pending)), context, initializer=_init_worker) as pool:
                futures = {pool.submit(execute_unit, task_config, seed, u): u for u in pending}
                for future in as_completed(futures):
                    unit = futures[future]
                    store.append(unit.uid, future.result())
                    bar.update(unit.size)
    return {u.uid: store.done[u.uid] for u in units}
