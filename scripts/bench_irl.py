"""MaxEnt IRL fits per second: ours (batched, torch) against the irl-maxent package, same run.

Both fit the same finite-horizon model to the same demonstrations: the navigation game's learning
phase (a 10×10 grid, 8 steps from the middle cell, k RBF features with σ = 1, demonstrations
optimal for random θ). irl-maxent runs its maximum-causal-entropy IRL on the time-expanded grid
(states (t, cell) for t = 0..T plus an absorbing end state, the only terminal), which for
deterministic moves is the same MaxEnt path distribution. irl-maxent cannot make an action
unavailable, so in this benchmark both use its grid convention, a move off the grid stays put;
before timing, the script checks that both compute the same likelihood gradient.

Each fit runs a fixed number of iterations, because a single optimal demonstration has no finite
maximum-likelihood θ and "converged" is not comparable: irl-maxent takes plain gradient-ascent steps
with its own Sga optimizer (its `irl_causal` loop, bounded), ours takes projected-Newton iterations
(gradient, Hessian and line search each), batched over all demonstrations. Both use one thread.
Ours is timed as the median of --repeats runs (it takes a fraction of a second); irl-maxent once.

Prints, and with --json writes, {"ours_fits_per_s", "irl_maxent_fits_per_s", "ratio", "settings"}.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads its BLAS: both sides single-threaded
os.environ.setdefault("OMP_NUM_THREADS", "1")

import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402
from tqdm import tqdm  # noqa: E402

from cirl_mujoco.core.demonstrations import expert_paths  # noqa: E402
from cirl_mujoco.core.features import cell_centres, rbf_features  # noqa: E402
from cirl_mujoco.core.irl import fit_maxent_irl, log_likelihood_gradient, path_feature_counts  # noqa: E402
from cirl_mujoco.core.solvers.mdp import DeterministicMDP  # noqa: E402
from cirl_mujoco.domains.goal_reaching.navigation import MOVES  # noqa: E402
from cirl_mujoco.results import package_versions, write_json  # noqa: E402

if not hasattr(np, "float"):
    # irl-maxent 0.1.0 calls np.float, an alias NumPy 1.24 removed; restore it so the package's
    # own code runs unmodified.
    np.float = float

from irl_maxent import maxent, optimizer, trajectory  # noqa: E402

WIDTH = HEIGHT = 10
HORIZON = 8


def bump_grid() -> tuple[np.ndarray, np.ndarray]:
    """next_state [S, A] with irl-maxent's convention: a move off the grid stays in place."""
    xy = cell_centres(WIDTH, HEIGHT).astype(np.int64)
    moved = np.clip(xy[:, None, :] + np.asarray(MOVES)[None], 0, [WIDTH - 1, HEIGHT - 1])
    return moved[..., 1] * WIDTH + moved[..., 0], np.ones(moved.shape[:2], dtype=bool)


def time_expanded(next_state: np.ndarray, phi: np.ndarray):
    """irl-maxent's inputs: p_transition [from, to, action], features [states, k], the end state.

    State t·S + s is cell s after t steps (t = 0..T); state (T+1)·S is the absorbing end, reached
    from every cell at t = T. Layer 0 and the end carry no features, so a path's feature count is
    Σ_{t ≥ 1} φ(s_t), as in ours.
    """
    n_cells, n_actions = next_state.shape
    end = (HORIZON + 1) * n_cells
    p = np.zeros((end + 1, end + 1, n_actions))
    for t in range(HORIZON):
        for s in range(n_cells):
            for a in range(n_actions):
                p[t * n_cells + s, (t + 1) * n_cells + next_state[s, a], a] = 1.0
    p[HORIZON * n_cells + np.arange(n_cells), end, :] = 1.0
    features = np.zeros((end + 1, phi.shape[1]))
    features[n_cells:end] = np.tile(phi, (HORIZON, 1))
    return p, features, end


def to_trajectory(path: list[int], n_cells: int, end: int) -> trajectory.Trajectory:
    states = [t * n_cells + s for t, s in enumerate(path)] + [end]
    return trajectory.Trajectory([(a, 0, b) for a, b in zip(states, states[1:], strict=False)])


def irl_maxent_fit(p, features, end, demo, steps, lr):
    """irl-maxent's `irl_causal` loop for exactly `steps` steps (its own loop runs to convergence)."""
    e_features = maxent.feature_expectation_from_trajectories(features, [demo])
    p_initial = maxent.initial_probabilities_from_trajectories(p.shape[0], [demo])
    theta = np.zeros(features.shape[1])
    optim = optimizer.Sga(lr=lr)
    optim.reset(theta)
    for _ in range(steps):
        e_svf = maxent.compute_expected_causal_svf(p, p_initial, [end], features.dot(theta), 1.0)
        optim.step(e_features - features.T.dot(e_svf))
    return theta


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", type=int, default=16, help="demonstrations (one fit each)")
    parser.add_argument("--steps", type=int, default=20, help="iterations per fit, both implementations")
    parser.add_argument("--features", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=5, help="timed runs of ours (median reported)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", metavar="PATH")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)

    rng = np.random.default_rng(args.seed)
    next_state, valid = bump_grid()
    mdp = DeterministicMDP.from_arrays(next_state, valid)
    positions = cell_centres(WIDTH, HEIGHT)
    phi = rbf_features(positions, positions[rng.choice(WIDTH * HEIGHT, args.features, replace=False)], 1.0)
    features = torch.as_tensor(phi).expand(args.demos, -1, -1).contiguous()
    theta_gt = torch.as_tensor(rng.uniform(-1, 1, (args.demos, args.features)))
    start = torch.full((args.demos,), (HEIGHT // 2) * WIDTH + WIDTH // 2)
    demos = expert_paths(mdp, features, theta_gt, start, HORIZON)
    counts = path_feature_counts(features, demos)

    print("building irl-maxent's time-expanded model ...", file=sys.stderr, flush=True)
    p, big_features, end = time_expanded(next_state, phi)
    trajectories = [to_trajectory(d.tolist(), WIDTH * HEIGHT, end) for d in demos]

    # Same model? Compare the two likelihood gradients at θ = 0 and at a random θ.
    gradient_gap = 0.0
    for theta in (np.zeros(args.features), rng.uniform(-1, 1, args.features)):
        ours = log_likelihood_gradient(
            mdp, features[:1], counts[:1], start[:1], torch.as_tensor(theta)[None], HORIZON, 1.0
        )[0].numpy()
        e_svf = maxent.compute_expected_causal_svf(
            p,
            maxent.initial_probabilities_from_trajectories(p.shape[0], trajectories[:1]),
            [end],
            big_features.dot(theta),
            1.0,
        )
        demo_counts = maxent.feature_expectation_from_trajectories(big_features, trajectories[:1])
        theirs = demo_counts - big_features.T.dot(e_svf)
        gradient_gap = max(gradient_gap, float(np.abs(ours - theirs).max()))
    if gradient_gap > 1e-6:
        raise SystemExit(f"the two models disagree (gradient gap {gradient_gap:.3g}): the comparison is void")

    fit_maxent_irl(mdp, features[:2], counts[:2], start[:2], HORIZON, 1.0, steps=1)  # warm-up
    ours_runs = []
    for _ in range(args.repeats):  # ours takes a fraction of a second: the median of a few runs
        t0 = time.perf_counter()
        fit_maxent_irl(mdp, features, counts, start, HORIZON, 1.0, steps=args.steps)
        ours_runs.append(time.perf_counter() - t0)
    ours_s = statistics.median(ours_runs)

    t0 = time.perf_counter()  # one bar update per fit; a fit takes seconds (0.585 fits/s in the README)
    for demo in tqdm(trajectories, desc="irl-maxent fits", unit="fit", file=sys.stderr):
        theta = irl_maxent_fit(p, big_features, end, demo, args.steps, lr=0.1)
        if not np.all(np.isfinite(theta)):
            raise SystemExit("irl-maxent produced a non-finite θ")
    theirs_s = time.perf_counter() - t0

    ours_rate, theirs_rate = args.demos / ours_s, args.demos / theirs_s
    result = {
        "ours_fits_per_s": ours_rate,
        "irl_maxent_fits_per_s": theirs_rate,
        "ratio": ours_rate / theirs_rate,
        "settings": {
            "grid": [WIDTH, HEIGHT],
            "horizon": HORIZON,
            "features": args.features,
            "sigma": 1.0,
            "rationality": 1.0,
            "demos": args.demos,
            "steps_per_fit": args.steps,
            "ours": "projected-Newton iterations (gradient + Hessian + Armijo search), batched over demos",
            "irl_maxent": "compute_expected_causal_svf + optimizer.Sga(lr=0.1) steps, one fit at a time",
            "time_expanded_states": int(p.shape[0]),
            "gradient_max_abs_diff": gradient_gap,
            "threads": 1,
            "seed": args.seed,
            "ours_wall_s": ours_s,
            "ours_wall_s_runs": ours_runs,
            "irl_maxent_wall_s": theirs_s,
            "versions": package_versions(("irl-maxent",)),
        },
    }
    work = f"{args.demos} fits × {args.steps} iterations"
    print(f"ours:       {ours_rate:10.1f} fits/s  ({work} in {ours_s:.3f} s)")
    print(f"irl-maxent: {theirs_rate:10.3f} fits/s  ({work} in {theirs_s:.2f} s)")
    print(f"ratio:      {result['ratio']:10.1f}×   (gradient agreement {gradient_gap:.1e})")
    if args.json:
        write_json(args.json, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
