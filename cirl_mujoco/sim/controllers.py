"""Low-level controllers: the Jaco's Cartesian motion and fingers, the human-hand proxy, placement IK.

Arm (`CartesianArm`): every end-effector move is a straight Cartesian segment of the pinch site,
timed by a minimum-jerk profile, with the tool axis pointing down and its yaw interpolated from the
start to the goal. It is tracked by differential IK at the control rate: each update computes the
pinch site's 6x6 Jacobian on the scene's own model (mj_jacSite), forms the twist
  v = ṗ_ref + k_p (p_ref − p),  ω = ψ̇_ref ẑ + k_o e(R_ref, R)
and writes the damped-least-squares joint velocities q̇ = Jᵀ (J Jᵀ + λ I)⁻¹ (v, ω) into the Jaco's
velocity actuators (kv 500), scaled down as a whole when a joint would exceed its velocity limit so
the direction of motion is kept. This is the measured recipe of docs/physics.md: it holds the tool
point within a millimetre or two of the segment, and costs a few numpy operations per update, so
physics still runs in long chunks between updates. The arm's links are gravity-compensated in the
model, so the servos carry only inertia and payload.

Fingers (`Fingers`): the three finger velocity actuators get one command: close (+) or open (−).
The actuators' force limit is what grips.

Hand proxy (`HandProxy`): its mocap body follows a minimum-jerk Cartesian path at a set peak speed.

Placement IK (`PlacementIK`): mink on an arm-only copy of the Jaco, for putting the arm at a point
at once (the start of a goal-reaching phase), never for motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from cirl_mujoco.sim.scene import ARM_JOINTS, FINGER_JOINTS, HAND_PREFIX, Scene, build_arm_model

_DOWN = np.array([0.0, 0.0, -1.0])
# Peak speed of a minimum-jerk profile relative to its average speed.
MIN_JERK_PEAK = 1.875


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk phase and its time derivative (per unit of s) at normalised time s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


def wrap_angle(angle: float) -> float:
    """`angle` in (−π, π]."""
    return float(np.angle(np.exp(1j * angle)))


def grasp_yaw(item_yaw: float, preferred: float) -> float:
    """Of the tool yaws that align the fingers with a square item's faces (the item's yaw plus a
    multiple of 90 degrees), the one nearest to `preferred`."""
    candidates = item_yaw + np.arange(-4, 5) * (np.pi / 2)
    return float(candidates[np.argmin(np.abs(np.angle(np.exp(1j * (candidates - preferred)))))])


def tool_rotation(yaw: float) -> np.ndarray:
    """The pinch-site orientation with its z axis pointing down and its x axis at `yaw` about world z
    (the fingers close along the site's x axis)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])


def _orientation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Small-angle rotation vector taking `current` to `target` (both 3x3, columns are axes): the
    axial part of target · currentᵀ, which equals ½ Σ_i current_i × target_i."""
    e = target @ current.T
    return 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])


@dataclass
class Segment:
    """A straight tool-point segment p0 -> p1 with yaw ψ0 -> ψ1, starting at t0, lasting `duration`."""

    p0: np.ndarray
    p1: np.ndarray
    yaw0: float
    yaw1: float
    t0: float
    duration: float

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(position, velocity, yaw, yaw rate) of the reference at time t."""
        phase, rate = min_jerk((t - self.t0) / self.duration)
        rate /= self.duration
        return (
            self.p0 + phase * (self.p1 - self.p0),
            rate * (self.p1 - self.p0),
            self.yaw0 + phase * (self.yaw1 - self.yaw0),
            rate * (self.yaw1 - self.yaw0),
        )

    def deviation(self, point: np.ndarray) -> float:
        """Distance of `point` from the segment (the straight line between p0 and p1, clamped)."""
        axis = self.p1 - self.p0
        length2 = float(axis @ axis)
        u = 0.0 if length2 < 1e-18 else min(1.0, max(0.0, float((point - self.p0) @ axis) / length2))
        return float(np.linalg.norm(point - (self.p0 + u * axis)))


class CartesianArm:
    """Straight-segment Cartesian control of the pinch site (see the module docstring)."""

    def __init__(self, scene: Scene):
        self.scene = scene
        cfg = scene.config["arm"]
        self.position_gain = float(cfg["position_gain"])
        self.orientation_gain = float(cfg["orientation_gain"])
        self.damping = float(cfg["damping"])
        self.min_time = float(cfg["min_move_time"])
        self.limits = scene.model.actuator_ctrlrange[scene.arm_actuators, 1].copy()
        self._jac = np.zeros((6, scene.model.nv))
        self._eye = self.damping * np.eye(6)
        self.segment: Segment | None = None
        self.max_deviation = 0.0  # of the tool point from the present segment

    def move_to(self, target: np.ndarray, yaw: float | None, speed: float, t_now: float) -> float:
        """Start a straight segment from the present tool pose to `target` (m) at peak `speed` (m/s),
        turning to `yaw` (rad; None keeps the present yaw) by the shortest way; returns its duration."""
        p0 = self.scene.ee_pos()
        yaw0 = self.scene.ee_yaw()
        yaw1 = yaw0 if yaw is None else yaw0 + wrap_angle(yaw - yaw0)
        target = np.asarray(target, dtype=float)
        duration = max(self.min_time, MIN_JERK_PEAK * float(np.linalg.norm(target - p0)) / speed)
        self.segment = Segment(p0, target, yaw0, yaw1, t_now, duration)
        self.max_deviation = 0.0
        return duration

    def hold(self, t_now: float) -> None:
        """Hold the present tool pose (before any move and after a failure)."""
        p = self.scene.ee_pos()
        yaw = self.scene.ee_yaw()
        self.segment = Segment(p, p, yaw, yaw, t_now, self.min_time)
        self.max_deviation = 0.0

    def apply(self, t_now: float) -> None:
        scene, m, d = self.scene, self.scene.model, self.scene.data
        p_ref, v_ref, yaw_ref, yaw_rate = self.segment.reference(t_now)
        site = scene.ee_site_id
        position = d.site_xpos[site]
        self.max_deviation = max(self.max_deviation, self.segment.deviation(position))
        mujoco.mj_jacSite(m, d, self._jac[:3], self._jac[3:], site)
        jacobian = self._jac[:, scene.arm_dof_adr]
        twist = np.empty(6)
        twist[:3] = v_ref + self.position_gain * (p_ref - position)
        twist[3:] = self.orientation_gain * _orientation_error(
            d.site_xmat[site].reshape(3, 3), tool_rotation(yaw_ref)
        )
        twist[5] += yaw_rate
        qd = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + self._eye, twist)
        excess = float(np.max(np.abs(qd) / self.limits))
        d.ctrl[scene.arm_actuators] = qd / excess if excess > 1.0 else qd


class Fingers:
    """Commands for the Jaco's three finger velocity servos: move (all at one velocity, positive
    closes) or grip.

    Closed at full force, finger 1 pushes with one unit of torque against fingers 2 and 3 (two
    units when both touch, one when finger 2 is at its limit), and a torque balance has no restoring
    force: the item creeps sideways until it slips out (docs/physics.md). `grip()` instead squeezes
    every finger a fixed angle past where it closed, as a spring: ctrl = k (q_grip − q), a torque
    kv·k·(q_grip − q). A finger pushed back squeezes harder, so the grip centres itself whichever
    fingers touch.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        cfg = scene.config["fingers"]
        self.squeeze = float(cfg["squeeze"])
        self.squeeze_gain = float(cfg["squeeze_gain"])
        self.velocity = np.zeros(3)
        self.grip_target: np.ndarray | None = None

    def set(self, velocity: float) -> None:
        """The same velocity command for all three fingers (closing or opening)."""
        self.velocity = np.full(3, float(velocity))
        self.grip_target = None

    def grip(self) -> None:
        """Hold what the fingers closed on: squeeze each `squeeze` rad past its present angle."""
        self.grip_target = self.scene.data.qpos[self.scene.finger_qpos_adr] + self.squeeze

    @property
    def closing(self) -> bool:
        return self.grip_target is not None or bool(np.any(self.velocity > 0))

    def apply(self) -> None:
        d, scene = self.scene.data, self.scene
        if self.grip_target is None:
            d.ctrl[scene.finger_actuators] = self.velocity
        else:
            d.ctrl[scene.finger_actuators] = self.squeeze_gain * (self.grip_target - d.qpos[scene.finger_qpos_adr])

    def speed(self) -> float:
        return float(np.max(np.abs(self.scene.data.qvel[self.scene.finger_dof_adr])))


class HandProxy:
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
        self.duration = max(self.min_time, MIN_JERK_PEAK * float(np.linalg.norm(self.dp)) / self.speed)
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


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray
    position_error: float
    axis_error: float
    iterations: int
    converged: bool


class PlacementIK:
    """Joint angles that put the pinch site at a point with the tool axis down, solved with mink on
    the arm-only model (the yaw left free and resolved by least joint motion from the start)."""

    def __init__(self, scene: Scene):
        cfg = scene.config["ik"]
        self.model = build_arm_model(scene.config)
        self.configuration = mink.Configuration(self.model)
        site = HAND_PREFIX + "pinchsite"
        self.position_task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.0)
        self.axis_task = mink.AxisAlignTask(site, "site", axis=(0.0, 0.0, 1.0), cost=1.0)
        self.axis_task.set_target(_DOWN)
        self.tasks = [self.position_task, self.axis_task]
        self.limits = [mink.ConfigurationLimit(self.model)]
        self.site_id = self.model.site(site).id
        self.arm_adr = np.array([self.model.jnt_qposadr[self.model.joint("jaco_arm/" + n).id] for n in ARM_JOINTS])
        finger_adr = [self.model.jnt_qposadr[self.model.joint(HAND_PREFIX + n).id] for n in FINGER_JOINTS]
        self.q_template = self.model.qpos0.copy()
        self.q_template[finger_adr] = scene.config["fingers"]["home"]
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
