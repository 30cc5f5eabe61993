"""Operational-space control of the Jaco's pinch site: torques from a Cartesian spring and damper.

The alternative to differential IK (`scene.controller = "osc"`). The same straight minimum-jerk
segments are tracked (controllers.Segment), but the arm's six actuators are torque motors
(scene._torque_motors: force = ctrl − d·q̇, the joint damping d applied by MuJoCo at every physics
step), and each control update sets

  τ = Jᵀ Λ (a_ref + K_p e_p + K_d (v_ref − v),  K_o e_o + D_o (ω_ref − ω)) + c + d·q̇,
  Λ = (J M⁻¹ Jᵀ + ε I)⁻¹,

with J the pinch site's 6 × n_arm Jacobian, M the joint-space inertia (MuJoCo's factorised mass
matrix of the scene's own model, armature included), c the Coriolis and centrifugal forces (MuJoCo's
bias forces less the gravity the links' gravcomp already cancels) and e_o the orientation error of
differential IK. The gains come from a natural frequency ω_n and a damping ratio ζ: K_p = ω_n², K_d =
2 ζ ω_n. Nothing is known of a payload: an item's weight is carried by the spring, a steady sag of
m g / (Λ K_p), a fraction of a millimetre. What the randomised arm (randomization.ArmDraw) changes
that this controller does not model: the motors' gains (a torque constant off by the draw) and the
joints' damping; its armature is in M.

A joint-space move (CartesianArm.move_joints, a side grasp's) is tracked here by computed torque,
τ = M (q̈_ref + K_d (q̇_ref − q̇) + K_p (q_ref − q)) + c + d·q̇, at the same ω_n and ζ.
"""

from __future__ import annotations

import mujoco
import numpy as np

from cirl_mujoco.sim.controllers import CartesianArm, min_jerk_acceleration, min_jerk_second_derivative
from cirl_mujoco.sim.scene import Scene, build_arm_model

# Regularisation of J M⁻¹ Jᵀ before inversion: keeps Λ finite near the wrist singularity.
_LAMBDA_REGULARISATION = 1e-6


class OperationalSpaceArm(CartesianArm):
    """Straight-segment Cartesian control of the pinch site by operational-space torques."""

    def __init__(self, scene: Scene):
        super().__init__(scene)
        cfg = scene.config["arm"]
        zeta = float(cfg["osc_damping_ratio"])
        w, wo = float(cfg["osc_frequency"]), float(cfg["osc_orientation_frequency"])
        self.stiffness = np.array([w * w] * 3 + [wo * wo] * 3)
        self.damping_gain = np.array([2 * zeta * w] * 3 + [2 * zeta * wo] * 3)
        self.joint_damping = float(cfg["osc_joint_damping"])
        m = scene.model
        self._minv_jt = np.zeros((6, m.nv))
        self._regularisation = _LAMBDA_REGULARISATION * np.eye(6)
        # self.limits (CartesianArm's: the actuators' ctrl range) are the motors' torque limits here.
        self._joint_speeds: np.ndarray | None = None

    def joint_speed_limits(self) -> np.ndarray:
        """The velocity servos' ctrl range as shipped (rad/s), read once from the arm-only model (whose
        actuators are not turned into motors): a joint-space move keeps to the same speeds as under
        differential IK."""
        if self._joint_speeds is None:
            model = build_arm_model(self.scene.config)
            self._joint_speeds = model.actuator_ctrlrange[: len(self.scene.arm_actuators), 1].copy()
        return self._joint_speeds

    def apply(self, t_now: float) -> None:
        scene, m, d = self.scene, self.scene.model, self.scene.data
        segment = self.segment
        p_ref, v_ref, yaw_ref, yaw_rate = segment.reference(t_now)
        a_ref = min_jerk_acceleration(segment, t_now)
        position = self._site_pos.tolist()
        deviation = segment.deviation(position)
        if deviation > self.max_deviation:
            self.max_deviation = deviation
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, scene.ee_site_id)
        twist = self._jac @ d.qvel  # the site's (v, ω) now
        error = np.empty(6)
        error[:3] = np.subtract(p_ref, position)
        error[3:] = self._orientation_error(yaw_ref)
        velocity_error = np.concatenate([np.subtract(v_ref, twist[:3]), np.array([0.0, 0.0, yaw_rate]) - twist[3:]])
        acceleration = self.stiffness * error + self.damping_gain * velocity_error
        acceleration[:3] += a_ref
        mujoco.mj_solveM(m, d, self._minv_jt, self._jac)  # rows of M⁻¹ Jᵀ
        inverse_lambda = self._jac @ self._minv_jt.T + self._regularisation
        force = np.linalg.solve(inverse_lambda, acceleration)
        dofs = scene.arm_dof_adr
        coriolis = d.qfrc_bias[dofs] - d.qfrc_gravcomp[dofs]
        torque = self._jac[:, dofs].T @ force + coriolis + self.joint_damping * d.qvel[dofs]
        self._ctrl[scene.arm_actuators] = np.clip(torque, -self.limits, self.limits)

    def _apply_joints(self, t_now: float) -> None:
        """A joint-space move's control update (see the module docstring)."""
        scene, m, d = self.scene, self.scene.model, self.scene.data
        q_ref, qd_ref = self.joint_reference(t_now)
        _, dq, t0, duration = self._joints
        scale = min_jerk_second_derivative(t_now, t0, duration)
        qdd_ref = 0.0 * dq if scale is None else scale * dq
        dofs = scene.arm_dof_adr
        kp, kd = self.stiffness[0], self.damping_gain[0]
        acceleration = np.zeros(m.nv)
        acceleration[dofs] = qdd_ref + kd * (qd_ref - d.qvel[dofs]) + kp * (q_ref - d.qpos[scene.arm_qpos_adr])
        inertial = np.zeros(m.nv)
        mujoco.mj_mulM(m, d, inertial, acceleration)
        coriolis = d.qfrc_bias[dofs] - d.qfrc_gravcomp[dofs]
        torque = inertial[dofs] + coriolis + self.joint_damping * d.qvel[dofs]
        self._ctrl[scene.arm_actuators] = np.clip(torque, -self.limits, self.limits)
