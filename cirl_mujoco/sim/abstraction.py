"""Physics -> abstract state for tray tasks: how many units lie in each tray, read from body positions.

This is the only way counts are produced: an item counts for a tray when its body origin lies inside
that tray's region, whoever put it there and whatever the plan intended. A dropped or misplaced item
therefore changes the count, and nothing here can be told what the count "should" be.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.sim.scene import KINDS, Item, Scene

COUNT_KEYS = {"paperclip": "paperclips", "staple": "staples"}


def tray_of(scene: Scene, item: Item) -> str | None:
    """The kind of the tray whose region holds the item's origin, or None when it is in no tray."""
    pos = scene.data.xpos[item.body_id]
    return next((kind for kind, region in scene.trays.items() if region.contains(pos)), None)


def tray_counts(scene: Scene) -> dict[str, int]:
    """{"paperclips": p, "staples": q}: units of the matching kind lying in each kind's tray.

    An item of the wrong kind in a tray (a staple crate in the paperclip tray) does not count.
    """
    counts = {COUNT_KEYS[kind]: 0 for kind in KINDS}
    for item in scene.items:
        if tray_of(scene, item) == item.kind:
            counts[COUNT_KEYS[item.kind]] += item.units
    return counts


def tray_counts_series(scene: Scene, xpos: np.ndarray) -> dict[str, np.ndarray]:
    """tray_counts over recorded frames: xpos is (F, nbody, 3) as FrameRecorder gives it; returns
    {"paperclips": (F,) int, "staples": (F,) int}."""
    counts = {COUNT_KEYS[kind]: np.zeros(len(xpos), dtype=np.int64) for kind in KINDS}
    for item in scene.items:
        region = scene.trays[item.kind]
        pos = xpos[:, item.body_id]
        inside = np.all((pos >= region.lo) & (pos <= region.hi), axis=1)
        counts[COUNT_KEYS[item.kind]] += inside * item.units
    return counts
