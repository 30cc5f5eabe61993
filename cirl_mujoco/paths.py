"""Where the package's data lives: assets/ (MJCF, meshes) and tasks/ (task specs).

An installed wheel carries both inside the package (see setup.py); a source checkout or an
editable install keeps them at the repository root. Either way callers ask here, never build paths
by hand, so a missing asset is reported in one place.
"""

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


class MissingAssetError(FileNotFoundError):
    """A file the package needs is not where it should be."""


def data_dir(name: str) -> Path:
    """The folder `name` (``assets`` or ``tasks``), installed copy first, then the checkout's."""
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise MissingAssetError(f"data folder '{name}' not found next to the cirl_mujoco package")


def asset_path(relative: str) -> Path:
    """Path of one asset file, or MissingAssetError naming it."""
    path = data_dir("assets") / relative
    if not path.is_file():
        raise MissingAssetError(f"missing asset: {relative} (looked in {path.parent})")
    return path


def tasks_dir() -> Path:
    return data_dir("tasks")
