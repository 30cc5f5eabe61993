"""The reachable-belief machinery: support points, max-plus convolution over subsets, exact dedup."""

import numpy as np
import pytest
from solver_brute_force import random_game
from threadpoolctl import threadpool_info, threadpool_limits

from cirl_mujoco.core import CIRLGame, solve
from cirl_mujoco.core.solvers import generalized, supports
from cirl_mujoco.core.solvers.alpha import distinct
from cirl_mujoco.core.solvers.supports import SupportPoints, convolve, unpack


def _brute_convolve(h, old, allowed):
    new = np.full(h.size, -np.inf)
    for u in range(h.size):
        for s in range(h.size):
            if s & ~u == 0 and s & ~allowed == 0:
                new[u] = max(new[u], h[s] + old[u ^ s])
    return new


@pytest.mark.parametrize("low_bits", [2, 11])  # 2: many chunks over the high bits; 11: one chunk
@pytest.mark.parametrize("allowed", [0b1111111, 0b0101101, 0])
def test_convolution_is_the_best_split(monkeypatch, low_bits, allowed):
    monkeypatch.setattr(supports, "_LOW_BITS", low_bits)
    rng = np.random.default_rng(allowed)
    m = 7
    h, old = rng.normal(size=2**m).round(1), rng.normal(size=2**m).round(1)  # rounded: many ties
    old[rng.random(2**m) < 0.2] = -np.inf
    new, split = convolve(h, old, allowed)
    np.testing.assert_array_equal(new, _brute_convolve(h, old, allowed))
    u = np.arange(2**m)
    assert np.all(split & ~u == 0) and np.all(split & ~allowed == 0)
    finite = np.isfinite(new)
    np.testing.assert_array_equal((h[split] + old[u ^ split])[finite], new[finite])
    parts = unpack([split], u)
    np.testing.assert_array_equal(parts[0] | parts[1], u)
    np.testing.assert_array_equal(parts[0] & parts[1], 0)


def test_support_points_are_the_restrictions_of_each_start_belief():
    T = np.ones((3, 1, 1, 3)) / 3
    P0 = np.array([[0.2, 0.0, 0.2], [0.1, 0.1, 0.1], [0.3, 0.0, 0.0]])
    game = CIRLGame(T, np.zeros((3, 1, 1, 3)), P0 / P0.sum(), 1.0, 1)
    points = SupportPoints(game)
    assert SupportPoints.count(game) == 3 + 7 + 1 == points.size
    rows = points.matrix()
    normalised = {tuple(np.round(r / r.sum(), 12)) for r in rows}
    assert {(0.5, 0.0, 0.5), (round(1 / 3, 12),) * 3, (1.0, 0.0, 0.0)} <= normalised
    assert rows.shape == (3 + 7 + 1, 3)  # the non-empty subsets; θ0 alone appears once per root
    assert points.bits(1, np.array([True, False, True])) == 0b101
    assert points.bits(0, np.array([False, True, True])) == 0b10  # root 0's support is θ0, θ2


def test_distinct_is_exact_and_maps_every_row():
    rng = np.random.default_rng(0)
    base = rng.random((50, 4))
    rows = np.vstack([base, base[::3], -0.0 * base[:1], 0.0 * base[:1], base[:5] + 1e-15])
    first, position = distinct(rows, inverse=True)
    assert first.tolist() == sorted(first.tolist())
    np.testing.assert_array_equal(rows[first][position], rows)
    assert first.size == 50 + 1 + 5  # copies merged, -0.0 and 0.0 merged, a 1e-15 shift kept apart
    np.testing.assert_array_equal(distinct(rows), first)


def _blas_threads() -> set[int]:
    return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}


def test_the_support_solve_runs_blas_on_one_thread_and_gives_the_caller_its_threads_back(monkeypatch):
    seen = []
    backup = generalized.SupportBackup.__call__

    def spy(self, s, after):
        seen.append(_blas_threads())
        return backup(self, s, after)

    monkeypatch.setattr(generalized.SupportBackup, "__call__", spy)
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        solve(random_game(0), "generalized", beliefs="reachable")
        assert _blas_threads() == before == {2}
    assert seen and all(threads == {1} for threads in seen)


def test_distinct_merges_integer_rows_exactly():
    rows = np.array([[0, -1, 3], [2, 5, -1], [0, -1, 3], [0, -1, 4], [2, 5, -1]], dtype=np.int64)
    first, position = distinct(rows, inverse=True)
    assert first.tolist() == [0, 1, 3] and position.tolist() == [0, 1, 0, 2, 1]
