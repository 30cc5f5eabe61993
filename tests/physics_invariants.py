"""An executor observer that checks, at every control update, what the issue of real grasps asks of
physics: no equality constraint involving a Jaco body is ever active, and an item the Jaco carries
is touched by at least two finger geoms during the carry (read from mjData.contact directly, not
from the executor's own bookkeeping)."""

from __future__ import annotations


class GraspInvariants:
    def __init__(self):
        self.ticks = 0
        self.carry_ticks: dict[str, int] = {}
        self.fewest_fingers: dict[str, int] = {}
        self.active_arm_equalities = 0

    def __call__(self, executor) -> None:
        scene = executor.scene
        m, d = scene.model, scene.data
        self.ticks += 1
        arm_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith("jaco_arm/")}
        for eq in range(m.neq):
            if d.eq_active[eq] and {int(m.eq_obj1id[eq]), int(m.eq_obj2id[eq])} & arm_bodies:
                self.active_arm_equalities += 1
        held = executor.carried.get("arm")
        if held is None or executor.phase != "place":
            return
        item = held.item
        fingers = set()
        for c in d.contact[: d.ncon]:
            for mine, other in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if m.geom_bodyid[mine] == item.body_id and other in scene.finger_geoms:
                    fingers.add(int(other))
        self.carry_ticks[item.name] = self.carry_ticks.get(item.name, 0) + 1
        self.fewest_fingers[item.name] = min(self.fewest_fingers.get(item.name, 99), len(fingers))
