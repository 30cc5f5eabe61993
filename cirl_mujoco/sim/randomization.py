"""Seeded scene randomization and sensing noise: what makes two episodes' physics differ.

A task's `[scene.randomization]` table has a `level` ("none", "nominal", "hard") and one table of
ranges per level (the "none" level has no ranges: nothing is perturbed). From the episode's seed,
three independent streams are drawn (so changing one noise source never shifts another):
- layout: every item's start position (uniform ± item_xy per axis) and yaw (± item_yaw_deg), mass
  (log-uniform factor in mass_scale), surface friction (uniform factor in friction_scale), and every
  container's position (± container_xy) and yaw (± container_yaw_deg), drawn once before the scene
  is built;
- hand: the human-hand proxy's placement error, Gaussian with σ = hand_noise (m) per axis on every
  point where it lets an item go;
- fumble: whether the human-hand proxy fumbles each take (HandFumble, `scene.human.fumble_rate`);
- perception: R's estimates of item poses, Gaussian with σ = pose_noise_xy (m) per axis and
  pose_noise_yaw_deg on the yaw. R plans its grasps from these estimates, never from the true poses;
- arm: the Jaco's dynamics, per arm joint a log-uniform factor on its damping (arm_damping_scale),
  its armature (arm_armature_scale) and its actuator's gains (arm_gain_scale: the velocity servo's
  kv, or the torque motor's gain and damping under `scene.controller = "osc"`). Unit at nominal,
  so the nominal arm is dm_control's, untouched; drawn at hard (ArmDraw).
The same seed gives the same draws, bit for bit; a different seed gives different physics.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.scene import Item, Scene

LEVELS = ("none", "nominal", "hard")
_STREAMS = {"layout": 0, "hand": 1, "perception": 2, "fumble": 3, "arm": 4}
RANGE_KEYS = (
    "item_xy",
    "item_yaw_deg",
    "mass_scale",
    "friction_scale",
    "container_xy",
    "container_yaw_deg",
    "hand_noise",
    "pose_noise_xy",
    "pose_noise_yaw_deg",
    "arm_damping_scale",
    "arm_armature_scale",
    "arm_gain_scale",
)


def default_randomization() -> dict:
    """The `[scene.randomization]` defaults: level nominal, and the ranges of each level."""
    return {
        "level": "nominal",
        "nominal": {
            "item_xy": 0.01,
            "item_yaw_deg": 15.0,
            "mass_scale": [0.8, 1.25],
            "friction_scale": [0.8, 1.2],
            "container_xy": 0.01,
            "container_yaw_deg": 3.0,
            "hand_noise": 0.003,
            "pose_noise_xy": 0.002,
            "pose_noise_yaw_deg": 2.0,
            "arm_damping_scale": [1.0, 1.0],
            "arm_armature_scale": [1.0, 1.0],
            "arm_gain_scale": [1.0, 1.0],
        },
        "hard": {
            "item_xy": 0.02,
            "item_yaw_deg": 30.0,
            "mass_scale": [0.5, 2.0],
            "friction_scale": [0.4, 1.2],
            "container_xy": 0.03,
            "container_yaw_deg": 10.0,
            "hand_noise": 0.008,
            "pose_noise_xy": 0.006,
            "pose_noise_yaw_deg": 6.0,
            "arm_damping_scale": [0.5, 2.0],
            "arm_armature_scale": [0.7, 1.4],
            "arm_gain_scale": [0.6, 1.5],
        },
    }


def check_randomization(table: dict) -> str | None:
    """None if `table` is a valid randomization table, else a message naming the bad key."""
    if table["level"] not in LEVELS:
        return f"level must be one of {', '.join(LEVELS)}, got '{table['level']}'"
    for level in LEVELS[1:]:
        ranges = table[level]
        for key in RANGE_KEYS:
            value = ranges[key]
            if isinstance(value, list):
                if len(value) != 2 or not all(isinstance(v, (int, float)) for v in value):
                    return f"{level}.{key} must be [low, high], got {value}"
                if not (0 < value[0] <= value[1] < float("inf")):
                    return f"{level}.{key} must satisfy 0 < low ≤ high < ∞, got {value}"
            elif not (0 <= value < float("inf")):
                return f"{level}.{key} must be ≥ 0 and finite, got {value}"
        if ranges["item_yaw_deg"] > 180 or ranges["container_yaw_deg"] > 180:
            return f"{level}: yaw ranges are at most 180 degrees"
    return None


def stream(seed: int, name: str) -> np.random.Generator:
    """The episode's generator for one noise source ("layout", "hand", "perception")."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_STREAMS[name],)))


@dataclass(frozen=True)
class Ranges:
    """The ranges of one level (all zero / unit for "none")."""

    item_xy: float = 0.0
    item_yaw: float = 0.0
    mass_scale: tuple[float, float] = (1.0, 1.0)
    friction_scale: tuple[float, float] = (1.0, 1.0)
    container_xy: float = 0.0
    container_yaw: float = 0.0
    hand_noise: float = 0.0
    pose_noise_xy: float = 0.0
    pose_noise_yaw: float = 0.0
    arm_damping_scale: tuple[float, float] = (1.0, 1.0)
    arm_armature_scale: tuple[float, float] = (1.0, 1.0)
    arm_gain_scale: tuple[float, float] = (1.0, 1.0)

    @classmethod
    def of(cls, table: dict) -> Ranges:
        if table["level"] == "none":
            return cls()
        r = table[table["level"]]
        return cls(
            item_xy=float(r["item_xy"]),
            item_yaw=float(np.radians(r["item_yaw_deg"])),
            mass_scale=(float(r["mass_scale"][0]), float(r["mass_scale"][1])),
            friction_scale=(float(r["friction_scale"][0]), float(r["friction_scale"][1])),
            container_xy=float(r["container_xy"]),
            container_yaw=float(np.radians(r["container_yaw_deg"])),
            hand_noise=float(r["hand_noise"]),
            pose_noise_xy=float(r["pose_noise_xy"]),
            pose_noise_yaw=float(np.radians(r["pose_noise_yaw_deg"])),
            **{key: (float(r[key][0]), float(r[key][1]))
               for key in ("arm_damping_scale", "arm_armature_scale", "arm_gain_scale")},
        )


@dataclass(frozen=True)
class ItemDraw:
    dx: float
    dy: float
    dyaw: float
    mass_scale: float
    friction_scale: float

    def as_dict(self) -> dict:
        return {"dx": self.dx, "dy": self.dy, "dyaw": self.dyaw, "mass_scale": self.mass_scale,
                "friction_scale": self.friction_scale}


@dataclass(frozen=True)
class ContainerDraw:
    dx: float
    dy: float
    dyaw: float

    def as_dict(self) -> dict:
        return {"dx": self.dx, "dy": self.dy, "dyaw": self.dyaw}


def draw_layout(ranges: Ranges, rng: np.random.Generator, items: list[str], containers: list[str]):
    """Per item and per container, the perturbation of its start pose and properties (by name; drawn
    in the given order, so the same names in the same order give the same draws)."""

    def uniform(half: float) -> float:
        return float(rng.uniform(-half, half)) if half > 0 else 0.0

    def log_uniform(bounds: tuple[float, float]) -> float:
        lo, hi = bounds
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if hi > lo else lo

    def linear(bounds: tuple[float, float]) -> float:
        lo, hi = bounds
        return float(rng.uniform(lo, hi)) if hi > lo else lo

    item_draws = {
        name: ItemDraw(uniform(ranges.item_xy), uniform(ranges.item_xy), uniform(ranges.item_yaw),
                       log_uniform(ranges.mass_scale), linear(ranges.friction_scale))
        for name in items
    }
    container_draws = {name: draw_container(ranges, rng) for name in containers}
    return item_draws, container_draws


def draw_container(ranges: Ranges, rng: np.random.Generator) -> ContainerDraw:
    """One container's perturbation (uniform ± container_xy per axis, ± container_yaw); a scene
    whose draws collide redraws with this from the same stream (kitchen.scene's bins)."""

    def uniform(half: float) -> float:
        return float(rng.uniform(-half, half)) if half > 0 else 0.0

    return ContainerDraw(uniform(ranges.container_xy), uniform(ranges.container_xy), uniform(ranges.container_yaw))


def _log_uniform(rng: np.random.Generator, bounds: tuple[float, float], size: int) -> tuple[float, ...]:
    lo, hi = bounds
    if hi <= lo:
        return (lo,) * size
    return tuple(float(v) for v in np.exp(rng.uniform(np.log(lo), np.log(hi), size=size)))


@dataclass(frozen=True)
class ArmDraw:
    """Factors on each arm joint's damping, armature and actuator gains (joint_1..joint_6 order)."""

    damping: tuple[float, ...]
    armature: tuple[float, ...]
    gain: tuple[float, ...]

    @classmethod
    def draw(cls, ranges: Ranges, rng: np.random.Generator, joints: int) -> ArmDraw | None:
        """The arm's draw from its own stream; None when every range is a single value of 1 (the
        nominal arm: nothing drawn, nothing changed)."""
        bounds = (ranges.arm_damping_scale, ranges.arm_armature_scale, ranges.arm_gain_scale)
        if all(b == (1.0, 1.0) for b in bounds):
            return None
        return cls(*(_log_uniform(rng, b, joints) for b in bounds))

    def apply(self, scene: Scene) -> None:
        """Scale the scene's model in place and refresh MuJoCo's constants that depend on it (the
        armature enters the inverse inertia that scales every constraint)."""
        m, dofs, actuators = scene.model, scene.arm_dof_adr, scene.arm_actuators
        m.dof_damping[dofs] *= self.damping
        m.dof_armature[dofs] *= self.armature
        gain = np.asarray(self.gain)
        m.actuator_gainprm[actuators, 0] *= gain  # force per unit ctrl
        m.actuator_biasprm[actuators, 2] *= gain  # force per unit joint velocity (−kv, or −damping)
        mujoco.mj_setConst(m, mujoco.MjData(m))  # on scratch data: mj_setConst works at qpos0
        mujoco.mj_forward(m, scene.data)

    def as_dict(self) -> dict:
        return {"damping": list(self.damping), "armature": list(self.armature), "gain": list(self.gain)}


class HandNoise:
    """The human-hand proxy's placement error: a Gaussian offset on every release point."""

    def __init__(self, ranges: Ranges, rng: np.random.Generator):
        self.sigma, self.rng = ranges.hand_noise, rng

    def perturb(self, point) -> np.ndarray:
        point = np.asarray(point, dtype=float).copy()
        if self.sigma > 0:
            point[:2] += self.rng.normal(0.0, self.sigma, size=2)
        return point


@dataclass(frozen=True)
class Fumble:
    """How one take of the hand proxy fails: "miss" (its grip closes on nothing) or "drop" (it lets
    go after `fraction` of its carry to the drop point)."""

    kind: str
    fraction: float = 0.0


class HandFumble:
    """A person's hand that fails: at each take, with probability `rate` (`scene.human.fumble_rate`),
    the hand proxy fumbles, a miss or a drop with equal probability. Nothing about it is scripted
    beyond that draw: a missed item stays where it stood, a dropped one falls from where the hand let
    go and lands where physics takes it, and the read-back says where that is. Three draws at every
    take, fumble or not, so one take's outcome never shifts another's."""

    def __init__(self, rate: float, rng: np.random.Generator):
        self.rate, self.rng = float(rate), rng

    def take(self) -> Fumble | None:
        fumbles, drop, fraction = self.rng.random(3)
        if fumbles >= self.rate:
            return None
        return Fumble("drop", float(fraction)) if drop < 0.5 else Fumble("miss")


class Perception:
    """R's pose estimates: the true pose of an item plus Gaussian noise, drawn anew at each look."""

    def __init__(self, scene: Scene, ranges: Ranges, rng: np.random.Generator):
        self.scene, self.ranges, self.rng = scene, ranges, rng

    def pose(self, item: Item) -> tuple[np.ndarray, float]:
        """(position (3,), yaw) of `item` as R estimates it now."""
        position = self.scene.item_pos(item)
        yaw = self.scene.item_yaw(item)
        if self.ranges.pose_noise_xy > 0:
            position[:2] += self.rng.normal(0.0, self.ranges.pose_noise_xy, size=2)
        if self.ranges.pose_noise_yaw > 0:
            yaw += float(self.rng.normal(0.0, self.ranges.pose_noise_yaw))
        return position, yaw
