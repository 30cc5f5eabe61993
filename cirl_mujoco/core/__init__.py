"""Game theory only: CIRL games, beliefs, human models, solvers. Never imports mujoco or rerun."""

from cirl_mujoco.core.belief import Belief, ImpossibleObservationError
from cirl_mujoco.core.game import CIRLGame, GameSpecError

__all__ = ["Belief", "CIRLGame", "GameSpecError", "ImpossibleObservationError"]
