"""What determinism checks leave out of a results JSON: when and how the run was started (the
envelope's volatile fields) and wall-clock figures. Everything else must be the same bits."""

from cirl_mujoco.results import VOLATILE_FIELDS

# The wall-clock figures a physical episode reports.
EPISODE_WALL_CLOCK = ("wall_seconds", "steps_per_second", "robot_steps_per_second", "logging_seconds")


def comparable(result: dict, wall_clock=("wall_seconds",)) -> dict:
    return {k: v for k, v in result.items() if k not in VOLATILE_FIELDS and k not in wall_clock}
