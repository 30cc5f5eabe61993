"""When a body is at rest: how far it moved and turned over a window, against two thresholds.

One rule, used by the executor's settle and by the read-back alike: a body rests when, over
`readback.rest_window` seconds (at least 0.1 s), its origin moved less than `rest_speed` × window
and it turned less than `rest_angular_speed` × window. Why displacement, not a sampled velocity: a
velocity read every control update (20 ms) aliases with contact vibration at that period (a board
resting tilted on another one read a constant 0.039 rad/s while it moved 0.047 mm in 3 s), and a
body that just began to tip reads almost zero. Why two thresholds: metres and radians are different
units; one speed limit for both judged rad/s against m/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

MIN_WINDOW = 0.1


@dataclass(frozen=True)
class Poses:
    """World positions (n, 3) and orientations (n, 4, MuJoCo w-x-y-z) of some bodies at a time (s)."""

    time: float
    pos: np.ndarray
    quat: np.ndarray

    @classmethod
    def of(cls, data: mujoco.MjData, bodies: np.ndarray) -> Poses:
        return cls(float(data.time), data.xpos[bodies].copy(), data.xquat[bodies].copy())


def rates(before: Poses, after: Poses) -> tuple[np.ndarray, np.ndarray]:
    """Mean linear (m/s) and angular (rad/s) speed of each body between two Poses: the distance its
    origin moved and the angle of its relative rotation, over the time between them."""
    span = after.time - before.time
    if span <= 0:
        raise ValueError(f"rates need a later pose, got a span of {span} s")
    moved = np.linalg.norm(after.pos - before.pos, axis=1)
    w1, v1 = before.quat[:, 0], before.quat[:, 1:]
    w2, v2 = after.quat[:, 0], after.quat[:, 1:]
    # The relative rotation conj(q1) q2; its angle is 2 atan2(|vector part|, |scalar part|), exact
    # at small angles where arccos of the scalar part is not.
    w = w1 * w2 + np.sum(v1 * v2, axis=1)
    vec = w1[:, None] * v2 - w2[:, None] * v1 - np.cross(v1, v2)
    turned = 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(w))
    return moved / span, turned / span


@dataclass(frozen=True)
class RestRule:
    """The thresholds (from the scene config's `readback` table) and the window."""

    linear: float
    angular: float
    window: float

    @classmethod
    def of(cls, config: dict) -> RestRule:
        cfg = config["readback"]
        return cls(float(cfg["rest_speed"]), float(cfg["rest_angular_speed"]), float(cfg["rest_window"]))

    def resting(self, before: Poses, after: Poses) -> np.ndarray:
        """Per body, whether it rested between the two poses (bool (n,))."""
        linear, angular = rates(before, after)
        return (linear < self.linear) & (angular < self.angular)

    def describe(self, before: Poses, after: Poses, index: int) -> str:
        linear, angular = rates(before, after)
        return f"{linear[index]:.4f} m/s, {angular[index]:.4f} rad/s over {after.time - before.time:.2f} s"

    def worst(self, before: Poses, after: Poses) -> int:
        """The body farthest over its thresholds (largest of linear / limit and angular / limit)."""
        linear, angular = rates(before, after)
        return int(np.argmax(np.maximum(linear / self.linear, angular / self.angular)))


def watch(model: mujoco.MjModel, data: mujoco.MjData, bodies: np.ndarray, rule: RestRule,
          scratch: mujoco.MjData | None = None) -> tuple[Poses, Poses]:
    """The poses of `bodies` now and after `rule.window` more seconds of physics, simulated on a copy
    of the state (controls, mocap and attachments held as they are; bodies asleep stay asleep): what
    an observer who watched for the window would have seen. The simulation itself is not touched."""
    copy = scratch if scratch is not None else mujoco.MjData(model)
    mujoco.mj_copyData(copy, model, data)
    before = Poses.of(copy, bodies)
    mujoco.mj_step(model, copy, nstep=max(1, int(np.ceil(rule.window / model.opt.timestep - 1e-9))))
    return before, Poses.of(copy, bodies)
