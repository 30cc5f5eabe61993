"""Low-level controllers: arm IK and joint tracking, the human-hand proxy's motion, suction grasp.

Arm: a target pinch-site position (pointing straight down) is turned into joint angles once per move
by mink (differential IK iterated to convergence on a scratch arm-only model, with joint limits as QP
constraints). The move itself is a minimum-jerk joint trajectory timed so that no joint exceeds a
fraction of the Jaco's velocity limits, tracked by dm_control's velocity actuators with
ctrl = qd_ref + kp (q_ref - q). Links are gravity-compensated in the model (body gravcomp), so the
servo only carries inertia and payload. Solving IK once per waypoint rather than every control tick
keeps the control loop to a few numpy operations, which is what lets physics run in long chunks.

Hand proxy: its mocap body follows a minimum-jerk Cartesian path at a configured peak speed.

Grasp: activating a weld equality with the bodies' current relative pose (see scene.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from cirl_mujoco.sim.scene import ARM_JOINTS, FINGER_JOINTS, Item, Scene, build_arm_model

_DOWN = np.array([0.0, 0.0, -1.0])
# Peak speed of a minimum-jerk profile relative to its average speed.
_MIN_JERK_PEAK = 1.875


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk phase and its time derivative (per unit of s) at normalised time s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray
    position_error: float
    axis_error: float
    iterations: int
    converged: bool


class ArmIK:
    """Pinch-site position with the tool axis pointing down, solved with mink on the arm-only model.

    The roll about the tool axis is left free and resolved by minimum joint motion from the start
    configuration, so consecutive solutions stay on one branch and joints do not spin.
    """

    def __init__(self, scene: Scene):
        cfg = scene.config["ik"]
        self.model = build_arm_model(scene.config)
        self.configuration = mink.Configuration(self.model)
        site = "jaco_arm/jaco_hand/pinchsite"
        self.position_task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.0)
        self.axis_task = mink.AxisAlignTask(site, "site", axis=(0.0, 0.0, 1.0), cost=1.0)
        self.axis_task.set_target(_DOWN)
        self.tasks = [self.position_task, self.axis_task]
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.site_id = self.model.site(site).id
        self.arm_adr = np.array(
            [self.model.jnt_qposadr[self.model.joint("jaco_arm/" + n).id] for n in ARM_JOINTS]
        )
        finger_adr = [
            self.model.jnt_qposadr[self.model.joint("jaco_arm/jaco_hand/" + n).id] for n in FINGER_JOINTS
        ]
        self.q_template = self.model.qpos0.copy()
        self.q_template[finger_adr] = scene.config["layout"]["finger_home"]
        self.max_iters = int(cfg["max_iters"])
        self.tolerance = float(cfg["tolerance"])
        self.damping = float(cfg["damping"])
        self.solver = cfg["solver"]

    def solve(self, q_start: np.ndarray, target: np.ndarray) -> IKResult:
        q = self.q_template.copy()
        q[self.arm_adr] = q_start
        self.configuration.update(q)
        self.position_task.set_target(mink.SE3.from_translation(np.asarray(target, dtype=float)))
        data = self.configuration.data
        for iteration in range(1, self.max_iters + 1):
            velocity = mink.solve_ik(
                self.configuration, self.tasks, 1.0, self.solver, damping=self.damping, limits=self.limits
            )
            self.configuration.integrate_inplace(velocity, 1.0)
            pos_err = float(np.linalg.norm(data.site_xpos[self.site_id] - target))
            axis_err = float(np.linalg.norm(data.site_xmat[self.site_id].reshape(3, 3)[:, 2] - _DOWN))
            if pos_err < self.tolerance and axis_err < 10 * self.tolerance:
                return IKResult(data.qpos[self.arm_adr].copy(), pos_err, axis_err, iteration, True)
        return IKResult(data.qpos[self.arm_adr].copy(), pos_err, axis_err, self.max_iters, False)


class JointTrajectory:
    """Minimum-jerk joint path q0 -> q1, timed so every joint stays within its speed limit."""

    def __init__(self, q0: np.ndarray, q1: np.ndarray, vmax: np.ndarray, min_time: float):
        self.q0, self.dq = q0.copy(), q1 - q0
        self.duration = max(min_time, float(np.max(_MIN_JERK_PEAK * np.abs(self.dq) / vmax)))

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        phase, rate = min_jerk(t / self.duration)
        return self.q0 + phase * self.dq, rate / self.duration * self.dq


class ArmController:
    """Joint-space tracking on the Jaco's velocity actuators; fingers held at their home opening."""

    def __init__(self, scene: Scene):
        self.scene = scene
        cfg = scene.config["arm"]
        self.kp = float(cfg["kp"])
        limits = scene.model.actuator_ctrlrange[scene.arm_actuators, 1]
        self.vmax = float(cfg["speed_fraction"]) * limits
        self.min_time = float(cfg["min_move_time"])
        self.finger_target = float(scene.config["layout"]["finger_home"])
        self.ik = ArmIK(scene)
        self.trajectory: JointTrajectory | None = None
        self.t0 = 0.0

    def move_to_joints(self, q_goal: np.ndarray, t_now: float) -> float:
        """Start a move from the present joint angles; returns its duration."""
        self.trajectory = JointTrajectory(self.scene.arm_q(), q_goal, self.vmax, self.min_time)
        self.t0 = t_now
        return self.trajectory.duration

    def hold(self) -> None:
        """Track the present joint angles (used before any move and after a failure)."""
        q = self.scene.arm_q()
        self.trajectory = JointTrajectory(q, q, self.vmax, self.min_time)

    def apply(self, t_now: float) -> None:
        scene, d = self.scene, self.scene.data
        q_ref, qd_ref = self.trajectory.at(t_now - self.t0)
        d.ctrl[scene.arm_actuators] = qd_ref + self.kp * (q_ref - d.qpos[scene.arm_qpos_adr])
        d.ctrl[scene.finger_actuators] = self.kp * (self.finger_target - d.qpos[scene.finger_qpos_adr])


class HandController:
    """Minimum-jerk Cartesian motion of the human-hand mocap body at a configured peak speed.

    In a scene without a hand proxy (scene.has_hand false) it is inert: apply() does nothing and
    move_to() is refused.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        self.speed = float(scene.config["hand"]["speed"])
        self.min_time = float(scene.config["hand"]["min_move_time"])
        self.p0 = scene.hand_pos() if scene.has_hand else np.zeros(3)
        self.dp = np.zeros(3)
        self.duration = self.min_time
        self.t0 = 0.0

    def move_to(self, target: np.ndarray, t_now: float) -> float:
        self.p0 = self.scene.hand_pos()
        self.dp = np.asarray(target, dtype=float) - self.p0
        self.duration = max(self.min_time, _MIN_JERK_PEAK * float(np.linalg.norm(self.dp)) / self.speed)
        self.t0 = t_now
        return self.duration

    def stop(self, t_now: float) -> None:
        """Hold the hand where it is (no-op without a hand proxy)."""
        if self.scene.has_hand:
            self.move_to(self.scene.hand_pos(), t_now)

    def apply(self, t_now: float) -> None:
        if not self.scene.has_hand:
            return
        phase, _ = min_jerk((t_now - self.t0) / self.duration)
        self.scene.data.mocap_pos[self.scene.hand_mocap_id] = self.p0 + phase * self.dp


def attach(scene: Scene, carrier: str, item: Item) -> None:
    """Activate the (carrier, item) weld at the bodies' present relative pose.

    Weld data layout: anchor (3, in body2's frame), relative position of body2 in body1's frame (3),
    relative orientation body1 -> body2 (4), torque scale (1). Anchor zero: the item's origin is held.
    The relative pose is model data, so this writes it into model.eq_data; every attach rewrites all
    of it, so reusing a scene stays deterministic.
    """
    m, d = scene.model, scene.data
    eq = scene.welds[(carrier, item.name)]
    b1, b2 = scene.carrier_body[carrier], item.body_id
    rel_pos = d.xmat[b1].reshape(3, 3).T @ (d.xpos[b2] - d.xpos[b1])
    inv_q1, rel_quat = np.zeros(4), np.zeros(4)
    mujoco.mju_negQuat(inv_q1, d.xquat[b1])
    mujoco.mju_mulQuat(rel_quat, inv_q1, d.xquat[b2])
    m.eq_data[eq, 0:3] = 0.0
    m.eq_data[eq, 3:6] = rel_pos
    m.eq_data[eq, 6:10] = rel_quat
    m.eq_data[eq, 10] = 1.0
    d.eq_active[eq] = 1


def release(scene: Scene, carrier: str, item: Item) -> None:
    scene.data.eq_active[scene.welds[(carrier, item.name)]] = 0


def carry_offset(scene: Scene, carrier: str, item: Item) -> float:
    """How far the carried item's origin is from where its weld holds it (0 when the weld holds)."""
    d = scene.data
    eq = scene.welds[(carrier, item.name)]
    b1 = scene.carrier_body[carrier]
    held = d.xpos[b1] + d.xmat[b1].reshape(3, 3) @ scene.model.eq_data[eq, 3:6]
    return float(np.linalg.norm(d.xpos[item.body_id] - held))
