"""The process an outside agent runs in (see agents/sandbox.py): builds it, then answers messages.

Started as `python -m cirl_mujoco.agents.sandbox_child IN OUT` with two pipe descriptors. The
current directory comes first on sys.path, as with `python -m`, so `module:attr` finds a module
beside the user, then the runner's own import path. Anything the agent raises is sent back as one
line, never printed as a traceback; its prints go to stderr, so the protocol's pipe stays the
agent's only way out. Messages arrive pickled; answers leave as JSON.
"""

from __future__ import annotations

import functools
import importlib
import inspect
import json
import os
import pickle
import reprlib
import select
import signal
import struct
import sys
import time
from importlib import metadata

# The entry-point groups outside agents are registered under (agents/registry.py reads them here).
GROUPS = {"robot": "cirl_mujoco.robots", "human model": "cirl_mujoco.humans"}
_HEADER = struct.Struct("!I")
_CLAIMS_PRIVILEGE = "claims privilege (privileged = True); only the built-in oracle is given θ"


def send_frame(fd: int, payload: bytes) -> None:
    """One message: its length (4 bytes, big-endian), then its bytes."""
    data = memoryview(_HEADER.pack(len(payload)) + payload)
    while data:
        data = data[os.write(fd, data):]


def recv_frame(fd: int, deadline: float | None = None, limit: int | None = None) -> bytes:
    """One whole message, read as it arrives. TimeoutError when `deadline` (time.monotonic) passes
    before all of it has (a sender that writes half a message and stops cannot hang the reader),
    EOFError when the other end closed, ValueError when it announces more than `limit` bytes."""

    def read(count: int) -> bytes:
        chunks, left = [], count
        while left:
            if deadline is not None:
                wait = deadline - time.monotonic()
                if wait <= 0 or not select.select([fd], [], [], wait)[0]:
                    raise TimeoutError
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                raise EOFError
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)

    (length,) = _HEADER.unpack(read(_HEADER.size))
    if limit is not None and length > limit:
        raise ValueError(f"a message of {length} bytes")
    return read(length)


def _factory(name: str, kind: str):
    from cirl_mujoco.agents import learned

    folder = learned.checkpoint_of(name) if kind == "robot" else None
    if folder is not None:  # ppo:DIR, a model `cirl-mujoco train` wrote
        learned.check_checkpoint(folder)
        return functools.partial(learned.PPORobot, folder)
    if ":" not in name:
        for ep in metadata.entry_points(group=GROUPS[kind]):
            if ep.name == name:
                return ep.load()
        raise LookupError(f"no installed {kind} named '{name}'")
    module_name, _, attr = name.partition(":")
    if not module_name or not attr:
        raise LookupError(f"'{name}' is not module:attr")
    module = importlib.import_module(module_name)
    try:
        return getattr(module, attr)
    except AttributeError:
        raise LookupError(f"module {module_name} has no attribute {attr}") from None


def options_not_taken(factory, names) -> list[str]:
    """The names among `names` that `factory` takes no keyword argument for (sorted); none where it
    takes **kwargs or its signature cannot be read. The registry's check for built-ins too."""
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return []
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return []
    return sorted(k for k in names if k not in params)


def _build(name: str, kind: str, options: dict):
    """(agent, None), or (None, (status, message)) saying why there is none."""
    try:
        factory = _factory(name, kind)
    except Exception as err:  # noqa: BLE001 - any failure to import is the agent's, reported in one line
        return None, ("refused", f"cannot import: {type(err).__name__}: {err}")
    if getattr(factory, "privileged", False):
        return None, ("refused", _CLAIMS_PRIVILEGE)
    extra = options_not_taken(factory, options)
    if extra:
        return None, ("refused", f"its factory takes no argument {', '.join(extra)}")
    try:
        agent = factory(**options)
    except Exception as err:  # noqa: BLE001
        return None, ("fault", f"its factory raised {type(err).__name__}: {err}")
    if getattr(agent, "privileged", False):
        return None, ("refused", _CLAIMS_PRIVILEGE)
    missing = [m for m in ("reset", "act") if not callable(getattr(agent, m, None))]
    if missing:
        return None, ("refused", f"has no {' or '.join(m + '()' for m in missing)} method "
                                 "(see cirl_mujoco.agents.protocol)")
    return agent, None


def _action(value):
    """An integer action as ("ok", int); anything else as ("fault", what it was)."""
    from cirl_mujoco.agents.protocol import is_action_index

    if is_action_index(value):
        return "ok", int(value)
    return "fault", f"returned {type(value).__name__} {reprlib.repr(value)}, not an integer action"


def _keep_siblings_out() -> None:
    """Make this process non-dumpable before any agent code runs. A robot and a human model started
    as the same agent user are otherwise each other's to read through /proc/PID/mem (an audit robot
    found its human's HumanInfo, θ included, in the human's heap): exec made this process dumpable
    again, whatever the runner is."""
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None).prctl(4, 0, 0, 0, 0)  # PR_SET_DUMPABLE


def main(argv: list[str]) -> int:
    _keep_siblings_out()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the runner's to handle; it stops us
    rx, tx = int(argv[0]), int(argv[1])
    os.dup2(2, 1)  # the agent's prints go to stderr, never into anything the runner writes

    def receive():
        return pickle.loads(recv_frame(rx))

    def send(answer) -> None:
        send_frame(tx, json.dumps(list(answer)).encode())

    _, name, kind, options, runner_path = receive()
    # The runner's import path (where it found its plug-ins), after the current directory.
    sys.path[:] = list(dict.fromkeys([os.getcwd(), *runner_path, *sys.path]))
    agent, why = _build(name, kind, options)
    if agent is None:
        send(why)
        return 1
    send(("ok", None))
    game = None
    while True:
        try:
            message = receive()
        except EOFError:
            return 0
        try:
            if message[0] == "reset":
                info, same_game = message[1], message[2]
                if same_game:
                    import dataclasses

                    info = dataclasses.replace(info, game=game)
                game = info.game
                agent.reset(info)
                send(("ok", None))
            else:
                send(_action(agent.act(message[1])))
        except Exception as err:  # noqa: BLE001 - the agent's fault, sent back as one line
            step = "reset" if message[0] == "reset" else "act"
            send(("fault", f"{step}() raised {type(err).__name__}: {' '.join(str(err).split())}"))


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
