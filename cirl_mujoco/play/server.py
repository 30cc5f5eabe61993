"""The play page's web server: a person plays H in a browser, their episodes go to the play record.

Starlette (ASGI) served by uvicorn. Each browser session is one participant, named by a cookie the
page sets on its first load ("browser-<16 hex digits>"), and plays one episode at a time
(play/live.LiveEpisode); episode i started on this server is the split's index `first_seed + i`.
Every MuJoCo call (building the world, a step, a render) runs on one worker thread, in order: an
EGL context belongs to the thread that made it, and physics is one thing at a time anyway.

The record stays whole whatever a browser does: only finished episodes are written, each by
rewriting the file atomically with every record so far (record.write_play), on the worker thread
(so writes never interleave). A bad request is refused before it touches the episode, with a
message the page shows: an unknown or not offered action (400), an action while R's step is still
being played (409), a request without the page's cookie (400). A tab that closes mid-episode tells
the server (a beacon on `pagehide`); that episode is dropped, not recorded, and the page says so
when the participant comes back. An unfinished episode at shutdown is dropped the same way.
"""

from __future__ import annotations

import asyncio
import json
import secrets
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Route

from cirl_mujoco.errors import UserError
from cirl_mujoco.play.live import LiveEpisode, PlayError

COOKIE = "cirl_participant"
PAGE = Path(__file__).with_name("static") / "play.html"
ABANDONED = "Your last episode was left unfinished when its tab closed: it is not in the play record."


@dataclass
class Seat:
    """One participant's place at the table: their episode, whether R's step is being played, the
    message the page shows next, and how many of their episodes were recorded."""

    participant: str
    episode: LiveEpisode | None = None
    busy: bool = False
    message: str = ""
    recorded: int = 0
    view: dict | None = None  # the episode as the page last saw it (made on the worker thread)
    drop_after_step: bool = field(default=False, repr=False)


class PlayServer:
    """The state behind the page: seats by cookie, the episode counter, the record so far."""

    def __init__(self, task: str, first_seed: int, robot: str | None, record_path: str | Path | None):
        from cirl_mujoco.play.record import read_play

        self.task, self.robot = task, robot
        self.next_index = int(first_seed)
        self.record_path = None if record_path is None else Path(record_path)
        # Episodes already in the file are kept, so the page appends to it; a malformed one refuses to start.
        self.records = ([r for _, r in read_play(self.record_path)]
                        if self.record_path is not None and self.record_path.exists() else [])
        self.seats: dict[str, Seat] = {}
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="physics")
        self.app = Starlette(routes=[
            Route("/", self.page),
            Route("/api/state", self.state),
            Route("/api/episode", self.new_episode, methods=["POST"]),
            Route("/api/action", self.action, methods=["POST"]),
            Route("/api/abandon", self.abandon, methods=["POST"]),
            Route("/api/scene.png", self.scene),
        ])

    async def _on_worker(self, fn, *args):
        return await asyncio.get_running_loop().run_in_executor(self.worker, fn, *args)

    # --- routes -----------------------------------------------------------------------------------

    async def page(self, request: Request) -> Response:
        response = HTMLResponse(PAGE.read_text(encoding="utf-8"))
        if request.cookies.get(COOKIE) not in self.seats:
            participant = f"browser-{secrets.token_hex(8)}"
            self.seats[participant] = Seat(participant)
            response.set_cookie(COOKIE, participant, httponly=True, samesite="strict")
        return response

    def _seat(self, request: Request) -> Seat:
        seat = self.seats.get(request.cookies.get(COOKIE, ""))
        if seat is None:
            raise PlayError("this browser has no participant id: open the play page (/) first")
        return seat

    async def state(self, request: Request) -> Response:
        try:
            seat = self._seat(request)
        except PlayError as err:
            return _refused(400, err)
        return JSONResponse(self._view(seat))

    async def new_episode(self, request: Request) -> Response:
        try:
            seat = self._seat(request)
            if seat.busy:
                raise PlayError("R is still moving: wait until this step has been played")
        except PlayError as err:
            return _refused(409 if "still moving" in str(err) else 400, err)
        seat.busy, seat.message = True, ""
        old, index = seat.episode, self.next_index
        self.next_index += 1
        seat.episode = seat.view = None
        try:
            if old is not None:
                await self._on_worker(old.close)
                if not old.done:
                    seat.message = "Your unfinished episode was dropped: it is not in the play record."
            seat.episode = await self._on_worker(LiveEpisode, self.task, index, self.robot)
            seat.view = await self._on_worker(seat.episode.view)
        except UserError as err:  # e.g. a robot that fails in its reset
            return _refused(400, err)
        finally:
            seat.busy = False
        return JSONResponse(self._view(seat))

    async def action(self, request: Request) -> Response:
        try:
            seat = self._seat(request)
            name = await _action_name(request)
            if seat.busy:
                raise PlayError(f"R is still moving: wait until this step has been played before choosing "
                                f"again ({name!r} was not played)")
            if seat.episode is None:
                raise PlayError("no episode is running: start one first")
            seat.episode.check(name)
        except PlayError as err:
            return _refused(409 if "still moving" in str(err) else 400, err)
        seat.busy, seat.message = True, ""
        asyncio.get_running_loop().run_in_executor(self.worker, self._play, seat, seat.episode, name)
        return JSONResponse({"accepted": name}, status_code=202)

    async def abandon(self, request: Request) -> Response:
        try:
            seat = self._seat(request)
        except PlayError as err:
            return _refused(400, err)
        if seat.episode is not None and not seat.episode.done:
            if seat.busy:
                seat.drop_after_step = True
            else:
                episode, seat.episode, seat.view, seat.message = seat.episode, None, None, ABANDONED
                await self._on_worker(episode.close)
        return JSONResponse({"abandoned": seat.episode is None or seat.drop_after_step})

    async def scene(self, request: Request) -> Response:
        try:
            seat = self._seat(request)
            if seat.episode is None:
                raise PlayError("no episode is running: start one first")
        except PlayError as err:
            return _refused(400, err)
        png = await self._on_worker(seat.episode.render)
        return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})

    # --- on the worker thread -----------------------------------------------------------------------

    def _play(self, seat: Seat, episode: LiveEpisode, name: str) -> None:
        """One step of `seat`'s episode; at its end, the record written. Never raises: what goes wrong
        is the page's message and the episode is dropped, unrecorded."""
        try:
            view = episode.act(name)
            if seat.drop_after_step and not episode.done:
                seat.episode, seat.view, seat.message = None, None, ABANDONED
                episode.close()
                return
            if episode.done and self.record_path is not None:
                self._append(episode.record(seat.participant))
                seat.recorded += 1
            seat.view = view  # only now: the page says "done" once the record holds the episode
        except Exception as err:  # a robot's fault or physics that failed: the page must hear of it
            if not isinstance(err, UserError):  # AgentFault is one
                traceback.print_exc()  # a bug: its traceback goes to the server's terminal too
            seat.episode = seat.view = None
            seat.message = f"the episode could not go on and is not recorded: {' '.join(str(err).split())}"
            episode.close()
        finally:
            seat.busy, seat.drop_after_step = False, False

    def _append(self, record: dict) -> None:
        from cirl_mujoco.play.record import write_play

        write_play(self.record_path, [*self.records, record])
        self.records.append(record)

    def _view(self, seat: Seat) -> dict:
        view = {"participant": seat.participant, "busy": seat.busy, "message": seat.message,
                "recorded": seat.recorded, "recording": self.record_path is not None, "task": self.task,
                "episode": seat.view}
        return view

    def close(self) -> int:
        """Stop the worker after the step in flight; how many unfinished episodes were dropped."""
        unfinished = [s.episode for s in self.seats.values() if s.episode is not None and not s.episode.done]
        for seat in self.seats.values():
            if seat.episode is not None:
                self.worker.submit(seat.episode.close)
        self.worker.shutdown(wait=True)
        return len(unfinished)


async def _action_name(request: Request) -> str:
    """The action a request names: a JSON object {"action": "<name>"}."""
    try:
        body = json.loads(await request.body() or b"null")
    except (ValueError, UnicodeDecodeError):
        raise PlayError('an action request must be JSON: {"action": "<one of the game\'s actions>"}') from None
    if not isinstance(body, dict) or not isinstance(body.get("action"), str):
        raise PlayError('an action request must be JSON: {"action": "<one of the game\'s actions>"}')
    return body["action"]


def _refused(status: int, err: UserError) -> JSONResponse:
    return JSONResponse({"error": str(err)}, status_code=status)
