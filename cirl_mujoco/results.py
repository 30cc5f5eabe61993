"""Results are data: written atomically, with the versions that produced them.

`write_json` writes to a temporary file beside the target and renames it, so an interrupted or
failed run never leaves a half-written result where the user asked for one.
"""

from __future__ import annotations

import json
import os
import platform
import tempfile
from importlib import metadata
from pathlib import Path

from cirl_mujoco.errors import UserError

# The core stack, then the analysis stack behind statistics and figures.
_PACKAGES = (
    "cirl-mujoco", "numpy", "torch", "mujoco", "dm-control", "rerun-sdk",
    "scipy", "pandas", "statsmodels", "pingouin", "matplotlib", "tqdm",
)


def package_versions(extra: tuple[str, ...] = ()) -> dict[str, str]:
    """Python's version and each package's (the core and analysis stacks, then `extra`)."""
    versions = {"python": platform.python_version()}
    for name in _PACKAGES + tuple(extra):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def check_output_path(path: str | Path, directory: bool = False) -> None:
    """Refuse, before any work is done, an output path that could not be written at the end.

    A file target must not be an existing directory (a `directory` target not an existing file),
    and its nearest existing ancestor must be a directory this process may write into.
    """
    path = Path(path)
    if path.exists() and path.is_dir() != directory:
        raise UserError(f"cannot write {path}: it is {'a file' if directory else 'a directory'}")
    ancestor = path.parent if not path.exists() else path
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise UserError(f"cannot write {path}: {ancestor} is not a writable directory")


def write_json(path: str | Path, payload: dict) -> Path:
    """Write `payload` to `path` atomically; a path that cannot be written is a UserError."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    except OSError as err:
        where = f" ({err.filename})" if err.filename and Path(err.filename).parent != path.parent else ""
        raise UserError(f"cannot write {path}: {err.strerror or err}{where}") from None
    try:
        with os.fdopen(fd, "w") as fh:
            json.dump(payload, fh, indent=2, sort_keys=False)
            fh.write("\n")
        os.chmod(tmp, 0o644)  # mkstemp makes it private; results are meant to be shared
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
