"""The office-supply task: the CIRL paper's worked example, solved abstractly and played in physics.

The abstract game is `office.game.office_supply_game`; the physical world is the Jaco + hand-proxy
scene of `office.scene`, seen through `office.world.OfficeWorld`. Scoring uses the physical counts,
so a dropped item costs reward.
"""

from __future__ import annotations

import functools
from functools import cached_property

from cirl_mujoco.domains.finite_task import FiniteGameTask, check_epsilon
from cirl_mujoco.domains.office.game import (
    MAX_HUMAN_ROUNDS,
    MAX_ITEMS,
    ROBOT_ACTIONS,
    check_robot_actions,
    human_actions,
    office_supply_game,
    theta_index,
    tie_preference,
)
from cirl_mujoco.domains.spec import EPISODE_SHARED, TaskSpec, check_episode_shared, require
from cirl_mujoco.errors import SpecError

KIND = "office-supplies"


def default_config() -> dict:
    from cirl_mujoco.domains.office.scene import default_scene_config

    return {
        # human_rounds × items: H makes `items` items in each of `human_rounds` rounds before R's turn
        # (the paper: one round of two items); human_pass: H may also make nothing in a round;
        # robot_actions: R's menu of (paperclips, staples) for its round (the paper's three).
        "game": {"theta_resolution": 1001, "human_rounds": 1, "items": 2, "human_pass": False,
                 "robot_actions": [list(a) for a in ROBOT_ACTIONS]},
        # epsilon: R's execution-noise term (agents/protocol.py), measured by `experiment fidelity`.
        "episode": {"theta": 0.49, "human": "expert", "robot": "irl", "beta": 5.0, "epsilon": 0.005,
                    **EPISODE_SHARED},
        "scene": default_scene_config(),
    }


def validate(config: dict, where: str) -> None:
    from cirl_mujoco.domains.office.scene import MAX_TOKENS_PER_KIND
    from cirl_mujoco.domains.scene_checks import check_scene

    game, ep = config["game"], config["episode"]
    resolution = game["theta_resolution"]
    require(resolution >= 2, where, "game.theta_resolution", f"must be ≥ 2, got {resolution}")
    require(1 <= game["human_rounds"] <= MAX_HUMAN_ROUNDS, where, "game.human_rounds",
            f"must be in [1, {MAX_HUMAN_ROUNDS}], got {game['human_rounds']}")
    require(1 <= game["items"] <= MAX_ITEMS, where, "game.items", f"must be in [1, {MAX_ITEMS}], got {game['items']}")
    require(game["human_rounds"] * game["items"] <= MAX_TOKENS_PER_KIND, where, "game.human_rounds × game.items",
            f"must be at most {MAX_TOKENS_PER_KIND} (H's tokens of a kind that the scene's stock and trays hold), "
            f"got {game['human_rounds'] * game['items']}")
    _check_menu(config, where)
    require(0.0 <= ep["theta"] <= 1.0, where, "episode.theta", f"must lie in [0, 1], got {ep['theta']}")
    check_episode_shared(config["episode"], where)
    check_epsilon(ep["epsilon"], where)
    check_scene(config["scene"], where)


def _check_menu(config: dict, where: str) -> None:
    """game.robot_actions: distinct (paperclips, staples) pairs that the scene's crates can make."""
    from cirl_mujoco.domains.office.scene import crate_stock

    try:
        menu = check_robot_actions(config["game"]["robot_actions"])
        crate_stock(config["scene"], menu)
    except SpecError as err:
        raise SpecError(f"{where}: {err}") from None
    except ValueError as err:
        raise SpecError(f"{where}: 'game.robot_actions' cannot be made from the scene's crates: {err}") from None


@functools.lru_cache(maxsize=8)
def _game(resolution: int, human_rounds: int, items: int, robot_actions: tuple, human_pass: bool):
    """One game object per config and process: every episode's task shares it, so what agents
    derive from a game (keyed by the object) is computed once, not once an episode."""
    return office_supply_game(resolution, human_rounds, items, robot_actions, human_pass)


def build(spec: TaskSpec, seed: int) -> OfficeSuppliesTask:
    return OfficeSuppliesTask(spec, seed)


class OfficeSuppliesTask(FiniteGameTask):
    """`cirl_mujoco.load("office-supplies")`: the game, the scene, and one-episode runs."""

    theta_option = "theta"
    outcome_keys = ("counts",)

    @cached_property
    def game(self):
        game = self.config["game"]
        return _game(game["theta_resolution"], game["human_rounds"], game["items"], self.robot_actions,
                     game["human_pass"])

    @property
    def tie_preference(self) -> tuple[int, ...]:
        return tuple(tie_preference(self.config["game"]["items"], self.config["game"]["human_pass"]))

    @property
    def human_actions(self) -> tuple[tuple[int, int], ...]:
        return human_actions(self.config["game"]["items"], self.config["game"]["human_pass"])

    @property
    def robot_actions(self) -> tuple[tuple[int, int], ...]:
        return check_robot_actions(self.config["game"]["robot_actions"])

    def theta_index(self, value) -> int:
        theta = self.config["episode"]["theta"] if value is None else float(value)
        require(0.0 <= theta <= 1.0, self.name, "theta", f"must lie in [0, 1], got {theta}")
        return theta_index(self.game, theta)

    def theta_label(self, index: int) -> float:
        return float(self.game.theta_values[index])

    def build_scene(self, seed: int = 0):
        """A fresh physical scene for an episode of this seed (layout randomised by it)."""
        from cirl_mujoco.domains.office.scene import build_office_scene

        game = self.config["game"]
        return build_office_scene(self.config["scene"], seed, tokens_per_kind=game["human_rounds"] * game["items"],
                                  robot_actions=self.robot_actions)

    @cached_property
    def scene(self):
        return self.build_scene(self.seed)

    def make_world(self, scene, theta_index: int, seed: int, recorder, observer):
        from cirl_mujoco.domains.office.world import OfficeWorld

        return OfficeWorld(scene, self.game, self.human_actions, self.robot_actions,
                           self.game.theta_values[theta_index], seed, recorder, observer)

    def intended_effect(self, actor: str, action: int) -> dict:
        p, q = (self.human_actions if actor == "human" else self.robot_actions)[action]
        return {name: units for name, units in (("paperclips", p), ("staples", q)) if units}

    def outcome(self, world, trace, theta_index: int) -> dict:
        """The counts the trays hold: read back from physics, or on the abstract game the units H's
        actions in its rounds and R's action in its round make."""
        from cirl_mujoco.domains.office.world import OfficeWorld

        if isinstance(world, OfficeWorld):
            p, q = world.counts()
        else:
            rounds = self.config["game"]["human_rounds"]
            made = [self.human_actions[a] for a in trace.human_actions[:rounds]]
            made += [self.robot_actions[a] for a in trace.robot_actions[rounds:rounds + 1]]
            p, q = (sum(units) for units in zip(*made, strict=True))
        return {"counts": {"paperclips": int(p), "staples": int(q)}}

    def format_result(self, result: dict) -> str:
        steps, rounds = result["steps"], self.config["game"]["human_rounds"]
        h = ") (".join(step["human"] for step in steps[:rounds]) if steps else "nothing"
        r = steps[rounds]["robot"] if len(steps) > rounds else "nothing"
        ok = sum(s["status"] == "ok" for s in result["statuses"])
        counts = result["counts"]
        lines = [
            f"θ = {result['theta']}: H ({result['human']}) made ({h}), R ({result['robot']}) made ({r})",
            f"physical counts: {counts['paperclips']} paperclips, {counts['staples']} staples"
            f"  -> return {result['return']:.4f}",
            "statuses: " + ", ".join(f"{s['actor']} ({s['action']}): {s['status']}" for s in result["statuses"])
            + f"  ({ok}/{len(result['statuses'])} ok)",
        ]
        if result.get("physics"):
            lines.append(
                f"sim {result['sim_seconds']:.2f} s in {result['wall_seconds']:.2f} s wall, "
                f"{result['steps_per_second']:.0f} physics steps/s, randomization {result['randomization']['level']}"
            )
        if result["stopped_early"]:
            lines.append(f"stopped early: {result['stopped_early']}")
        return "\n".join(lines)

