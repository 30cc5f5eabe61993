"""The play page (`cirl-mujoco play`) driven by a real headless browser, episode by episode.

Each test starts the command as a user would (a subprocess, `--port 0`), drives Debian's chromium
through Playwright the way a person would (buttons, arrow keys), and then reads the play record
with the project's reader (play/record.read_play): what the browser clicked must be what the record
says H chose, θ on the page must be the record's, and nothing unfinished may be in it. `make test`
installs chromium where it is missing; without it these tests fail, they do not skip.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from cirl_mujoco.cli import main
from cirl_mujoco.play.record import read_play

CHROMIUM = "/usr/bin/chromium"
ROOT = Path(__file__).resolve().parents[1]
STEP_TIMEOUT_MS = 60_000  # one step of physics on a loaded 2-core machine, with room to spare


class Server:
    """`cirl-mujoco play` in a subprocess, its URL read from its first line."""

    def __init__(self, tmp_path: Path, *args: str):
        self.out, self.err = tmp_path / "server.out", tmp_path / "server.err"
        code = "import sys; from cirl_mujoco.cli import main; sys.exit(main(sys.argv[1:]))"
        env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "egl"}
        with open(self.out, "w") as out, open(self.err, "w") as err:
            self.proc = subprocess.Popen([sys.executable, "-c", code, "play", *args, "--port", "0"], stdout=out,
                                         stderr=err, env=env, cwd=ROOT)
        deadline = time.monotonic() + 120
        while "open http" not in self.out.read_text():
            assert self.proc.poll() is None, f"the server exited: {self.err.read_text()}"
            assert time.monotonic() < deadline, "the server did not start in 120 s"
            time.sleep(0.1)
        self.url = self.out.read_text().split("open ", 1)[1].split()[0]

    def stop(self) -> str:
        """Ctrl-C, as a person stops it: exit status 130 and one line saying what was kept (returned)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            self.proc.wait(timeout=60)
        err = self.err.read_text()
        assert self.proc.returncode == 130 and err.startswith("cirl-mujoco: interrupted: "), err
        return err


@pytest.fixture
def browser():
    assert Path(CHROMIUM).exists(), f"{CHROMIUM} is missing: `make test` installs it (apt-get install chromium)"
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        # --no-sandbox: chromium refuses to run as root (CI's `make test`) with its sandbox
        launched = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])
        yield launched
        launched.close()


def _wait_ready(page) -> None:
    """Until the page has an episode and R is not moving (the actions are enabled or it is done)."""
    page.wait_for_function(
        "() => current && current.episode && !current.busy", timeout=STEP_TIMEOUT_MS)


def _offered(page) -> list[str]:
    return page.eval_on_selector_all("#actions [data-action]", "els => els.map(e => e.dataset.action)")


def _play_out(page, choose) -> list[str]:
    """Play until #episode-done, each step's action chosen by choose(offered, t); the actions played."""
    played = []
    while not page.locator("#episode-done").count():
        _wait_ready(page)
        if page.locator("#episode-done").count():
            break
        name = choose(_offered(page), len(played))
        played.append(name)
        before = page.evaluate("current.episode.steps.length")  # the page's own count, not ours
        page.click(f"#actions [data-action='{name}']")
        page.wait_for_function(f"() => !current.busy && current.episode && current.episode.steps.length > {before}",
                               timeout=STEP_TIMEOUT_MS)
    page.wait_for_selector("#episode-done", timeout=STEP_TIMEOUT_MS)
    return played


def _names(record: dict) -> list[str]:
    return [record["names"]["human_actions"][s["human_action"]] for s in record["steps"]]


def test_office_episode_in_browser(tmp_path, browser):
    record = tmp_path / "play.jsonl"
    server = Server(tmp_path, "office-supplies", "--record-play", str(record))
    try:
        page = browser.new_page(viewport={"width": 1200, "height": 900})
        page.goto(server.url)
        _wait_ready(page)
        theta = page.get_attribute("[data-theta]", "data-theta")
        assert "paperclips" in page.inner_text("#secret")
        assert sorted(_offered(page)) == ["0,2", "1,1", "2,0"]
        # The scene is MuJoCo's render, fetched as a PNG.
        page.wait_for_function("() => document.getElementById('scene').naturalWidth === 640", timeout=STEP_TIMEOUT_MS)
        # Bad requests: an unknown action, then a second action while R (and H's hand) move.
        assert page.evaluate("sendAction('fly')") == 400
        assert "unknown action 'fly'" in page.inner_text("#message")
        first = "2,0" if float(theta) > 0.5 else "0,2"
        page.click(f"[data-action='{first}']")
        assert page.evaluate("sendAction('1,1')") == 409
        assert "R is still moving" in page.inner_text("#message")
        page.wait_for_function("() => !current.busy && current.episode.steps.length === 1", timeout=STEP_TIMEOUT_MS)
        # the screenshot shows the scene after that step, not the one before it
        page.wait_for_function("() => { const img = document.getElementById('scene');"
                               " return img.src.includes('step=1&') && img.complete && img.naturalWidth === 640; }",
                               timeout=STEP_TIMEOUT_MS)
        page.screenshot(path=tmp_path / "play.png", full_page=True)
        assert (tmp_path / "play.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        shown = page.inner_text("#steps tbody")
        assert first in shown and "ok" in shown  # what H did, what R did, and how physics went
        # in H's round R's action changes nothing, so the table names none
        assert page.inner_text("#steps tbody tr:first-child td:nth-child(3)") == "nothing (your move)"
        played = [first, *_play_out(page, lambda offered, t: offered[0])]
        assert page.inner_text("#steps tbody tr:nth-child(2) td:nth-child(3)") != "nothing (your move)"  # R's round
        done = page.inner_text("#episode-done")
        assert "Return" in done and page.locator("#beliefs tr").count() == 1 + 2  # a row per step R acted
    finally:
        out = server.stop()
    assert "interrupted: 1 episode recorded to" in out
    [(where, rec)] = read_play(record)
    assert rec["task"] == "office-supplies-v1" and rec["human"] == "person" and rec["physics"]
    assert rec["participant"].startswith("browser-") and rec["robot"] == "irl"
    assert f"{rec['theta']:g}" == theta
    assert _names(rec) == played  # 1,1 (refused while R moved) and fly are not in it
    assert f"{rec['return']:.3f}" in done


def test_kitchen_closed_tab_and_two_episodes(tmp_path, browser):
    record = tmp_path / "play.jsonl"
    server = Server(tmp_path, "chef-world-small", "--seed", "5", "--record-play", str(record))
    try:
        context = browser.new_context()
        page = context.new_page()
        page.goto(server.url)
        _wait_ready(page)
        assert "Your recipe" in page.inner_text("#secret")
        assert sorted(_offered(page)) == ["add0", "add1", "wait"]
        page.click("[data-action='add0']")
        page.wait_for_function("() => !current.busy && current.episode.steps.length === 1", timeout=STEP_TIMEOUT_MS)
        page.close(run_before_unload=True)  # the tab closes mid-episode
        deadline = time.monotonic() + 30
        while "tab closed" not in context.request.get(server.url + "api/state").json()["message"]:
            assert time.monotonic() < deadline, "the server never heard the tab close"
            time.sleep(0.1)
        page = context.new_page()  # the same browser session comes back
        page.goto(server.url)
        page.wait_for_function("() => document.getElementById('message').textContent.includes('not in the play')")
        page.click("#new-episode")
        _wait_ready(page)
        first_theta = page.get_attribute("[data-theta]", "data-theta")
        first = _play_out(page, lambda offered, t: offered[t % len(offered)])
        page.click("#new-episode")
        page.wait_for_function("() => current.episode && current.episode.steps.length === 0 && !current.busy",
                               timeout=STEP_TIMEOUT_MS)
        second = _play_out(page, lambda offered, t: offered[-1])
        assert "R's belief" in page.inner_text("#episode-done")
    finally:
        out = server.stop()
    assert "interrupted: 2 episodes recorded to" in out
    records = [r for _, r in read_play(record)]
    # Episode index 5 was the closed tab's: not recorded; 6 and 7 were played out.
    assert [r["seed"] for r in records] == [6, 7]
    assert len({r["participant"] for r in records}) == 1
    assert [_names(r) for r in records] == [first, second]
    assert str(records[0]["theta"]) == first_theta
    assert all(len(r["steps"]) == 4 and r["task"] == "chef-world-small-v1" for r in records)


def test_goal_reaching_with_arrow_keys(tmp_path, browser):
    record = tmp_path / "play.jsonl"
    server = Server(tmp_path, "goal-reaching", "--record-play", str(record))
    keys = {"ArrowUp": "N", "ArrowDown": "S", "ArrowRight": "E", "ArrowLeft": "W"}
    pressed = ["ArrowUp", "ArrowRight", "ArrowRight", "ArrowDown", "ArrowLeft", "ArrowUp", "ArrowUp", "ArrowLeft"]
    try:
        page = browser.new_page()
        page.goto(server.url)
        _wait_ready(page)
        learning = 0
        while "demonstration" in page.inner_text("#phase"):
            assert sorted(_offered(page)) == ["E", "N", "S", "W", "stay"]
            page.keyboard.press(pressed[learning % len(pressed)])
            learning += 1
            page.wait_for_function(f"() => !current.busy && current.episode.steps.length === {learning}",
                                   timeout=STEP_TIMEOUT_MS)
        assert _offered(page) == ["stay"]  # R's deployment: H's moves are not carried out
        deployment = _play_out(page, lambda offered, t: offered[0])
        assert "θ̂" in page.inner_text("#episode-done")
    finally:
        server.stop()
    [(_, rec)] = read_play(record)
    assert rec["family"] == "navigation" and rec["human"] == "person"
    assert _names(rec) == [keys[pressed[i % len(pressed)]] for i in range(learning)] + deployment
    assert len(rec["steps"]) == 16 and rec["episode"]["centres"] and "deploy_start" in rec["episode"]


def test_bad_requests_over_http(tmp_path):
    """Without a browser: requests a page never makes still get a clear refusal, and change nothing."""
    record = tmp_path / "play.jsonl"
    server = Server(tmp_path, "office-supplies", "--record-play", str(record))
    try:
        status, body = _post(server.url + "api/action", b'{"action": "2,0"}')
        assert status == 400 and "open the play page" in body["error"]
        cookie = urllib.request.urlopen(server.url).headers["Set-Cookie"].split(";")[0]
        status, body = _post(server.url + "api/action", b'{"action": "2,0"}', cookie)
        assert status == 400 and "no episode is running" in body["error"]
        assert _post(server.url + "api/episode", b"", cookie)[0] == 200
        status, body = _post(server.url + "api/action", b"not json", cookie)
        assert status == 400 and "must be JSON" in body["error"]
        status, body = _post(server.url + "api/action", b'{"action": "3,0"}', cookie)
        assert status == 400 and "unknown action '3,0'" in body["error"]
    finally:
        out = server.stop()
    assert "interrupted: 0 episodes recorded to" in out and not record.exists()


def _post(url: str, data: bytes, cookie: str | None = None) -> tuple[int, dict]:
    request = urllib.request.Request(url, data=data, method="POST", headers={"Cookie": cookie} if cookie else {})
    try:
        with urllib.request.urlopen(request, timeout=120) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


def test_play_command_refuses_bad_input_in_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"format": "cirl-mujoco-play", "version": 1}\n')
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen()
    try:
        for argv, expected in (
            (["play", "no-such-task", "--port", "0"], "no-such-task"),
            (["play", "office-supplies", "--port", "70000"], "--port must lie in 0..65535"),
            (["play", "office-supplies", "--port", "0", "--host", "localhost"], "--host must be an IP address"),
            (["play", "office-supplies", "--port", "0", "--robot", "no-such-robot"], "no-such-robot"),
            (["play", "office-supplies", "--port", "0", "--record-play", str(bad)], f"{bad}:1:"),
            (["play", "office-supplies", "--port", str(taken.getsockname()[1])], "cannot listen on 127.0.0.1:"),
        ):
            assert main(argv) == 2, argv
            err = capsys.readouterr().err
            assert err.startswith("cirl-mujoco: error: ") and expected in err and err.count("\n") == 1, err
    finally:
        taken.close()
    assert bad.read_text() == '{"format": "cirl-mujoco-play", "version": 1}\n'  # a refused start leaves it alone
