"""The physical goal-reaching scene (issue 3): the Jaco's end-effector moving over a grid drawn on a table.

The grid (rows x cols cells of `cell_size` metres, centred at `grid.centre` on the table) is drawn with
one visual-only tile per cell; RBF centres are visual-only pucks whose colour encodes the sign of
θ_i (green positive, red negative, grey zero) and whose saturation, radius and height grow with |θ_i|.
Nothing on the table collides except the table itself, so the end-effector moves freely above it.

Coordinates, matching core/features.py: cell (row r, col c) has grid coordinates (x, y) = (c, r),
and RBF centres are given in those units. In the world, grid x (columns) runs along world +x (away
from the robot base) and grid y (rows, the abstract game's N = row + 1) along world +y (the robot's
left). The end-effector's target for a cell is the cell centre at `grid.ee_height` above the table.

An abstract move is `move_plan(scene, cell)`: the pinch site to the next cell centre on a straight
Cartesian segment, through the same controller as every other arm motion (H "teleoperates" with the same
plans; only Plan.actor differs). `start_plan(scene, cell)` puts the arm at a cell at once (IK from
the home pose written into the joints, no simulated time; see executor.PlaceArm): the deployment
start, or the episode start. What the abstract layer sees is the physical end-effector read back
with `cell_of` (or `cells_of` over a recorded path, or `nearest_cell` where a cell is needed even off
the grid), never the commanded cell.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.executor import MoveArm, PlaceArm, Plan, Primitive
from cirl_mujoco.sim.scene import Scene, common_config, compose_scene, jaco_layout, load_root

ACTORS = ("human", "robot")
_TILE_RGBA = ((0.93, 0.93, 0.90, 1.0), (0.80, 0.80, 0.77, 1.0))
_POSITIVE, _NEGATIVE, _NEUTRAL = (0.10, 0.70, 0.25), (0.85, 0.15, 0.10), (0.55, 0.55, 0.55)


def default_reach_config(
    rows: int = 10,
    cols: int = 10,
    centres=None,
    theta=None,
    cell_size: float = 0.04,
) -> dict:
    """Every tunable of the goal-reaching scene, as plain TOML-friendly data.

    Shared sections as in sim.scene.common_config; a move here is one short cell step, so its
    minimum duration is shorter than in the other scenes (0.1 s). Plus:
    layout: arm base, home pose, finger opening (no hand proxy in this scene);
    grid: `rows`, `cols`, `cell_size` (m), `centre` (world x, y of the grid's middle), `ee_height`
      (pinch-site height above the table at a cell target), `tile_gap` (m between drawn tiles);
    rbf: `centres` ([k][2] in grid coordinates, x = col, y = row), `theta` ([k]), `theta_scale`
      (|θ| at which a marker is fully saturated and largest), `radius` and `height` ([min, max] of
      a marker puck, m, scaled by |θ|/theta_scale).
    """
    centres = [] if centres is None else [[float(c[0]), float(c[1])] for c in np.asarray(centres, dtype=float)]
    theta = [] if theta is None else [float(t) for t in np.asarray(theta, dtype=float).ravel()]
    config = common_config()
    config["arm"].update({"min_move_time": 0.1, "settle_timeout": 1.0})
    config["layout"] = jaco_layout()  # no hand proxy in this scene
    config["grid"] = {
        "rows": int(rows),
        "cols": int(cols),
        "cell_size": float(cell_size),
        # 0.48 m out, not nearer: at x = 0.45 the placement at the near column straightens the wrist
        # (joint 5 at 0.02 rad, the Jacobian's least singular value 0.0008) and moves from there
        # time out; at 0.48 the least over the grid is 0.067 (docs/physics.md, "Goal reaching").
        "centre": [0.48, 0.0],
        "ee_height": 0.08,
        "tile_gap": 0.002,
    }
    config["rbf"] = {
        "centres": centres,
        "theta": theta,
        "theta_scale": 1.0,
        "radius": [0.006, 0.016],
        "height": [0.002, 0.04],
    }
    return config


@dataclass
class ReachInfo:
    """Goal-reaching handles (Scene.extra): grid shape, cell size (m), world x-y of cell (0, 0)'s
    centre, the end-effector target height, the table top height, and per RBF marker its body and
    geom ids with the centres (grid units) and θ it shows now (set_rbf changes them)."""

    rows: int
    cols: int
    cell_size: float
    origin: np.ndarray
    ee_height: float
    table_z: float
    marker_bodies: np.ndarray
    marker_geoms: np.ndarray
    centres: np.ndarray
    theta: np.ndarray

    @property
    def num_cells(self) -> int:
        return self.rows * self.cols


def marker_look(theta: float, rbf: dict) -> tuple[list[float], float, float]:
    """(rgba, radius, half height) of the marker for one θ_i: hue by sign, size by magnitude."""
    m = min(1.0, abs(float(theta)) / float(rbf["theta_scale"]))
    hue = _POSITIVE if theta > 0 else _NEGATIVE if theta < 0 else _NEUTRAL
    rgb = [(1 - m) * _NEUTRAL[i] + m * hue[i] for i in range(3)]
    radius = rbf["radius"][0] + m * (rbf["radius"][1] - rbf["radius"][0])
    height = rbf["height"][0] + m * (rbf["height"][1] - rbf["height"][0])
    return rgb + [1.0], radius, height / 2


def _check(config: dict) -> tuple[np.ndarray, np.ndarray]:
    grid, rbf = config["grid"], config["rbf"]
    if int(grid["rows"]) < 1 or int(grid["cols"]) < 1:
        raise ValueError(f"grid must have at least 1 row and 1 column, got {grid['rows']} x {grid['cols']}")
    if not float(grid["cell_size"]) > 0:
        raise ValueError(f"grid.cell_size must be > 0, got {grid['cell_size']}")
    centres = np.asarray(rbf["centres"], dtype=float).reshape(-1, 2)
    theta = np.asarray(rbf["theta"], dtype=float).ravel()
    if len(centres) != len(theta):
        raise ValueError(f"rbf: {len(centres)} centres but {len(theta)} θ values")
    if not float(rbf["theta_scale"]) > 0:
        raise ValueError("rbf.theta_scale must be > 0")
    return centres, theta


def build_reach_scene(config: dict | None = None) -> Scene:
    """Compose, compile and reset the goal-reaching scene (default: default_reach_config()).

    Scene.kind is "reach", Scene.extra a ReachInfo, no items, no regions, no hand proxy. Body names:
    "grid" (the tiles, geoms "cell_<row>_<col>"), "rbf_<i>" (one marker per centre, geom
    "rbf_<i>_puck"), plus the workspace's and the Jaco's. ValueError when the grid does not fit on the
    table top; cirl_mujoco.paths.MissingAssetError when an asset is missing.
    """
    config = copy.deepcopy(default_reach_config() if config is None else config)
    centres, theta = _check(config)
    grid, rbf = config["grid"], config["rbf"]
    rows, cols, cs = int(grid["rows"]), int(grid["cols"]), float(grid["cell_size"])
    centre = np.asarray(grid["centre"], dtype=float)
    origin = centre - cs * np.array([(cols - 1) / 2, (rows - 1) / 2])

    root = load_root("common/workspace.xml")
    root.model = "reach"
    table = root.find("geom", "table_top")
    t_pos, t_half = np.asarray(table.pos, dtype=float), np.asarray(table.size, dtype=float)
    table_z = float(t_pos[2] + t_half[2])
    lo, hi = origin - cs / 2, origin + cs * np.array([cols - 1, rows - 1]) + cs / 2
    if np.any(lo < t_pos[:2] - t_half[:2]) or np.any(hi > t_pos[:2] + t_half[:2]):
        raise ValueError(
            f"a {rows} x {cols} grid of {cs} m cells centred at {centre.tolist()} does not fit on the table"
        )

    visual = {"contype": 0, "conaffinity": 0, "group": 1}
    board = root.worldbody.add("body", name="grid", pos=[0.0, 0.0, table_z])
    half = cs / 2 - float(grid["tile_gap"]) / 2
    for r in range(rows):
        for c in range(cols):
            x, y = origin + cs * np.array([c, r])
            board.add(
                "geom",
                name=f"cell_{r}_{c}",
                type="box",
                pos=[x, y, 0.0005],
                size=[half, half, 0.0005],
                rgba=_TILE_RGBA[(r + c) % 2],
                **visual,
            )
    for i, (xy, th) in enumerate(zip(centres, theta, strict=True)):
        rgba, radius, half_h = marker_look(th, rbf)
        wx, wy = origin + cs * xy
        body = root.worldbody.add("body", name=f"rbf_{i}", pos=[wx, wy, table_z])
        body.add(
            "geom",
            name=f"rbf_{i}_puck",
            type="cylinder",
            pos=[0, 0, 0.001 + half_h],
            size=[radius, half_h],
            rgba=rgba,
            **visual,
        )

    def info(model: mujoco.MjModel, data: mujoco.MjData) -> ReachInfo:
        return ReachInfo(
            rows=rows,
            cols=cols,
            cell_size=cs,
            origin=origin,
            ee_height=float(grid["ee_height"]),
            table_z=table_z,
            marker_bodies=np.array([model.body(f"rbf_{i}").id for i in range(len(theta))], dtype=np.int64),
            marker_geoms=np.array([model.geom(f"rbf_{i}_puck").id for i in range(len(theta))], dtype=np.int64),
            centres=centres.copy(),
            theta=theta.copy(),
        )

    return compose_scene(root, config, [], [], kind="reach", extra=info)


def _info(scene: Scene) -> ReachInfo:
    if scene.kind != "reach":
        raise ValueError(f"expected a goal-reaching scene, got the {scene.kind} scene")
    return scene.extra


def _cell(info: ReachInfo, cell) -> tuple[int, int]:
    row, col = (int(v) for v in cell)
    if (row, col) != tuple(cell) or not (0 <= row < info.rows and 0 <= col < info.cols):
        raise ValueError(f"cell must be (row, col) with 0 <= row < {info.rows}, 0 <= col < {info.cols}; got {cell}")
    return row, col


def cell_index(scene: Scene, cell) -> int:
    """Row-major index of (row, col), as the abstract navigation game numbers its states."""
    info = _info(scene)
    row, col = _cell(info, cell)
    return row * info.cols + col


def index_cell(scene: Scene, index: int) -> tuple[int, int]:
    """(row, col) of a row-major cell index."""
    info = _info(scene)
    if not 0 <= int(index) < info.num_cells:
        raise ValueError(f"cell index must be in [0, {info.num_cells}), got {index}")
    row, col = divmod(int(index), info.cols)
    return row, col


def cell_centre(scene: Scene, cell) -> np.ndarray:
    """World position (3,) the end-effector goes to for (row, col): the cell centre, ee_height above
    the table."""
    info = _info(scene)
    row, col = _cell(info, cell)
    x, y = info.origin + info.cell_size * np.array([col, row])
    return np.array([x, y, info.table_z + info.ee_height])


def grid_coords(scene: Scene, positions) -> np.ndarray:
    """Continuous grid coordinates (x = col, y = row; cell centres at integers) of world positions
    [..., 3] (or [..., 2]) -> [..., 2]. Height is ignored. For RBF features of physical positions:
    core.features.rbf_features(grid_coords(scene, ee), centres, σ)."""
    info = _info(scene)
    p = np.asarray(positions, dtype=float)[..., :2]
    return (p - info.origin) / info.cell_size


def cells_of(scene: Scene, positions) -> np.ndarray:
    """(row, col) per world position [F, 3] -> int64 [F, 2]; rows of -1 where the position is off the
    grid. A cell spans [c - 1/2, c + 1/2) x [r - 1/2, r + 1/2) in grid coordinates; height ignored."""
    info = _info(scene)
    g = np.floor(grid_coords(scene, np.atleast_2d(positions)) + 0.5).astype(np.int64)
    on = (g[:, 0] >= 0) & (g[:, 0] < info.cols) & (g[:, 1] >= 0) & (g[:, 1] < info.rows)
    out = np.stack([g[:, 1], g[:, 0]], axis=1)
    out[~on] = -1
    return out


def cell_of(scene: Scene, position) -> tuple[int, int] | None:
    """The (row, col) under a world position (e.g. scene.ee_pos()), None when it is off the grid."""
    row, col = cells_of(scene, np.asarray(position, dtype=float).reshape(1, -1))[0]
    return None if row < 0 else (int(row), int(col))


def nearest_cell(scene: Scene, position) -> tuple[int, int]:
    """The (row, col) under a world position, or, off the grid (only after a failed move), the
    grid's nearest cell."""
    info = _info(scene)
    x, y = np.floor(grid_coords(scene, position) + 0.5)
    return int(np.clip(y, 0, info.rows - 1)), int(np.clip(x, 0, info.cols - 1))


def _actor(actor: str) -> str:
    if actor not in ACTORS:
        raise ValueError(f"actor must be one of {ACTORS}, got {actor!r}")
    return actor


def move_plan(scene: Scene, cell, actor: str = "robot") -> Plan:
    """Move the end-effector to `cell`'s centre with the arm controller (H teleoperating or R
    driving: the same motion, `actor` only labels it). Status ok once it is within
    arm.position_tolerance and still; timeout if IK fails or it does not settle in time."""
    target = cell_centre(scene, cell)
    step = MoveArm((float(target[0]), float(target[1]), float(target[2])))
    return Plan(actor=_actor(actor), primitives=(Primitive("move", (step,)),))


def start_plan(scene: Scene, cell, actor: str = "robot") -> Plan:
    """Put the end-effector at `cell`'s centre at once (executor.PlaceArm: IK from home, joints set,
    zero velocity, no simulated time): the start of a phase, e.g. R's random deployment start."""
    target = cell_centre(scene, cell)
    step = PlaceArm((float(target[0]), float(target[1]), float(target[2])))
    return Plan(actor=_actor(actor), primitives=(Primitive("move", (step,)),))


def set_rbf(scene: Scene, centres, theta) -> None:
    """Move and recolour the RBF markers in the compiled model (same count as built), so one scene can
    serve many trials. Call before a Rerun recording is opened: the logger reads geometry once."""
    info = _info(scene)
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    theta = np.asarray(theta, dtype=float).ravel()
    if len(centres) != len(info.marker_bodies) or len(theta) != len(info.marker_bodies):
        raise ValueError(
            f"this scene was built with {len(info.marker_bodies)} RBF markers; got {len(centres)} centres "
            f"and {len(theta)} θ values"
        )
    m, rbf = scene.model, scene.config["rbf"]
    for body, geom, xy, th in zip(info.marker_bodies, info.marker_geoms, centres, theta, strict=True):
        rgba, radius, half_h = marker_look(th, rbf)
        m.body_pos[body, :2] = info.origin + info.cell_size * xy
        m.geom_size[geom, :2] = [radius, half_h]
        m.geom_rbound[geom] = np.hypot(radius, half_h)
        m.geom_pos[geom, 2] = 0.001 + half_h
        m.geom_rgba[geom] = rgba
    info.centres, info.theta = centres.copy(), theta.copy()
    rbf["centres"], rbf["theta"] = centres.tolist(), theta.tolist()
    mujoco.mj_forward(m, scene.data)
