"""The robot's view of every task registered with Gymnasium: `gymnasium.make("cirl_mujoco/<Task>-v<N>")`.

`register_all` runs when cirl_mujoco.envs is imported, which `import cirl_mujoco` does (Gymnasium
1.x loads no plug-ins by itself). Ids are the task specs' names in CamelCase: office-supplies-v1 ->
cirl_mujoco/OfficeSupplies-v1, registered with `max_episode_steps` = the game's horizon. Keyword
arguments of gymnasium.make go to `CIRLGymEnv`: physics (True by default: the MuJoCo scene at about
0.5 steps/s; `physics=False` is the abstract game, tens of thousands of steps/s through
envs/fast_play.py, or with `fast=False` through episode.Session as evaluate plays it, the reference
the fast path is tested against), human, beta, overrides, split, render_mode.

What a learner gets, and why:
- observations are envs.history.History's arrays: everything R may know so far (its step, the state
  read back, every move of H's that physics showed and every one of its own), non-negative, so that
  every Stable-Baselines3 policy and FlattenObservation take them; θ is never in them;
- `action_masks()` (as sb3-contrib's MaskablePPO reads it) and `info["action_mask"]`: the actions
  that are not ruinous (envs/masks.py);
- `info["statuses"]`: how each plan of the step went ("ok" on the abstraction); at the episode's
  end also `info["return"]` (the discounted return) and `info["physics_failed"]` (a plan that did
  not come out as meant, or physics that stopped the episode). θ never appears in `info`;
- seeds: episode i after `reset(seed=S)` is index S·2³² + i of the split (train by default,
  splits.py), so each copy of a vector environment (make_vec and SB3 seed copy k with S + k) plays
  its own episodes, disjoint from every other copy's; with no seed the stream is drawn at random,
  as Gymnasium's environments do;
- a step after the episode ended is a clear error (reset first);
- `render_mode="rgb_array"` renders the MuJoCo scene as physics left it; on the abstraction, which
  moves nothing, the episode's scene as it was built. In goal reaching the scene's markers show θ:
  a render is for people watching, never an observation.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from cirl_mujoco.agents.protocol import is_action_index
from cirl_mujoco.envs.fast_play import SessionEpisodes, fast_episodes
from cirl_mujoco.envs.history import History
from cirl_mujoco.envs.masks import mask_rows
from cirl_mujoco.envs.robot_env import make
from cirl_mujoco.episode import discounted_return
from cirl_mujoco.errors import UserError
from cirl_mujoco.splits import MAX_INDEX, check_split

NAMESPACE = "cirl_mujoco"
STREAM_EPISODES = 2**32  # episodes a seed's stream holds before it would run into the next seed's
MAX_STREAM_SEED = MAX_INDEX // STREAM_EPISODES
RENDER_SIZE = (360, 480)


class CIRLGymEnv(gymnasium.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, task: str, human=None, physics: bool = True, beta=None, overrides=None,
                 split: str = "train", render_mode: str | None = None, fast: bool = True):
        if render_mode == "human":
            raise UserError("render_mode 'human' is not offered: cirl-mujoco runs headless (no display); "
                            "use render_mode='rgb_array' or the Rerun log")
        if render_mode not in (None, "rgb_array"):
            raise UserError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        if check_split(split) == "test":
            raise UserError("a learner's environment plays train or validation: the test split is played "
                            "through `cirl-mujoco evaluate`, where it can be sealed")
        self.split = split
        self._env = make(task, human=human, physics=physics, seed=0, overrides=overrides, beta=beta, split=split)
        self.episodes = fast_episodes(self._env) if fast and not physics else SessionEpisodes(self._env)
        self.history = History(self._env.game)
        self._masks = mask_rows(self._env.game)
        self.observation_space = self.history.space
        self.action_space = spaces.Discrete(self._env.game.num_robot_actions)
        self._actions = int(self.action_space.n)
        self._stream: int | None = None
        self._renderer = None
        self._shown = None  # (episode, world) of the latest render: the abstraction's scene is built once an episode
        _learn_horizon(self._env.task.name, self._env.game.horizon)

    @property
    def task_info(self):
        """What R may know of the current episode (agents.protocol.TaskInfo, without θ)."""
        root = self._env._root
        return None if root is None else self._env.task.info(root)

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            if isinstance(seed, bool) or not 0 <= seed < MAX_STREAM_SEED:
                raise UserError(f"seed must lie in 0..{MAX_STREAM_SEED - 1}, got {seed}")
            self._stream = int(seed)
            self._env.reseed(self._stream * STREAM_EPISODES)
        elif self._stream is None:
            self._stream = int(self.np_random.integers(MAX_STREAM_SEED))
            self._env.reseed(self._stream * STREAM_EPISODES)
        episodes = self.episodes
        episodes.begin()
        self.history.begin(episodes.game, episodes.state)
        return self.history.arrays(), self._info([])

    def step(self, action):
        episodes = self.episodes
        if episodes.done:
            raise RuntimeError("the episode is over (or not started): call reset() before step()")
        if type(action) is not int:
            if not is_action_index(action):
                raise ValueError(f"action {action!r} is not in {self.action_space}")
            action = int(action)
        if not 0 <= action < self._actions:
            raise ValueError(f"action {action!r} is not in {self.action_space}")
        state, shown, reward, done, statuses = episodes.step(action)
        history = self.history
        history.record(history.t + 1, state, shown, action)
        info = {"statuses": list(statuses), "action_mask": self._masks[history.state].copy()}
        if done:
            info["return"] = discounted_return(episodes.rewards, episodes.game.discount)
            info["physics_failed"] = episodes.physics_failed
        return history.arrays(), float(reward), done, False, info

    def _info(self, statuses) -> dict:
        return {"statuses": list(statuses), "action_mask": self.action_masks()}

    def action_masks(self) -> np.ndarray:
        """[A_R] bool: the actions worth considering now (envs/masks.py), for MaskablePPO."""
        return self._masks[self.history.state].copy()

    def render(self):
        if self.render_mode != "rgb_array" or self._env._root is None:
            return None
        import mujoco

        episode = (self._env._seed, self._env._episodes)
        if self._shown is None or self._shown[0] != episode:
            self._shown = (episode, self._env.physical_world())
        scene = _scene_of(self._shown[1])
        if self._renderer is None or self._renderer.model is not scene.model:
            self.close()
            self._renderer = mujoco.Renderer(scene.model, *RENDER_SIZE)
        camera = mujoco.MjvCamera()
        camera.lookat[:], camera.distance, camera.azimuth, camera.elevation = [0.5, 0.0, 0.05], 1.6, 200, -40
        self._renderer.update_scene(scene.data, camera)
        return self._renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def make_gym_env(task: str, **kwargs) -> CIRLGymEnv:
    """The registered entry point. A function, not the class: gymnasium.make reads a class's
    metadata and would wrap render_mode="human" in a pygame window that fails on its first frame;
    through a function the mode reaches CIRLGymEnv, which refuses it in one line."""
    return CIRLGymEnv(task, **kwargs)


def _learn_horizon(spec_name: str, horizon: int) -> None:
    """Give the registered id its max_episode_steps, the game's horizon. It is known only once the
    task is loaded (registering every id at import must not build every game), and gymnasium.make
    reads the registered spec after it built the environment, so the first make wraps the
    environment in a TimeLimit of the horizon, as every later one does."""
    spec = gymnasium.registry.get(gym_id(spec_name))
    if spec is not None and spec.max_episode_steps is None:
        spec.max_episode_steps = int(horizon)


def _scene_of(world):
    """The MuJoCo scene of an episode's physical world (the office's and kitchen's own, goal
    reaching's through its arm)."""
    scene = getattr(world, "scene", None) or getattr(getattr(world, "arm", None), "scene", None)
    if scene is None:
        raise RuntimeError("this world has no MuJoCo scene to render")
    return scene


def gym_id(spec_name: str) -> str:
    """office-supplies-v1 -> cirl_mujoco/OfficeSupplies-v1."""
    base, _, version = spec_name.rpartition("-v")
    return f"{NAMESPACE}/{''.join(part.capitalize() for part in base.split('-'))}-v{version}"


def register_all() -> None:
    """Register every task spec."""
    from cirl_mujoco.domains.registry import describe_all

    rows, _ = describe_all()
    for row in rows:
        if gym_id(row["name"]) not in gymnasium.registry:
            gymnasium.register(id=gym_id(row["name"]), entry_point=make_gym_env, kwargs={"task": row["name"]})

