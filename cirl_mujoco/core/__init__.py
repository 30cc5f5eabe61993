"""Game theory only: CIRL games, beliefs, human models, solvers. Never imports mujoco or rerun."""

from cirl_mujoco.core.belief import Belief, ImpossibleObservationError
from cirl_mujoco.core.game import CIRLGame, GameSpecError
from cirl_mujoco.core.solvers import solve

__all__ = ["Belief", "CIRLGame", "GameSpecError", "ImpossibleObservationError", "solve"]
