"""Runs navigation-game work units in local processes, skipping units a results store already has.

A unit is a fixed slice of trials played with one human model (and, for cross-validation, every η
of a grid); its rows depend on nothing but the unit and the config. Units are fixed before any
worker starts and every process computes with one torch thread, so a unit's rows are the same bits
whichever worker runs it, however many workers there are, and whether or not the run was resumed.
The parent process is the only writer of the store.

One `Runner` serves a whole experiment: with more than one worker it keeps one pool of processes,
forked once from the parent (torch already imported, the instructive candidate set already built),
whose workers stay warm between the experiment's stages. Workers die with the parent process, even
under SIGKILL, and leave Ctrl-C to it: the parent stops them and keeps the completed units.
"""

from __future__ import annotations

import ctypes
import importlib
import json
import multiprocessing
import os
import signal
import sys
import threading
import time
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


@contextmanager
def _single_thread() -> Iterator[None]:
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


_PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(parent_pid: int) -> None:
    """Make this process end when `parent_pid` does, however it ends (SIGKILL included).

    On Linux the kernel sends SIGKILL at the parent's death (PR_SET_PDEATHSIG); elsewhere a daemon
    thread polls the parent pid. Either way, a parent already gone by the time this runs ends us now.
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    else:

        def watch() -> None:
            while os.getppid() == parent_pid:
                time.sleep(0.5)
            os._exit(1)

        threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()
    if os.getppid() != parent_pid:
        os._exit(1)


def _init_worker(parent_pid: int) -> None:
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the whole group; the parent handles it
    torch.set_num_threads(1)


class Runner:
    """Runs an experiment's units into `store` (`run`, once per stage), with one progress bar over
    all `total` rows and, for workers > 1, one process pool for every stage; use it with `with`."""

    def __init__(self, task_config: dict, seed: int, store: ResultsStore, workers: int, total: int):
        self.task_config, self.seed, self.store, self.workers = task_config, seed, store, workers
        self._bar = tqdm(total=total, initial=store.rows, unit="row", dynamic_ncols=True)
        self._pool: ProcessPoolExecutor | None = None
        self._before: set = set()  # child processes that are not the pool's
        self._workers: list = []

    def __enter__(self) -> Runner:
        return self

    def run(self, units: list[Unit], desc: str) -> dict[str, list[dict]]:
        """Every unit's rows (from the store where done, else computed and stored), by unit id."""
        pending = [u for u in units if u.uid not in self.store.done]
        self._bar.set_description(desc)
        if self.workers <= 1:
            with _single_thread():
                for unit in pending:
                    self._store(unit, execute_unit(self.task_config, self.seed, unit))
        elif pending:
            pool = self._warm_pool()
            futures = {pool.submit(execute_unit, self.task_config, self.seed, u): u for u in pending}
            self._workers = [p for p in multiprocessing.active_children() if p not in self._before]
            for future in as_completed(futures):
                self._store(futures[future], future.result())
        return {u.uid: self.store.done[u.uid] for u in units}

    def _store(self, unit: Unit, rows: list[dict]) -> None:
        self.store.append(unit.uid, rows)
        self._bar.update(unit.size)

    def _warm_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            if self.task_config["instructive"]["search"] == "exact":  # built once, inherited by every worker
                with _single_thread():
                    _ = _game(self.task_config, float(self.task_config["rationality"])).candidates
            self._before = set(multiprocessing.active_children())
            # fork, not spawn: a spawned worker imports torch again (2 CPU-s, and 8-10 s of wall time
            # on a busy 2-core machine), which cost more than a second worker saved. The parent has run
            # no torch op and holds no other thread's lock when it forks (the pool forks its workers
            # before starting its own manager thread), so the children start clean and at once.
            self._pool = ProcessPoolExecutor(
                self.workers, multiprocessing.get_context("fork"), initializer=_init_worker, initargs=(os.getpid(),)
            )
        return self._pool

    def __exit__(self, exc_type, exc, tb) -> None:
        self._bar.close()
        if self._pool is None:
            return
        if exc_type is not None:  # interrupted or failed: stop the workers now, not after their units
            for process in self._workers:
                process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)
