"""The instructive human's η, cross-validated on the navigation game's validation trials, and cached.

η of least mean regret on `validation_samples` trials of the validation stream (disjoint from the
trials episodes and experiments play), over the spec's η grid, exactly as the experiments choose
it. The result is cached (`cache_dir()`), keyed by everything it depends on (the game's settings,
k, the seed, the source of the code that computes it, torch's version), so a second run with the
same settings skips it.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

import numpy as np
import torch

from cirl_mujoco.domains.goal_reaching.navigation import NavigationGame
from cirl_mujoco.errors import UserError
from cirl_mujoco.progress import progress
from cirl_mujoco.results import write_json

# Validation trials per progress step of the η cross-validation (a row's bits do not depend on how
# the trials are batched, so this only sets how often the bar moves).
CV_CHUNK = 10
# The settings the cross-validation depends on (besides k and the seed): not the scene, not the episode.
_CV_KEYS = ("grid", "horizon", "learning_steps", "sigma", "rationality", "instructive", "irl")


def cache_dir() -> Path:
    """Where cross-validated η are kept: $CIRL_MUJOCO_CACHE_DIR, else $XDG_CACHE_HOME/cirl-mujoco,
    else ~/.cache/cirl-mujoco."""
    if os.environ.get("CIRL_MUJOCO_CACHE_DIR"):
        return Path(os.environ["CIRL_MUJOCO_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cirl-mujoco"


def _code_digest() -> str:
    """A hash of the source the cross-validation runs (the game-theory core and the navigation game),
    so a cached η is never reused by code that would compute a different one."""
    package = Path(__file__).resolve().parent.parent.parent
    digest = hashlib.sha256()
    for path in sorted([*package.glob("core/**/*.py"), package / "domains" / "goal_reaching" / "navigation.py"]):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _cv_key(num_features: int, config: dict, seed: int) -> str:
    key = {
        "config": {k: config[k] for k in _CV_KEYS},
        "num_features": num_features,
        "seed": seed,
        "code": _code_digest(),
        "torch": torch.__version__,
    }
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def cross_validated_eta(game: NavigationGame, num_features: int, config: dict, seed: int) -> dict:
    """{"eta", "curve", "cached", "cache"}: η of least mean regret on the validation stream (ties: the
    smallest η) with its curve, read from the cache when this exact cross-validation ran before."""
    path = cache_dir() / "eta" / f"{_cv_key(num_features, config, seed)}.json"
    if path.exists():
        return {**json.loads(path.read_text()), "cached": True, "cache": str(path)}
    inst = config["instructive"]
    grid = inst["eta_grid"]
    trials = [game.sample_trial(num_features, "validation", i, seed) for i in range(inst["validation_samples"])]
    rows = []
    with progress(total=len(trials) * len(grid), desc="cross-validating η", unit="row") as bar:
        for i in range(0, len(trials), CV_CHUNK):
            chunk = trials[i : i + CV_CHUNK]
            rows += game.play(chunk, "instructive", etas=grid)
            bar.update(len(chunk) * len(grid))
    curve = [
        {"eta": float(eta), "regret_mean": float(np.mean([r["regret"] for r in rows if r["eta"] == float(eta)]))}
        for eta in grid
    ]
    found = {"eta": min(curve, key=lambda c: c["regret_mean"])["eta"], "curve": curve}
    try:
        write_json(path, found)
    except UserError as err:  # the run does not need the cache, but the user should know it is off
        print(f"cirl-mujoco: warning: η not cached: {err}", file=sys.stderr)
        return {**found, "cached": False, "cache": None}
    return {**found, "cached": False, "cache": str(path)}
