"""`cirl-mujoco play TASK --port N`: a local web page on which a person plays the human H.

The page (play/server.py, play/static/play.html) shows θ, the scene as MuJoCo renders it after each
step, what R did, and H's actions; each finished episode is appended to `--record-play FILE` as a
play record (docs/play-format.md) of human "person", its participant the browser session's id.
Episodes are the train split's, from index `--seed` on (one more for each episode started). The
server listens on the loopback address unless `--host` says otherwise; `--port 0` takes a free
port. Ctrl-C (or SIGTERM) stops it, as the CLI stops any command: one line saying how many episodes
the record kept, exit status 130; unfinished episodes are dropped, never half-written.
"""

from __future__ import annotations

import ipaddress
import signal
import socket
import sys
from typing import NoReturn


def register(subparsers) -> None:
    p = subparsers.add_parser("play", help="serve a web page on which a person plays the human H")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument("--port", type=int, required=True, help="TCP port to listen on (0: any free port)")
    p.add_argument("--host", default="127.0.0.1",
                   help="address to listen on (default 127.0.0.1, this machine only)")
    p.add_argument("--seed", type=int, default=0, help="the first episode's index in the train split (default 0)")
    p.add_argument("--robot", help="robot: a name from `cirl-mujoco list`, or module:attr (default: the spec's)")
    p.add_argument("--record-play", metavar="FILE",
                   help="append each finished episode to this play record (docs/play-format.md)")
    p.set_defaults(func=run)


def run(args) -> NoReturn:
    from cirl_mujoco.errors import UserError
    from cirl_mujoco.results import OutputLock, check_output_path
    from cirl_mujoco.splits import check_index

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port must lie in 0..65535, got {args.port}")
    check_index(args.seed)
    _address(args.host)
    _check_task_and_robot(args.task, args.robot)
    lock = None
    if args.record_play:
        # Locked, not claimed: a claimed output is removed when the command fails, and this file
        # holds every episode played so far.
        check_output_path(args.record_play)
        lock = OutputLock(args.record_play)
        lock.acquire()
    try:
        _serve(args)
    finally:
        if lock is not None:
            lock.release()


def _check_task_and_robot(task: str, robot: str | None) -> None:
    """Refuse an unknown task or robot before the server starts (a page that cannot play is no page)."""
    from cirl_mujoco.agents.registry import make_robot
    from cirl_mujoco.domains import registry

    loaded = registry.load(task, seed=0)
    agent = make_robot(robot or loaded.config["episode"]["robot"], family=loaded.family)
    close = getattr(agent, "close", None)
    if close is not None:
        close()


def _serve(args) -> NoReturn:
    """Serve until Ctrl-C (or SIGTERM); then Interrupted, saying what the record kept (exit 130)."""
    from cirl_mujoco.errors import Interrupted, UserError
    from cirl_mujoco.play.server import PlayServer

    server = PlayServer(args.task, args.seed, args.robot, args.record_play)
    family = socket.AF_INET6 if _address(args.host).version == 6 else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind((args.host, args.port))
        sock.listen(128)  # before the URL is printed: a browser that is quick to connect waits, is not refused
    except OSError as err:
        sock.close()
        server.close()
        raise UserError(f"cannot listen on {args.host}:{args.port}: {err.strerror or err}") from None
    host, port = sock.getsockname()[:2]
    url = f"http://[{host}]:{port}/" if family == socket.AF_INET6 else f"http://{host}:{port}/"
    print(f"play {args.task}: open {url}  (Ctrl-C stops)", flush=True)
    if not ipaddress.ip_address(host).is_loopback:
        print(f"warning: listening on {host}, reachable from other machines", file=sys.stderr, flush=True)
    try:
        _uvicorn_server(server.app).run(sockets=[sock])
    finally:
        sock.close()
        dropped = server.close()
    recorded = sum(seat.recorded for seat in server.seats.values())
    raise Interrupted(f"{recorded} episode{'s' if recorded != 1 else ''} recorded"
                      + (f" to {args.record_play}" if args.record_play else " (not recording)")
                      + (f"; {dropped} unfinished episode{'s' if dropped != 1 else ''} dropped" if dropped else ""))


def _uvicorn_server(app):
    """uvicorn's Server, except that Ctrl-C or SIGTERM only ends `run`: uvicorn raises the signal
    again once it has shut down, and a SIGTERM raised again would end the process before the worker
    stopped and the record's lock was released. The command then says what it kept."""
    import uvicorn

    class Server(uvicorn.Server):
        def handle_exit(self, sig, frame) -> None:
            if self.should_exit and sig == signal.SIGINT:
                self.force_exit = True  # a second Ctrl-C: stop without waiting for open connections
            self.should_exit = True

    return Server(uvicorn.Config(app, log_level="warning", lifespan="off"))


def _address(host: str):
    """--host as an IP address (a name is refused: which address it means is the resolver's)."""
    from cirl_mujoco.errors import UserError

    try:
        return ipaddress.ip_address(host)
    except ValueError:
        raise UserError(f"--host must be an IP address (such as 127.0.0.1), got {host!r}") from None
