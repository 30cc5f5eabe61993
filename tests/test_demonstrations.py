"""Human demonstrations: the exact instructive argmax and the expert against enumerating every path."""

import numpy as np
import pytest
import torch
from navigation_brute_force import all_paths, counts, neighbours

from cirl_mujoco.core.demonstrations import (
    PathCandidates,
    beam_instructive_paths,
    exact_instructive_choice,
    expert_paths,
    instructive_objective,
    maxent_targets,
)
from cirl_mujoco.core.features import cell_centres, rbf_features
from cirl_mujoco.core.irl import path_feature_counts
from cirl_mujoco.domains.goal_reaching.navigation import grid_mdp

W, H, T, START, K = 4, 4, 5, 5, 3


@pytest.fixture(scope="module")
def setup():
    mdp = grid_mdp(W, H)
    rng = np.random.default_rng(3)
    centres = [cell_centres(W, H)[rng.choice(W * H, K, replace=False)] for _ in range(6)]
    phi = torch.stack([torch.as_tensor(rbf_features(cell_centres(W, H), c, 1.0)) for c in centres])
    theta = torch.as_tensor(rng.uniform(-1, 1, size=(6, K)))
    paths = all_paths(W, H, START, T)
    return mdp, phi, theta, paths, PathCandidates.build(mdp, START, T)


def test_candidates_are_one_valid_path_per_distinct_visit_multiset(setup):
    mdp, _, _, paths, cands = setup
    expected = {tuple(sorted(p[1:])) for p in paths}
    got = [tuple(sorted(p[1:])) for p in cands.paths.tolist()]
    assert len(got) == len(set(got)) == len(expected) == len(cands)
    assert set(got) == expected
    assert len(expected) < len(paths)  # the point: fewer candidates than paths
    for p in cands.paths.tolist():
        assert p[0] == START
        assert all(b in neighbours(W, H, a) for a, b in zip(p, p[1:], strict=False))


def test_candidate_feature_counts_match_their_paths(setup):
    _, phi, _, _, cands = setup
    got = cands.feature_counts(phi[0]).numpy()
    np.testing.assert_allclose(got, counts(phi[0].numpy(), cands.paths.tolist()), atol=1e-12)


@pytest.mark.parametrize("eta", [0.0, 0.1, 1.0, 10.0])
def test_exact_instructive_argmax_equals_the_best_of_every_path(setup, eta):
    mdp, phi, theta, paths, cands = setup
    start = torch.full((len(theta),), START)
    target = maxent_targets(mdp, phi, theta, start, T, 1.0)
    choice = exact_instructive_choice(cands, phi, theta, target, [eta, 2 * eta + 0.5])
    for b in range(len(theta)):
        every = torch.as_tensor(counts(phi[b].numpy(), paths))
        for j, e in enumerate([eta, 2 * eta + 0.5]):
            best = instructive_objective(every, theta[b], target[b], e).max().item()
            chosen = cands.paths[choice[b, j]]
            value = instructive_objective(
                path_feature_counts(phi[b : b + 1], chosen[None]), theta[b], target[b], e
            )
            assert value.item() == pytest.approx(best, abs=1e-12)


def test_instructive_differs_from_expert_for_large_eta(setup):
    mdp, phi, theta, _, cands = setup
    start = torch.full((len(theta),), START)
    target = maxent_targets(mdp, phi, theta, start, T, 1.0)
    choice = exact_instructive_choice(cands, phi, theta, target, [0.0, 10.0])
    reward = [path_feature_counts(phi, cands.paths[choice[:, j]]) for j in range(2)]
    gain = [(r * theta).sum(-1) for r in reward]
    assert torch.all(gain[0] >= gain[1] - 1e-12)  # informativeness costs reward ...
    assert torch.any(gain[0] > gain[1] + 1e-6)  # ... and it is paid somewhere


def test_expert_takes_a_best_path(setup):
    mdp, phi, theta, paths, _ = setup
    demo = expert_paths(mdp, phi, theta, torch.full((len(theta),), START), T)
    for b in range(len(theta)):
        r = (phi[b] @ theta[b]).numpy()
        assert r[demo[b, 1:].numpy()].sum() == pytest.approx(
            max(r[list(p[1:])].sum() for p in paths), abs=1e-12
        )
    again = expert_paths(mdp, phi, theta, torch.full((len(theta),), START), T)
    assert torch.equal(demo, again)


def test_beam_search_is_exact_when_wide_and_never_better(setup):
    mdp, phi, theta, _, cands = setup
    start = torch.full((len(theta),), START)
    target = maxent_targets(mdp, phi, theta, start, T, 1.0)
    exact = cands.paths[exact_instructive_choice(cands, phi, theta, target, [1.0])[:, 0]]
    value = {}
    for name, paths in (
        ("exact", exact),
        ("wide", beam_instructive_paths(mdp, phi, theta, target, 1.0, start, T, 1.0, len(cands))),
        ("narrow", beam_instructive_paths(mdp, phi, theta, target, 1.0, start, T, 1.0, 2)),
    ):
        value[name] = instructive_objective(path_feature_counts(phi, paths), theta, target, 1.0)
    torch.testing.assert_close(value["wide"], value["exact"], rtol=0, atol=1e-12)
    assert torch.all(value["narrow"] <= value["exact"] + 1e-12)


def test_limits_and_bad_eta(setup):
    mdp, phi, theta, _, cands = setup
    with pytest.raises(ValueError, match="beam search"):
        PathCandidates.build(mdp, START, T, max_nodes=100)
    with pytest.raises(ValueError, match="η must be ≥ 0"):
        exact_instructive_choice(cands, phi, theta, theta, [-0.1])
    with pytest.raises(ValueError, match="η must be ≥ 0"):
        beam_instructive_paths(mdp, phi, theta, theta, -1.0, torch.full((6,), START), T, 1.0, 10)
