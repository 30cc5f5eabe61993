"""R's grasp, chosen from an item's estimated shape, never from a table of grasps per task.

A perception system reports an item's primitive shape, its size and its pose; here the shape and
size are the item's shell geom as the compiled model holds it (`estimate_shape`: type and size, no
task knowledge, no θ), and the pose is R's noisy estimate (sim/randomization.Perception). From
these `plan_grasp` chooses a top-down pinch with the Jaco's three fingers:
- yaw: the fingers close along the tool's x axis. A box is taken across its narrower horizontal
  side (either of two tool yaws; a square box any of four); an upright cylinder or a sphere is
  round about the vertical, so its estimated yaw is ignored. Of the yaws that fit, the one nearest
  the scene's preferred yaw.
- height: the pinch site at a sphere's equator; at a box's or a cylinder's centre, lowered by as
  much as the item is taller than REFERENCE_HEIGHT, at most LOW_PINCH (the fingertips touch up to
  about 2 cm above the pinch site, so a tall item pinched at its centre hangs from contacts above its
  centre of mass and can pivot out of the grip); never more than PALM_CLEARANCE below the top, where
  the palm would land on it. The place lowers the item to the same height above the floor it was
  taken at (`GraspChoice.lift`).
- opening: the width the fingers must close across, which must lie within what the hand holds
  (MIN_WIDTH to MAX_WIDTH); anything else is refused with a PlanError naming the item's size, as is
  a shape the planner does not know or a size that is not positive and finite.
The approach is always vertical: measured in the office scene, a top-down pinch at the centre
holds every class of the mixed object set (sim/objects.py), tall 7 cm cylinders and 5 cm spheres
included (docs/physics.md), so no side grasp is needed there; the arm's controller points the tool
down only (sim/controllers.CartesianArm), so an item that would need one is refused, not faked.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.controllers import grasp_yaw
from cirl_mujoco.sim.executor import PlanError
from cirl_mujoco.sim.scene import SHAPES, Item, Scene

# Widths (m) across which the fingers close and hold, measured in the office scene
# (scripts/bench_objects.py, docs/physics.md §7): from 2 cm (fingers near their 1.35 rad limit; 4 of
# 5 box actions and 5 of 5 sphere actions ok) to 6 cm (the open hand's aperture; 4 of 5 box and 5
# of 5 sphere actions ok). The mixed object set stays within 2.5–5 cm.
MIN_WIDTH, MAX_WIDTH = 0.02, 0.06
# Distance (m) from the pinch site up to the lowest part of the hand above it between the fingers:
# the knuckles and palm start about 6 cm above the pinch site (read from the Jaco's geoms), 5 mm
# kept clear.
PALM_CLEARANCE = 0.055
# A tall box or cylinder is pinched below its centre by its height over REFERENCE_HEIGHT, at most
# LOW_PINCH (m). Measured with a 5 x 4.2 x 5.4 cm, 328 g box (scripts/bench_objects.py, docs/physics.md
# §7): 12 of 16 actions ok pinched at its centre or 7 mm higher, 16 of 16 7 mm lower. The 4 cm office
# crate, at the reference height, is pinched at its centre as before.
REFERENCE_HEIGHT = 0.04
LOW_PINCH = 0.007
# Boxes whose horizontal sides differ by less than this (m) are square: four yaws fit.
SQUARE_TOLERANCE = 0.002
_GEOM_SHAPES = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
                int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere"}
_SIZE_LENGTH = {"box": 3, "cylinder": 2, "sphere": 1}


@dataclass(frozen=True)
class ShapeEstimate:
    """An item's primitive shape and its MuJoCo size: box half extents (x, y, z in the item's
    frame), cylinder (radius, half height, axis vertical), sphere (radius)."""

    shape: str
    size: tuple[float, ...]

    def half_height(self) -> float:
        return float(self.size[{"box": 2, "cylinder": 1, "sphere": 0}[self.shape]])


@dataclass(frozen=True)
class GraspChoice:
    """Where and how the Jaco takes an item: the pinch site's world position `point` with the tool
    pointing down at `yaw` (rad), `lift` (m) the pinch site's height above the item's bottom, and
    `opening` (m) the width the fingers close across. `rule` says which rule chose it (for reports)."""

    point: np.ndarray
    yaw: float
    lift: float
    opening: float
    rule: str


def estimate_shape(scene: Scene, item: Item) -> ShapeEstimate:
    """The item's shape as the model holds it (its shell geom's type and size)."""
    model = scene.model
    kind = _GEOM_SHAPES.get(int(model.geom_type[item.shell_geom]))
    if kind is None:
        raise PlanError(f"{item.name}: no grasp for a geom of type {int(model.geom_type[item.shell_geom])}")
    return ShapeEstimate(kind, tuple(float(v) for v in model.geom_size[item.shell_geom][: _SIZE_LENGTH[kind]]))


def _nearest(candidates: np.ndarray, preferred: float) -> float:
    return float(candidates[np.argmin(np.abs(np.angle(np.exp(1j * (candidates - preferred)))))])


def _yaw_and_width(estimate: ShapeEstimate, item_yaw: float, preferred: float) -> tuple[float, float, str]:
    """Tool yaw, the width the fingers close across, and the rule used."""
    if estimate.shape != "box":
        return float(preferred), 2.0 * estimate.size[0], f"{estimate.shape}: round about z, preferred yaw"
    hx, hy = estimate.size[0], estimate.size[1]
    if abs(hx - hy) < SQUARE_TOLERANCE:
        return grasp_yaw(item_yaw, preferred), 2.0 * min(hx, hy), "square box: nearest face alignment"
    # The fingers close along the tool's x axis: across the box's y axis when x is its long side.
    across = item_yaw + (np.pi / 2 if hx > hy else 0.0)
    candidates = across + np.arange(-2, 3) * np.pi
    return _nearest(candidates, preferred), 2.0 * min(hx, hy), "box: across its narrower side"


def plan_grasp(estimate: ShapeEstimate, position, item_yaw: float, preferred_yaw: float) -> GraspChoice:
    """The grasp of an item of shape `estimate` whose centre R estimates at `position` (world, m)
    with yaw `item_yaw` (rad), preferring the tool yaw `preferred_yaw`. PlanError if the hand cannot
    hold it (see the module docstring)."""
    if estimate.shape not in SHAPES:
        raise PlanError(f"no grasp for a {estimate.shape!r}: shapes are {', '.join(SHAPES)}")
    size = np.asarray(estimate.size, dtype=float)
    if size.size != _SIZE_LENGTH[estimate.shape] or not np.all(np.isfinite(size)) or not np.all(size > 0):
        raise PlanError(f"a {estimate.shape} of size {list(estimate.size)}: sizes must be "
                        f"{_SIZE_LENGTH[estimate.shape]} positive, finite numbers")
    yaw, width, rule = _yaw_and_width(estimate, float(item_yaw), float(preferred_yaw))
    if not MIN_WIDTH <= width <= MAX_WIDTH:
        raise PlanError(f"a {estimate.shape} {width * 100:.1f} cm across: the Jaco's fingers hold "
                        f"{MIN_WIDTH * 100:.0f} to {MAX_WIDTH * 100:.0f} cm")
    half_height = estimate.half_height()
    point = np.array(position, dtype=float)
    lift = half_height
    lower = 0.0 if estimate.shape == "sphere" else min(max(2.0 * half_height - REFERENCE_HEIGHT, 0.0), LOW_PINCH)
    if half_height + lower > PALM_CLEARANCE:
        # Very tall: the palm would land on the top; take it PALM_CLEARANCE below the top instead.
        lower = PALM_CLEARANCE - half_height
        rule += ", below the top (the palm clears it)"
    elif lower > 0.0:
        rule += f", {lower * 1000:.0f} mm below the centre (tall)"
    if lower != 0.0:
        lift = half_height - lower
        point[2] -= lower
    return GraspChoice(point=point, yaw=yaw, lift=lift, opening=width, rule=rule)
