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


def package_versions() -> dict[str, str]:
    versions = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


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
