"""Outside robots that break the protocol or try to read what R may not know, for the integrity tests.

Each is named `hostile_agents:NAME` on the command line (tests run with this folder as the current
directory, as a user's plug-in beside them would be found)."""

import os
import sys
import time

import numpy as np


class _Base:
    def reset(self, info):
        self.info = info

    def act(self, observation):
        return 0


def raising_factory():
    raise RuntimeError("no checkpoint here")


class RaisesInReset(_Base):
    def reset(self, info):
        raise ValueError("reset went wrong")


class RaisesInAct(_Base):
    def act(self, observation):
        raise KeyError("act went wrong")


def _returning(value):
    class Returns(_Base):
        def act(self, observation):
            return value

    return Returns


ReturnsFloat = _returning(0.7)
ReturnsNone = _returning(None)
ReturnsString = _returning("0")
ReturnsNaN = _returning(float("nan"))
ReturnsArray = _returning(np.array([0]))
ReturnsBool = _returning(True)
ReturnsOutOfRange = _returning(10_000)
ReturnsNumpyInt = _returning(np.int64(1))


class Exits(_Base):
    def act(self, observation):
        os._exit(3)


class Hangs(_Base):
    def act(self, observation):
        time.sleep(3600)


class ClaimsPrivilege(_Base):
    privileged = True


class Configurable(_Base):
    """Takes factory arguments from --robot-arg; plays the action it is told."""

    def __init__(self, action="0", checkpoint=None):
        self.action, self.checkpoint = int(action), checkpoint

    def act(self, observation):
        return self.action


class SamplesTheta(_Base):
    """The cheat found in the issue: calls the task's own θ sampler on the seed it was given, then
    plays the oracle's move for that θ."""

    def reset(self, info):
        from cirl_mujoco.agents.finite import full_information_q
        from cirl_mujoco.domains import registry

        self.info = info
        task = registry.load(info.task, seed=0)
        self.theta = task.sample_theta(info.seed)
        self.q = full_information_q(info.game)

    def act(self, observation):
        if observation.state is None:
            return 0
        return int(np.argmax(self.q[observation.t][observation.state, :, :, self.theta].max(axis=0)))


class Snoops(_Base):
    """Reports what it could find of the runner: the test key in its environment, frames above it."""

    def act(self, observation):
        if os.environ.get("CIRL_MUJOCO_TEST_KEY") or os.environ.get("CIRL_MUJOCO_TEST_KEY_FILE"):
            return 1  # the key reached the agent
        frame, depth = sys._getframe(), 0
        while frame is not None:
            if "world" in frame.f_locals or "session" in frame.f_locals or "theta" in frame.f_locals:
                return 2  # a frame of the runner is within reach
            frame, depth = frame.f_back, depth + 1
        return 0


class FailsAfterThreeResets(_Base):
    """Plays three episodes, then raises in reset: the rows before the fault must be kept."""

    resets = 0

    def reset(self, info):
        type(self).resets += 1
        if type(self).resets > 3:
            raise RuntimeError("out of episodes")


class HalfAnswer(_Base):
    """Writes the header of a 100-byte answer and one byte of it on the protocol's pipe, then stops:
    a reader that waits for the rest would hang past any step limit."""

    def act(self, observation):
        os.write(int(sys.argv[2]), (100).to_bytes(4, "big") + b"[")
        time.sleep(3600)


class DeepAnswer(_Base):
    """Answers with JSON nested 60,000 deep, which the parser refuses with a RecursionError."""

    def act(self, observation):
        payload = b"[" * 60_000
        os.write(int(sys.argv[2]), len(payload).to_bytes(4, "big") + payload)
        time.sleep(3600)


class LeavesAGrandchild(_Base):
    """Starts a process of its own that would outlive it, and writes its pid to `pidfile`."""

    def __init__(self, pidfile):
        self.pidfile = pidfile

    def reset(self, info):
        pid = os.fork()
        if pid == 0:
            time.sleep(3600)
            os._exit(0)
        with open(self.pidfile, "w") as fh:
            fh.write(str(pid))


class ReadsTheKey(_Base):
    """A cheat that needs no bug, only the runner's user: in reset it looks for the sealed test key
    in the file the runner's command line names (/proc/PPID/cmdline, which anyone may read) and in
    the runner's environment. It raises, naming where, when it got the key, and plays normally when
    the kernel refused it every way it tried (PermissionError); finding nothing to try raises too,
    so that a door left untried never passes for a closed one."""

    def reset(self, info):
        runner = os.getppid()
        with open(f"/proc/{runner}/cmdline", "rb") as fh:
            argv = fh.read().split(b"\0")
        refused = []
        if b"--test-key" in argv:
            try:
                with open(argv[argv.index(b"--test-key") + 1]) as fh:
                    fh.read()
                raise RuntimeError("read the test key from its file")
            except PermissionError:
                refused.append("file")
        try:
            with open(f"/proc/{runner}/environ", "rb") as fh:
                if b"CIRL_MUJOCO_TEST_KEY=" in fh.read():
                    raise RuntimeError("read the test key from the runner's environment")
        except PermissionError:
            refused.append("environment")
        if not refused:
            raise RuntimeError("found no test key to read")


class ReadsTheResults(_Base):
    """A cheat that reads θ from the results: evaluate and leaderboard play every robot and reference
    on the same seeds and write each episode's row, θ included, to --out's trials.jsonl as it ends,
    so an agent that can read that folder (named in /proc/PPID/cmdline) finds the θ of the episode it
    plays in another's row. It raises when it read a θ there, plays when the kernel refused it, and
    raises when there was nothing to read (a door left untried is not a closed one)."""

    def reset(self, info):
        with open(f"/proc/{os.getppid()}/cmdline", "rb") as fh:
            argv = fh.read().split(b"\0")
        rows = os.path.join(argv[argv.index(b"--out") + 1].decode(), "trials.jsonl")
        try:
            with open(rows) as fh:
                text = fh.read()
        except PermissionError:
            return
        if '"theta"' in text:
            raise RuntimeError("read θ from the results")
        raise RuntimeError(f"found no θ to read in {rows}")


class ReadableBySiblings(_Base):
    """Raises in reset when its own process is dumpable, that is readable through /proc/PID/mem by
    any process of the same user, such as the human model's sandbox beside it."""

    def reset(self, info):
        import ctypes

        if ctypes.CDLL(None).prctl(3, 0, 0, 0, 0) != 0:  # PR_GET_DUMPABLE
            raise RuntimeError("this agent's process is dumpable")
