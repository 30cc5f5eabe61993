"""`solve`: one entry point for the coordination-POMDP solvers of a finite CIRL game.

  naive        Theorem 1's reduction with decision rules enumerated (the reference; refuses big games)
  generalized  Malik et al.'s update, exact, with α-vector pruning (rational or Boltzmann human)
  point-based  the same update over belief points; a lower bound, reported with its gap to the
               full-information upper bound
Options are checked here, so a typo or an out-of-range value is a one-line UserError, not a crash
minutes into a solve.
"""

from __future__ import annotations

import dataclasses
import math
import time
from functools import partial

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers import generalized, naive, point_based
from cirl_mujoco.core.solvers.alpha import DEFAULT_TOL, Pruner
from cirl_mujoco.core.solvers.bounds import full_information_bound
from cirl_mujoco.core.solvers.induction import backward_induction, initial_value
from cirl_mujoco.core.solvers.result import AlphaPolicy, SolveResult
from cirl_mujoco.errors import UnknownNameError, UserError

METHODS = ("naive", "generalized", "point-based")
HUMANS = ("rational", "boltzmann")
DEFAULT_BETA = 5.0
_OPTIONS = {
    "naive": {"max_actions": naive.DEFAULT_MAX_ACTIONS, "tol": DEFAULT_TOL},
    "generalized": {"tol": DEFAULT_TOL, "max_plans": generalized.DEFAULT_MAX_PLANS},
    "point-based": {"points": point_based.DEFAULT_POINTS, "seed": 0},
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
    human. horizon overrides the game's. opts by method: naive max_actions, tol; generalized tol,
    max_plans; point-based points (a count or a [P, |Θ|] array of beliefs), seed.
    """
    if method not in METHODS:
        raise UnknownNameError(f"unknown solver '{method}' (known: {', '.join(METHODS)})")
    if human not in HUMANS:
        raise UnknownNameError(f"unknown human model '{human}' (known: {', '.join(HUMANS)})")
    beta = _check_beta(human, beta)
    if human == "boltzmann" and method != "generalized":
        raise UserError(f"solver '{method}' supports human='rational' only; use 'generalized' for boltzmann")
    unknown = sorted(set(opts) - set(_OPTIONS[method]))
    if unknown:
        raise UserError(
            f"unknown option(s) for solver '{method}': {', '.join(unknown)} "
            f"(known: {', '.join(_OPTIONS[method])})"
        )
    options = {**_OPTIONS[method], **opts}
    if horizon is not None:
        if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
            raise UserError(f"horizon must be an integer ≥ 1, got {horizon!r}")
        game = dataclasses.replace(game, horizon=horizon)

    start = time.perf_counter()
    stats: dict = {}
    if method == "point-based":
        beliefs = point_based.belief_points(game, options["points"], int(options["seed"]))
        sets = backward_induction(game, point_based.PointBackup(game, beliefs))
        value = initial_value(game, sets[0])
        bound = full_information_bound(game)
        stats.update(belief_points=int(beliefs.shape[0]), upper_bound=bound, gap=bound - value)
    else:
        pruner = Pruner(options["tol"])
        if method == "naive":
            naive.check_size(game, int(options["max_actions"]))
            backup = partial(naive.naive_backup, game, pruner=pruner)
            stats["coordinator_actions"] = naive.coordinator_actions(game)
        elif human == "rational":
            backup = partial(generalized.rational_backup, game, pruner=pruner)
        else:
            backup = partial(
                generalized.boltzmann_backup,
                game,
                pruner=pruner,
                beta=beta,
                max_plans=int(options["max_plans"]),
            )
        sets = backward_induction(game, backup)
        value = initial_value(game, sets[0])
        stats["lp_calls"] = pruner.lp_calls
    sizes = [len(a) for layer in sets for a in layer.values()]
    stats.update(
        method=method,
        human=human,
        beta=beta,
        seconds=time.perf_counter() - start,
        state_steps=len(sizes),
        alpha_vectors=int(sum(sizes)),
        max_alpha_per_state=int(max(sizes)),
    )
    return SolveResult(value=value, policy=AlphaPolicy(game, sets), stats=stats)


def _check_beta(human: str, beta: float | None) -> float | None:
    if human == "rational":
        if beta is not None:
            raise UserError("beta applies to human='boltzmann' only")
        return None
    beta = DEFAULT_BETA if beta is None else beta
    if isinstance(beta, bool) or not isinstance(beta, (int, float)) or not math.isfinite(beta) or beta < 0:
        raise UserError(f"beta must be a finite number ≥ 0, got {beta!r}")
    return float(beta)
