"""A fingerprint of an outside agent's code and of the checkpoints it names, for the results store.

Rows of an outside agent are keyed by this fingerprint (experiments/episodes.py), so a robot
retrained or edited under the same name is scored afresh instead of inheriting its old rows. The
code is found without running it, looked up from the current directory first, as the sandbox
imports it: for `module:attr` in a package, every file under the top-level package (code, data,
weights shipped with it); for a single module, it and every .py file beside it (the helpers it may
import); for an entry point the files its distribution installed. A factory argument whose value names an
existing file or folder (`--robot-arg checkpoint=DIR`) is a checkpoint: its bytes count too.
Built-in agents have none (their code is the package's, which every result records).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import os
import sys
from importlib import metadata
from pathlib import Path

_MAX_FILES = 10_000  # past this a folder is not hashed file by file but refused


def _hash_tree(digest, root: Path, suffixes: tuple[str, ...] | None) -> None:
    paths = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
    if len(paths) > _MAX_FILES:
        from cirl_mujoco.errors import UserError

        raise UserError(f"{root} holds more than {_MAX_FILES:,} files: too many to fingerprint as a checkpoint")
    for path in paths:
        if suffixes is not None and path.suffix not in suffixes:
            continue
        if "__pycache__" in path.parts:
            continue
        digest.update(str(path.relative_to(root) if path != root else path.name).encode() + b"\0")
        digest.update(path.read_bytes())


def _code(name: str, group: str) -> tuple[list[Path], tuple[str, ...] | None]:
    """(the files or folders to hash, the suffixes that count there: None for all) of an outside
    agent's name."""
    from cirl_mujoco.agents import learned

    folder = learned.checkpoint_of(name)
    if folder is not None:  # ppo:DIR: the code that plays it, and the whole folder
        here = Path(learned.__file__).parent.parent
        return [Path(learned.__file__), here / "envs" / "history.py", here / "envs" / "masks.py", Path(folder)], None
    if ":" not in name:
        for ep in metadata.entry_points(group=group):
            if ep.name == name and ep.dist is not None:
                files = [Path(ep.dist.locate_file(f)) for f in (ep.dist.files or ())]
                return sorted(p for p in files if p.is_file() and "__pycache__" not in p.parts), None
        return [], None
    top = name.partition(":")[0].split(".")[0]
    spec = importlib.machinery.PathFinder.find_spec(top, [os.getcwd(), *sys.path])
    if spec is None or spec.origin in (None, "built-in", "frozen"):
        return [], None
    origin = Path(spec.origin)
    if spec.submodule_search_locations:
        return [origin.parent], None
    return sorted(origin.parent.glob("*.py")), (".py",)


def agent_fingerprint(name: str, group: str, args: dict | None = None) -> str:
    """16 hex digits naming an outside agent's code and the checkpoints among its `args`."""
    digest = hashlib.sha256(name.encode() + b"\0")
    paths, suffixes = _code(name, group)
    for path in paths:
        _hash_tree(digest, path, suffixes)
    for key, value in sorted((args or {}).items()):
        digest.update(f"{key}={value}\0".encode())
        path = Path(str(value))
        if path.exists():
            _hash_tree(digest, path, None)
    return digest.hexdigest()[:16]
