"""One episode of a task whose game is a finite CIRLGame (office supplies, ChefWorld), in physics or
on the abstraction: what `run_episode` does for both.

A task kind subclasses `FiniteGameTask` and supplies its game, how an episode's θ is named
(`theta_option`), its scene and world, its blueprint and what its outcome is (`outcome`: the
counts the trays hold, the pot's contents). Everything else is shared: the robot and the human
model come from the agent registry (R gets the TaskInfo without θ, H and a privileged robot get θ),
the scene is built from the seed with the spec's randomization, the episode loop runs, the Rerun log
is written, and the results carry every figure physics produced.
"""

from __future__ import annotations

import time
from functools import cached_property

import numpy as np

from cirl_mujoco.agents.learned import check_task
from cirl_mujoco.agents.protocol import HumanInfo, TaskInfo
from cirl_mujoco.agents.registry import is_privileged, make_human, make_robot
from cirl_mujoco.domains.episode_io import abandoned_on_failure, finish, reject_unknown_options, start_recording
from cirl_mujoco.domains.spec import TaskSpec, agent_limits, human_options, require
from cirl_mujoco.episode import AbstractWorld, run_episode
from cirl_mujoco.splits import agent_seed

_PRIOR_STREAM = 0x7E7A  # the spawn key of an episode's θ draw, apart from every physics stream


def check_epsilon(epsilon: float, where: str) -> None:
    require(0.0 <= epsilon < 1.0, where, "episode.epsilon", f"(execution noise ε) must lie in [0, 1), got {epsilon}")


class FiniteGameTask:
    """`cirl_mujoco.load(name, seed=S)` for a finite-game task: .game, .build_scene(), .run_episode()."""

    family = "finite"  # the agent registry's game family (agents/registry.py)
    tie_preference: tuple[int, ...] | None = None
    # Whether Θ has coordinates whose belief mean is worth plotting (office θ: yes; recipes: no).
    plot_belief_mean = True
    # The results' keys that make up the task's outcome, compared between physics and abstraction.
    outcome_keys: tuple[str, ...] = ()

    def __init__(self, spec: TaskSpec, seed: int):
        self.spec, self.seed, self.name = spec, seed, spec.name
        self.config = spec.config

    # --- what a task kind provides --------------------------------------------------------------

    @cached_property
    def game(self):
        raise NotImplementedError

    theta_option: str = "theta"

    def theta_index(self, value) -> int:
        """The θ index of the episode option `theta_option` (default: the spec's)."""
        raise NotImplementedError

    def theta_label(self, index: int):
        """How results name θ (the θ value, the recipe index)."""
        raise NotImplementedError

    def build_scene(self, seed: int):
        raise NotImplementedError

    def make_world(self, scene, theta_index: int, seed: int, recorder, observer):
        raise NotImplementedError

    def outcome(self, world, trace, theta_index: int) -> dict:
        """The task's own figures of the final state (physics: read back; abstract: the game's)."""
        raise NotImplementedError

    def intended_effect(self, actor: str, action: int) -> dict:
        """What a plan for `action` is meant to change in the counts the world reads back
        (non-zero changes only), the yardstick of an "ok" status."""
        raise NotImplementedError

    def blueprint(self):
        return None

    # --- shared ---------------------------------------------------------------------------------

    def new_world(self, seed: int, theta_index: int, physics: bool = True, record: bool = False, observer=None):
        """A fresh world for one episode: the scene built from `seed` (its layout randomised by it)
        with its frame recorder (recording when `record`), or the abstract game."""
        if not physics:
            return AbstractWorld(self.game, theta_index, seed)
        from cirl_mujoco.sim.recorder import FrameRecorder

        scene = self.build_scene(seed)
        recorder = FrameRecorder(scene, every=None if record else 0)
        if recorder.enabled:
            recorder.record()
        return self.make_world(scene, theta_index, seed, recorder, observer)

    def sample_theta(self, seed: int) -> int:
        """A θ index drawn from the game's prior (P0's marginal over Θ) with `seed`'s own stream."""
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(_PRIOR_STREAM,)))
        return int(rng.choice(self._prior.size, p=self._prior))

    @cached_property
    def _prior(self) -> np.ndarray:
        """P0's marginal over Θ, normalised: what sample_theta draws from (computed once, not per draw)."""
        prior = self.game.initial.sum(axis=0)
        return prior / prior.sum()

    def episode_options(self, seed: int) -> dict:
        """The run_episode options of the benchmark's episode `seed`: its θ drawn from the prior."""
        return {self.theta_option: self.theta_label(self.sample_theta(seed))}

    def info(self, seed: int) -> TaskInfo:
        """What R knows of the episode whose root seed is `seed`: the game, ε, and a seed of R's own
        (splits.agent_seed), from which θ and the scene's draws cannot be computed without the root, which
        only the key makes secret (on an unsealed split a robot can search the public roots)."""
        return TaskInfo(
            task=self.name,
            game=self.game,
            epsilon=float(self.config["episode"]["epsilon"]),
            seed=agent_seed(seed, "robot"),
            human_tie_preference=self.tie_preference,
        )

    def human_info(self, seed: int, theta_index: int) -> HumanInfo:
        """What H knows of episode `seed`: what R knows, θ, and a seed of H's own (not R's)."""
        fields = {**vars(self.info(seed)), "seed": agent_seed(seed, "human")}
        return HumanInfo(**fields, theta_index=int(theta_index))

    def beta_for(self, human: str, beta: float | None) -> float | None:
        """The Boltzmann β a human model plays with: the one given, else the spec's for boltzmann."""
        return self.config["episode"]["beta"] if beta is None and human == "boltzmann" else beta

    def agents(self, robot: str, human: str, beta: float | None, robot_args: dict | None = None,
               human_args: dict | None = None, user: str | None = None):
        """Fresh robot and human objects by registry name (see agents/registry.py); outside ones in
        sandboxes with the spec's limits, their factories given `robot_args` / `human_args`, run as
        the OS user `user` if given."""
        check_task(robot, self)  # a learned robot on a game it was not trained on, in one line
        limits = agent_limits(self.config)
        return (make_robot(robot, family=self.family, args=robot_args, limits=limits, user=user),
                make_human(human, family=self.family, args=human_args, limits=limits, user=user,
                           **human_options(self.config, human, beta)))

    def run_episode(
        self,
        rrd=None,
        json_path=None,
        robot=None,
        human=None,
        beta=None,
        physics: bool = True,
        record=None,
        observer=None,
        agents=None,
        play=None,
        **options,
    ) -> dict:
        """One episode with this task's seed; returns the results dict (and writes the .rrd / JSON).

        robot / human are registry names (default: the spec's), or `agents` gives ready objects
        (robot, human) to reuse across episodes; `physics=False` plays the abstract game instead of
        the scene; `record` forces frame recording on or off (default: on when an .rrd is asked
        for); `observer(executor)` is called after every control update (tests); `play(task, game,
        trace, result)` is called once the episode is over (play/record.PlayCapture)."""
        theta_value = options.pop(self.theta_option, None)
        reject_unknown_options(self.name, options)
        ep = self.config["episode"]
        k = self.theta_index(theta_value)
        robot_name, human_name = robot or ep["robot"], human or ep["human"]
        beta = self.beta_for(human_name, beta)
        robot_agent, human_agent = agents if agents is not None else self.agents(robot_name, human_name, beta)
        as_run = {**self.config, "episode": dict(self.config["episode"])}  # only the episode's table changes
        as_run["episode"].update({self.theta_option: self.theta_label(k), "robot": robot_name, "human": human_name})
        if beta is not None:
            as_run["episode"]["beta"] = float(beta)
        info, human_info = self.info(self.seed), self.human_info(self.seed, k)
        wall0 = time.perf_counter()
        robot_agent.reset(human_info if is_privileged(robot_name) else info)
        human_agent.reset(human_info)

        record = bool(rrd) if record is None else record
        world = self.new_world(self.seed, k, physics, record, observer)
        recording = start_recording(rrd, world.scene.model, self, self.blueprint(), as_run) if physics else None
        with abandoned_on_failure(recording):
            log = None
            if recording:
                from cirl_mujoco.viz.rerun import GameBeliefLog

                log = GameBeliefLog(recording, self.game, self.plot_belief_mean)
            trace = run_episode(self.game, world, robot_agent, human_agent, k, log)
            if recording:
                from cirl_mujoco.viz.rerun import log_physics

                log_physics(recording, world.scene, world.runner.recorder.arrays(), world.results,
                            world.runner.count_log)
                recording.close()
        result = self._result(trace, world, k, robot_name, human_name, beta, physics)
        result["wall_seconds"] = time.perf_counter() - wall0
        result["logging_seconds"] = recording.seconds if recording else 0.0
        if play is not None:
            play(self, self.game, trace, result)
        return finish(result, as_run, json_path)

    def _result(self, trace, world, k: int, robot: str, human: str, beta, physics: bool) -> dict:
        game = self.game
        names_h, names_r = game.human_action_names, game.robot_action_names
        result = {
            "task": self.name,
            "seed": self.seed,
            self.theta_option: self.theta_label(k),
            "robot": robot,
            "human": human,
            "beta": beta,
            "epsilon": float(self.config["episode"]["epsilon"]),
            "physics": physics,
            "return": trace.discounted_return,
            "rewards": trace.rewards,
            "steps": trace.named_steps(game),
            "beliefs": trace.beliefs,
            "statuses": [
                {"actor": e.actor, "action": (names_h if e.actor == "human" else names_r)[e.action],
                 "status": e.status, "detail": e.detail, "effect": e.effect,
                 "intended": self.intended_effect(e.actor, e.action)}
                for e in trace.executions
            ],
            "stopped_early": trace.stopped_early,
            **self.outcome(world, trace, k),
        }
        if physics:
            from cirl_mujoco.domains.physical_world import physics_figures

            draws = dict(world.scene.extra.draws)
            if world.runner.arm_draw is not None:
                draws["arm"] = world.runner.arm_draw.as_dict()
            result.update(
                physics_figures(trace.executions, world.results, world.scene),
                randomization={"level": self.config["scene"]["randomization"]["level"], "draws": draws},
            )
        return result
