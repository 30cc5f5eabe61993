"""`cirl-mujoco train TASK --algo ppo`: a robot learned with PPO, as a baseline beside the planners.

The learner is sb3-contrib's MaskablePPO (Stable-Baselines3) with its MultiInputPolicy, on the
Gymnasium environment every user gets (envs/gym_env.py): observations are everything R observed so
far (envs/history.py), the mask rules out ruinous actions (envs/masks.py), and θ reaches it through
nothing but H's moves and the rewards, the same channel as any robot's. Episodes come from the
train split only: copy k of the `envs` vector copies plays the stream seed·64 + k (disjoint from
every other copy's and from validation and test). `--human population` draws a population member
per episode from the episode's own stream, as evaluate does on the test split.

DIR gets model.zip (the policy; `ppo:DIR` plays it in run, evaluate and leaderboard), train.json
(the run and its provenance), progress.csv (SB3's log: one row per rollout), episodes.csv (every
training episode's return and length, with the step it ended at) and curve.png (the learning
curve). A run interrupted or asked for more steps resumes from its last checkpoint (saved every
`checkpoint_every` steps and at the end); a resumed run is not bit-identical to an uninterrupted
one, because the environments' streams start afresh (on stream seed·64 + 16·r + k after the r-th
resume, so no episode is replayed).
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np

from cirl_mujoco.agents.learned import MODEL_FILE, RECORD_FILE
from cirl_mujoco.errors import Interrupted, UserError

LEARNER_PACKAGES = ("stable-baselines3", "sb3-contrib", "gymnasium")
MAX_STEPS = 50_000_000
MAX_ENVS = 16
MAX_RESUMES = 4  # stream seed·64 + 16·r + k: r < 4, k < 16
HYPERPARAMETERS = {"n_steps": 128, "batch_size": 256, "n_epochs": 10, "learning_rate": 3e-4,
                   "gae_lambda": 0.95, "ent_coef": 0.01, "clip_range": 0.2}


def _vector_env(task: str, human: str, physics: bool, seed: int, resumes: int, envs: int, beta, overrides):
    import gymnasium
    from stable_baselines3.common.vec_env import DummyVecEnv

    from cirl_mujoco.envs.gym_env import CIRLGymEnv

    class OwnStream(gymnasium.Wrapper):
        """Plays its own stream whatever seed SB3 passes (SB3 seeds copy k with seed + k, which would
        make copy 1 of seed 0 replay copy 0 of seed 1, and a resumed run replay its episodes)."""

        def __init__(self, env, stream: int):
            super().__init__(env)
            self.stream = stream

        def reset(self, *, seed=None, options=None):
            return self.env.reset(seed=self.stream if seed is not None else None, options=options)

    def one(k: int):
        def build():
            env = CIRLGymEnv(task, human=human, physics=physics, beta=beta, overrides=overrides, split="train")
            return OwnStream(env, seed * 64 + 16 * resumes + k)

        return build

    return DummyVecEnv([one(k) for k in range(envs)])


class _Recorder:
    """SB3 callback: every finished training episode into episodes.csv, a checkpoint every
    `every` steps, and a progress line now and then."""

    def __init__(self, out: Path, every: int, total: int, started: int):
        from stable_baselines3.common.callbacks import BaseCallback

        recorder = self

        class Callback(BaseCallback):
            def _on_step(self) -> bool:
                return recorder.on_step(self.model, self.locals)

        self.callback = Callback()
        self.out, self.every, self.total = out, every, total
        self.next_save = started + every
        self.next_report = started
        self.returns: list[float] = []
        self.file = (out / "episodes.csv").open("a", newline="")
        self.writer = csv.writer(self.file)
        if self.file.tell() == 0:
            self.writer.writerow(["step", "return"])
        self.save = None  # set by train: saves the model and the run record

    def on_step(self, model, local) -> bool:
        step = model.num_timesteps
        for done, info in zip(local["dones"], local["infos"], strict=True):
            if done and "return" in info:
                self.writer.writerow([step, repr(info["return"])])
                self.returns.append(info["return"])
        if step >= self.next_save:
            self.file.flush()
            self.save(model)
            self.next_save += self.every
        if step >= self.next_report:
            recent = self.returns[-200:]
            mean = f"{np.mean(recent):.4f}" if recent else "n/a"
            print(f"train: {step:,}/{self.total:,} steps, mean return of the last {len(recent)} episodes {mean}",
                  flush=True)
            self.next_report += max(self.total // 10, 1)
        return True

    def close(self):
        self.file.close()


def train(task: str, human: str, steps: int, seed: int, out: Path, physics: bool = False, envs: int = 4,
          beta: float | None = None, overrides: dict | None = None, device: str = "cpu",
          checkpoint_every: int | None = None) -> dict:
    """Train (or resume) a MaskablePPO robot; returns the run record also written to DIR/train.json."""
    import torch
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.logger import configure

    from cirl_mujoco.domains import registry

    if not 1 <= envs <= MAX_ENVS:
        raise UserError(f"--envs must be in [1, {MAX_ENVS}], got {envs}")
    rollout = HYPERPARAMETERS["n_steps"] * envs
    if not rollout <= steps <= MAX_STEPS:
        raise UserError(f"--steps must be in [{rollout:,}, {MAX_STEPS:,}] (one rollout is n_steps "
                        f"{HYPERPARAMETERS['n_steps']} × {envs} copies), got {steps}")
    if not 0 <= seed < 2**20:
        raise UserError(f"--seed must be in [0, 2^20), got {seed}")
    spec_task = registry.load(task, seed=0, overrides=overrides)
    config = {"task": spec_task.name, "algo": "ppo", "human": human, "beta": beta, "physics": physics,
              "seed": seed, "envs": envs, "overrides": overrides or {}, "split": "train",
              "hyperparameters": HYPERPARAMETERS, "device": device}
    out.mkdir(parents=True, exist_ok=True)
    record_path = out / RECORD_FILE
    previous = _previous_record(record_path)
    if previous is not None and not (out / MODEL_FILE).is_file():
        raise UserError(f"{out} holds a run record but no {MODEL_FILE}: it cannot be resumed; use another --out")
    if previous is not None and previous["config"] != config:
        changed = sorted(k for k in config if previous["config"].get(k) != config[k])
        raise UserError(f"{out} holds a run with other settings ({', '.join(changed)}): use another --out")
    done = previous["steps_done"] if previous else 0
    resumes = previous["resumes"] + 1 if previous and done < steps else (previous["resumes"] if previous else 0)
    if resumes >= MAX_RESUMES:
        raise UserError(f"{out} was resumed {MAX_RESUMES - 1} times already: start a fresh --out")
    torch.set_num_threads(1)
    start = time.perf_counter()
    if done < steps:
        venv = _vector_env(task, human, physics, seed, resumes, envs, beta, overrides)
        gamma = float(venv.envs[0].unwrapped._env.game.discount)
        if previous:
            # SB3's model file is cloudpickled: resuming runs what it holds, so resume only runs of your
            # own (playing one, as ppo:DIR, happens in a sandbox instead).
            try:
                model = MaskablePPO.load(out / MODEL_FILE, env=venv, device=device)
            except Exception as err:  # noqa: BLE001 - a damaged model file, in one line
                raise UserError(f"{out / MODEL_FILE} cannot be resumed: {type(err).__name__}: {err}") from None
            print(f"train: resuming {out} at {model.num_timesteps:,} of {steps:,} steps", flush=True)
        else:
            model = MaskablePPO("MultiInputPolicy", venv, seed=seed, gamma=gamma, device=device, verbose=0,
                                **HYPERPARAMETERS)
        model.set_logger(configure(str(out), ["csv"]))
        every = checkpoint_every or max(steps // 10, HYPERPARAMETERS["n_steps"] * envs)
        recorder = _Recorder(out, every, steps, model.num_timesteps)
        def save(m) -> None:
            m.save(out / MODEL_FILE)
            _write_record(record_path, config, int(m.num_timesteps), resumes, previous,
                          time.perf_counter() - start)

        recorder.save = save
        try:
            model.learn(total_timesteps=steps - model.num_timesteps, callback=recorder.callback,
                        reset_num_timesteps=False)
        except KeyboardInterrupt:
            recorder.close()
            save(model)
            raise Interrupted(f"the model at {model.num_timesteps:,} of {steps:,} steps is kept in {out}; "
                              "rerun the same command to resume") from None
        recorder.close()
        save(model)
        venv.close()
    record = json.loads(record_path.read_text())
    plot_curve(out)
    return record


def _previous_record(path: Path) -> dict | None:
    """The run record a folder holds (None: a fresh run); one that is not a record is a UserError."""
    if not path.is_file():
        return None
    try:
        record = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise UserError(f"{path} is not a run record that train wrote: {err}") from None
    if not (isinstance(record, dict) and isinstance(record.get("config"), dict)
            and isinstance(record.get("steps_done"), int) and isinstance(record.get("resumes"), int)):
        raise UserError(f"{path} is not a run record that train wrote (config, steps_done and resumes expected)")
    return record


def _write_record(path: Path, config: dict, done: int, resumes: int, previous, wall: float) -> None:
    from cirl_mujoco.results import package_versions, stamp, write_json

    wall_total = (previous["wall_seconds"] if previous else 0.0) + wall
    record = stamp({"experiment": "train", "task": config["task"], "steps_done": done, "resumes": resumes,
                    "wall_seconds": wall_total}, config, config["seed"])
    record["versions"] = package_versions(LEARNER_PACKAGES)
    write_json(path, record)


def learning_curve(out: Path) -> tuple[np.ndarray, np.ndarray]:
    """(steps, return): the training episodes' return in `out`/episodes.csv, a running mean over
    windows of 1% of the run, against the step each window ends at (empty arrays before any)."""
    rows = list(csv.DictReader((out / "episodes.csv").open()))
    if not rows:
        return np.zeros(0), np.zeros(0)
    steps = np.array([int(r["step"]) for r in rows])
    returns = np.array([float(r["return"]) for r in rows])
    window = max(len(rows) // 100, 1)
    return steps[window - 1:], np.convolve(returns, np.ones(window) / window, mode="valid")


def plot_curve(out: Path) -> None:
    """curve.png: the run's learning curve (learning_curve)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    record = json.loads((out / RECORD_FILE).read_text())
    fig, ax = plt.subplots(figsize=(6, 3.2))
    ax.plot(*learning_curve(out))
    ax.set_xlabel("training steps")
    ax.set_ylabel("episode return (train split)")
    ax.set_title(f"PPO on {record['task']} with the {record['config']['human']} human", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "curve.png", dpi=110)
    plt.close(fig)
