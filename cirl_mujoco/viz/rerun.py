"""Rerun logging: the only module that imports rerun.

One `EpisodeRecording` per .rrd file. The scene's geometry is logged once (static) through
rerun-loader-mjcf; body transforms, paths and counts arrive in bulk after each executed action as
column sends (one `send_columns` per entity instead of one `rr.log` per frame, which at ~77 µs a call
would dominate a physical episode). Beliefs and decisions are logged per decision, which is rare.

Time lines: `sim_time` (seconds of simulated physics) for everything physical, and `decision`
(an integer step of the abstract game) for beliefs and decisions, so the belief plots line up with
the physical motion that produced each observation.
"""

from __future__ import annotations

import functools
import os
import time
import types
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun_loader_mjcf import MJCFLogger, MJCFRecorder

from cirl_mujoco.errors import UserError

SCENE = "scene"
TIMELINE = "sim_time"
DECISION = "decision"


def _beside_scene(scene_name: str, extra_contents: list[str], plots: list) -> rrb.Blueprint:
    """Every task's layout: the 3D scene over the decision log, beside a column of plots, with
    `sim_time` the active timeline (the viewer would otherwise open on its own `log_time`, where the
    physics, sent in bulk after the episode, all sits at one instant)."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(name=scene_name, origin="/", contents=[f"{SCENE}/**", "paths/**", *extra_contents]),
                rrb.TextLogView(name="decisions", origin="decisions"),
                row_shares=[4, 1],
            ),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
        collapse_panels=True,
    )


def default_blueprint() -> rrb.Blueprint:
    """Office supplies: R's belief over θ when it acts (bar chart, and its mean over time) and the
    tray counts read back after each action."""
    return _beside_scene("scene", [], [
        rrb.BarChartView(name="R's belief over θ", origin="belief/current"),
        rrb.TimeSeriesView(name="belief mean", origin="belief/mean"),
        rrb.TimeSeriesView(name="tray counts", origin="counts"),
    ])


def goal_reaching_blueprint() -> rrb.Blueprint:
    """Goal reaching: the grid and RBF markers in 3D, the reward maps and R's θ̂ per IRL step."""
    return _beside_scene("scene", ["rbf/**"], [
        rrb.Horizontal(
            rrb.Spatial2DView(name="true reward", origin="reward/true"),
            rrb.Spatial2DView(name="inferred reward", origin="reward/inferred"),
        ),
        rrb.TimeSeriesView(name="θ̂ per IRL iteration", origin="irl/theta_hat"),
    ])


def chef_world_blueprint() -> rrb.Blueprint:
    """ChefWorld: R's belief over recipes (now, and each recipe's probability over time), the pot."""
    return _beside_scene("kitchen", [], [
        rrb.BarChartView(name="belief over recipes", origin="belief/current"),
        rrb.TimeSeriesView(name="recipe probabilities", origin="belief/theta"),
        rrb.TimeSeriesView(name="pot contents", origin="counts"),
    ])


def _timed(method):
    """Adds the wall time of each call to `self.seconds`: the logging cost an episode pays."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return method(self, *args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start

    return wrapper


class EpisodeRecording:
    """Writes one episode's .rrd: scene, transforms, paths, beliefs, counts, decisions.

    The file is written to a temporary name and moved into place by `close()`, so a failed run
    never leaves a half-written .rrd where the user asked for one. `seconds` is the wall time spent
    in this object so far, opening and the final flush included.
    """

    seconds = 0.0

    @_timed
    def __init__(
        self,
        path: str | Path,
        model,
        application_id: str = "cirl-mujoco",
        recording_id: str = "0",
        blueprint: rrb.Blueprint | None = None,
    ):
        self.path = Path(path)
        self._partial = self.path.with_name(self.path.name + ".partial")
        if self.path.is_dir():
            raise UserError(f"cannot write {self.path}: it is a directory")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UserError(f"cannot write {self.path}: {err.strerror or err}") from None
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id)
        self.rec.save(str(self._partial), default_blueprint=blueprint or default_blueprint())
        self._paths: dict[str, list[np.ndarray]] = {}
        try:
            self.rec.set_time(TIMELINE, duration=0.0)
            self._mjcf = MJCFLogger(model, entity_path_prefix=SCENE)
            self._mjcf.log_model(recording=self.rec)
        except BaseException:
            self.abandon()  # the caller never gets an object to abandon
            raise

    # --- physics, in bulk -------------------------------------------------------------------
    @_timed
    def log_frames(self, times: np.ndarray, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Every body's pose at each recorded time (xquat in MuJoCo's wxyz; converted inside)."""
        if len(times) == 0:
            return
        recorder = MJCFRecorder(self._mjcf, timeline_name=TIMELINE, recording=self.rec)
        for t, pos, quat in zip(times, xpos, xquat, strict=True):
            recorder.record(types.SimpleNamespace(time=float(t), xpos=pos, xquat=quat))
        recorder.flush()

    @_timed
    def log_path(self, name: str, times: np.ndarray, points: np.ndarray, color) -> None:
        """Grow the line strip `paths/<name>` over time (the full path so far at each time)."""
        if len(times) == 0:
            return
        pieces = self._paths.setdefault(name, [])
        pieces.append(np.asarray(points, dtype=np.float32))
        strip = np.concatenate(pieces)
        self.rec.set_time(TIMELINE, duration=float(times[-1]))
        self.rec.log(f"paths/{name}", rr.LineStrips3D([strip], colors=[color], radii=[0.004]))

    @_timed
    def log_static_path(self, name: str, points: np.ndarray, color) -> None:
        """A whole path at once (e.g. an abstract path through cell centres), `paths/<name>`."""
        strip = np.asarray(points, dtype=np.float32)
        self.rec.log(f"paths/{name}", rr.LineStrips3D([strip], colors=[color], radii=[0.003]), static=True)

    @_timed
    def log_markers(self, name: str, positions: np.ndarray, colors, radii, labels) -> None:
        self.rec.log(
            name, rr.Points3D(positions, colors=colors, radii=radii, labels=labels, show_labels=True), static=True
        )

    @_timed
    def log_image(self, name: str, values: np.ndarray, vmin: float, vmax: float) -> None:
        """A scalar map as a colour image (row 0 at the bottom, like the grid's y axis)."""
        from matplotlib import colormaps

        scaled = (np.asarray(values, float) - vmin) / max(vmax - vmin, 1e-12)
        rgb = (colormaps["RdYlGn"](np.clip(scaled, 0, 1))[..., :3] * 255).astype(np.uint8)
        self.rec.log(name, rr.Image(np.ascontiguousarray(rgb[::-1])), static=True)

    @_timed
    def log_series(self, name: str, timeline: str, values: np.ndarray) -> None:
        """values [N, d] as d scalar series `name/<i>` over the integer time line `timeline`."""
        values = np.asarray(values, dtype=np.float64)
        index = [rr.TimeColumn(timeline, sequence=np.arange(len(values)))]
        for i in range(values.shape[1]):
            self.rec.send_columns(f"{name}/{i}", indexes=index, columns=rr.Scalars.columns(scalars=values[:, i]))

    @_timed
    def log_counts(self, times: np.ndarray, counts: dict[str, np.ndarray]) -> None:
        """Counts over sim time (tray counts, the pot's contents), one series per name."""
        if len(times) == 0:
            return
        index = [rr.TimeColumn(TIMELINE, duration=np.asarray(times, dtype=np.float64))]
        for name, values in counts.items():
            self.rec.send_columns(
                f"counts/{name}", indexes=index, columns=rr.Scalars.columns(scalars=np.asarray(values, float))
            )

    # --- decisions, rare --------------------------------------------------------------------
    def _at(self, step: int, sim_time: float) -> None:
        self.rec.set_time(DECISION, sequence=step)
        self.rec.set_time(TIMELINE, duration=sim_time)

    @_timed
    def log_belief(self, label: str, step: int, sim_time: float, probs: np.ndarray, theta, mean=None) -> None:
        """R's belief as a bar chart over Θ (`belief/<label>`), and as series: its mean when `mean`
        is given (a Θ with coordinates), else each θ's probability (`belief/theta/<i>`, a finite Θ
        of labels such as recipes)."""
        self._at(step, sim_time)
        self.rec.log(f"belief/{label}", rr.BarChart(np.asarray(probs, float), abscissa=np.asarray(theta, float)))
        if mean is None:
            for i, p in enumerate(probs):
                self.rec.log(f"belief/theta/{i}", rr.Scalars([float(p)]))
            return
        for i, m in enumerate(np.atleast_1d(mean)):
            suffix = "" if np.ndim(mean) == 0 else f"/{i}"
            self.rec.log(f"belief/mean{suffix}", rr.Scalars([float(m)]))

    @_timed
    def log_decision(self, step: int, sim_time: float, text: str) -> None:
        self._at(step, sim_time)
        self.rec.log("decisions", rr.TextLog(text, level="INFO"))

    @_timed
    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
        os.replace(self._partial, self.path)

    def abandon(self) -> None:
        """Drop the partial file (the run failed; nothing half-written is left behind)."""
        self.rec.disconnect()
        self._partial.unlink(missing_ok=True)


def entity_paths(path: str | Path) -> set[str]:
    """Every entity path in an .rrd file (for tests and for checking a run's output)."""
    from rerun.chunk import RrdReader

    return {str(chunk.entity_path) for chunk in RrdReader(str(path)).stream()}


class DecisionLog:
    """The episode loop's log (episode.EpisodeLog) written into an `EpisodeRecording`: each decision
    and each execution, as text on the decision time line."""

    def __init__(self, recording: EpisodeRecording):
        self.recording = recording
        # The latest decision step: executions belong to it (a joint step may execute two plans).
        self._step = 0

    def decision(self, step, sim_time, text) -> None:
        self._step = step
        self.recording.log_decision(step, sim_time, text)

    def executed(self, execution) -> None:
        self.recording.log_decision(
            self._step, execution.sim_time,
            f"{execution.actor} finished: {execution.status} ({execution.physics_steps} physics steps)",
        )


class GameBeliefLog(DecisionLog):
    """A DecisionLog that also plots R's belief over a finite game's Θ when R acts."""

    def __init__(self, recording: EpisodeRecording, game, plot_mean: bool = True):
        super().__init__(recording)
        self.theta, self.plot_mean = game.theta_values, plot_mean

    def belief(self, label, step, sim_time, belief) -> None:
        mean = belief.mean(self.theta) if self.plot_mean else None
        self.recording.log_belief(label, step, sim_time, belief.probs, self.theta, mean)


HAND_COLOR = (230, 150, 60)
ARM_COLOR = (60, 140, 230)


def log_physics(recording: EpisodeRecording, scene, frames: dict, results, count_log) -> None:
    """After an episode: all body transforms, the read-back counts and both agents' paths, in bulk.

    `frames` is `FrameRecorder.arrays()`; `results` the executor's results in execution order, whose
    cumulative sim time splits the paths so each grows at the end of the action that drew it;
    `count_log` the [(sim_time, {name: count})] the world read back after each plan (the tray
    counts, the pot's contents), plotted as step series. The hand path is skipped in scenes without
    a hand proxy.
    """
    times = frames["time"]
    recording.log_frames(times, frames["xpos"], frames["xquat"])
    if count_log and count_log[0][1]:
        count_times = np.array([t for t, _ in count_log])
        names = list(count_log[0][1])
        recording.log_counts(count_times, {n: np.array([c[n] for _, c in count_log]) for n in names})
    start = 0.0
    for result in results:
        end = start + result.sim_seconds
        window = (times > start - 1e-12) & (times <= end + 1e-12)
        if "hand" in frames:
            recording.log_path("human_hand", times[window], frames["hand"][window], HAND_COLOR)
        recording.log_path("robot_end_effector", times[window], frames["ee"][window], ARM_COLOR)
        start = end
