"""Outside agents run in a process of their own and talk to the runner only through messages.

A robot or human model named `module:attr` or by an installed entry point is code the benchmark
does not trust: in the runner's process it could walk the call stack to the world and read θ, call
the task's samplers on the episode's root seed, or read the test key from the environment. So it is
built and played in a fresh Python interpreter (agents/sandbox_child.py), started with the
environment less the test key, and all it ever receives is what the protocol gives it: the factory's
options, `reset(info)` with the TaskInfo (HumanInfo for a human model), `act(observation)`.

Everything that can go wrong with it is its fault and reported as such (errors.AgentFault, one line
naming the agent, the step and the cause): its factory, reset or act raising; an answer that is not
an integer action (a float is not truncated, None or a string not taken for 0); the process exiting;
no answer within the limits (`episode.setup_timeout` for the factory and each reset, which may
solve a game, `episode.step_timeout`, also `--step-timeout`, for each act). A process that ran over
is killed; every child dies with the process that started it, SIGKILL included. Given an agent
user (agents/agent_user.py), the process is started as that user, so the files, memory and signals
of the runner's user are out of its reach too.
"""

from __future__ import annotations

import atexit
import ctypes
import dataclasses
import json
import os
import pickle
import signal
import subprocess
import sys
import time
import weakref
from dataclasses import dataclass

from cirl_mujoco.agents.sandbox_child import recv_frame, send_frame
from cirl_mujoco.errors import AgentFault, UserError
from cirl_mujoco.splits import scrubbed_environment

_LIVE: weakref.WeakSet = weakref.WeakSet()
_MAX_ANSWER = 1 << 16  # bytes: an answer is a status and an integer or one line


@dataclass(frozen=True)
class Limits:
    """Seconds an outside agent may take: to be built and for each reset, and for each act."""

    setup: float = 60.0
    step: float = 5.0


def _die_with_parent() -> None:  # runs in the child between fork and exec
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG


def _keep_out_of_this_process() -> None:
    """Make this (the runner's) process non-dumpable before it starts an agent: a process of the same
    user can then no longer read its memory or environment through /proc, nor ptrace it (the test key
    is in both). It does not stop an agent running as root, which may read anything: run entrants as
    a user of their own (--agent-user)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(4, 0, 0, 0, 0)  # PR_SET_DUMPABLE


_CHILD_MAIN = "import sys; from cirl_mujoco.agents.sandbox_child import main; sys.exit(main(sys.argv[1:]))"


class SandboxedAgent:
    """A proxy with `reset(info)` and `act(observation)` for the outside agent `name` ("robot" or
    "human model" is `kind`), built in its own process with the factory's keyword `options`, as the
    OS user `user` where one is given (else as this process's user)."""

    def __init__(self, name: str, kind: str, options: dict, limits: Limits = Limits(), user: str | None = None):
        self.name, self.kind, self.options, self.limits, self.user = name, kind, dict(options), limits, user
        self.label = f"{kind} '{name}'"
        self._process: subprocess.Popen | None = None
        self._start()

    # --- the child process ----------------------------------------------------------------------

    def _start(self) -> None:
        _keep_out_of_this_process()
        child_in, parent_out = os.pipe()
        parent_in, child_out = os.pipe()
        # Not `-m cirl_mujoco.agents.sandbox_child`: importing the package imports that module first,
        # and runpy then warns on stderr, a second line under every one-line error.
        command = [sys.executable, "-c", _CHILD_MAIN, str(child_in), str(child_out)]
        env, as_user = scrubbed_environment(), {}
        if self.user is not None:  # looked up here: a forked worker or a Ray node starts its own
            from cirl_mujoco.agents.agent_user import lookup

            user = lookup(self.user)
            env, as_user = user.environment(env), user.popen_options()
        try:
            # A session of its own, so that closing it stops whatever the agent started too. The user
            # is switched before preexec_fn runs, which must come after: a switch clears PDEATHSIG.
            self._process = subprocess.Popen(
                command, pass_fds=(child_in, child_out), env=env, stdin=subprocess.DEVNULL,
                preexec_fn=_die_with_parent, start_new_session=True, **as_user,
            )
        except OSError as err:
            os.close(parent_in)
            os.close(parent_out)
            who = "" if self.user is None else f" as user {self.user}"
            raise UserError(f"cannot start {self.label}{who}: {err.strerror or err}") from None
        finally:
            os.close(child_in)
            os.close(child_out)
        self._pid = os.getpid()
        self._rx, self._tx = parent_in, parent_out
        self._sent_game = None
        _LIVE.add(self)
        self._ask(("build", self.name, self.kind, self.options, list(sys.path)), self.limits.setup,
                  "while being built")

    def _ask(self, message: tuple, limit: float, step):
        """Send `message` and return the child's answer, or raise the agent's fault.

        Messages go out pickled with the standard pickler (multiprocessing's would hand torch tensors
        over as shared memory); answers come back as JSON of [status, value], which a hostile
        child cannot turn into code here the way a pickle could."""
        try:
            send_frame(self._tx, pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))
        except OSError:
            raise self._fault(step, self._exit_cause()) from None
        try:
            raw = recv_frame(self._rx, time.monotonic() + limit, _MAX_ANSWER)
        except TimeoutError:
            self.close()
            raise self._fault(step, f"did not answer within {limit:g} s") from None
        except (EOFError, OSError):
            raise self._fault(step, self._exit_cause()) from None
        except ValueError:
            self.close()
            raise self._fault(step, "answered something that is not a protocol message") from None
        try:
            status, value = json.loads(raw)
            if status not in ("ok", "fault", "refused"):
                raise ValueError(status)
        except (ValueError, TypeError, RecursionError):
            self.close()
            raise self._fault(step, "answered something that is not a protocol message") from None
        if status == "ok":
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)):
                raise self._fault(step, f"answered {value!r}, not an integer action")
            return value
        if status == "refused":
            self.close()
            raise UserError(f"{self.label}: {value}")
        raise self._fault(step, value)

    def _exit_cause(self) -> str:
        try:
            code = self._process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.close()
            return "stopped answering"
        return f"its process exited (status {code})"

    def _fault(self, step, cause: str) -> AgentFault:
        return AgentFault(self.label, step, cause)

    def _ensure_own_process(self) -> None:
        """A proxy inherited by a forked worker starts a child of its own (the pipes are its parent's),
        and so does one whose child was stopped after a fault."""
        if os.getpid() != self._pid:
            for end in (self._tx, self._rx):
                os.close(end)  # this process's copies only; the parent's child is not ours to stop
            self._process = None
        if self._process is None:
            self._start()

    # --- the protocol -----------------------------------------------------------------------------

    def reset(self, info) -> None:
        self._ensure_own_process()
        same_game = info.game is self._sent_game
        message = dataclasses.replace(info, game=None) if same_game else info
        self._ask(("reset", message, same_game), self.limits.setup, "in reset")
        self._sent_game = info.game

    def act(self, observation):
        self._ensure_own_process()
        return self._ask(("act", observation), self.limits.step, observation.t)

    def close(self) -> None:
        process, self._process = self._process, None
        if process is None or os.getpid() != self._pid:
            return
        for end in (self._tx, self._rx):
            os.close(end)
        try:
            os.killpg(process.pid, signal.SIGKILL)  # the agent and anything it started in its session
        except ProcessLookupError:
            pass
        process.wait()

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - interpreter shutdown: nothing left to report to
            pass


@atexit.register
def _close_all() -> None:
    for agent in list(_LIVE):
        agent.close()
