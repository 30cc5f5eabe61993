"""`solve`: one entry point for the coordination-POMDP solvers of a finite CIRL game.

  naive        Theorem 1's reduction with decision rules enumerated (the reference; refuses big games)
  generalized  Malik et al.'s update, exact: for a rational human the best plan at every reachable
               belief (or the whole upper envelope when those are too many to list); for a Boltzmann
               human every distinct plan (refuses big games)
  point-based  the same update over belief points; a lower bound, reported with its gap to the
               full-information upper bound (a Boltzmann human does no better than a rational one)
Whatever the solver, `.value` is the expected return of the plan `.policy` follows (result.py), and
`stats["exact"]` says whether it is also the optimum. Options are checked here, so a typo or an
out-of-range value is a one-line UserError, not a crash minutes into a solve.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from functools import partial

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers import boltzmann, generalized, naive, point_based
from cirl_mujoco.core.solvers.alpha import Observations
from cirl_mujoco.core.solvers.bounds import full_information_bound
from cirl_mujoco.core.solvers.induction import backward_induction, initial_value
from cirl_mujoco.core.solvers.pruning import EnvelopePruner, EnvelopeTooLarge, PointPruner, value_scale
from cirl_mujoco.core.solvers.result import AlphaPolicy, SolveResult
from cirl_mujoco.core.solvers.supports import MAX_POINTS, SupportPoints
from cirl_mujoco.errors import UnknownNameError, UserError

METHODS = ("naive", "generalized", "point-based")
HUMANS = ("rational", "boltzmann")
BELIEFS = ("auto", "reachable", "all")
DEFAULT_BETA = 5.0
_OPTIONS = {
    ("naive", "rational"): {"max_actions": naive.DEFAULT_MAX_ACTIONS, "beliefs": "auto"},
    ("generalized", "rational"): {"beliefs": "auto"},
    ("generalized", "boltzmann"): {"max_plans": boltzmann.DEFAULT_MAX_PLANS},
    ("point-based", "rational"): {"points": point_based.DEFAULT_POINTS, "seed": 0},
    ("point-based", "boltzmann"): {"points": point_based.DEFAULT_POINTS, "seed": 0},
}


def solve(
    game: CIRLGame,
    method: str = "generalized",
    human: str = "rational",
    beta: float | None = None,
    *,
    horizon: int | None = None,
    **opts,
) -> SolveResult:
    """Solve `game` exactly (naive, generalized) or from below (point-based) over its finite horizon.

    beta is the Boltzmann human's rationality (default 5, the paper's); it is an error for a rational
    human. horizon overrides the game's. opts by method: naive max_actions, beliefs; generalized
    beliefs (rational), max_plans (Boltzmann); point-based points (a count or a [P, |Θ|] array of
    beliefs) and seed. beliefs: "reachable" keeps the best plan at every
    belief play can reach, "all" the whole upper envelope, "auto" the first unless there are more
    than supports.MAX_POINTS such beliefs.
    """
    if method not in METHODS:
        raise UnknownNameError(f"unknown solver '{method}' (known: {', '.join(METHODS)})")
    if human not in HUMANS:
        raise UnknownNameError(f"unknown human model '{human}' (known: {', '.join(HUMANS)})")
    beta = _check_beta(human, beta)
    if (method, human) not in _OPTIONS:
        raise UserError(f"solver '{method}' supports human='rational' only; use 'generalized' or 'point-based'")
    known = _OPTIONS[(method, human)]
    unknown = sorted(set(opts) - set(known))
    if unknown:
        raise UserError(
            f"unknown option(s) for solver '{method}' with a {human} human: {', '.join(unknown)} "
            f"(known: {', '.join(known)})"
        )
    options = {**known, **opts}
    if horizon is not None:
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise UserError(f"horizon must be an integer ≥ 1, got {horizon!r}")
        game = dataclasses.replace(game, horizon=horizon)

    start = time.perf_counter()
    backup, stats, pruner = _backup(game, method, human, beta, options)
    one_thread = isinstance(backup, generalized.SupportBackup)  # its products are small (generalized.py)
    try:
        with generalized.one_blas_thread() if one_thread else contextlib.nullcontext():
            sets = backward_induction(game, backup)
    except EnvelopeTooLarge as error:
        raise UserError(_too_large(game, error)) from None
    value = initial_value(game, sets[0])
    if method == "point-based":
        bound = full_information_bound(game)
        stats.update(upper_bound=bound, gap=bound - value)
    sizes = [len(a) for layer in sets for a in layer.values()]
    stats.update(
        method=method,
        human=human,
        beta=beta,
        exact=method != "point-based",
        seconds=time.perf_counter() - start,
        state_steps=len(sizes),
        alpha_vectors=int(sum(sizes)),
        max_alpha_per_state=int(max(sizes)),
    )
    if pruner is not None:
        stats.update(pruner.stats())
    return SolveResult(value=value, policy=AlphaPolicy(game, sets), stats=stats)


def _backup(game: CIRLGame, method: str, human: str, beta: float | None, options: dict):
    """The backup for (method, human), the stats known before solving, and the pruner whose figures
    are read after (None for the backups that prune nothing or prune without one)."""
    obs = Observations(game.transition)
    if method == "point-based":
        beliefs = point_based.belief_points(game, options["points"], int(options["seed"]))
        stats = {"belief_points": int(beliefs.shape[0])}
        if human == "rational":
            return point_based.PointBackup(game, beliefs), stats, None
        return boltzmann.PointBackup(game, beliefs, beta), stats, None
    if human == "boltzmann":
        _check_max_plans(options["max_plans"])
        return partial(boltzmann.exact_backup, game, beta=beta, max_plans=options["max_plans"], obs=obs), {}, None
    beliefs = _resolve_beliefs(game, options["beliefs"])
    stats = {"beliefs": beliefs}
    if method == "naive":
        naive.check_size(game, int(options["max_actions"]))
        stats["coordinator_actions"] = naive.coordinator_actions(game)
        pruner = PointPruner(SupportPoints(game).matrix()) if beliefs == "reachable" else _envelope(game)
        return partial(naive.naive_backup, game, pruner=pruner, obs=obs), stats, pruner
    if beliefs == "reachable":
        points = SupportPoints(game)
        return generalized.SupportBackup(game, points), {**stats, "belief_points": points.size}, None
    pruner = _envelope(game)
    return partial(generalized.envelope_backup, game, pruner=pruner, obs=obs), stats, pruner


def _envelope(game: CIRLGame) -> EnvelopePruner:
    return EnvelopePruner(value_scale(game))


def _too_large(game: CIRLGame, error: EnvelopeTooLarge) -> str:
    """The refusal of an envelope solve that cannot finish in about a minute, with what can solve it."""
    count = SupportPoints.count(game)
    if count <= MAX_POINTS:
        advice = f"beliefs='reachable' solves it exactly over its {count:,} reachable beliefs"
    else:
        advice = (f"it has {count:,} reachable beliefs, over the {MAX_POINTS:,} of beliefs='reachable'; "
                  "solver 'point-based' gives a lower bound")
    return f"the LP envelope (beliefs='all') cannot finish in about a minute: {error}; {advice}"


def _resolve_beliefs(game: CIRLGame, beliefs) -> str:
    if beliefs not in BELIEFS:
        raise UserError(f"beliefs must be one of {', '.join(BELIEFS)}, got {beliefs!r}")
    if beliefs == "auto":
        return "reachable" if SupportPoints.count(game) <= MAX_POINTS else "all"
    return beliefs


def _check_max_plans(max_plans) -> None:
    if isinstance(max_plans, bool) or not isinstance(max_plans, int) or max_plans < 1:
        raise UserError(f"max_plans must be an integer ≥ 1, got {max_plans!r}")


def _check_beta(human: str, beta: float | None) -> float | None:
    if human == "rational":
        if beta is not None:
            raise UserError("beta applies to human='boltzmann' only")
        return None
    beta = DEFAULT_BETA if beta is None else beta
    if isinstance(beta, bool) or not isinstance(beta, (int, float)) or not math.isfinite(beta) or beta < 0:
        raise UserError(f"beta must be a finite number ≥ 0, got {beta!r}")
    return float(beta)
