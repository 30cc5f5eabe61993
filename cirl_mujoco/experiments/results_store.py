"""An experiment's output folder: run.json (what was run) and trials.jsonl (one row per trial).

Rows arrive a work unit at a time, each unit's rows in one appended write, so a run killed at any
moment leaves complete units plus at most one partly written one. Reopening the folder keeps the
complete units (and rewrites the file without the broken tail), which is how a restarted run skips
finished work. A folder made for a different experiment, seed or config is refused rather than
mixed in, except where unit ids name everything their rows depend on (`compare`). Floats are
written by `json` as the shortest repr that round-trips, so resumed rows are
bit-identical to freshly computed ones.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

from cirl_mujoco.errors import UserError
from cirl_mujoco.results import OutputLock, stamp, write_json


class ResultsStore:
    """run.json + trials.jsonl in `directory`; `done` maps each complete unit id to its rows.

    The folder is locked (results.OutputLock) from opening until `close`, so a second run on the
    same folder is refused with one line naming the first instead of appending every row twice.
    Use it with `with`, or call `close`.
    """

    def __init__(self, directory: Path, run: dict, compare: tuple[str, ...] | None = None):
        self.directory = Path(directory)
        self.rows_path = self.directory / "trials.jsonl"
        self._created = not self.directory.exists()
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UserError(f"cannot write {self.directory}: {err.strerror or err}") from None
        self._lock = OutputLock(self.directory)
        self._lock.acquire()
        try:
            self._open(run, compare)
        except BaseException:
            self.close()
            raise

    def _open(self, run: dict, compare: tuple[str, ...] | None) -> None:
        """`compare`: the run.json keys that must match a previous run's (None: all of `run`). Where
        a unit's id names everything its rows depend on (evaluate, leaderboard), only the
        experiment must match: a narrower or different run reuses the rows it shares and run.json
        then describes the latest run."""
        info_path = self.directory / "run.json"
        keys = tuple(run) if compare is None else compare
        if info_path.exists():
            previous = json.loads(info_path.read_text())
            if {k: previous.get(k) for k in keys} != {k: run[k] for k in keys}:
                raise UserError(
                    f"{self.directory} holds results of a different run (experiment, seed or config differ); "
                    "use another --out"
                )
        if not info_path.exists() or compare is not None:
            write_json(info_path, stamp(run, run["config"], run["seed"]))
        self.done = self._load()

    @property
    def rows(self) -> int:
        """How many rows the complete units hold."""
        return sum(map(len, self.done.values()))

    @property
    def kept(self) -> int:
        """How many rows the complete units on disk hold: what an interrupted run keeps, counted from
        the file, since a Ctrl-C can land between a unit's write and `done` being updated."""
        return sum(map(len, self._read()[0].values()))

    def close(self) -> None:
        self._lock.release()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        """On a failure (not an interrupt, whose message names the folder) a folder this store made
        and that holds no rows is removed: a run that failed before its first unit leaves nothing."""
        if exc_type is not None and not issubclass(exc_type, KeyboardInterrupt) and self._created and not self.kept:
            for path in (self.directory / "run.json", self.rows_path):
                path.unlink(missing_ok=True)
            if not any(self.directory.iterdir()):
                self.directory.rmdir()
        self.close()

    def _read(self) -> tuple[dict[str, list[dict]], bool]:
        """(the complete units on disk, whether the file also holds anything else)."""
        if not self.rows_path.exists():
            return {}, False
        units: dict[str, list[dict]] = {}
        for line in self.rows_path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # the torn last line of a killed write
            units.setdefault(row["unit"], []).append(row)
        done = {uid: rows for uid, rows in units.items() if len(rows) == rows[0]["unit_size"]}
        return done, sum(map(len, done.values())) != sum(map(len, units.values())) or self._has_torn_tail()

    def _load(self) -> dict[str, list[dict]]:
        done, broken = self._read()
        if broken:
            self._rewrite(done)
        return done

    def _has_torn_tail(self) -> bool:
        text = self.rows_path.read_bytes()
        return bool(text) and not text.endswith(b"\n")

    def _rewrite(self, done: dict[str, list[dict]]) -> None:
        fd, tmp = tempfile.mkstemp(prefix=".trials.", dir=self.directory)
        with os.fdopen(fd, "w") as fh:
            for rows in done.values():
                fh.write("".join(json.dumps(r) + "\n" for r in rows))
        os.replace(tmp, self.rows_path)

    def append(self, uid: str, rows: list[dict]) -> None:
        """Record a finished unit: all its rows in one write, flushed to disk before returning."""
        tagged = [{"unit": uid, "unit_size": len(rows), **row} for row in rows]
        with open(self.rows_path, "a") as fh:
            fh.write("".join(json.dumps(r, allow_nan=False) + "\n" for r in tagged))
            fh.flush()
            os.fsync(fh.fileno())
        self.done[uid] = tagged
