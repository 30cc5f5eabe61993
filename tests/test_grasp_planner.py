"""The grasp planner and the mixed object set: each class gets the grasp its geometry needs, sizes
the hand cannot hold are refused, the drawn set stays within its ranges, and the shape R plans from
is the geom the model holds."""

import math

import numpy as np
import pytest

from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config
from cirl_mujoco.sim.controllers import grasp_yaw
from cirl_mujoco.sim.executor import PlanError
from cirl_mujoco.sim.grasp_planner import (
    LOW_PINCH,
    MAX_WIDTH,
    MIN_WIDTH,
    PALM_CLEARANCE,
    SIDE_HEADING_OFFSET,
    SIDE_HEIGHT,
    ShapeEstimate,
    approach_for,
    estimate_shape,
    plan_grasp,
    side_heading,
)
from cirl_mujoco.sim.objects import (
    CLASSES,
    DENSITY,
    GRASP_WIDTH,
    LONG_SIDE,
    MASS,
    TALL_HEIGHT,
    TALL_MASS,
    TALL_WIDTH,
    draw_objects,
)

PREFERRED = math.pi / 2
CENTRE = np.array([0.2, -0.4, 0.02])


def _turn(angle: float) -> float:
    """|angle| wrapped into [0, π]: how far a tool yaw is from another, the shortest way."""
    return abs(math.remainder(angle, 2 * math.pi))


def _same_axis(a: float, b: float, period: float) -> bool:
    """a and b differ by a multiple of `period` (the symmetries of a grasp)."""
    r = (a - b) % period
    return min(r, period - r) < 1e-9


def test_a_square_box_is_taken_at_its_centre_on_the_face_alignment_nearest_the_preferred_yaw():
    for item_yaw in (-2.0, 0.0, 0.3, 1.2, 3.0):
        grasp = plan_grasp(ShapeEstimate("box", (0.02, 0.02, 0.02)), CENTRE, item_yaw, PREFERRED)
        assert grasp.yaw == grasp_yaw(item_yaw, PREFERRED)  # the crates' grasp, as before object sets
        assert _same_axis(grasp.yaw, item_yaw, math.pi / 2) and _turn(grasp.yaw - PREFERRED) <= math.pi / 4 + 1e-9
        assert np.array_equal(grasp.point, CENTRE) and grasp.lift == 0.02 and grasp.opening == pytest.approx(0.04)


@pytest.mark.parametrize("size, across", [((0.035, 0.0125, 0.02), 0.025), ((0.0125, 0.035, 0.02), 0.025)])
def test_a_long_box_is_taken_across_its_narrow_side(size, across):
    for item_yaw in (-1.0, 0.0, 0.4, 2.5):
        grasp = plan_grasp(ShapeEstimate("box", size), CENTRE, item_yaw, PREFERRED)
        # The fingers close along the tool's x axis: along the box's short axis.
        short_axis = item_yaw + (math.pi / 2 if size[0] > size[1] else 0.0)
        assert _same_axis(grasp.yaw, short_axis, math.pi)
        assert _turn(grasp.yaw - PREFERRED) <= math.pi / 2 + 1e-9
        assert grasp.opening == pytest.approx(across)


@pytest.mark.parametrize("estimate", [ShapeEstimate("cylinder", (0.015, 0.02)), ShapeEstimate("sphere", (0.025,))])
def test_round_items_ignore_their_estimated_yaw_and_are_pinched_at_the_centre(estimate):
    grasps = [plan_grasp(estimate, CENTRE, item_yaw, PREFERRED) for item_yaw in (-2.0, 0.0, 0.7)]
    assert {g.yaw for g in grasps} == {PREFERRED}
    assert all(np.array_equal(g.point, CENTRE) and g.lift == estimate.half_height() for g in grasps)
    assert grasps[0].opening == pytest.approx(2 * estimate.size[0])


@pytest.mark.parametrize("shape", ["box", "cylinder"])
@pytest.mark.parametrize(
    "height, lower", [(0.03, 0.0), (0.04, 0.0), (0.045, 0.005), (0.06, LOW_PINCH), (0.07, LOW_PINCH)]
)
def test_tall_boxes_and_cylinders_are_pinched_below_their_centre(shape, height, lower):
    size = (0.02, 0.015, height / 2) if shape == "box" else (0.015, height / 2)
    centre = np.array([0.3, 0.1, height / 2])
    grasp = plan_grasp(ShapeEstimate(shape, size), centre, 0.0, PREFERRED)
    assert centre[2] - grasp.point[2] == pytest.approx(lower, abs=1e-12)
    assert grasp.lift == pytest.approx(height / 2 - lower, abs=1e-12)  # the pinch's height above the bottom
    assert np.array_equal(grasp.point[:2], centre[:2])


def test_a_sphere_is_pinched_at_its_equator_whatever_its_size():
    for radius in (0.0125, 0.025, 0.03):
        centre = np.array([0.3, 0.1, radius])
        grasp = plan_grasp(ShapeEstimate("sphere", (radius,)), centre, 0.0, PREFERRED)
        assert np.array_equal(grasp.point, centre) and grasp.lift == radius


def test_a_very_tall_cylinder_is_taken_below_its_top_where_the_palm_clears_it():
    half = 0.07  # 14 cm tall: pinched at its centre, its top would stand 7 cm into the hand
    centre = np.array([0.3, 0.1, half])
    grasp = plan_grasp(ShapeEstimate("cylinder", (0.015, half)), centre, 0.0, PREFERRED)
    top = centre[2] + half
    assert top - grasp.point[2] == pytest.approx(PALM_CLEARANCE)
    assert grasp.point[2] - grasp.lift == pytest.approx(centre[2] - half)  # lift is measured from the bottom
    assert np.array_equal(grasp.point[:2], centre[:2])


@pytest.mark.parametrize(
    "estimate, message",
    [
        (ShapeEstimate("sphere", (MAX_WIDTH / 2 + 0.005,)), "cm across"),
        (ShapeEstimate("sphere", (MIN_WIDTH / 2 - 0.002,)), "cm across"),
        (ShapeEstimate("cylinder", (0.04, 0.02)), "cm across"),
        (ShapeEstimate("box", (0.05, 0.04, 0.02)), "cm across"),  # both sides wider than the hand
        (ShapeEstimate("box", (0.02, -0.02, 0.02)), "positive, finite"),
        (ShapeEstimate("box", (0.02, 0.02, float("nan"))), "positive, finite"),
        (ShapeEstimate("cylinder", (0.02,)), "positive, finite"),
        (ShapeEstimate("sphere", (0.0,)), "positive, finite"),
        (ShapeEstimate("ellipsoid", (0.02, 0.02, 0.02)), "no grasp for a 'ellipsoid'"),
    ],
)
def test_sizes_and_shapes_the_hand_cannot_hold_are_refused(estimate, message):
    with pytest.raises(PlanError, match=message):
        plan_grasp(estimate, CENTRE, 0.0, PREFERRED)


def test_a_long_box_narrow_enough_across_is_held_though_its_length_exceeds_the_hand():
    grasp = plan_grasp(ShapeEstimate("box", (0.05, 0.02, 0.02)), CENTRE, 0.0, PREFERRED)
    assert grasp.opening == pytest.approx(0.04) and _same_axis(grasp.yaw, math.pi / 2, math.pi)


def test_the_mixed_set_stays_in_its_ranges_and_every_draw_is_graspable():
    draws = list(draw_objects(0, [f"item_{i}" for i in range(600)]).values())
    assert draws == list(draw_objects(0, [f"item_{i}" for i in range(600)]).values())  # seeded
    assert draws != list(draw_objects(1, [f"item_{i}" for i in range(600)]).values())
    counts = {c: sum(d.shape == c for d in draws) for c in CLASSES}
    assert all(150 < n < 250 for n in counts.values()), counts
    for d in draws:
        estimate = ShapeEstimate(d.shape, d.size)
        size = d.size
        extents = 2 * np.array(size if d.shape == "box" else (size[0], size[0], size[-1]))
        assert GRASP_WIDTH[0] - 1e-12 <= extents.min() and extents.max() <= LONG_SIDE + 1e-12
        assert MASS[0] - 1e-12 <= d.mass <= MASS[1] + 1e-12
        assert DENSITY[0] * d.volume - 1e-12 <= d.mass <= DENSITY[1] * d.volume + 1e-12
        plan_grasp(estimate, CENTRE, 0.0, PREFERRED)  # raises if the hand could not hold it
    sizes = [2 * max(d.size) for d in draws]
    assert min(sizes) < 0.03 and max(sizes) > 0.065  # the set spans about 2.5 to 7 cm


def test_the_shape_r_plans_from_is_the_geom_the_model_holds():
    config = default_scene_config()
    config["objects"] = "mixed"
    scene = build_office_scene(config, seed=4)
    drawn = scene.extra.draws["objects"]
    robot = [it for it in scene.items if it.owner == "robot"]
    assert set(drawn) == {it.name for it in robot}
    for item in robot:
        estimate = estimate_shape(scene, item)
        assert estimate.shape == drawn[item.name]["shape"]
        assert estimate.size == pytest.approx(tuple(drawn[item.name]["size"]))
        assert float(scene.model.body_mass[item.body_id]) == pytest.approx(drawn[item.name]["mass"])
        assert item.half_height == pytest.approx(estimate.half_height())
    tokens = [it for it in scene.items if it.owner == "human"]
    assert all(estimate_shape(scene, it).shape == "box" for it in tokens)
    boxes = build_office_scene(default_scene_config(), seed=4)
    assert "objects" not in boxes.extra.draws
    assert all(estimate_shape(boxes, it) == ShapeEstimate("box", (0.02, 0.02, 0.02))
               for it in boxes.items if it.owner == "robot")


def test_a_box_too_tall_to_pinch_low_from_above_is_taken_from_the_side_and_nothing_else_is():
    # From above a box is pinched at most PALM_CLEARANCE below its top; past SIDE_HEIGHT that is
    # less than LOW_PINCH below its centre, where it pivots out (docs/physics.md §7).
    assert SIDE_HEIGHT == pytest.approx(2 * (PALM_CLEARANCE - LOW_PINCH))
    tall, short = SIDE_HEIGHT / 2 + 0.001, SIDE_HEIGHT / 2 - 0.001
    assert approach_for(ShapeEstimate("box", (0.02, 0.02, tall))) == "side"
    assert approach_for(ShapeEstimate("box", (0.02, 0.02, short))) == "top"
    assert approach_for(ShapeEstimate("cylinder", (0.02, 0.06))) == "top"  # three fingers wrap a cylinder
    assert approach_for(ShapeEstimate("sphere", (0.025,))) == "top"
    assert plan_grasp(ShapeEstimate("box", (0.02, 0.02, short)), CENTRE, 0.0, PREFERRED).approach == "top"


def test_the_side_heading_turns_off_the_line_from_the_base_away_from_its_x_axis():
    for point, turn in (((0.11, -0.47), -1), ((0.25, 0.47), 1)):
        radial = math.atan2(point[1], point[0])
        expected = radial + turn * SIDE_HEADING_OFFSET
        assert _turn(side_heading((0.0, 0.0), point) - expected) == pytest.approx(0.0, abs=1e-12)
    assert _turn(side_heading((0.1, 0.2), (0.21, -0.27)) - side_heading((0.0, 0.0), (0.11, -0.47))) < 1e-12


@pytest.mark.parametrize("item_yaw", [-0.3, 0.0, 0.25, 2.0])
def test_a_tall_box_is_approached_along_its_face_normals_narrower_grip_then_nearest_heading_first(item_yaw):
    centre = np.array([0.11, -0.47, 0.06])
    grasp = plan_grasp(ShapeEstimate("box", (0.022, 0.016, 0.06)), centre, item_yaw, PREFERRED)
    assert grasp.approach == "side" and np.array_equal(grasp.point, centre) and grasp.lift == pytest.approx(0.06)
    preferred = side_heading((0.0, 0.0), centre)
    headings = [o.heading for o in grasp.side_options]
    assert len(headings) == 4 and all(_same_axis(h, item_yaw, math.pi / 2) for h in headings)
    keys = [(round(o.opening, 3), _turn(o.heading - preferred)) for o in grasp.side_options]
    assert keys == sorted(keys) and keys[0][0] == pytest.approx(0.032) and keys[-1][0] == pytest.approx(0.044)
    for option in grasp.side_options:
        along_x = _same_axis(option.heading, item_yaw, math.pi)  # in along the box's x axis: close across y
        assert option.opening == pytest.approx(0.032 if along_x else 0.044)
        assert option.standoff > (0.022 if along_x else 0.016)
    assert _same_axis(grasp.yaw, headings[0] - math.pi / 2, 2 * math.pi)  # the fingers close square to it


def test_a_tall_box_the_fingers_cannot_span_from_any_side_is_refused_and_a_long_one_only_one_way():
    with pytest.raises(PlanError, match="from the side"):
        plan_grasp(ShapeEstimate("box", (0.035, 0.032, 0.06)), CENTRE, 0.0, PREFERRED)
    long = plan_grasp(ShapeEstimate("box", (0.035, 0.015, 0.06)), CENTRE, 0.0, PREFERRED)
    assert {round(o.opening, 3) for o in long.side_options} == {0.03}  # across its 3 cm side only
    assert all(_same_axis(o.heading, 0.0, math.pi) for o in long.side_options)


def test_the_mixed_tall_set_adds_tall_boxes_without_moving_the_other_sets_draws():
    names = [f"item_{i}" for i in range(800)]
    mixed = draw_objects(3, names)
    assert mixed == draw_objects(3, names, "mixed")  # the mixed set's draws as before
    tall_set = list(draw_objects(3, names, "mixed-tall").values())
    labels = [d.label or d.shape for d in tall_set]
    assert all(150 < labels.count(c) < 250 for c in (*CLASSES, "tall box")), {c: labels.count(c) for c in set(labels)}
    talls = [d for d in tall_set if d.label == "tall box"]
    for d in talls:
        assert d.shape == "box" and d.as_dict()["class"] == "tall box"
        assert TALL_WIDTH[0] - 1e-12 <= 2 * d.size[1] <= 2 * d.size[0] <= TALL_WIDTH[1] + 1e-12
        assert TALL_HEIGHT[0] - 1e-12 <= 2 * d.size[2] <= TALL_HEIGHT[1] + 1e-12
        assert TALL_MASS[0] - 1e-12 <= d.mass <= TALL_MASS[1] + 1e-12
    approaches = [plan_grasp(ShapeEstimate(d.shape, d.size), CENTRE, 0.0, PREFERRED).approach for d in tall_set]
    assert {a for a, d in zip(approaches, tall_set, strict=True) if d.label != "tall box"} == {"top"}
    side = sum(a == "side" for a in approaches)
    assert 0.3 * len(talls) < side < 0.7 * len(talls)  # 9.6–12 of the 8–12 cm draws: about 60 %
    assert "class" not in next(iter(mixed.values())).as_dict()
