"""A human hand that can fail: `scene.human.fumble_rate` makes the hand proxy miss or drop, in physics.

A missed token stays where it stood; a dropped one falls from where the hand let go and lands where
physics takes it; the statuses and the counts come from the executor's checks and the read-back,
as for any failure, never from the draw.
"""

import numpy as np
import pytest

import cirl_mujoco
from cirl_mujoco.domains.kitchen.scene import add_plan, build_kitchen_scene, default_kitchen_config, pot_contents
from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, human_plan, tray_counts
from cirl_mujoco.sim.executor import Executor
from cirl_mujoco.sim.randomization import HandFumble, HandNoise, Perception, Ranges, stream
from cirl_mujoco.sim.readback import placements


def _first_take(kind: str) -> int:
    """The first seed whose first take at rate 1 is a `kind` fumble."""
    return next(s for s in range(100) if HandFumble(1.0, stream(s, "fumble")).take().kind == kind)


def test_the_fumble_draw_fails_at_its_rate_half_misses_half_drops():
    fumble = HandFumble(0.3, stream(0, "fumble"))
    takes = [fumble.take() for _ in range(4000)]
    failed = [t for t in takes if t is not None]
    assert len(failed) / len(takes) == pytest.approx(0.3, abs=0.025)
    assert sum(t.kind == "miss" for t in failed) / len(failed) == pytest.approx(0.5, abs=0.05)
    assert all(0 <= t.fraction < 1 for t in failed if t.kind == "drop")
    assert HandFumble(0.0, stream(0, "fumble")).take() is None


def _office(seed: int):
    config = default_scene_config()
    config["randomization"]["level"] = "none"
    scene = build_office_scene(config, 0)
    return Executor(scene, fumble=HandFumble(1.0, stream(seed, "fumble"))), HandNoise(Ranges(), stream(0, "hand"))


def test_a_missed_take_leaves_the_token_where_it_stood():
    ex, hand = _office(_first_take("miss"))
    token = ex.scene.item("paperclip_token_0")
    start = ex.scene.item_pos(token)
    result = ex.run(human_plan(ex.scene, (2, 0), hand))
    assert result.status == "missed" and "H's hand fumbled" in result.detail
    assert np.linalg.norm(ex.scene.item_pos(token) - start) < 0.005
    assert tray_counts(ex.scene) == {"paperclips": 0, "staples": 0}
    assert placements(ex.scene)["paperclip_token_0"].container is None


def test_a_dropped_token_falls_and_counts_only_where_it_came_to_rest():
    ex, hand = _office(_first_take("drop"))
    scene = ex.scene
    token = scene.item("paperclip_token_0")
    start = scene.item_pos(token)
    result = ex.run(human_plan(scene, (2, 0), hand))
    assert result.status == "dropped" and "H's hand fumbled and let go" in result.detail
    assert not scene.data.eq_active.any()
    where = placements(scene)["paperclip_token_0"]
    assert where.reason in ("", "outside")  # resting, held by nothing
    resting = scene.item_pos(token)
    assert resting[2] < 0.06 and np.linalg.norm(resting[:2] - start[:2]) > 0.02  # it fell on the way
    counted = tray_counts(scene)["paperclips"]
    assert counted == (1 if where.container == "paperclip" else 0)


def test_a_kitchen_add_that_fumbles_shows_in_the_pot_as_physics_left_it():
    config = default_kitchen_config()
    config["randomization"]["level"] = "none"
    scene = build_kitchen_scene(config, 2, 0)
    ex = Executor(scene, fumble=HandFumble(1.0, stream(_first_take("drop"), "fumble")))
    hand, seen = HandNoise(Ranges(), stream(0, "hand")), Perception(scene, Ranges(), stream(0, "perception"))
    result = ex.run(add_plan(scene, "human", 0, hand, seen))
    assert result.status in ("dropped", "misplaced", "ok")
    in_pot = int(pot_contents(scene)[0])
    assert in_pot == sum(p.container == "pot" for p in placements(scene).values())
    assert (result.status == "ok") == (in_pot == 1)


def test_a_fumbling_hand_set_in_the_spec_fails_the_humans_actions_and_r_sees_what_physics_showed():
    task = cirl_mujoco.load("office-supplies", seed=0, overrides={"scene": {"human": {"fumble_rate": 1.0}}})
    result = task.run_episode(theta=0.9, robot="irl", human="expert")
    human = next(s for s in result["statuses"] if s["actor"] == "human")
    assert human["status"] in ("missed", "dropped") and "fumbled" in human["detail"]
    assert result["config"]["scene"]["human"]["fumble_rate"] == 1.0
    # What the hand made: R observes an action only when the trays changed by one (office.world).
    made = (human["effect"].get("paperclips", 0), human["effect"].get("staples", 0))
    seen = result["steps"][0]["observed_human"]
    assert seen == (f"{made[0]},{made[1]}" if made in ((0, 2), (1, 1), (2, 0)) else None)
    assert result["counts"]["paperclips"] >= made[0] and seen != "2,0"
