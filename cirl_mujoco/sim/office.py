"""Abstract office-supply actions -> motion plans, from the present physics state.

human_plan((p, q)) has the hand proxy carry p paperclip tokens and q staple tokens from its stock into
their trays; robot_plan((pa, qa)) has the arm carry crates whose stated units add up to exactly pa
paperclips and qa staples. Items are chosen among those not already in a tray, and each goes to a
free slot of its tray. The plans only say where to move; what ends up in the trays is read back from
physics afterwards (abstraction.tray_counts).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from cirl_mujoco.sim.abstraction import tray_of
from cirl_mujoco.sim.executor import MoveArmHome, MoveHand, Plan, PlanError, Primitive, Settle, pick_and_place
from cirl_mujoco.sim.scene import KINDS, Item, Scene

__all__ = ["PlanError", "human_plan", "robot_plan"]


def _in_stock(scene: Scene, owner: str, kind: str) -> list[Item]:
    return [it for it in scene.items if it.owner == owner and it.kind == kind and tray_of(scene, it) is None]


def _free_slots(scene: Scene, kind: str, owner: str, count: int) -> list[np.ndarray]:
    """`count` drop-off points (x, y) in the kind's tray with no item origin within slot_clearance."""
    cfg = scene.config["plan"]
    centre = scene.trays[kind].centre[:2]
    offsets = cfg["crate_slots" if owner == "robot" else "token_slots"]
    occupied = [scene.item_pos(it)[:2] for it in scene.items]
    free = [
        centre + np.asarray(off)
        for off in offsets
        if all(np.linalg.norm(centre + np.asarray(off) - p) > cfg["slot_clearance"] for p in occupied)
    ]
    if len(free) < count:
        raise PlanError(f"the {kind} tray has {len(free)} free {owner} slots, {count} needed")
    return free[:count]


def _pick_and_place(scene: Scene, carrier: str, item: Item, slot: np.ndarray) -> list[Primitive]:
    """Approach from above, grasp at the item's top, lift, carry over the slot, lower, release, lift."""
    cfg = scene.config["plan"]
    clearance = cfg["arm_clearance" if carrier == "arm" else "hand_clearance"]
    pos = scene.item_pos(item)
    grasp = pos + np.array([0.0, 0.0, item.half_height + clearance])
    floor_top = scene.trays[item.kind].lo[2] + 0.005
    place_z = floor_top + cfg["release_gap"] + 2 * item.half_height + clearance
    place = np.array([slot[0], slot[1], place_z])
    return pick_and_place(carrier, item.name, grasp, place, lift=cfg["approach_height"])


def human_plan(scene: Scene, action: tuple[int, int]) -> Plan:
    """The hand proxy puts p paperclip tokens and q staple tokens into their trays, then goes home."""
    steps: list[Primitive] = []
    targets = {}
    for kind, count in zip(KINDS, action, strict=True):
        stock = _in_stock(scene, "human", kind)
        if count < 0 or count > len(stock):
            raise PlanError(f"human cannot make {count} {kind}s: {len(stock)} tokens in stock")
        for token, slot in zip(stock[:count], _free_slots(scene, kind, "human", count), strict=True):
            steps += _pick_and_place(scene, "hand", token, slot)
            targets[token.name] = kind
    home = scene.hand_home
    steps += [MoveHand((float(home[0]), float(home[1]), float(home[2]))), Settle()]
    return Plan(actor="human", steps=tuple(steps), targets=targets)


def _crates_for(stock: list[Item], units: int) -> list[Item]:
    """Fewest crates (earliest in stock order on ties) whose units sum to exactly `units`."""
    for size in range(len(stock) + 1):
        for combo in combinations(stock, size):
            if sum(it.units for it in combo) == units:
                return list(combo)
    raise PlanError(f"no set of crates {[it.units for it in stock]} adds up to {units}")


def robot_plan(scene: Scene, action: tuple[int, int]) -> Plan:
    """The arm puts crates holding exactly pa paperclips and qa staples into their trays, then goes home."""
    steps: list[Primitive] = []
    targets = {}
    for kind, units in zip(KINDS, action, strict=True):
        if units < 0:
            raise PlanError(f"robot cannot make {units} {kind}s")
        crates = _crates_for(_in_stock(scene, "robot", kind), units)
        for crate, slot in zip(crates, _free_slots(scene, kind, "robot", len(crates)), strict=True):
            steps += _pick_and_place(scene, "arm", crate, slot)
            targets[crate.name] = kind
    steps += [MoveArmHome(), Settle()]
    return Plan(actor="robot", steps=tuple(steps), targets=targets)
