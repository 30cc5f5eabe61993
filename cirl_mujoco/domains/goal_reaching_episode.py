"""One physical goal-reaching episode (issue 3): teleoperated demonstration, IRL, deployment, in MuJoCo.

H's demonstration (expert or instructive, chosen on the abstract game) is executed by the arm's
controller as teleoperation; R observes the end-effector's physical path read back and discretised
to cells, fits θ̂ by MaxEnt IRL on those cells, then drives the arm from its random start along the
path optimal for θ̂. Regret is reported twice: abstractly (cells) and physically (the true RBF reward
of the end-effector's actual positions). η for the instructive human is cross-validated on the
abstract game's validation trials, as in the experiments, unless given; the result is cached
(`cache_dir()`), keyed by everything it depends on, so a second run with the same settings skips it.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from cirl_mujoco.core.features import rbf_features
from cirl_mujoco.core.irl import fit_maxent_irl, path_feature_counts
from cirl_mujoco.core.metrics import deployment_kl, regret_by_start, reward_l2
from cirl_mujoco.core.solvers.mdp import rollout, value_iteration
from cirl_mujoco.domains.episode_io import abandoned_on_failure
from cirl_mujoco.domains.navigation_game import HUMANS, NavigationGame, Trial
from cirl_mujoco.errors import SpecError, UserError
from cirl_mujoco.results import write_json

DEMO_COLOR, DEPLOY_COLOR = (230, 150, 60), (60, 140, 230)


# Validation trials per progress step of the η cross-validation (a row's bits do not depend on how
# the trials are batched, so this only sets how often the bar moves).
CV_CHUNK = 10
# The settings the cross-validation depends on (besides k and the seed): not the scene, not the episode.
_CV_KEYS = ("grid", "horizon", "learning_steps", "sigma", "rationality", "instructive", "irl")


def cache_dir() -> Path:
    """Where cross-validated η are kept: $CIRL_MUJOCO_CACHE_DIR, else $XDG_CACHE_HOME/cirl-mujoco,
    else ~/.cache/cirl-mujoco."""
    if os.environ.get("CIRL_MUJOCO_CACHE_DIR"):
        return Path(os.environ["CIRL_MUJOCO_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "cirl-mujoco"


def _code_digest() -> str:
    """A hash of the source the cross-validation runs (the game-theory core and the navigation game),
    so a cached η is never reused by code that would compute a different one."""
    package = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for path in sorted([*package.glob("core/**/*.py"), package / "domains" / "navigation_game.py"]):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def _cv_key(num_features: int, config: dict, seed: int) -> str:
    key = {
        "config": {k: config[k] for k in _CV_KEYS},
        "num_features": num_features,
        "seed": seed,
        "code": _code_digest(),
        "torch": torch.__version__,
    }
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()


def cross_validated_eta(game: NavigationGame, num_features: int, config: dict, seed: int) -> dict:
    """{"eta", "curve", "cached", "cache"}: η of least mean regret on the validation stream (ties: the
    smallest η) with its curve, read from the cache when this exact cross-validation ran before."""
    path = cache_dir() / "eta" / f"{_cv_key(num_features, config, seed)}.json"
    if path.exists():
        return {**json.loads(path.read_text()), "cached": True, "cache": str(path)}
    inst = config["instructive"]
    grid = inst["eta_grid"]
    trials = [game.sample_trial(num_features, "validation", i, seed) for i in range(inst["validation_samples"])]
    rows = []
    with tqdm(total=len(trials) * len(grid), desc="cross-validating η", unit="row", dynamic_ncols=True) as bar:
        for i in range(0, len(trials), CV_CHUNK):
            chunk = trials[i : i + CV_CHUNK]
            rows += game.play(chunk, "instructive", etas=grid)
            bar.update(len(chunk) * len(grid))
    curve = [
        {"eta": float(eta), "regret_mean": float(np.mean([r["regret"] for r in rows if r["eta"] == float(eta)]))}
        for eta in grid
    ]
    found = {"eta": min(curve, key=lambda c: c["regret_mean"])["eta"], "curve": curve}
    try:
        write_json(path, found)
    except UserError as err:  # the run does not need the cache, but the user should know it is off
        print(f"cirl-mujoco: warning: η not cached: {err}", file=sys.stderr)
        return {**found, "cached": False, "cache": None}
    return {**found, "cached": False, "cache": str(path)}


def run_physical_episode(config: dict, seed: int, human: str, eta: float | None, recording_factory=None) -> dict:
    """The episode's results dict; `recording_factory(model)` opens an EpisodeRecording if logging."""
    from cirl_mujoco.domains.reach_executor import ReachPathExecutor
    from cirl_mujoco.sim.recorder import FrameRecorder

    if human not in HUMANS:
        raise SpecError(f"unknown human model '{human}' for goal-reaching (known: {', '.join(HUMANS)})")
    if eta is not None and human != "instructive":
        raise SpecError(f"--eta is the instructive human's; the {human} human has none")
    if eta is not None and not 0 <= eta < float("inf"):
        raise SpecError(f"η must be ≥ 0 and finite, got {eta}")
    wall0 = time.perf_counter()
    game = NavigationGame.from_config(config)
    k = config["num_features"]
    trial: Trial = game.sample_trial(k, "run", 0, seed)
    eta_info = {"eta": None, "source": "not used (expert)"}
    if human == "instructive":
        if eta is None:
            eta_info = {"source": "cross-validation", **cross_validated_eta(game, k, config, seed)}
            eta = eta_info["eta"]
        else:
            eta_info = {"eta": float(eta), "source": "given"}
    features, theta = game.batch([trial])
    planned_demo = game.demonstrations(features, theta, human, (eta or 0.0,))[0, 0]

    executor = ReachPathExecutor(config)
    try:
        scene = executor.executor_for(k).scene
    except ValueError as err:  # the spec's grid or scene table does not make a buildable scene
        raise SpecError(f"goal-reaching scene: {err}") from None
    recordings = []

    def run_phase(phase: str, path: torch.Tensor):
        executor.recorder = FrameRecorder(scene)
        realized = executor(trial, phase, path.cpu().numpy())
        recordings.append((executor.last, executor.recorder.arrays()))
        return torch.as_tensor(realized)

    realized_demo = run_phase("demonstration", planned_demo)
    mdp, lam = game.mdp, game.rationality
    fit = fit_maxent_irl(
        mdp, features, path_feature_counts(features, realized_demo[None]), realized_demo[:1],
        game.learning_steps, lam, tol=game.irl_tol, max_iters=game.irl_max_iters, record_history=True,
    )
    true_reward = torch.einsum("bsk,bk->bs", features, theta)
    est_reward = torch.einsum("bsk,bk->bs", features, fit.theta)
    steps = game.deployment_steps
    start = torch.as_tensor([trial.deploy_start])
    planned_deploy = rollout(mdp, value_iteration(mdp, est_reward, steps).policy, start)[0]
    realized_deploy = run_phase("deployment", planned_deploy)

    best = float(value_iteration(mdp, true_reward, steps).value[0][0, trial.deploy_start])
    by_start = regret_by_start(mdp, true_reward, est_reward, steps)[0]
    deploy_run, _ = recordings[1]
    physical_reward = rbf_features(deploy_run.grid_xy[1:], trial.centres, game.sigma) @ trial.theta
    abstract_earned = float(true_reward[0, realized_deploy[1:]].sum())
    result = {
        "human": human,
        "num_features": k,
        "eta": eta_info,
        "centres": trial.centres.tolist(),
        "theta": trial.theta.tolist(),
        "theta_hat": fit.theta[0].tolist(),
        "irl_iterations": int(fit.iterations[0]),
        "demonstration": {"planned": planned_demo.tolist(), "realized": realized_demo.tolist()},
        "deployment": {
            "start": trial.deploy_start,
            "planned": planned_deploy.tolist(),
            "realized": realized_deploy.tolist(),
        },
        "regret": {
            "abstract": best - abstract_earned,
            "physical": best - float(physical_reward.sum()),
            "expected_over_starts": float(by_start.mean()),
        },
        "kl": float(deployment_kl(mdp, true_reward, est_reward, steps, lam)[0]),
        "l2": float(reward_l2(true_reward, est_reward)[0]),
        "statuses": [
            {"actor": "human" if run.phase == "demonstration" else "robot", "phase": run.phase,
             "cell": int(cell), "status": status}
            for run, _ in recordings
            for cell, status in zip(run.planned, run.statuses, strict=True)
        ],
        "sim_seconds": float(sum(run.sim_seconds for run, _ in recordings)),
    }
    if recording_factory is not None:
        recording = recording_factory(scene.model)
        with abandoned_on_failure(recording):
            _log(recording, game, scene, trial, recordings, fit, true_reward, est_reward, planned_demo, planned_deploy)
            recording.close()
        result["logging_seconds"] = recording.seconds
    result["wall_seconds"] = time.perf_counter() - wall0
    return result


def _log(recording, game, scene, trial, recordings, fit, true_reward, est_reward, planned_demo, planned_deploy):
    """Everything issue 3 asks the .rrd to show, the physical phases one after the other in sim time."""
    from cirl_mujoco.domains.reach_scene import cell_centre, index_cell

    def centres_of(path):
        return np.array([cell_centre(scene, index_cell(scene, int(i))) for i in path])

    offset = 0.0
    for (run, frames), name, color in zip(recordings, ("demonstration", "deployment"), (DEMO_COLOR, DEPLOY_COLOR),
                                          strict=True):
        times = frames["time"] + offset
        recording.log_frames(times, frames["xpos"], frames["xquat"])
        recording.log_path(f"{name}/physical", times, frames["ee"], color)
        recording.log_decision(0 if name == "demonstration" else 1, float(offset),
                               f"{name}: {run.statuses.count('ok')}/{len(run.statuses)} moves ok;"
                               f" cells {run.realized.tolist()}")
        offset = float(times[-1]) if len(times) else offset
    recording.log_static_path("demonstration/abstract", centres_of(planned_demo), DEMO_COLOR)
    recording.log_static_path("deployment/abstract", centres_of(planned_deploy), DEPLOY_COLOR)
    shape = (game.height, game.width)
    true_map, est_map = true_reward[0].reshape(shape).numpy(), est_reward[0].reshape(shape).numpy()
    bound = max(np.abs(true_map).max(), np.abs(est_map).max(), 1e-9)
    recording.log_image("reward/true", true_map, -bound, bound)
    recording.log_image("reward/inferred", est_map, -bound, bound)
    positions = np.array([cell_centre(scene, (int(round(y)), int(round(x)))) for x, y in trial.centres])
    colors = [(40, 170, 60) if t > 0 else (200, 50, 50) if t < 0 else (140, 140, 140) for t in trial.theta]
    radii = [0.004 + 0.01 * abs(t) for t in trial.theta]
    labels = [f"θ{i}={t:+.2f}" for i, t in enumerate(trial.theta)]
    recording.log_markers("rbf/centres", positions, colors, radii, labels)
    recording.log_series("irl/theta_hat", "irl_iteration", fit.history[:, 0].numpy())


def format_result(result: dict) -> str:
    r = result["regret"]
    eta = result["eta"]["eta"]
    ok = sum(s["status"] == "ok" for s in result["statuses"])
    return "\n".join([
        f"{result['human']} human, {result['num_features']} RBF features"
        + (f", η = {eta} ({result['eta']['source']}{', cached' if result['eta'].get('cached') else ''})"
           if eta is not None else ""),
        f"θ_GT = {np.round(result['theta'], 3).tolist()}  θ̂ = {np.round(result['theta_hat'], 3).tolist()}"
        f"  ({result['irl_iterations']} IRL iterations)",
        f"demonstration cells: {result['demonstration']['realized']}",
        f"deployment cells:    {result['deployment']['realized']}",
        f"regret: abstract {r['abstract']:.4f}, physical {r['physical']:.4f}, "
        f"expected over starts {r['expected_over_starts']:.4f};  KL {result['kl']:.4f}  ℓ2 {result['l2']:.4f}",
        f"statuses: {ok}/{len(result['statuses'])} moves ok;  sim {result['sim_seconds']:.2f} s in "
        f"{result['wall_seconds']:.2f} s wall",
    ])
