"""cirl-mujoco: Cooperative Inverse Reinforcement Learning tasks played out in MuJoCo physics.

`load(name, seed=...)` builds a benchmark task from its spec in tasks/; the task carries its
abstract CIRL game (`.game`) and, built on first use, its physical scene and episode runner.
"""

from cirl_mujoco.domains.registry import load

__all__ = ["load"]
__version__ = "0.1.0"
