"""Runs one motion plan in physics until it is done or fails, and says how it went.

A plan is a sequence of primitives (move the arm's pinch site or the hand proxy to a point, place the
arm at a point instantly, attach an item to a carrier, release, let things settle) plus the region
(tray, pot) each manipulated item must end in. The
executor steps physics in chunks of `control_period / timestep` steps between control updates
(mujoco.mj_step with nstep), which keeps Python out of the inner loop: throughput stays close to raw
mj_step on the same model. Status, in the order checked:
  unstable  a MuJoCo warning (bad qacc/qpos/qvel, full contact or constraint buffers) or a NaN;
  timeout   the arm did not reach a target (IK did not converge, or tracking did not settle in
            time), or items did not come to rest;
  dropped   a grasp missed its item, a carried item left its grasp, an item ended outside the region
            the plan meant for it, or an item the plan did not touch entered or left a region;
  ok        otherwise.
Nothing is corrected after the fact: the physics state is what it is, and the caller reads counts
from it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from cirl_mujoco.sim.abstraction import region_of
from cirl_mujoco.sim.controllers import ArmController, HandController, attach, carry_offset, release
from cirl_mujoco.sim.scene import Item, Scene

_UNSTABLE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)
STATUSES = ("ok", "timeout", "dropped", "unstable")


@dataclass(frozen=True)
class MoveArm:
    """Bring the pinch site to `target` (world, m), tool axis down."""

    target: tuple[float, float, float]


@dataclass(frozen=True)
class MoveArmHome:
    """Bring the arm back to its home joint angles."""


@dataclass(frozen=True)
class PlaceArm:
    """Put the pinch site at `target` (tool axis down) at once: joint angles from IK solved from the
    home pose (so the result does not depend on where the arm was), written into qpos with zero
    joint velocity, no simulated time spent. For starting an episode or a phase at a given point
    (e.g. the goal-reaching deployment start cell); the arm must hold nothing. IK failure: timeout."""

    target: tuple[float, float, float]


@dataclass(frozen=True)
class MoveHand:
    """Bring the hand proxy's palm to `target` (world, m)."""

    target: tuple[float, float, float]


@dataclass(frozen=True)
class Attach:
    """Grasp `item` with `carrier` ("arm" | "hand"); it must be within the carrier's reach."""

    carrier: str
    item: str


@dataclass(frozen=True)
class Release:
    """Let go of whatever `carrier` holds."""

    carrier: str


@dataclass(frozen=True)
class Settle:
    """Hold still until every item is at rest (at least executor.settle_time)."""


Primitive = MoveArm | MoveArmHome | PlaceArm | MoveHand | Attach | Release | Settle


class PlanError(ValueError):
    """The requested action cannot be made from what is in stock (or where things are now)."""


def _point(p) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def pick_and_place(
    carrier: str,
    item: str,
    grasp,
    place,
    lift: float | None = None,
    transit_z: float | None = None,
) -> list[Primitive]:
    """The eight primitives of one carry: above the grasp point, down, attach, up, over the place point,
    down, release, up. "Up" is `lift` above each point (office) or the absolute height `transit_z`
    (kitchen); give exactly one. Points are the carrier's tool point (pinch site / palm), world m."""
    if (lift is None) == (transit_z is None):
        raise ValueError("give exactly one of lift and transit_z")
    move = MoveArm if carrier == "arm" else MoveHand
    grasp, place = np.asarray(grasp, dtype=float), np.asarray(place, dtype=float)

    def up(p: np.ndarray) -> np.ndarray:
        return p + np.array([0.0, 0.0, lift]) if lift is not None else np.array([p[0], p[1], transit_z])

    return [
        move(_point(up(grasp))),
        move(_point(grasp)),
        Attach(carrier, item),
        move(_point(up(grasp))),
        move(_point(up(place))),
        move(_point(place)),
        Release(carrier),
        move(_point(up(place))),
    ]


@dataclass(frozen=True)
class Plan:
    """What to do, who does it (for reports), and the region key (scene.regions) each manipulated
    item must end in. An empty `steps` is a valid plan (nothing happens, status ok)."""

    actor: str
    steps: tuple[Primitive, ...]
    targets: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class ExecutionResult:
    """status is one of STATUSES; detail says what failed (empty when ok); failed_step indexes
    plan.steps (None when ok or when only the final checks failed); steps counts physics steps."""

    status: str
    detail: str
    steps: int
    sim_seconds: float
    wall_seconds: float
    failed_step: int | None

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else 0.0


class _Failure(Exception):
    def __init__(self, status: str, detail: str):
        super().__init__(detail)
        self.status, self.detail = status, detail


class FrameRecorder:
    """Samples the scene every `every` physics steps into growable numpy arrays (every=0: off;
    None: the config's executor.record_every). Sampling counts steps across runs, so one recorder
    can follow a whole episode; call record() yourself for a frame of the initial state.

    arrays() gives, for F frames and B = model.nbody bodies (body_names gives their order):
      time (F,), xpos (F, B, 3), xquat (F, B, 4) as w x y z, hand (F, 3) hand-proxy position (only
      in scenes with a hand proxy), ee (F, 3) pinch-site position; all float64, in world
      coordinates, ready for column sends. A PlaceArm jump takes no physics steps, so it is only
      sampled with the next frame (call record() after it for a frame of the placed arm).
    """

    def __init__(self, scene: Scene, every: int | None = None, capacity: int = 1024):
        if every is None:
            every = int(scene.config["executor"]["record_every"])
        if every < 0:
            raise ValueError("recorder interval must be >= 0")
        self.scene, self.every = scene, every
        self.body_names = [scene.model.body(i).name for i in range(scene.model.nbody)]
        self._n = 0
        self._since = 0
        nb = scene.model.nbody
        self._time = np.empty(capacity)
        self._xpos = np.empty((capacity, nb, 3))
        self._xquat = np.empty((capacity, nb, 4))
        self._hand = np.empty((capacity, 3))
        self._ee = np.empty((capacity, 3))

    @property
    def enabled(self) -> bool:
        return self.every > 0

    def steps_to_next(self) -> int:
        return self.every - self._since

    def advanced(self, nsteps: int) -> None:
        """Physics moved `nsteps` steps (never past the next sample point); record when one is due."""
        self._since += nsteps
        if self._since >= self.every:
            self._since = 0
            self.record()

    def record(self) -> None:
        if self._n == len(self._time):
            self._grow()
        d, i = self.scene.data, self._n
        self._time[i] = d.time
        self._xpos[i] = d.xpos
        self._xquat[i] = d.xquat
        if self.scene.hand_mocap_id is not None:
            self._hand[i] = d.mocap_pos[self.scene.hand_mocap_id]
        self._ee[i] = d.site_xpos[self.scene.ee_site_id]
        self._n += 1

    def _grow(self) -> None:
        for name in ("_time", "_xpos", "_xquat", "_hand", "_ee"):
            old = getattr(self, name)
            new = np.empty((2 * len(old),) + old.shape[1:])
            new[: len(old)] = old
            setattr(self, name, new)

    def arrays(self) -> dict[str, np.ndarray]:
        n = self._n
        frames = {"time": self._time[:n], "xpos": self._xpos[:n], "xquat": self._xquat[:n]}
        if self.scene.hand_mocap_id is not None:
            frames["hand"] = self._hand[:n]
        frames["ee"] = self._ee[:n]
        return frames


class Executor:
    """Interprets plans on one scene. Keeps the controllers (and the IK scratch model) across plans.

    run() reports physical outcomes as a status; a malformed plan (an unknown carrier, releasing
    nothing, grasping while holding) is a bug in the caller and raises ValueError instead.
    """

    def __init__(self, scene: Scene):
        self.scene = scene
        cfg = scene.config
        self.chunk = max(1, round(cfg["physics"]["control_period"] / scene.model.opt.timestep))
        self.arm = ArmController(scene)
        self.hand = HandController(scene)
        self.carried: dict[str, Item] = {}
        self._arm_cfg, self._grasp_cfg, self._exec_cfg = cfg["arm"], cfg["grasp"], cfg["executor"]
        self._item_dofs = np.array(
            [dof for it in scene.items for dof in range(it.dof_adr, it.dof_adr + 6)], dtype=np.int64
        )
        self._recorder: FrameRecorder | None = None
        self._warnings0 = self._warning_count()
        self._steps = 0
        self.arm.hold()

    def reset(self) -> None:
        """Reset the scene to its home state and the controllers with it (nothing carried)."""
        self.scene.reset()
        self.carried.clear()
        self.arm.hold()
        self.hand.stop(self.scene.data.time)

    def run(self, plan: Plan, recorder: FrameRecorder | None = None) -> ExecutionResult:
        d = self.scene.data
        self._recorder = recorder if recorder is not None and recorder.enabled else None
        self._warnings0 = self._warning_count()
        self._steps = 0
        start_wall, start_sim = time.perf_counter(), d.time
        membership0 = self._membership()
        status, detail, failed = "ok", "", None
        for index, primitive in enumerate(plan.steps):
            try:
                self._execute(primitive)
            except _Failure as failure:
                status, detail, failed = failure.status, failure.detail, index
                self.arm.hold()
                break
        if status == "ok":
            status, detail = self._final_check(plan, membership0)
        return ExecutionResult(
            status=status,
            detail=detail,
            steps=self._steps,
            sim_seconds=d.time - start_sim,
            wall_seconds=time.perf_counter() - start_wall,
            failed_step=failed,
        )

    # --- primitives -------------------------------------------------------------------------------

    def _execute(self, primitive: Primitive) -> None:
        d = self.scene.data
        if isinstance(primitive, MoveArm):
            target = np.asarray(primitive.target, dtype=float)
            solution = self.arm.ik.solve(self.scene.arm_q(), target)
            if not solution.converged:
                raise _Failure(
                    "timeout",
                    f"IK did not converge for arm target {target.round(3).tolist()} "
                    f"(position error {solution.position_error:.4f} m)",
                )
            self._move_arm(solution.q, target)
        elif isinstance(primitive, MoveArmHome):
            home = self.scene.home_qpos[self.scene.arm_qpos_adr]
            self._move_arm(home, None)
        elif isinstance(primitive, PlaceArm):
            self._place_arm(np.asarray(primitive.target, dtype=float))
        elif isinstance(primitive, MoveHand):
            if not self.scene.has_hand:
                raise ValueError(f"malformed plan: the {self.scene.kind} scene has no hand proxy to move")
            duration = self.hand.move_to(np.asarray(primitive.target, dtype=float), d.time)
            self._run_for(duration)
        elif isinstance(primitive, Attach):
            self._attach(primitive)
        elif isinstance(primitive, Release):
            item = self.carried.pop(primitive.carrier, None)
            if item is None:
                raise ValueError(f"malformed plan: {primitive.carrier} told to release but holds nothing")
            release(self.scene, primitive.carrier, item)
        elif isinstance(primitive, Settle):
            self._settle()
        else:
            raise TypeError(f"not a primitive: {primitive!r}")

    def _move_arm(self, q_goal: np.ndarray, target: np.ndarray | None) -> None:
        d, scene, cfg = self.scene.data, self.scene, self._arm_cfg
        duration = self.arm.move_to_joints(q_goal, d.time)
        self._run_for(duration)
        deadline = d.time + cfg["settle_timeout"]
        while True:
            if target is None:
                error = float(np.max(np.abs(scene.arm_q() - q_goal)))
                reached = error < cfg["joint_tolerance"]
            else:
                error = float(np.linalg.norm(scene.ee_pos() - target))
                reached = error < cfg["position_tolerance"]
            still = float(np.max(np.abs(d.qvel[scene.arm_dof_adr]))) < cfg["settle_speed"]
            if reached and still:
                return
            if d.time >= deadline:
                goal = "home" if target is None else str(target.round(3).tolist())
                raise _Failure("timeout", f"arm did not settle at {goal} (error {error:.4f})")
            self._tick()

    def _place_arm(self, target: np.ndarray) -> None:
        if "arm" in self.carried:
            raise ValueError(f"malformed plan: arm told to jump while holding {self.carried['arm'].name}")
        scene, d = self.scene, self.scene.data
        solution = self.arm.ik.solve(scene.home_qpos[scene.arm_qpos_adr], target)
        if not solution.converged:
            raise _Failure(
                "timeout",
                f"IK did not converge for arm placement {target.round(3).tolist()} "
                f"(position error {solution.position_error:.4f} m)",
            )
        d.qpos[scene.arm_qpos_adr] = solution.q
        d.qvel[scene.arm_dof_adr] = 0.0
        d.qpos[scene.finger_qpos_adr] = self.arm.finger_target
        d.qvel[scene.finger_dof_adr] = 0.0
        mujoco.mj_forward(scene.model, d)
        self.arm.hold()
        error = float(np.linalg.norm(scene.ee_pos() - target))
        if error >= self._arm_cfg["position_tolerance"]:
            raise _Failure("timeout", f"arm placed {error:.4f} m from {target.round(3).tolist()}")

    def _attach(self, primitive: Attach) -> None:
        if primitive.carrier not in self.scene.carrier_body:
            raise ValueError(
                f"carrier must be one of {tuple(self.scene.carrier_body)} in the {self.scene.kind} scene, "
                f"got {primitive.carrier!r}"
            )
        if primitive.carrier in self.carried:
            held = self.carried[primitive.carrier].name
            raise ValueError(f"malformed plan: {primitive.carrier} told to grasp while holding {held}")
        scene, item = self.scene, self.scene.item(primitive.item)
        grip = scene.ee_pos() if primitive.carrier == "arm" else scene.hand_pos()
        top = scene.item_pos(item) + np.array([0.0, 0.0, item.half_height])
        reach = self._grasp_cfg["arm_reach" if primitive.carrier == "arm" else "hand_reach"]
        gap = float(np.linalg.norm(grip - top))
        if gap > reach:
            raise _Failure(
                "dropped",
                f"{primitive.carrier} missed {item.name}: {gap:.3f} m from its top (reach {reach} m)",
            )
        attach(scene, primitive.carrier, item)
        self.carried[primitive.carrier] = item

    def _settle(self) -> None:
        d, cfg = self.scene.data, self._exec_cfg
        start = d.time
        while True:
            speeds = d.qvel[self._item_dofs]
            resting = speeds.size == 0 or float(np.max(np.abs(speeds))) < cfg["settle_speed"]
            if d.time - start >= cfg["settle_time"] and resting:
                return
            if d.time - start >= cfg["max_settle_time"]:
                raise _Failure("timeout", f"items still moving after {cfg['max_settle_time']} s")
            self._tick()

    # --- stepping ---------------------------------------------------------------------------------

    def _run_for(self, duration: float) -> None:
        end = self.scene.data.time + duration
        while self.scene.data.time < end - 1e-9:
            self._tick()

    def _tick(self) -> None:
        """One control update, then `chunk` physics steps, then the safety checks."""
        scene, d = self.scene, self.scene.data
        self.arm.apply(d.time)
        self.hand.apply(d.time)
        remaining = self.chunk
        recorder = self._recorder
        dt = scene.model.opt.timestep
        t_end = d.time + self.chunk * dt
        while remaining:
            n = remaining if recorder is None else min(remaining, recorder.steps_to_next())
            mujoco.mj_step(scene.model, d, nstep=n)
            remaining -= n
            if recorder is not None:
                recorder.advanced(n)
        self._steps += self.chunk
        # On a bad qpos/qvel/qacc MuJoCo resets mjData (time back to 0, warning counters cleared and
        # then set to 1), so a repeated instability leaves the warning count unchanged: a clock that
        # fell behind catches that case.
        if d.time < t_end - 0.5 * dt:
            raise _Failure("unstable", f"MuJoCo reset the simulation after an instability before t={t_end:.3f} s")
        if self._warning_count() != self._warnings0 or not np.isfinite(d.qacc).all():
            raise _Failure("unstable", f"MuJoCo reported instability at t={d.time:.3f} s")
        tolerance = self._grasp_cfg["carry_tolerance"]
        for carrier, item in self.carried.items():
            offset = carry_offset(scene, carrier, item)
            if offset > tolerance:
                raise _Failure("dropped", f"{item.name} slipped {offset:.3f} m from the {carrier}'s grasp")

    def _warning_count(self) -> int:
        return int(sum(self.scene.data.warning[w].number for w in _UNSTABLE_WARNINGS))

    # --- outcome ----------------------------------------------------------------------------------

    def _membership(self) -> dict[str, str | None]:
        """Which region (key of scene.regions) each item's origin lies in, or None."""
        return {item.name: region_of(self.scene, item) for item in self.scene.items}

    def _final_check(self, plan: Plan, before: dict[str, str | None]) -> tuple[str, str]:
        after = self._membership()
        regions = self.scene.regions
        problems = []
        for name, key in plan.targets.items():
            if after[name] != key:
                where = "no region" if after[name] is None else f"the {regions[after[name]].label}"
                problems.append(f"{name} ended in {where}, not the {regions[key].label}")
        for name in after:
            if name not in plan.targets and after[name] != before[name]:
                problems.append(
                    f"{name} was moved from {before[name] or 'stock'} to {after[name] or 'stock'}"
                )
        return ("dropped", "; ".join(problems)) if problems else ("ok", "")


def raw_steps_per_second(scene: Scene, steps: int = 2000) -> float:
    """Throughput of bare mj_step (one nstep call) on the scene's compiled model, from a copy of the
    present state held still by zero velocity commands: the yardstick for executor throughput."""
    data = mujoco.MjData(scene.model)
    data.qpos[:] = scene.data.qpos
    data.qvel[:] = scene.data.qvel
    data.mocap_pos[:] = scene.data.mocap_pos
    data.mocap_quat[:] = scene.data.mocap_quat
    data.eq_active[:] = scene.data.eq_active
    mujoco.mj_forward(scene.model, data)
    start = time.perf_counter()
    mujoco.mj_step(scene.model, data, nstep=steps)
    return steps / (time.perf_counter() - start)
