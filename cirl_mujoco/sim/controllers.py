"""Low-level controllers: the Jaco's Cartesian motion and fingers, the human-hand proxy, placement IK.

Arm (`CartesianArm`): every end-effector move is a straight Cartesian segment of the pinch site,
timed by a minimum-jerk profile, with the tool axis pointing down and its yaw interpolated from the
start to the goal. It is tracked by differential IK at the control rate: each update computes the
pinch site's 6x6 Jacobian on the scene's own model (mj_jacSite), forms the twist
  v = ṗ_ref + k_p (p_ref − p),  ω = ψ̇_ref ẑ + k_o e(R_ref, R)
and writes the damped-least-squares joint velocities q̇ = Jᵀ (J Jᵀ + λ I)⁻¹ (v, ω) into the Jaco's
velocity actuators (kv 500), scaled down as a whole when a joint would exceed its velocity limit so
the direction of motion is kept. This is the measured recipe of docs/physics.md: it holds the tool
point within a millimetre or two of the segment, and runs compiled (sim/arm_law.py), a few
microseconds an update, so physics still runs in long chunks between updates. The arm's links are
gravity-compensated in the model, so the servos carry only inertia and payload. With
`scene.controller = "osc"` the same segments are tracked by operational-space torques instead
(sim/osc.py).

A side grasp (sim/side_grasp.py) needs the tool tilted, and turning the tool along a Cartesian path
drives the Jaco's wrist through its singularity, where differential IK stalls (docs/physics.md §7).
So the arm also moves in joint space (`move_joints`: a minimum-jerk path from the present joint
angles to IK-solved ones, ctrl = q̇_ref + k (q_ref − q)), and a Cartesian segment can hold a fixed
tool orientation (`move_to(..., rotation=R)`) instead of pointing down. A joint move swaps its
own per-update function in on the instance (`apply`) only while it runs; a held orientation is a
flag and a matrix the compiled law reads.

Fingers (`Fingers`): the three finger velocity actuators get one command: close (+) or open (−).
The actuators' force limit is what grips.

Hand proxy (`HandProxy`): its mocap body follows a minimum-jerk Cartesian path at a set peak speed.

Placement IK (`PlacementIK`): mink on an arm-only copy of the Jaco, for putting the arm at a point
at once (the start of a goal-reaching phase), and for planning a side grasp's joint goals and
checking its chains (sim/side_grasp.py); it never runs in the control loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.scene import ARM_JOINTS, FINGER_JOINTS, HAND_PREFIX, Scene, build_arm_model

_DOWN = np.array([0.0, 0.0, -1.0])
# Peak speed of a minimum-jerk profile relative to its average speed.
MIN_JERK_PEAK = 1.875


def _law():
    """sim/arm_law.py, imported on first use: importing numba costs about 0.4 s, which runs that move
    the arm pay and abstract ones, importing the scene modules for their plan types, do not."""
    from cirl_mujoco.sim import arm_law

    return arm_law


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk phase and its rate at normalised time s (arm_law.min_jerk: one formula for the
    arm's segments, its joint moves and the hand proxy)."""
    return _law().min_jerk(s)


def min_jerk_second_derivative(t: float, t0: float, duration: float) -> float | None:
    """The second time derivative of a minimum-jerk phase started at t0 and lasting `duration`, at
    time t (per s²); None before and after the move, where the acceleration is zero."""
    s = (t - t0) / duration
    if not 0.0 < s < 1.0:
        return None
    return 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (duration * duration)


def min_jerk_acceleration(segment: Segment, t: float) -> tuple[float, float, float]:
    """The reference acceleration (m/s²) of `segment` at time t (zero before and after it)."""
    scale = min_jerk_second_derivative(t, segment.t0, segment.duration)
    if scale is None:
        return 0.0, 0.0, 0.0
    ax, ay, az = segment.packed[3:6].tolist()
    return scale * ax, scale * ay, scale * az


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """A slice selecting the same entries as the index array `indices` where they are consecutive
    (indexing by it gives a view, not a copy), else `indices` itself."""
    first = int(indices[0])
    if np.array_equal(indices, np.arange(first, first + len(indices))):
        return slice(first, first + len(indices))
    return indices


def distance(a, b) -> float:
    """Euclidean distance of two 3-sequences of floats, as np.linalg.norm(a - b) computes it: the
    squares summed in order, then the root (math.dist rounds differently)."""
    dx, dy, dz = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


def wrap_angle(angle: float) -> float:
    """`angle` in (−π, π]."""
    return float(np.angle(np.exp(1j * angle)))


def tool_rotation(yaw: float, tilt: float) -> np.ndarray:
    """The tool orientation (columns: the pinch site's x, y, z axes in the world) at `yaw` and
    `tilt`: Rz(yaw) · diag(1, −1, −1) · Rx(tilt). At tilt 0 the tool points down with its x axis (the
    fingers' closing direction) at `yaw`; tilting turns it about that x axis, which stays horizontal,
    so the approach axis (site z) points at heading yaw + π/2, `tilt` from straight down."""
    c, s, ct, st = math.cos(yaw), math.sin(yaw), math.cos(tilt), math.sin(tilt)
    return np.array([[c, s * ct, -s * st], [s, -c * ct, c * st], [0.0, -st, -ct]])


def grasp_yaw(item_yaw: float, preferred: float) -> float:
    """Of the tool yaws that align the fingers with a square item's faces (the item's yaw plus a
    multiple of 90 degrees), the one nearest to `preferred`."""
    candidates = item_yaw + np.arange(-4, 5) * (np.pi / 2)
    return float(candidates[np.argmin(np.abs(np.angle(np.exp(1j * (candidates - preferred)))))])


@dataclass
class Segment:
    """A straight tool-point segment p0 -> p1 with yaw ψ0 -> ψ1, starting at t0, lasting `duration`;
    `packed` is its layout for the compiled control law (sim/arm_law.py), which computes its
    reference and the tool point's deviation from it."""

    p0: np.ndarray
    p1: np.ndarray
    yaw0: float
    yaw1: float
    t0: float
    duration: float

    def __post_init__(self):
        start = [float(v) for v in self.p0]
        axis = [float(b) - a for a, b in zip(start, self.p1, strict=True)]
        self.packed = _law().pack_segment(start, axis, float(self.yaw0), float(self.yaw1) - float(self.yaw0),
                                           float(self.t0), float(self.duration))

    def reference(self, t: float) -> tuple[tuple[float, float, float], tuple[float, float, float], float, float]:
        """(position, velocity, yaw, yaw rate) of the reference at time t."""
        rx, ry, rz, vx, vy, vz, yaw, yaw_rate = _law().reference(self.packed, t)
        return (rx, ry, rz), (vx, vy, vz), yaw, yaw_rate

    def deviation(self, point) -> float:
        """Distance of `point` from the segment (the straight line between p0 and p1, clamped)."""
        return _law().deviation(self.packed, float(point[0]), float(point[1]), float(point[2]))


class CartesianArm:
    """Straight-segment Cartesian control of the pinch site (see the module docstring).

    apply() runs at every control update: mj_jacSite on the scene's model, then the compiled law
    (sim/arm_law.py) reads the site through views of mjData made once and writes the arm's
    actuators through a view of mjData.ctrl."""

    def __init__(self, scene: Scene):
        self.scene = scene
        cfg = scene.config["arm"]
        self.position_gain = float(cfg["position_gain"])
        self.orientation_gain = float(cfg["orientation_gain"])
        self.damping = float(cfg["damping"])
        self.min_time = float(cfg["min_move_time"])
        self.limits = scene.model.actuator_ctrlrange[scene.arm_actuators, 1].copy()
        self._gains = np.array([self.position_gain, self.orientation_gain, self.damping])
        self._track, self._orientation = _law().track_segment, _law().orientation_error
        self._jac = np.zeros((6, scene.model.nv))
        self._jacp, self._jacr = self._jac[:3], self._jac[3:]
        d, site = scene.data, scene.ee_site_id
        self._site_pos, self._site_mat = d.site_xpos[site], d.site_xmat[site]
        self._ctrl = d.ctrl
        # What apply() touches, bound once.
        self._model, self._data, self._site_id = scene.model, d, site
        self._arm_columns = np.ascontiguousarray(scene.arm_dof_adr, dtype=np.int64)
        arm_ctrl = _as_slice(scene.arm_actuators)
        if not isinstance(arm_ctrl, slice):
            raise ValueError("the arm's actuators must be consecutive: the control law writes them through a view")
        self._arm_ctrl = arm_ctrl
        self._arm_ctrl_view = d.ctrl[arm_ctrl]
        self.segment: Segment | None = None
        self.max_deviation = 0.0  # of the tool point from the present segment
        # A fixed tool orientation held instead of pointing down (a side grasp's; None: down).
        self.rotation: np.ndarray | None = None
        self._no_rotation = np.eye(3)  # what the compiled law is passed while pointing down (it reads none)
        self._joints: tuple[np.ndarray, np.ndarray, float, float] | None = None  # a joint-space move

    def move_to(self, target: np.ndarray, yaw: float | None, speed: float, t_now: float,
                rotation: np.ndarray | None = None) -> float:
        """Start a straight segment from the present tool pose to `target` (m) at peak `speed` (m/s),
        turning to `yaw` (rad; None keeps the present yaw) by the shortest way; returns its duration.
        With `rotation` (3x3, the site's axes as columns) the tool holds that orientation instead,
        which must be the present one (reached by move_joints): no segment turns a tilted tool."""
        self._set_rotation(rotation)
        p0 = self.scene.ee_pos()
        yaw0 = self.scene.ee_yaw()
        yaw1 = yaw0 if yaw is None or rotation is not None else yaw0 + wrap_angle(yaw - yaw0)
        target = np.asarray(target, dtype=float)
        duration = max(self.min_time, MIN_JERK_PEAK * float(np.linalg.norm(target - p0)) / speed)
        self.segment = Segment(p0, target, yaw0, yaw1, t_now, duration)
        self.max_deviation = 0.0
        return duration

    def hold(self, t_now: float) -> None:
        """Hold the present tool pose (before any move and after a failure), in the orientation the
        arm holds now (down, or a side grasp's fixed one)."""
        self._set_rotation(self.rotation)
        p = self.scene.ee_pos()
        yaw = self.scene.ee_yaw()
        self.segment = Segment(p, p, yaw, yaw, t_now, self.min_time)
        self.max_deviation = 0.0

    @property
    def joint_moving(self) -> bool:
        """Whether a joint-space move is what the arm tracks now."""
        return self._joints is not None

    def joint_speed_limits(self) -> np.ndarray:
        """The arm joints' velocity limits (rad/s): the velocity servos' ctrl range."""
        return self.limits

    def move_joints(self, q_goal: np.ndarray, t_now: float, speed: float,
                    rotation: np.ndarray | None) -> float:
        """Start a minimum-jerk joint-space move from the present arm joint angles to `q_goal`, no
        joint faster than `speed` times its velocity limit; returns its duration. `rotation` is the
        tool orientation at `q_goal` (None: down), held by the Cartesian moves after it."""
        q0 = self.scene.data.qpos[self.scene.arm_qpos_adr].copy()
        dq = np.asarray(q_goal, dtype=float) - q0
        limits = speed * self.joint_speed_limits()
        duration = max(self.min_time, MIN_JERK_PEAK * float(np.max(np.abs(dq) / limits)))
        self._joints = (q0, dq, t_now, duration)
        self.rotation = None if rotation is None else np.array(rotation, dtype=float)
        self.segment = None
        self.apply = self._apply_joints  # on the instance, until the next Cartesian move (_set_rotation)
        return duration

    def _set_rotation(self, rotation: np.ndarray | None) -> None:
        """Back to Cartesian tracking (the class's apply), pointing down or holding `rotation`."""
        self.__dict__.pop("apply", None)
        self._joints = None
        self.rotation = None if rotation is None else np.array(rotation, dtype=float)

    def joint_reference(self, t_now: float) -> tuple[np.ndarray, np.ndarray]:
        """(q_ref, q̇_ref) of the joint-space move at time t_now."""
        q0, dq, t0, duration = self._joints
        phase, rate = min_jerk((t_now - t0) / duration)
        return q0 + phase * dq, (rate / duration) * dq

    def _apply_joints(self, t_now: float) -> None:
        """A joint-space move's control update: the velocity servos get q̇_ref + k_p (q_ref − q),
        scaled down as a whole where a joint would exceed its limit."""
        q_ref, qd_ref = self.joint_reference(t_now)
        qd = qd_ref + self.position_gain * (q_ref - self._data.qpos[self.scene.arm_qpos_adr])
        excess = float(np.max(np.abs(qd) / self.limits))
        self._ctrl[self._arm_ctrl] = qd / excess if excess > 1.0 else qd

    def apply(self, t_now: float) -> None:
        mujoco.mj_jacSite(self._model, self._data, self._jacp, self._jacr, self._site_id)
        rotation = self.rotation
        hold = rotation is not None
        deviation = self._track(t_now, self.segment.packed, self._gains, hold,
                                rotation if hold else self._no_rotation, self._site_pos, self._site_mat,
                                self._jac, self._arm_columns, self.limits, self._arm_ctrl_view)
        if deviation > self.max_deviation:
            self.max_deviation = deviation

    def _orientation_error(self, yaw: float) -> tuple[float, float, float]:
        """Small-angle rotation vector taking the pinch site's orientation to the tool orientation:
        the fixed `rotation` where one is held, else pointing down with the fingers' closing axis
        (site x) at `yaw` (arm_law.orientation_error)."""
        rotation = self.rotation
        hold = rotation is not None
        return self._orientation(yaw, hold, rotation if hold else self._no_rotation, self._site_mat)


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
        d = scene.data
        self._ctrl, self._qpos, self._qvel = d.ctrl, d.qpos, d.qvel

    def set(self, velocity: float) -> None:
        """The same velocity command for all three fingers (closing or opening)."""
        self.velocity = np.full(3, float(velocity))
        self.grip_target = None

    def grip(self) -> None:
        """Hold what the fingers closed on: squeeze each `squeeze` rad past its present angle."""
        self.grip_target = self.scene.data.qpos[self.scene.finger_qpos_adr] + self.squeeze
        self._grip = self.grip_target.tolist()

    @property
    def closing(self) -> bool:
        return self.grip_target is not None or bool(np.any(self.velocity > 0))

    def apply(self) -> None:
        scene = self.scene
        if self.grip_target is None:
            self._ctrl[scene.finger_actuators] = self.velocity
        else:
            k, angles = self.squeeze_gain, self._qpos[scene.finger_qpos_adr].tolist()
            self._ctrl[scene.finger_actuators] = [k * (g - q) for g, q in zip(self._grip, angles, strict=True)]

    def speed(self) -> float:
        """The fastest finger's speed (rad/s)."""
        return max(map(abs, self._qvel[self.scene.finger_dof_adr].tolist()))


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
        self._end = (self.p0 + 1.0 * self.dp).tolist()
        self._mocap = scene.data.mocap_pos[scene.hand_mocap_id] if scene.has_hand else None

    def move_to(self, target: np.ndarray, t_now: float) -> float:
        self.p0 = self.scene.hand_pos()
        self.dp = np.asarray(target, dtype=float) - self.p0
        self.duration = max(self.min_time, MIN_JERK_PEAK * float(np.linalg.norm(self.dp)) / self.speed)
        self.t0 = t_now
        self._end = (self.p0 + 1.0 * self.dp).tolist()
        return self.duration

    def stop(self, t_now: float) -> None:
        """Hold the hand where it is (no-op without a hand proxy)."""
        if self.scene.has_hand:
            self.move_to(self.scene.hand_pos(), t_now)

    def apply(self, t_now: float) -> None:
        if self._mocap is None:
            return
        if t_now - self.t0 >= self.duration:
            # The move is over (phase 1): the end point, written only where the mocap is elsewhere.
            if self._mocap.tolist() != self._end:
                self._mocap[:] = self._end
            return
        phase, _ = min_jerk((t_now - self.t0) / self.duration)
        self._mocap[:] = self.p0 + phase * self.dp


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray
    position_error: float
    axis_error: float
    iterations: int
    converged: bool


class PlacementIK:
    """Joint angles that put the pinch site at a point with the tool axis down, solved with mink on
    the arm-only model (the yaw left free and resolved by least joint motion from the start), or in
    a full orientation (a side grasp's pre-grasp pose, the goal of a joint-space move)."""

    def __init__(self, scene: Scene):
        import mink  # here, not at the top: mink pulls in qpsolvers and scipy.sparse (half a second),
        # which an abstract evaluation, importing the office scene's config, never needs

        self._mink = mink
        cfg = scene.config["ik"]
        self.model = build_arm_model(scene.config)
        self.configuration = mink.Configuration(self.model)
        site = HAND_PREFIX + "pinchsite"
        self.position_task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=0.0)
        self.axis_task = mink.AxisAlignTask(site, "site", axis=(0.0, 0.0, 1.0), cost=1.0)
        self.axis_task.set_target(_DOWN)
        self.tasks = [self.position_task, self.axis_task]
        self.pose_task = mink.FrameTask(site, "site", position_cost=1.0, orientation_cost=1.0)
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

    def solve(self, q_start: np.ndarray, target: np.ndarray, rotation: np.ndarray | None = None) -> IKResult:
        """Joint angles from `q_start` (the arm's six) that put the pinch site at `target` (world, m)
        with the tool axis down (yaw free), or, given `rotation` (3x3: the site's axes as columns in
        the world), in that full orientation; `axis_error` is then the Frobenius distance of the
        site's orientation from it. Iterated from `q_start`, so the solution is the one nearest it
        along mink's steps (the continuous joints are not wrapped)."""
        q = self.q_template.copy()
        q[self.arm_adr] = q_start
        self.configuration.update(q)
        mink = self._mink
        target = np.asarray(target, dtype=float)
        if rotation is None:
            self.position_task.set_target(mink.SE3.from_translation(target))
            tasks, goal = self.tasks, None
        else:
            goal = np.asarray(rotation, dtype=float)
            self.pose_task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(goal), target))
            tasks = [self.pose_task]
        data = self.configuration.data
        for iteration in range(1, self.max_iters + 1):
            velocity = mink.solve_ik(
                self.configuration, tasks, 1.0, self.solver, damping=self.damping, limits=self.limits
            )
            self.configuration.integrate_inplace(velocity, 1.0)
            pos_err = float(np.linalg.norm(data.site_xpos[self.site_id] - target))
            site_mat = data.site_xmat[self.site_id].reshape(3, 3)
            if goal is None:
                axis_err = float(np.linalg.norm(site_mat[:, 2] - _DOWN))
            else:
                axis_err = float(np.linalg.norm(site_mat - goal))
            if pos_err < self.tolerance and axis_err < 10 * self.tolerance:
                return IKResult(data.qpos[self.arm_adr].copy(), pos_err, axis_err, iteration, True)
        return IKResult(data.qpos[self.arm_adr].copy(), pos_err, axis_err, self.max_iters, False)

    def smallest_singular_value(self, q: np.ndarray) -> float:
        """The smallest singular value of the pinch site's 6 x 6 arm Jacobian at the arm's joint
        angles `q`: near 0 at a singularity, where differential IK stalls (0.002 with joint 5 at π,
        0.15 at home; docs/physics.md §7)."""
        data = mujoco.MjData(self.model)
        data.qpos[:] = self.q_template
        data.qpos[self.arm_adr] = q
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)
        jacp, jacr = np.zeros((3, self.model.nv)), np.zeros((3, self.model.nv))
        mujoco.mj_jacSite(self.model, data, jacp, jacr, self.site_id)
        dofs = [self.model.jnt_dofadr[self.model.joint("jaco_arm/" + n).id] for n in ARM_JOINTS]
        return float(np.linalg.svd(np.vstack([jacp, jacr])[:, dofs], compute_uv=False)[-1])
