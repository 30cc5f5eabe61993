"""The office-supply task: the CIRL paper's worked example, solved abstractly and played in physics.

The abstract game is `office_game.office_supply_game`; the physical world is the Jaco + hand-proxy
scene of `sim/`. `OfficeWorld` is the abstraction in both directions: an abstract action becomes a
pick-and-place plan for the executor, and the abstract state is read back from the units physics
shows in each tray. Scoring uses those physical counts, so a dropped item costs reward.
"""

from __future__ import annotations

import time
from functools import cached_property

import numpy as np

from cirl_mujoco.core.humans import HUMAN_MODELS, ROBOT_POLICIES, make_human, make_robot
from cirl_mujoco.domains.episode_io import abandoned_on_failure, finish, reject_unknown_options, start_recording
from cirl_mujoco.domains.office_game import (
    EXPERT_TIE_PREFERENCE,
    HUMAN_ACTIONS,
    ROBOT_ACTIONS,
    SINK,
    START,
    after_human,
    office_supply_game,
    reward_of_counts,
    theta_index,
)
from cirl_mujoco.domains.spec import TaskSpec, require
from cirl_mujoco.episode import Execution, run_apprenticeship_episode

KIND = "office-supplies"


def default_config() -> dict:
    from cirl_mujoco.sim.scene import default_scene_config

    return {
        "game": {"theta_resolution": 1001},
        "episode": {"theta": 0.49, "human": "expert", "robot": "irl"},
        "scene": default_scene_config(),
    }


def validate(config: dict, where: str) -> None:
    game, ep = config["game"], config["episode"]
    require(game["theta_resolution"] >= 2, where, "game.theta_resolution", "must be ≥ 2")
    _check_episode_options(where, ep["theta"], ep["human"], ep["robot"])


def _check_episode_options(where: str, theta: float, human: str, robot: str) -> None:
    require(0.0 <= theta <= 1.0, where, "theta", f"must lie in [0, 1], got {theta}")
    require(human in HUMAN_MODELS, where, "human", f"must be one of {', '.join(HUMAN_MODELS)}, got '{human}'")
    require(robot in ROBOT_POLICIES, where, "robot", f"must be one of {', '.join(ROBOT_POLICIES)}, got '{robot}'")


def build(spec: TaskSpec, seed: int) -> OfficeSuppliesTask:
    return OfficeSuppliesTask(spec, seed)


class OfficeWorld:
    """The physical office scene seen through the abstraction of the office game.

    The round counter is the world's clock (how many actions have run), not a decision: with it the
    tray counts identify the abstract state: start (empty trays), one state per human action, or the
    sink (the counts read after H's round plus one robot action's units). Counts that match no state
    of the current round give None.
    """

    def __init__(self, scene, recorder):
        from cirl_mujoco.sim.executor import Executor

        self.scene = scene
        self.executor = Executor(scene)
        self.recorder = recorder
        self.round = 0
        self._made_by_human = None  # the (p, q) read after round 0, once recognised
        self.results = []  # ExecutionResult per executed action, for statuses and throughput

    def counts(self) -> dict[str, int]:
        from cirl_mujoco.sim.abstraction import tray_counts

        return tray_counts(self.scene)

    def execute(self, actor: str, action: int) -> Execution:
        from cirl_mujoco.sim import office

        if actor == "human":
            plan = office.human_plan(self.scene, HUMAN_ACTIONS[action])
        else:
            plan = office.robot_plan(self.scene, ROBOT_ACTIONS[action])
        result = self.executor.run(plan, self.recorder)
        self.results.append(result)
        self.round += 1
        return Execution(actor, action, result.status, float(self.scene.data.time), result.steps)

    def observe_state(self) -> int | None:
        c = self.counts()
        pq = (c["paperclips"], c["staples"])
        if self.round == 0:
            return START if pq == (0, 0) else None
        if self.round == 1:
            if pq not in HUMAN_ACTIONS:
                return None
            self._made_by_human = pq
            return after_human(HUMAN_ACTIONS.index(pq))
        h = self._made_by_human
        made = {(h[0] + r[0], h[1] + r[1]) for r in ROBOT_ACTIONS} if h else set()
        return SINK if pq in made else None


class OfficeSuppliesTask:
    """`cirl_mujoco.load("office-supplies")`: the game, the scene, and one-episode runs."""

    def __init__(self, spec: TaskSpec, seed: int):
        self.spec, self.seed, self.name = spec, seed, spec.name
        self.config = spec.config

    @cached_property
    def game(self):
        return office_supply_game(self.config["game"]["theta_resolution"])

    def build_scene(self):
        """A fresh physical scene (each episode gets its own, so episodes cannot leak state)."""
        from cirl_mujoco.sim.scene import build_scene

        return build_scene(self.config["scene"])

    @cached_property
    def scene(self):
        return self.build_scene()

    def run_episode(self, rrd=None, json_path=None, theta=None, human=None, robot=None, record=None, **other):
        """One physical episode; returns the results dict (and writes the .rrd / JSON if asked).

        `record` forces frame recording on or off (default: on when an .rrd is requested), so the
        benchmark can time episodes without logging.
        """
        reject_unknown_options(self.name, other)
        ep = self.config["episode"]
        theta = ep["theta"] if theta is None else float(theta)
        human_name = human or ep["human"]
        robot_name = robot or ep["robot"]
        _check_episode_options(self.name, theta, human_name, robot_name)
        game = self.game
        k = theta_index(game, theta)
        h = make_human(game, human_name, EXPERT_TIE_PREFERENCE)
        _, assumed = make_robot(game, robot_name, h, EXPERT_TIE_PREFERENCE)

        from cirl_mujoco.sim.executor import FrameRecorder

        wall0 = time.perf_counter()
        scene = self.build_scene()
        record = bool(rrd) if record is None else record
        recorder = FrameRecorder(scene, every=None if record else 0)
        if recorder.enabled:
            recorder.record()
        world = OfficeWorld(scene, recorder)
        recording = start_recording(rrd, scene.model, self)
        with abandoned_on_failure(recording):
            log = None
            if recording:
                from cirl_mujoco.viz.rerun import GameBeliefLog

                log = GameBeliefLog(recording, game)
            trace = run_apprenticeship_episode(game, h, assumed, k, world, np.random.default_rng(self.seed), log)
            if recording:
                from cirl_mujoco.viz.rerun import log_physics

                log_physics(recording, scene, recorder.arrays(), world.results)
                recording.close()
        result = self._result(theta, trace, world, time.perf_counter() - wall0)
        result["logging_seconds"] = recording.seconds if recording else 0.0
        return finish(result, self.config, json_path)

    def _result(self, theta, trace, world: OfficeWorld, wall: float) -> dict:
        counts = world.counts()
        steps = sum(r.steps for r in world.results)
        sim_seconds = float(world.scene.data.time)
        executor_wall = sum(r.wall_seconds for r in world.results)
        game = self.game
        return {
            "task": self.name,
            "seed": self.seed,
            "theta": theta,
            "human_action": list(HUMAN_ACTIONS[trace.human_action]),
            "robot_action": list(ROBOT_ACTIONS[trace.robot_actions[0]]) if trace.robot_actions else None,
            "counts": counts,
            "reward": reward_of_counts(theta, counts["paperclips"], counts["staples"]),
            "belief": {
                "mean_before": trace.belief_before.mean(game.theta_values),
                "mean_after": trace.belief_after.mean(game.theta_values) if trace.belief_after else None,
            },
            "statuses": [
                {
                    "actor": e.actor,
                    "action": list((HUMAN_ACTIONS if e.actor == "human" else ROBOT_ACTIONS)[e.action]),
                    "status": e.status,
                }
                for e in trace.executions
            ],
            "stopped_early": trace.stopped_early,
            "sim_seconds": sim_seconds,
            "wall_seconds": wall,
            "steps_per_second": steps / executor_wall if executor_wall > 0 else 0.0,
        }

    @staticmethod
    def format_result(result: dict) -> str:
        belief = result["belief"]
        lines = [
            f"θ = {result['theta']}: H made {tuple(result['human_action'])},"
            f" R made {tuple(result['robot_action']) if result['robot_action'] else 'nothing'}",
            f"physical counts: {result['counts']['paperclips']} paperclips, {result['counts']['staples']} staples"
            f"  -> reward {result['reward']:.4f}",
            f"R's belief mean: {belief['mean_before']:.4f} before, "
            + (f"{belief['mean_after']:.4f} after" if belief["mean_after"] is not None else "no update"),
            "statuses: " + ", ".join(f"{s['actor']} {tuple(s['action'])}: {s['status']}" for s in result["statuses"]),
            f"sim {result['sim_seconds']:.2f} s in {result['wall_seconds']:.2f} s wall,"
            f" {result['steps_per_second']:.0f} physics steps/s",
        ]
        if result["stopped_early"]:
            lines.append(f"stopped early: {result['stopped_early']}")
        return "\n".join(lines)
