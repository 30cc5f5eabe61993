"""cirl-mujoco: Cooperative Inverse Reinforcement Learning tasks played out in MuJoCo physics.

`load(name, seed=...)` builds a benchmark task from its spec in tasks/; the task carries its
abstract CIRL game (`.game`) and, built on first use, its physical scene and episode runner.
`make(name, human=..., physics=..., seed=...)` gives the robot's view of a task as a dm_env
environment (importing the package also registers every such task with Gymnasium as
`cirl_mujoco/<Task>-v<N>`).
"""

import os

# Set before any submodule is imported: results.py stamps it into every results JSON.
__version__ = "0.1.0"

# Rendering is headless (EGL) unless the user chose otherwise or a display exists; it must be set
# before mujoco is first imported, which no module of this package does at import.
if "DISPLAY" not in os.environ:
    os.environ.setdefault("MUJOCO_GL", "egl")

from cirl_mujoco.domains.registry import load  # noqa: E402
from cirl_mujoco.envs import make  # noqa: E402

__all__ = ["load", "make"]
