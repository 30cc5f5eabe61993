"""Runs an experiment's seeded units into its results store: in process, in local worker processes,
or as Ray tasks, and identically whichever.

A unit is any picklable object with a stable `uid` and a `size` (the rows it yields, for progress);
`execute(unit) -> rows` computes it. A unit's rows must depend on nothing but the unit (its seed
included) and the arguments bound into `execute`, and every process computes with one torch thread,
so the rows are the same bits whichever worker or machine runs them, however many there are, and
whether or not the run was resumed. The parent process is the only writer of the store.

One `Runner` serves a whole experiment:
- executor "local", one worker: units run in this process;
- executor "local", more workers: one pool of processes forked once from the parent (after
  `prepare()` has built what they share), warm between the experiment's stages; workers die with
  the parent, even under SIGKILL, and leave Ctrl-C to it: the parent stops them and keeps the
  completed units;
- executor "ray": each unit is a Ray task. Without `address` a local Ray runtime is started with
  `workers` CPUs (and stopped at the end); with `address` the existing cluster is used, where each
  node imports cirl_mujoco itself (it must be installed there) and the parent still writes the store.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from pathlib import Path

from cirl_mujoco.errors import Interrupted, UserError
from cirl_mujoco.experiments.results_store import ResultsStore
from cirl_mujoco.progress import progress

EXECUTORS = ("local", "ray")


def _one_torch_thread() -> int | None:
    """Make torch compute with one thread in this process: now if it is imported, else when it is
    (its intra-op pool reads OMP_NUM_THREADS at import). Not importing it here spares an abstract run
    of a finite game the 2–3 s torch takes to load. Returns the previous count, if torch was loaded."""
    torch = sys.modules.get("torch")
    if torch is None:
        os.environ["OMP_NUM_THREADS"] = "1"
        return None
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    return previous


@contextmanager
def _single_thread() -> Iterator[None]:
    previous = _one_torch_thread()
    try:
        yield
    finally:
        if previous is not None:
            sys.modules["torch"].set_num_threads(previous)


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
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the CLI's handler, forked with us: terminate() ends us
    _one_torch_thread()


def _in_one_thread(execute: Callable, unit) -> list[dict]:
    """What a Ray task runs: the unit, computed with one torch thread like every other worker."""
    _one_torch_thread()
    return execute(unit)


def check_executor(executor: str, address: str | None, workers: int) -> None:
    if executor not in EXECUTORS:
        raise UserError(f"--executor must be one of {', '.join(EXECUTORS)}, got '{executor}'")
    if address is not None and executor != "ray":
        raise UserError("--address names a Ray cluster; it needs --executor ray")
    if workers < 1:
        raise UserError(f"--workers must be ≥ 1, got {workers}")


class Runner:
    """Runs units into `store` (`run`, once per stage), with one progress bar over all `total` rows;
    use it with `with`."""

    def __init__(
        self,
        store: ResultsStore,
        workers: int,
        total: int,
        execute: Callable,
        prepare: Callable[[], None] | None = None,
        executor: str = "local",
        address: str | None = None,
        unit_name: str = "row",
        initial: int | None = None,
    ):
        check_executor(executor, address, workers)
        self.store, self.workers, self.execute, self.prepare = store, workers, execute, prepare
        self.executor, self.address = executor, address
        self._bar = progress(total=total, initial=store.rows if initial is None else initial, unit=unit_name)
        self._pool: ProcessPoolExecutor | None = None
        self._before: set = set()  # child processes that are not the pool's
        self._workers: list = []
        self._ray_started = False

    def __enter__(self) -> Runner:
        return self

    def run(self, units: list, desc: str) -> dict[str, list[dict]]:
        """Every unit's rows (from the store where done, else computed and stored), by unit id."""
        pending = [u for u in units if u.uid not in self.store.done]
        self._bar.set_description(desc)
        if not pending:
            pass
        elif self.executor == "ray":
            self._run_ray(pending)
        elif self.workers <= 1:
            with _single_thread():
                for unit in pending:
                    self._store(unit, self.execute(unit))
        else:
            pool = self._warm_pool()
            futures = {pool.submit(self.execute, u): u for u in pending}
            self._workers = [p for p in multiprocessing.active_children() if p not in self._before]
            for future in as_completed(futures):
                self._store(futures[future], future.result())
        return {u.uid: self.store.done[u.uid] for u in units}

    def _store(self, unit, rows: list[dict]) -> None:
        self.store.append(unit.uid, rows)
        self._bar.update(unit.size)

    def _warm_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            if self.prepare is not None:
                with _single_thread():
                    self.prepare()
            self._before = set(multiprocessing.active_children())
            # fork, not spawn: a spawned worker imports torch again (2 CPU-s, and 8-10 s of wall time
            # on a busy 2-core machine), which cost more than a second worker saved. The parent has run
            # no torch op and holds no other thread's lock when it forks (the pool forks its workers
            # before starting its own manager thread), so the children start clean and at once.
            self._pool = ProcessPoolExecutor(
                self.workers, multiprocessing.get_context("fork"), initializer=_init_worker, initargs=(os.getpid(),)
            )
        return self._pool

    def _run_ray(self, pending: list) -> None:
        import logging

        import ray

        if not ray.is_initialized():
            quiet = {"log_to_driver": False, "logging_level": logging.ERROR}
            if self.address:
                ray.init(address=self.address, **quiet)
            else:
                ray.init(num_cpus=self.workers, include_dashboard=False, **quiet)
                self._ray_started = True
        task = ray.remote(num_cpus=1)(_in_one_thread)
        execute = ray.put(self.execute)
        refs = {task.remote(execute, unit): unit for unit in pending}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                self._store(refs.pop(ref), ray.get(ref))

    def __exit__(self, exc_type, exc, tb) -> None:
        self._bar.close()
        if self._ray_started:
            import ray

            ray.shutdown()
        if self._pool is None:
            return
        if exc_type is not None:  # interrupted or failed: stop the workers now, not after their units
            for process in self._workers:
                process.terminate()
        self._pool.shutdown(wait=True, cancel_futures=True)


def run_stored(
    out: Path,
    run_info: dict,
    units: list,
    execute: Callable,
    desc: str,
    workers: int = 1,
    executor: str = "local",
    address: str | None = None,
    unit_name: str = "episode",
    reuse_rows: bool = False,
) -> dict[str, list[dict]]:
    """Open (or resume) the results store in `out` for `run_info`, run every unit it does not hold,
    and return each unit's rows by uid. `reuse_rows`: the units' ids name everything their rows
    depend on, so a store of another run of the same experiment lends the rows it shares. A Ctrl-C
    becomes `Interrupted`, saying what the store kept and how to resume."""
    with ResultsStore(out, run_info, ("experiment",) if reuse_rows else None) as store:
        found = sum(len(store.done[u.uid]) for u in units if u.uid in store.done)
        if found:
            print(f"resuming {out}: found {found} of {len(units)} {unit_name}s done", file=sys.stderr)
        try:
            with Runner(store, workers, len(units), execute, executor=executor, address=address,
                        unit_name=unit_name, initial=found) as runner:
                return runner.run(units, desc)
        except KeyboardInterrupt:
            raise Interrupted(f"kept {store.kept} of {len(units)} {unit_name}s in {out}; "
                              "rerun the same command to resume") from None
