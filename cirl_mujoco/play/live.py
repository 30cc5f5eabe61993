"""One physical episode in which a person plays H: the play page's game, without the web.

The episode is the benchmark's own: the task's episode `index` of `split` (its root seed, θ drawn
from it as `evaluate` draws it), its physical world, a built-in robot from the agent registry, and
episode.Session stepping both. Only H's actions come from outside (`Session.step(a_R,
human_action=...)`), so the play record it leaves (`record`) is the same as a human model's in
`run`, with human "person". R decides on each observation before H's action for that step is in,
as in `episode.run_episode` (the two act on the same observation), and its choice is shown only
once the step is played.

Which of H's actions the page offers (`available`): all of the game's, except where the game itself
says H's action changes nothing — the office's round where R makes its 90 units, goal reaching's
deployment (its world carries out R's moves only) — where the one action offered is the first
("stay" on the grid), so a person is never asked a question whose answer is thrown away.

Everything here touches MuJoCo (the world, the renderer), so one thread must make every call on an
episode (play/server.py's worker): an EGL context belongs to the thread that made it.
"""

from __future__ import annotations

import io

import numpy as np

from cirl_mujoco.agents.registry import is_privileged, make_robot
from cirl_mujoco.domains import registry
from cirl_mujoco.domains.spec import agent_limits
from cirl_mujoco.episode import Session, agent_label
from cirl_mujoco.errors import UserError
from cirl_mujoco.splits import episode_seed

PERSON = "person"  # the record's human model for play by a person (docs/play-format.md)
RENDER_SIZE = (480, 640)


class PlayError(UserError):
    """A request the episode cannot take now (an action not offered, an episode that is over)."""


class LiveEpisode:
    def __init__(self, task: str, index: int, robot: str | None = None, split: str = "train",
                 overrides: dict | None = None):
        root = episode_seed(split, index)
        self.task = registry.load(task, seed=root, overrides=overrides)
        self.split, self.index, self.overrides = split, int(index), dict(overrides or {})
        self.robot_name = robot or self.task.config["episode"]["robot"]
        self.theta = self.task.sample_theta(root)
        info, human_info = self.task.info(root), self.task.human_info(root, self.theta)
        self.game = info.game
        self.robot = make_robot(self.robot_name, family=self.task.family, limits=agent_limits(self.task.config))
        self.robot.reset(human_info if is_privileged(self.robot_name) else info)
        self.world = self.task.new_world(root, self.theta, physics=True)
        self.session = Session(self.game, self.world, None, self.theta, robot_label=agent_label(self.robot, "robot"))
        self.observation = self.session.start()
        self.steps: list[dict] = []  # what the page shows of each step played
        self._renderer = None
        self._decide()

    # --- the episode ------------------------------------------------------------------------------

    def _decide(self) -> None:
        """R's action on the current observation (and its belief then, as run_episode keeps it)."""
        self._pending = self.robot.act(self.observation)
        belief = getattr(self.robot, "belief", None)
        if belief is not None:
            self.session.trace.beliefs.append(belief.probs.tolist())

    @property
    def done(self) -> bool:
        return self.session.done

    def available(self) -> list[int]:
        """H's actions the page offers now (see the module docstring); none once the episode is over."""
        if self.done:
            return []
        if self.task.family == "navigation":
            from cirl_mujoco.domains.goal_reaching.view import STAY

            return list(range(self.game.num_human_actions)) if self.observation.t < self.game.learning_steps else [STAY]
        state = self.observation.state
        if state is not None and _human_action_moot(self.game, state):
            return [0]
        return list(range(self.game.num_human_actions))

    def check(self, name: str) -> int:
        """The index of H's action `name` (the game's action name), or a PlayError saying why it
        cannot be played now (touches no physics: the server asks before it queues a step)."""
        names = list(self.game.human_action_names)
        if self.done:
            raise PlayError("the episode is over: start a new one")
        if name not in names:
            raise PlayError(f"unknown action {name[:40]!r}: this game's actions are {', '.join(names)}")
        offered = self.available()
        if names.index(name) not in offered:
            raise PlayError(f"action {name!r} is not offered now: choose one of "
                            f"{', '.join(names[a] for a in offered)}")
        return names.index(name)

    def act(self, name: str) -> dict:
        """Play H's action `name` with R's decided action; the step's view."""
        names = self.game.human_action_names
        action = self.check(name)
        before = len(self.session.trace.executions)
        t, state = self.observation.t, self.observation.state
        self.observation, reward, done = self.session.step(self._pending, human_action=action)
        trace = self.session.trace
        self.steps.append({
            "t": t,
            "human": name,
            # None where R's action changes nothing (H's rounds of the office): the table says so
            # instead of naming an action R did not take
            "robot": None if self.task.family == "finite" and _robot_action_moot(self.game, state)
            else self.game.robot_action_names[trace.robot_actions[-1]],
            "seen_of_human": None if trace.observed_human_actions[-1] is None
            else names[trace.observed_human_actions[-1]],
            "reward": reward,
            "statuses": [f"{e.actor} {'place' if e.action is None else self._action_name(e)}: {e.status}"
                         + (f" ({e.detail})" if e.detail else "") for e in trace.executions[before:]],
        })
        if not done:
            self._decide()
        return self.view()

    def _action_name(self, execution) -> str:
        names = self.game.human_action_names if execution.actor == "human" else self.game.robot_action_names
        return names[execution.action]

    # --- what the page shows ----------------------------------------------------------------------

    def theta_text(self) -> tuple[str, str]:
        """(θ as the record names it, the sentence that tells the person their secret)."""
        task = self.task
        if task.name.startswith("office-supplies"):
            value = task.theta_label(self.theta)
            return (f"{value:g}", f"You want {value:.0%} paperclips: a paperclip is worth {value:.2f} to you, "
                                  f"a staple {1 - value:.2f}. R does not know this.")
        if task.family == "navigation":
            values = ", ".join(f"{t:+.2f}" for t in self.theta)
            return (f"[{values}]", f"Your reward weights on the scene's markers are θ = [{values}]: green markers "
                                   "(θ > 0) are places you like, red ones places you dislike. Show R, by moving the "
                                   "arm, where the good places are; R then moves from its own start.")
        recipe = task.world.recipes[self.theta]
        names = self.world.scene.extra.ingredient_names
        wanted = ", ".join(f"{int(c)} {n}" for n, c in zip(names, recipe, strict=True) if c)
        return (str(int(self.theta)), f"Your recipe (number {int(self.theta)}) is {wanted}. R does not know it: "
                                      "it learns from what you add.")

    def action_labels(self) -> dict[str, str]:
        """How the page labels each of H's actions (the data-action attribute keeps the game's name)."""
        names = self.game.human_action_names
        if self.task.name.startswith("office-supplies"):
            return {n: "make {} paperclip{} and {} staple{}".format(p, "" if p == "1" else "s", q,
                                                                      "" if q == "1" else "s")
                    for n, (p, q) in ((n, n.split(",")) for n in names)}
        if self.task.family == "navigation":
            return {"N": "↑ up (N)", "S": "↓ down (S)", "E": "→ right (E)", "W": "← left (W)", "stay": "stay"}
        ingredients = self.world.scene.extra.ingredient_names
        return {n: "wait" if n == "wait" else f"add a {ingredients[int(n[3:])]}" for n in names}

    def phase_text(self) -> str:
        if self.done:
            return "The episode is over."
        t, names = self.observation.t, self.game.state_names
        if self.task.family == "navigation":
            if t < self.game.learning_steps:
                return f"Step {t + 1} of {self.game.horizon}: your demonstration — move the arm (arrow keys)."
            return f"Step {t + 1} of {self.game.horizon}: R's turn — watch where it goes."
        state = None if self.observation.state is None else names[self.observation.state]
        where = "" if state is None else f" (state {state})"
        if len(self.available()) == 1:
            return f"Step {t + 1} of {self.game.horizon}{where}: R's move — nothing you do changes it."
        if state is not None and state.startswith("R:"):  # ChefWorld's turns: R's (kitchen.game)
            return (f"Step {t + 1} of {self.game.horizon}{where}: R's turn — wait (adding out of turn ruins "
                    "the dish).")
        return f"Step {t + 1} of {self.game.horizon}{where}: your move."

    def view(self) -> dict:
        names = self.game.human_action_names
        value, sentence = self.theta_text()
        labels = self.action_labels()
        offered = self.available()
        if len(offered) == 1 and not self.done:  # H's action changes nothing now: the page just goes on
            labels[names[offered[0]]] = "go on: watch R's move"
        view = {
            "task": self.task.name, "split": self.split, "seed": self.index, "robot": self.robot_name,
            "theta": value, "theta_text": sentence, "phase": self.phase_text(), "t": self.observation.t,
            "horizon": self.game.horizon, "done": self.done,
            "actions": [{"name": names[a], "label": labels[names[a]]} for a in offered],
            "steps": self.steps,
        }
        if self.done:
            trace = self.session.trace
            view["return"] = trace.discounted_return
            view["stopped_early"] = trace.stopped_early
            view["beliefs"] = trace.beliefs
            view["theta_labels"] = ([str(self.task.theta_label(k)) for k in range(self.game.num_theta)]
                                    if self.task.family == "finite" else [])
            theta_hat = getattr(self.robot, "theta_hat", None)
            view["theta_hat"] = None if theta_hat is None else [float(x) for x in np.asarray(theta_hat)]
        return view

    def render(self) -> bytes:
        """The scene as physics left it, as PNG bytes."""
        import mujoco
        from PIL import Image

        from cirl_mujoco.envs.gym_env import _scene_of

        scene = _scene_of(self.world)
        if self._renderer is None:
            self._renderer = mujoco.Renderer(scene.model, *RENDER_SIZE)
        camera = mujoco.MjvCamera()
        camera.lookat[:], camera.distance, camera.azimuth, camera.elevation = [0.5, 0.0, 0.05], 1.6, 200, -40
        self._renderer.update_scene(scene.data, camera)
        out = io.BytesIO()
        Image.fromarray(self._renderer.render()).save(out, format="PNG")
        return out.getvalue()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        close = getattr(self.robot, "close", None)
        if close is not None:
            close()

    # --- the record -------------------------------------------------------------------------------

    def record(self, participant: str) -> dict:
        """The finished episode's play record (play/record.py), played by `participant`."""
        from cirl_mujoco.play.record import PlayCapture
        from cirl_mujoco.splits import split_record

        if not self.done:
            raise PlayError("the episode is not over: only whole episodes are recorded")
        capture = PlayCapture(self.split, self.index, split_record(self.split, None)["sealed"], self.overrides,
                              PERSON, participant=participant)
        result = {"robot": self.robot_name, "physics": True}
        if self.task.family == "navigation":
            trial = self.task.trial_of(self.task.seed)
            result.update(theta=[float(t) for t in self.theta], centres=trial.centres.tolist(),
                          deployment={"start": int(trial.deploy_start)})
        else:
            result[self.task.theta_option] = self.task.theta_label(self.theta)
        capture(self.task, self.game, self.session.trace, result)
        return capture.records[0]


def _human_action_moot(game, state: int) -> bool:
    """Whether at `state` H's action changes neither where the game goes nor what it pays, whatever
    R does and whatever θ is (the office's R round)."""
    transition, reward = game.transition[state], game.reward[state]  # [A_H, A_R, S'], [A_H, A_R, Θ]
    return bool(np.all(transition == transition[:1]) and np.all(reward == reward[:1]))


def _robot_action_moot(game, state: int) -> bool:
    """Whether at `state` R's action changes neither where the game goes nor what it pays, whatever
    H does and whatever θ is (the office's H rounds)."""
    transition, reward = game.transition[state], game.reward[state]
    return bool(np.all(transition == transition[:, :1]) and np.all(reward == reward[:, :1]))
