"""The arm's per-update control law, compiled: a straight segment's reference, the tool's
orientation error and differential IK's damped least squares (controllers.CartesianArm).

Why compiled (numba, no fast-math): the law runs at every 20 ms control update, and as numpy it
was a few dozen calls on 3-vectors and 6 × 6 matrices whose per-call overhead, between mj_step
chunks that evict the interpreter's caches, cost a quarter of the executor's time (docs/physics.md
§5). Written as loops, it costs a few microseconds, and every float comes from one IEEE operation
in the order written here: no BLAS kernel whose sums depend on the operands' memory alignment or
on the library's build (OpenBLAS gave the same Jᵀx different last bits at different alignments),
and no fused multiply-add. The same inputs give the same bits on every machine that runs the same
instructions.

A segment is packed as a float64 array (`Segment.packed`): start (3), axis (3), yaw at the start,
yaw change, start time, duration, squared length.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from numba import njit

# Indices into a packed segment.
_YAW0, _DYAW, _T0, _DURATION, _LENGTH2 = 6, 7, 8, 9, 10


def _compiled(function):
    """`function` compiled, its machine code cached on disk beside this module (or in
    $NUMBA_CACHE_DIR). Where no cache can be written (a read-only install without a writable home
    or $NUMBA_CACHE_DIR), numba refuses to cache at all: the law is then compiled in every process
    (about 6 s), with one warning that says how to avoid it."""
    try:
        return njit(cache=True)(function)
    except RuntimeError as err:
        if "no locator available" not in str(err):
            raise
        if not _uncached:
            warnings.warn("cirl-mujoco: no writable cache for the compiled arm law; it is compiled in every "
                          "process. Set NUMBA_CACHE_DIR to a writable folder to compile it once.",
                          RuntimeWarning, stacklevel=2)
        _uncached.append(function.__name__)
        return njit(function)


_uncached: list[str] = []  # the functions compiled without a cache (see _compiled)


def pack_segment(start, axis, yaw0: float, dyaw: float, t0: float, duration: float) -> np.ndarray:
    """A segment in the layout the compiled functions read (see the module docstring)."""
    length2 = axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]
    return np.array([*start, *axis, yaw0, dyaw, t0, duration, length2], dtype=np.float64)


@_compiled
def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk phase and its time derivative (per unit of s) at normalised time s in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) * (1.0 - s)


@_compiled
def reference(segment: np.ndarray, t: float) -> tuple[float, float, float, float, float, float, float, float]:
    """The segment's reference at time t: position (3), velocity (3), yaw, yaw rate."""
    duration = segment[_DURATION]
    phase, rate = min_jerk((t - segment[_T0]) / duration)
    rate = rate / duration
    return (segment[0] + phase * segment[3], segment[1] + phase * segment[4], segment[2] + phase * segment[5],
            rate * segment[3], rate * segment[4], rate * segment[5],
            segment[_YAW0] + phase * segment[_DYAW], rate * segment[_DYAW])


@_compiled
def deviation(segment: np.ndarray, x: float, y: float, z: float) -> float:
    """Distance of the point (x, y, z) from the segment (the straight line from its start along its
    axis, clamped to its ends)."""
    dx, dy, dz = x - segment[0], y - segment[1], z - segment[2]
    length2 = segment[_LENGTH2]
    u = 0.0
    if length2 >= 1e-18:
        u = min(1.0, max(0.0, (dx * segment[3] + dy * segment[4] + dz * segment[5]) / length2))
    ex, ey, ez = dx - u * segment[3], dy - u * segment[4], dz - u * segment[5]
    return math.sqrt(ex * ex + ey * ey + ez * ez)


@_compiled
def orientation_error(yaw: float, hold: bool, rotation: np.ndarray, site_mat: np.ndarray) -> tuple[float, float, float]:
    """Small-angle rotation vector taking the site's orientation R (`site_mat`, mjData.site_xmat's
    row-major 9) to the target T: the axial part of T · Rᵀ. T is `rotation` (3 × 3, the site's axes
    as columns) where `hold`, else the tool pointing down with its x axis (the fingers' closing
    direction) at `yaw` about world z."""
    target = np.empty((3, 3))
    if hold:
        target[:, :] = rotation
    else:
        c, s = math.cos(yaw), math.sin(yaw)
        target[0, 0], target[0, 1], target[0, 2] = c, s, 0.0
        target[1, 0], target[1, 1], target[1, 2] = s, -c, 0.0
        target[2, 0], target[2, 1], target[2, 2] = 0.0, 0.0, -1.0
    e = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            row = 3 * j
            e[i, j] = target[i, 0] * site_mat[row] + target[i, 1] * site_mat[row + 1] + target[i, 2] * site_mat[row + 2]
    return 0.5 * (e[2, 1] - e[1, 2]), 0.5 * (e[0, 2] - e[2, 0]), 0.5 * (e[1, 0] - e[0, 1])


@_compiled
def track_segment(t: float, segment: np.ndarray, gains: np.ndarray, hold: bool, rotation: np.ndarray,
                  site_pos: np.ndarray, site_mat: np.ndarray, jacobian: np.ndarray, columns: np.ndarray,
                  limits: np.ndarray, ctrl: np.ndarray) -> float:
    """One differential-IK update: writes the arm's joint velocities into `ctrl` (its six actuators,
    in the order of `columns`) and returns the tool point's distance from the segment.

    twist = (ṗ_ref + k_p (p_ref − p), ω_ref + k_o e(R_ref, R)), q̇ = Jᵀ (J Jᵀ + λ I)⁻¹ twist, the
    solve by Cholesky (J Jᵀ + λ I is symmetric positive definite for λ > 0; a non-finite Jacobian
    gives NaNs, which MuJoCo reports as an instability). q̇ is scaled down as a whole where a joint
    would exceed its limit, so the direction of motion is kept. `gains` is (k_p, k_o, λ); `jacobian`
    mj_jacSite's 6 × nv (translation rows, then rotation), of which `columns` are the arm's."""
    rx, ry, rz, vx, vy, vz, yaw_ref, yaw_rate = reference(segment, t)
    px, py, pz = site_pos[0], site_pos[1], site_pos[2]
    off = deviation(segment, px, py, pz)
    kp, ko, damping = gains[0], gains[1], gains[2]
    ex, ey, ez = orientation_error(yaw_ref, hold, rotation, site_mat)
    twist = np.empty(6)
    twist[0], twist[1], twist[2] = vx + kp * (rx - px), vy + kp * (ry - py), vz + kp * (rz - pz)
    twist[3], twist[4], twist[5] = ko * ex, ko * ey, ko * ez + yaw_rate
    n = columns.shape[0]
    jac = np.empty((6, n))
    for r in range(6):
        for c in range(n):
            jac[r, c] = jacobian[r, columns[c]]
    # Cholesky factor L of the damped Gram matrix, row by row.
    low = np.zeros((6, 6))
    for i in range(6):
        for j in range(i + 1):
            g = 0.0
            for c in range(n):
                g += jac[i, c] * jac[j, c]
            if i == j:
                g += damping
            for k in range(j):
                g -= low[i, k] * low[j, k]
            low[i, j] = math.sqrt(g) if i == j else g / low[j, j]
    y = np.empty(6)
    for i in range(6):
        v = twist[i]
        for k in range(i):
            v -= low[i, k] * y[k]
        y[i] = v / low[i, i]
    for i in range(5, -1, -1):
        v = y[i]
        for k in range(i + 1, 6):
            v -= low[k, i] * y[k]
        y[i] = v / low[i, i]
    qd = np.empty(n)
    excess = 0.0
    for c in range(n):
        v = 0.0
        for r in range(6):
            v += jac[r, c] * y[r]
        qd[c] = v
        excess = max(excess, abs(v / limits[c]))
    for c in range(n):
        ctrl[c] = qd[c] / excess if excess > 1.0 else qd[c]
    return off


def compile_now() -> None:
    """Compile (or load from the cache) every function here for the argument types the controllers
    pass, so the first physical episode after an install does not pay numba's compile time (about
    6 s on 2 cores). `make install` calls it; tests/test_arm_law.py checks that an episode then
    adds no signature."""
    segment = pack_segment([0.0, 0.0, 0.0], [0.1, 0.0, 0.0], 0.0, 0.0, 0.0, 1.0)
    min_jerk(0.5)
    reference(segment, 0.5)
    deviation(segment, 0.0, 0.0, 0.0)
    rotation, site_mat = np.eye(3), np.eye(3).ravel()
    orientation_error(0.0, False, rotation, site_mat)
    track_segment(0.5, segment, np.array([1.0, 1.0, 0.01]), False, rotation, np.zeros(3), site_mat,
                  np.eye(6, 9), np.arange(6, dtype=np.int64), np.ones(6), np.zeros(6))


COMPILED = (min_jerk, reference, deviation, orientation_error, track_segment)
