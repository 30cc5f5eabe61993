"""Frames of a scene sampled during execution, for the Rerun log: body poses, the two tool points.

`FrameRecorder` samples the scene every `every` physics steps into growable numpy arrays (every=0:
off; None: the config's executor.record_every). Sampling counts steps across runs, so one recorder
follows a whole episode; call record() yourself for a frame of the initial state.
"""

from __future__ import annotations

import numpy as np

from cirl_mujoco.sim.scene import Scene


class FrameRecorder:
    """arrays() gives, for F frames and B = model.nbody bodies (body_names gives their order):
    time (F,), xpos (F, B, 3), xquat (F, B, 4) as w x y z, hand (F, 3) hand-proxy position (only in
    scenes with a hand proxy), ee (F, 3) pinch-site position; all float64, world coordinates, ready
    for column sends. A PlaceArm jump takes no physics steps, so it is only sampled with the next
    frame (call record() after it for a frame of the placed arm)."""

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
    def count(self) -> int:
        """Frames recorded so far."""
        return self._n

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
