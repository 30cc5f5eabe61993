"""Physics -> abstract state for container tasks: how many units lie in each region, read from body
positions.

This is the only way counts are produced: an item counts for a region (a tray, the pot) when its body
origin lies inside that region, whoever put it there and whatever the plan intended. A dropped or
misplaced item therefore changes the count, and nothing here can be told what the count "should" be.
The kitchen's per-ingredient pot contents live in kitchen.py on the same primitives; the goal-reaching
scene's discretisation of the end-effector into cells lives in reach.py.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.sim.scene import KINDS, Item, Scene

COUNT_KEYS = {"paperclip": "paperclips", "staple": "staples"}


def region_of(scene: Scene, item: Item) -> str | None:
    """The key of the first scene region that holds the item's origin, or None when it is in none."""
    pos = scene.data.xpos[item.body_id]
    return next((key for key, region in scene.regions.items() if region.contains(pos)), None)


def tray_of(scene: Scene, item: Item) -> str | None:
    """Office name of `region_of`: the kind of the tray whose region holds the item, or None."""
    return region_of(scene, item)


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
        counts[COUNT_KEYS[item.kind]] += scene.trays[item.kind].contains_many(xpos[:, item.body_id]) * item.units
    return counts


def counts_series(scene: Scene, xpos: np.ndarray) -> dict[str, np.ndarray]:
    """The counts a logger plots for any scene, over recorded frames (xpos as FrameRecorder gives it):
    office -> tray_counts_series; kitchen -> the pot's contents per ingredient name
    (kitchen.pot_contents_series); reach -> {} (nothing is counted there)."""
    if scene.kind == "office":
        return tray_counts_series(scene, xpos)
    if scene.kind == "kitchen":
        from cirl_mujoco.sim.kitchen import pot_contents_series

        series = pot_contents_series(scene, xpos)
        return {name: series[:, i] for i, name in enumerate(scene.extra.ingredient_names)}
    return {}
