"""Solvers for finite CIRL games and for the MDPs derived from them."""

from cirl_mujoco.core.solvers.pomdp import solve

__all__ = ["solve"]
