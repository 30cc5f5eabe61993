"""The compiled arm control law (sim/arm_law.py) against the same law written independently in
numpy (np.linalg.solve, matrix products), and its bits against memory layout."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cirl_mujoco.sim import arm_law
from cirl_mujoco.sim.controllers import tool_rotation


def _random_case(rng):
    nv = 9
    jacobian = rng.normal(size=(6, nv)) * 0.3
    columns = np.sort(rng.choice(nv, size=6, replace=False)).astype(np.int64)  # the arm's, among all dofs
    rotation = tool_rotation(rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 1.4))
    site_rotation = tool_rotation(rng.uniform(-math.pi, math.pi), rng.uniform(0.0, 0.1))
    start, axis = rng.normal(size=3) * 0.3, rng.normal(size=3) * 0.2
    segment = arm_law.pack_segment(start.tolist(), axis.tolist(), rng.uniform(-3, 3), rng.uniform(-1, 1),
                                   rng.uniform(0, 2), rng.uniform(0.3, 2))
    t = segment[8] + rng.uniform(-0.2, 1.2) * segment[9]
    site_pos = start + rng.uniform(0, 1) * axis + rng.normal(size=3) * 0.01
    gains = np.array([rng.uniform(1, 20), rng.uniform(1, 20), rng.uniform(1e-4, 1e-1)])
    limits = rng.uniform(0.2, 2.0, size=6)
    return t, segment, gains, rotation, site_pos, site_rotation, jacobian, columns, limits


def _numpy_law(t, segment, gains, hold, rotation, site_pos, site_rotation, jacobian, columns, limits):
    """The law as plain numpy, from its definition (controllers.py's module docstring)."""
    start, axis, yaw0, dyaw, t0, duration = segment[:3], segment[3:6], segment[6], segment[7], segment[8], segment[9]
    s = min(max((t - t0) / duration, 0.0), 1.0)
    phase, rate = s**3 * (10 - 15 * s + 6 * s**2), 30 * s**2 * (1 - s) ** 2 / duration
    p_ref, v_ref, yaw = start + phase * axis, rate * axis, yaw0 + phase * dyaw
    u = np.clip(np.dot(site_pos - start, axis) / np.dot(axis, axis), 0.0, 1.0)
    off = np.linalg.norm(site_pos - (start + u * axis))
    c, sn = math.cos(yaw), math.sin(yaw)
    target = rotation if hold else np.array([[c, sn, 0.0], [sn, -c, 0.0], [0.0, 0.0, -1.0]])
    e = target @ site_rotation.T
    error = 0.5 * np.array([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]])
    twist = np.concatenate([v_ref + gains[0] * (p_ref - site_pos), gains[1] * error + [0.0, 0.0, rate * dyaw]])
    jac = jacobian[:, columns]
    qd = jac.T @ np.linalg.solve(jac @ jac.T + gains[2] * np.eye(6), twist)
    excess = np.max(np.abs(qd) / limits)
    return (qd / excess if excess > 1 else qd), off, error, yaw


@pytest.mark.parametrize("hold", [False, True])
def test_the_compiled_law_equals_the_numpy_law(hold):
    rng = np.random.default_rng(7)
    for _ in range(200):
        t, segment, gains, rotation, site_pos, site_rotation, jacobian, columns, limits = _random_case(rng)
        ctrl = np.zeros(6)
        off = arm_law.track_segment(t, segment, gains, hold, rotation, site_pos, site_rotation.ravel().copy(),
                                    jacobian, columns, limits, ctrl)
        expected, expected_off, expected_error, yaw = _numpy_law(t, segment, gains, hold, rotation, site_pos,
                                                            site_rotation, jacobian, columns, limits)
        scale = max(1.0, float(np.max(np.abs(expected))))
        assert np.max(np.abs(ctrl - expected)) < 1e-9 * scale
        assert off == pytest.approx(expected_off, abs=1e-14)
        error = arm_law.orientation_error(yaw, hold, rotation, site_rotation.ravel().copy())
        assert np.allclose(error, expected_error, atol=1e-14)


def test_the_law_scales_an_excessive_velocity_down_as_a_whole():
    rng = np.random.default_rng(3)
    t, segment, gains, rotation, site_pos, site_rotation, jacobian, columns, limits = _random_case(rng)
    limits = np.full(6, 1e-3)
    ctrl = np.zeros(6)
    arm_law.track_segment(t, segment, gains, False, rotation, site_pos, site_rotation.ravel().copy(), jacobian,
                          columns, limits, ctrl)
    unscaled, _, _, _ = _numpy_law(t, segment, gains, False, rotation, site_pos, site_rotation, jacobian, columns,
                                np.full(6, 1e9))
    assert np.max(np.abs(ctrl) / limits) == pytest.approx(1.0)
    assert np.allclose(ctrl / np.linalg.norm(ctrl), unscaled / np.linalg.norm(unscaled))


def test_the_bits_do_not_depend_on_where_the_operands_lie_in_memory():
    """BLAS gave the same product different last bits at different alignments of the Jacobian
    (docs/physics.md §5); the compiled law's loops do not."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        t, segment, gains, rotation, site_pos, site_rotation, jacobian, columns, limits = _random_case(rng)
        results = []
        for offset in range(8):  # the Jacobian at 8 different 8-byte offsets from a 64-byte boundary
            raw = np.zeros(jacobian.size + 16)
            shift = (-raw.ctypes.data // 8) % 8 + offset
            moved = raw[shift:shift + jacobian.size].reshape(jacobian.shape)
            moved[:] = jacobian
            ctrl = np.zeros(6)
            arm_law.track_segment(t, segment, gains, False, rotation, site_pos, site_rotation.ravel().copy(), moved,
                                  columns, limits, ctrl)
            results.append(ctrl.tobytes())
        assert len(set(results)) == 1


def test_a_non_finite_jacobian_gives_non_finite_velocities_for_the_executor_to_report():
    rng = np.random.default_rng(5)
    t, segment, gains, rotation, site_pos, site_rotation, jacobian, columns, limits = _random_case(rng)
    jacobian[2, columns[3]] = np.nan
    ctrl = np.zeros(6)
    arm_law.track_segment(t, segment, gains, False, rotation, site_pos, site_rotation.ravel().copy(), jacobian,
                          columns, limits, ctrl)
    assert not np.all(np.isfinite(ctrl))


def test_compile_now_covers_every_signature_an_episode_uses():
    """An episode after compile_now() compiles nothing more: the controllers pass the argument
    types it compiled for (a view of another layout would compile, and cost, a second version)."""
    import cirl_mujoco

    arm_law.compile_now()
    before = {f.__name__: list(f.signatures) for f in arm_law.COMPILED}
    assert all(len(s) == 1 for s in before.values()), before
    runs = (("office-supplies", {"scene": {"objects": "mixed-tall"}}),
            ("office-supplies", {"scene": {"controller": "osc"}}), ("chef-world-small", {}), ("goal-reaching", {}))
    for task, overrides in runs:
        cirl_mujoco.load(task, seed=8, overrides=overrides).run_episode(record=False)
    assert {f.__name__: list(f.signatures) for f in arm_law.COMPILED} == before


def test_an_abstract_evaluation_does_not_import_numba(tmp_path):
    code = ("import sys; from cirl_mujoco.cli import main; "
            f"main(['evaluate', 'office-supplies', '--robot', 'irl', '--human', 'expert', '--episodes', '2', "
            f"'--abstract', '--out', {str(tmp_path / 'out')!r}]); print('numba' in sys.modules)")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "False"


def test_a_read_only_install_compiles_the_law_uncached_with_one_warning(tmp_path):
    """Where neither the package's folder nor the home can be written, numba refuses to cache; the
    law then compiles per process and says so once, instead of failing at import."""
    folder = tmp_path / "ro"
    folder.mkdir()
    (folder / "arm_law.py").write_text(Path(arm_law.__file__).read_text())
    script = (f"mount --bind {folder} {folder} && mount -o remount,bind,ro {folder} && "
              f"env -u NUMBA_CACHE_DIR HOME={folder} {sys.executable} -W default -c "
              f"\"import sys; sys.path.insert(0, '{folder}'); import arm_law; arm_law.compile_now(); "
              f"print(len(arm_law._uncached))\"")
    result = subprocess.run(["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=300)
    if result.returncode != 0 and "Traceback" not in result.stderr:  # unshare or mount refused, not Python
        pytest.skip(f"no private read-only mount here: {result.stderr.strip()[:200]}")
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["5"]
    assert result.stderr.count("no writable cache for the compiled arm law") == 1
