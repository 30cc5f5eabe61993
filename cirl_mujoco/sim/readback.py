"""Physics -> where each item is, read from the MuJoCo state the way a careful observer would.

An item counts in a container only when all of these hold, each read from the state now:
- it lies above that container's inner floor, in the container's frame as the container stands now
  (a pushed or randomised tray is read where it is);
- its container stands upright: the floor's normal within `readback.upright_tilt_deg` of vertical
  (a tray lying upside down on an item holds nothing);
- it rests: watched over `readback.rest_window` on a copy of the state, it moves and turns slower
  than `readback.rest_speed` and `rest_angular_speed` (sim/rest.py: the executor's settle uses the
  same rule, so a settled scene reads at rest and a crate that has just begun to tip does not);
- no carrier holds it: no Jaco geom and no hand-proxy geom touches it, and no attachment weld is on;
- it is supported by the container: it touches the container's geoms, or touches an item that is
  itself supported by the container (a stack in the pot counts, a unit balanced on the rim does not
  unless the rim is the container's and the unit is over its floor).
Everything else is "outside" every container, whatever any plan intended. This is the only source of
counts for every task: the executor's statuses and the abstract state read back both come from it.

Contacts come from MuJoCo's own collision pass. With island sleeping on, bodies asleep are not
collided (their contacts vanish from mjData), so the read-back then evaluates the contacts on an
awake copy of the state; the simulation itself is not touched (the watch runs on a copy too).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.rest import RestRule, watch
from cirl_mujoco.sim.scene import Item, Scene

HELD, MOVING, UNSUPPORTED, OUTSIDE = "held", "moving", "unsupported", "outside"


@dataclass(frozen=True)
class Placement:
    """Where one item is: `container` (a Scene.containers key) when it counts there, else None and
    `reason` says why not ("held", "moving", "unsupported", "outside"); "" when it counts."""

    container: str | None
    reason: str


def _contact_pairs(scene: Scene) -> list[tuple[int, int]]:
    """(geom1, geom2) of every active contact in the present state."""
    m, d = scene.model, scene.data
    if not m.opt.enableflags & mujoco.mjtEnableBit.mjENBL_SLEEP:
        return [(int(c.geom1), int(c.geom2)) for c in d.contact[: d.ncon]]
    awake = scene.scratch("awake")
    mujoco.mj_resetData(m, awake)  # as a new mjData: the state below on defaults
    awake.qpos[:], awake.qvel[:] = d.qpos, d.qvel
    awake.mocap_pos[:], awake.mocap_quat[:] = d.mocap_pos, d.mocap_quat
    awake.eq_active[:] = d.eq_active
    flags = m.opt.enableflags
    m.opt.enableflags = flags & ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    try:
        mujoco.mj_forward(m, awake)
    finally:
        m.opt.enableflags = flags
    return [(int(c.geom1), int(c.geom2)) for c in awake.contact[: awake.ncon]]


def placements(scene: Scene) -> dict[str, Placement]:
    """Every item's Placement, by item name (see the module docstring for the rules)."""
    m, d = scene.model, scene.data
    cfg = scene.config["readback"]
    owner_of_geom = {g: item.name for item in scene.items for g in item.geoms}
    container_of_geom = {g: name for name, c in scene.containers.items() for g in c.geoms}
    carriers = scene.arm_geoms | scene.hand_geoms
    touching: dict[str, set[str]] = {item.name: set() for item in scene.items}
    held = {name for name, eq in scene.hand_welds.items() if d.eq_active[eq]}
    for g1, g2 in _contact_pairs(scene):
        for a, b in ((g1, g2), (g2, g1)):
            name = owner_of_geom.get(a)
            if name is None:
                continue
            if b in carriers:
                held.add(name)
            elif b in owner_of_geom:
                touching[name].add("item:" + owner_of_geom[b])
            elif b in container_of_geom:
                touching[name].add("container:" + container_of_geom[b])

    upright = np.cos(np.radians(cfg["upright_tilt_deg"]))
    standing = {name: c for name, c in scene.containers.items() if c.normal(d)[2] >= upright}
    rule = RestRule.of(scene.config)
    bodies = np.array([item.body_id for item in scene.items], dtype=np.int64)
    resting = (rule.resting(*watch(m, d, bodies, rule, scene.scratch("watch"))) if bodies.size
               else np.zeros(0, dtype=bool))
    candidate: dict[str, Placement] = {}
    for index, item in enumerate(scene.items):
        inside = [name for name, c in standing.items() if c.holds_point(d, d.xpos[item.body_id])]
        if item.name in held:
            candidate[item.name] = Placement(None, HELD)
        elif not inside:
            candidate[item.name] = Placement(None, OUTSIDE)
        elif not resting[index]:
            candidate[item.name] = Placement(None, MOVING)
        else:
            candidate[item.name] = Placement(inside[0], UNSUPPORTED)

    # Support spreads from the container's own geoms through resting items, within one container.
    supported: set[str] = set()
    changed = True
    while changed:
        changed = False
        for name, place in candidate.items():
            if place.reason != UNSUPPORTED or name in supported:
                continue
            links = touching[name]
            if f"container:{place.container}" in links or any(
                f"item:{other}" in links and candidate[other].container == place.container
                for other in supported
            ):
                supported.add(name)
                changed = True
    return {
        name: Placement(place.container, "") if name in supported else Placement(None, place.reason)
        for name, place in candidate.items()
    }


def container_of(scene: Scene, item: Item) -> str | None:
    """The container the item counts in now, or None."""
    return placements(scene)[item.name].container


def contents(scene: Scene, container: str) -> list[Item]:
    """The items counting in `container` now, in scene order."""
    where = placements(scene)
    return [item for item in scene.items if where[item.name].container == container]

