"""Results are data: written atomically, stamped with what produced them, and never mixed.

- `write_json` writes to a temporary file beside the target and renames it, so an interrupted or
  failed run never leaves a half-written result where the user asked for one, and a rerun replaces
  the previous result in one step.
- `stamp` wraps a result in the envelope every results JSON carries (schema version, command line,
  package version, git commit, UTC time, resolved config, seed, dependency versions): a result file
  alone says what produced it and how to produce it again.
- `OutputLock` holds an exclusive lock beside an output for as long as a run writes it, so two runs
  on the same output cannot mix their contents: the second is refused with one line naming the first.
- `Outputs` is one command's set of claimed output files: checked and locked before any work is done,
  and, if the command fails or is interrupted, removed again with any folder made for them.
"""

from __future__ import annotations

import fcntl
import functools
import json
import os
import platform
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path

from cirl_mujoco import __version__
from cirl_mujoco.errors import UserError

# Bumped whenever a field of the envelope changes meaning or goes away (adding one does not).
SCHEMA_VERSION = 1
# Envelope fields that differ between two runs computing the same thing (when, and with which output
# paths); determinism checks compare results without them and without the wall-clock figures.
VOLATILE_FIELDS = ("timestamp", "command")

# The core stack, then the analysis stack behind statistics and figures.
_PACKAGES = (
    "cirl-mujoco", "numpy", "torch", "mujoco", "dm-control", "rerun-sdk",
    "scipy", "pandas", "statsmodels", "pingouin", "matplotlib", "tqdm",
)
_CHECKOUT = Path(__file__).resolve().parent.parent
_command: list[str] | None = None


def package_versions(extra: tuple[str, ...] = ()) -> dict[str, str]:
    """Python's version and each package's (the core and analysis stacks, then `extra`)."""
    return dict(_package_versions(tuple(extra)))


@functools.cache
def _package_versions(extra: tuple[str, ...]) -> dict[str, str]:
    """Read once per process: reading installed metadata costs milliseconds a package."""
    versions = {"python": platform.python_version()}
    for name in _PACKAGES + tuple(extra):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


@functools.cache
def git_state() -> dict:
    """{"commit", "dirty"} of the git checkout this package runs from; both null where it does not run
    from one (an installed wheel, no git). `dirty` ignores untracked files. Read once per process."""

    def git(*args: str) -> str:
        done = subprocess.run(
            ["git", "-C", str(_CHECKOUT), *args], capture_output=True, text=True, timeout=5, check=True
        )
        return done.stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != _CHECKOUT:
            return {"commit": None, "dirty": None}  # a package installed inside some other repository
        return {"commit": git("rev-parse", "HEAD"), "dirty": bool(git("status", "--porcelain", "-uno"))}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


@contextmanager
def command_line(argv: list[str]) -> Iterator[None]:
    """Record `argv` as the command line of the results written inside (the CLI sets it, so an
    in-process `main([...])` records its own arguments rather than its host process's)."""
    global _command
    previous, _command = _command, list(argv)
    try:
        yield
    finally:
        _command = previous


def stamp(result: dict, config: dict, seed: int | None) -> dict:
    """`result` in the provenance envelope: schema_version first, then the result's own fields, then
    the resolved config as run, the seed, the command line (the process's own outside the CLI), the
    package version, the git commit, the UTC time and the dependency versions."""
    return {
        "schema_version": SCHEMA_VERSION,
        **result,
        "config": config,
        "seed": seed,
        "command": list(sys.argv) if _command is None else _command,
        "package_version": __version__,
        "git": git_state(),
        "timestamp": datetime.now(UTC).isoformat(timespec="seconds"),
        "versions": package_versions(),
    }


def check_output_path(path: str | Path, directory: bool = False) -> None:
    """Refuse, before any work is done, an output path that could not be written at the end.

    A file target must not be an existing directory nor end in '/' (a `directory` target must not be
    an existing file), nor a device, FIFO or socket (a result replaces its target by renaming a file
    onto it, which would replace /dev/full itself), and the nearest existing ancestor of what will be
    created must be a directory this process may write into. An existing regular file is fine: it is
    replaced.
    """
    if not directory and str(path).endswith(("/", os.sep)):
        raise UserError(f"cannot write {path}: a path ending in '/' names a directory; give a file name")
    path = Path(path)
    if path.exists() and path.is_dir() != directory:
        raise UserError(f"cannot write {path}: it is {'a file' if directory else 'a directory'}")
    if path.exists() and not directory and not path.is_file():
        raise UserError(f"cannot write {path}: it is a device, FIFO or socket, not a file; give a file path")
    ancestor = path if directory and path.exists() else path.parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise UserError(f"cannot write {path}: {ancestor} is not a writable directory")


def _os_error(path: Path, err: OSError) -> UserError:
    where = f" ({err.filename})" if err.filename and Path(err.filename).parent != path.parent else ""
    return UserError(f"cannot write {path}: {err.strerror or err}{where}")


def write_json(path: str | Path, payload: dict) -> Path:
    """Write `payload` to `path` atomically; a path that cannot be written is a UserError. A symbolic
    link is written through: the file it points to is replaced, not the link (/dev/stdout redirected
    to a file replaces that file, never /dev/stdout)."""
    path = Path(os.path.realpath(path)) if os.path.islink(path) else Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    except OSError as err:
        raise _os_error(path, err) from None
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(payload, fh, indent=2, sort_keys=False, allow_nan=False)
            fh.write("\n")
        os.chmod(tmp, 0o644)  # mkstemp makes it private; results are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class OutputLock:
    """An exclusive `flock` on `.<name>.lock` beside `path`, from `acquire` until `release`.

    The lock file holds the holder's pid and command line, so a refused run can say who holds it.
    It is removed on release; a run that opened it just before the removal notices (the name then
    points at another inode, or nothing) and tries again, so the file never outlives its lock.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.lock_path = self.path.parent / f".{self.path.name}.lock"
        self._fd: int | None = None

    def acquire(self) -> None:
        while True:
            try:
                fd = os.open(self.lock_path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as err:
                raise _os_error(self.path, err) from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 4096, 0).decode(errors="replace").strip() or "starting up"
                os.close(fd)
                raise UserError(
                    f"{self.path} is in use by another run ({holder}); wait for it to finish or write elsewhere"
                ) from None
            try:
                current = os.stat(self.lock_path).st_ino
            except FileNotFoundError:
                current = None
            if current == os.fstat(fd).st_ino:
                break
            os.close(fd)  # released and removed while we waited for it: take the new one
        command = " ".join(sys.argv if _command is None else _command).replace("\n", " ")
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}: {command}".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        if self._fd is None:
            return
        self.lock_path.unlink(missing_ok=True)  # while still holding it: see the class docstring
        os.close(self._fd)
        self._fd = None


def _signature(path: Path) -> tuple | None:
    try:
        st = path.stat()
    except FileNotFoundError:
        return None
    return st.st_ino, st.st_mtime_ns, st.st_size


class Outputs:
    """The output files of one command: `claim` each before the work; leave with `with`.

    On a failed or interrupted exit every claimed file this command wrote is removed, so no output
    of a run that did not finish is left behind (nor a mix of old and new outputs); so is every
    folder made for them that is left empty. Locks are released either way.
    """

    def __init__(self) -> None:
        self._locks: dict[Path, OutputLock] = {}
        self._before: dict[Path, tuple | None] = {}
        self._made: list[Path] = []

    def claim(self, path: str | Path) -> Path:
        """Check, lock and remember an output file; returns it as a Path."""
        check_output_path(path)
        path = Path(path)
        key = path.resolve()
        if key in self._locks:
            raise UserError(f"{path} is given as more than one output of this command")
        self._make_folder(path.parent)
        lock = OutputLock(path)
        lock.acquire()
        self._locks[key] = lock
        self._before[path] = _signature(path)
        return path

    def _make_folder(self, folder: Path) -> None:
        missing = []
        while not folder.exists():
            missing.append(folder)
            folder = folder.parent
        for folder in reversed(missing):
            try:
                folder.mkdir()
            except OSError as err:
                raise _os_error(folder, err) from None
            self._made.append(folder)

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            for path, before in self._before.items():
                if _signature(path) != before:
                    path.unlink(missing_ok=True)
        for lock in self._locks.values():
            lock.release()
        for folder in reversed(self._made):
            if folder.exists() and not any(folder.iterdir()):
                folder.rmdir()
