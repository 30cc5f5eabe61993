"""R's grasp, chosen from an item's estimated shape, never from a table of grasps per task.

A perception system reports an item's primitive shape, its size and its pose; here the shape and
size are the item's shell geom as the compiled model holds it (`estimate_shape`: type and size, no
task knowledge, no θ), and the pose is R's noisy estimate (sim/randomization.Perception). From
these `plan_grasp` chooses a pinch with the Jaco's three fingers, from above unless the item is a
tall box:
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
- approach (`approach_for`): from above, except a box too tall to be pinched LOW_PINCH below its
  centre from above (taller than SIDE_HEIGHT = 2 (PALM_CLEARANCE − LOW_PINCH), 9.6 cm: the palm would
  land on its top), which is taken from the side. Measured top-down (scripts/bench_objects.py,
  docs/physics.md §7, 10 seeds, nominal, two picks an action): a 4 × 4 × 12 cm 400 g box 4/10 and
  a 3 × 3 × 12 cm 200 g box 4/10 actions ok (the box pivots 2–3 cm in the fingers on the lift), a
  4 × 4 × 10 cm 250 g box 9/10 and a 4.5 × 3 × 10 cm 300 g one 8/10; at or under 9 cm 9/10 and
  10/10; cylinders up to 12 cm tall 10/10 (three fingers wrap them), so they stay top-down. From
  the side, the 12 cm and the 4.5 × 3 × 10 cm boxes 10/10 each, and 10/10 at hard. A side grasp
  (`side_options`) approaches along one of the box's horizontal face normals and closes across the
  other pair of faces, the pinch site at the box's centre; the normals are ordered across the
  narrower side first, then by how near they are to `side_heading` (sim/side_grasp.py chooses among
  them by reach).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.controllers import grasp_yaw, wrap_angle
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
# A box taller than this (m) is taken from the side (see the module docstring): 9.6 cm.
SIDE_HEIGHT = 2.0 * (PALM_CLEARANCE - LOW_PINCH)
# A side grasp's preferred approach heading turns this far (rad) from the direction base → item,
# away from the base's x axis: measured with the Jaco's IK at the office's stock and tray points
# (docs/physics.md §7), a tilted tool's wrist stays well clear of its singularity (the arm
# Jacobian's smallest singular value ≥ 0.11, 0.15 at home) for approach headings 30–90° off that
# line, 60° in the middle; along it the elbow folds onto its limit.
SIDE_HEADING_OFFSET = np.radians(60.0)
# The open fingers start this far (m) beyond an item's near face on a side approach.
SIDE_STANDOFF = 0.05
# A cylinder taken from the side (only when forced: scripts/bench_objects.py --approach side) is
# approached at the preferred heading turned by these (rad).
SIDE_CYLINDER_TURNS = tuple(np.radians(t) for t in (0.0, -30.0, 30.0))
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
class SideOption:
    """One way to take an item from the side: the approach `heading` (rad, world), the `opening` (m)
    the fingers close across and `standoff` (m), how far before the pinch point along the approach the
    open hand starts."""

    heading: float
    opening: float
    standoff: float


@dataclass(frozen=True)
class GraspChoice:
    """Where and how the Jaco takes an item: the pinch site's world position `point` with the tool
    pointing down at `yaw` (rad), `lift` (m) the pinch site's height above the item's bottom, and
    `opening` (m) the width the fingers close across. `rule` says which rule chose it (for reports).
    `approach` is "top", or "side" with `side_options` the ways to take it, best first (`yaw` and
    `opening` are then the first's: the fingers close along heading − π/2)."""

    point: np.ndarray
    yaw: float
    lift: float
    opening: float
    rule: str
    approach: str = "top"
    side_options: tuple[SideOption, ...] = ()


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


def approach_for(estimate: ShapeEstimate) -> str:
    """"side" for a box too tall to pinch from above (see the module docstring), else "top"."""
    return "side" if estimate.shape == "box" and 2.0 * estimate.half_height() > SIDE_HEIGHT else "top"


def side_heading(base, point) -> float:
    """The preferred approach heading (rad) of a side grasp at `point` by an arm standing at `base`
    (world x, y): the direction base → point turned SIDE_HEADING_OFFSET away from the base's x axis
    (clockwise on the −y side, anticlockwise on the +y side)."""
    dx, dy = float(point[0]) - float(base[0]), float(point[1]) - float(base[1])
    return float(np.arctan2(dy, dx) + np.copysign(SIDE_HEADING_OFFSET, dy))


def _side_grasp(estimate: ShapeEstimate, point: np.ndarray, item_yaw: float, heading: float) -> GraspChoice:
    """A tall box taken from the side at its centre, along each face normal whose other faces the
    fingers can close across, nearest `heading` first; an upright cylinder (round about z) along
    `heading` and SIDE_CYLINDER_TURNS from it. A sphere has no side grasp here (PlanError)."""
    if estimate.shape == "sphere":
        raise PlanError("no side grasp for a sphere: the planner takes spheres from above")
    options = []
    if estimate.shape == "cylinder":
        radius = estimate.size[0]
        options = [SideOption(wrap_angle(heading + turn), 2.0 * radius, radius + SIDE_STANDOFF)
                   for turn in SIDE_CYLINDER_TURNS]
        sizes = f"a cylinder {2 * radius * 100:.1f} cm across"
    else:
        hx, hy = estimate.size[0], estimate.size[1]
        for k in range(4):
            normal = wrap_angle(item_yaw + k * np.pi / 2)
            width, depth = (2.0 * hy, hx) if k % 2 == 0 else (2.0 * hx, hy)
            options.append(SideOption(normal, width, depth + SIDE_STANDOFF))
        sizes = f"a box {2 * hx * 100:.1f} x {2 * hy * 100:.1f} cm across"
    options = [o for o in options if MIN_WIDTH <= o.opening <= MAX_WIDTH]
    if not options:
        raise PlanError(f"{sizes} from the side: the Jaco's fingers hold {MIN_WIDTH * 100:.0f} to "
                        f"{MAX_WIDTH * 100:.0f} cm")
    # The narrower grip first (as from above), then the heading nearest the preferred one.
    options.sort(key=lambda o: (round(o.opening, 3), abs(wrap_angle(o.heading - heading))))
    first = options[0]
    rule = "tall box: from the side, along a face normal" if estimate.shape == "box" else "cylinder: from the side"
    return GraspChoice(point=point, yaw=wrap_angle(first.heading - np.pi / 2), lift=estimate.half_height(),
                       opening=first.opening, rule=rule,
                       approach="side", side_options=tuple(options))


def plan_grasp(estimate: ShapeEstimate, position, item_yaw: float, preferred_yaw: float,
               base=(0.0, 0.0)) -> GraspChoice:
    """The grasp of an item of shape `estimate` whose centre R estimates at `position` (world, m)
    with yaw `item_yaw` (rad), preferring the tool yaw `preferred_yaw`, by an arm standing at `base`
    (world x, y; a side grasp's headings are ordered from it). PlanError if the hand cannot hold it
    (see the module docstring)."""
    if estimate.shape not in SHAPES:
        raise PlanError(f"no grasp for a {estimate.shape!r}: shapes are {', '.join(SHAPES)}")
    size = np.asarray(estimate.size, dtype=float)
    if size.size != _SIZE_LENGTH[estimate.shape] or not np.all(np.isfinite(size)) or not np.all(size > 0):
        raise PlanError(f"a {estimate.shape} of size {list(estimate.size)}: sizes must be "
                        f"{_SIZE_LENGTH[estimate.shape]} positive, finite numbers")
    if approach_for(estimate) == "side":
        point = np.array(position, dtype=float)
        return _side_grasp(estimate, point, float(item_yaw), side_heading(base, point))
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
