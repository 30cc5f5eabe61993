"""--agent-user: an outside agent started as an OS user of its own cannot read what the runner's can.

The channel (hostile_agents:ReadsTheKey): a plug-in finds the sealed test key's file in the runner's
command line (/proc/PPID/cmdline, which anyone may read) and opens it, or reads the runner's
environment. As the runner's user (root, here and in CI) it gets the key both ways, and the run
ends with its fault naming the way; started as `nobody`, the kernel refuses it both, and it plays.
These runs are CLI subprocesses, so that the runner's command line is a real one, under an
interpreter the agent user can run: this one, or else a virtual environment of the system's Python
of the same version that sees this one's site-packages (this machine's Python lives under /root,
mode 700). They skip, saying why, where nobody cannot import cirl_mujoco from this checkout.
"""

import contextlib
import json
import os
import shutil
import site
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from cli_errors import one_line_error

from cirl_mujoco.agents import agent_user
from cirl_mujoco.errors import UserError
from cirl_mujoco.experiments.episodes import agents_record

AGENT_USER = "nobody"
KEY = "a maintainer's secret key, 32 chars"
TESTS = Path(__file__).resolve().parent
CLI = "import sys; from cirl_mujoco.cli import main; sys.exit(main())"


def _user() -> agent_user.AgentUser:
    try:
        return agent_user.lookup(AGENT_USER)
    except UserError as err:
        pytest.skip(f"cannot start agents as {AGENT_USER}: {err}")


@pytest.fixture(scope="module")
def shared():
    """A folder anyone may search (pytest's own are 0700): what is closed in it is closed by its own mode."""
    path = Path(tempfile.mkdtemp(prefix="cirl-agent-user-"))
    path.chmod(0o755)
    yield path
    shutil.rmtree(path)


def _environment() -> dict[str, str]:
    """This process's environment for a runner: this checkout first on the import path, and no key,
    no agent user set from outside."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("CIRL_MUJOCO_")}
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS.parent), *filter(None, [env.get("PYTHONPATH")])])
    return env


@pytest.fixture(scope="module")
def python(shared):
    """An interpreter the agent user can run cirl_mujoco's sandbox child with, from the tests folder."""
    user, reasons = _user(), []
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    system = shutil.which(version, path="/usr/local/bin:/usr/bin:/bin")
    candidates = [sys.executable] + ([system] if system and os.path.realpath(system) !=
                                     os.path.realpath(sys.executable) else [])
    for candidate in candidates:
        executable = candidate
        if candidate != sys.executable:  # a venv of the system's Python over this one's packages
            venv = shared / "venv"
            subprocess.run([candidate, "-m", "venv", "--without-pip", str(venv)], check=True)
            (venv / "lib" / version / "site-packages" / "this-python.pth").write_text(
                "\n".join(site.getsitepackages()) + "\n")
            executable = str(venv / "bin" / "python")
        try:
            with contextlib.chdir(TESTS):  # where the runs start, and look up hostile_agents
                agent_user.check(user, executable, _environment())
        except UserError as err:
            reasons.append(f"{executable}: {err}")
        else:
            return executable
    pytest.skip(f"{AGENT_USER} cannot run cirl_mujoco from this checkout: " + "; ".join(reasons))


def _evaluate(python, out, *extra, env=None, cwd=TESTS, robot="hostile_agents:ReadsTheKey"):
    argv = [python, "-c", CLI, "evaluate", "office-supplies", "--robot", robot, "--human", "expert",
            "--episodes", "2", "--abstract", "--out", str(out), *extra]
    return subprocess.run(argv, cwd=cwd, env={**_environment(), **(env or {})}, capture_output=True, text=True,
                          timeout=300)


def _one_line(run, *messages) -> str:
    assert run.returncode == 2, run.stderr
    assert run.stderr.startswith("cirl-mujoco: error: ") and run.stderr.count("\n") == 1, run.stderr
    for message in messages:
        assert message in run.stderr, run.stderr
    return run.stderr


def _key_file(shared) -> Path:
    path = shared / "test-key"
    path.write_text(KEY)
    path.chmod(0o600)
    return path


@pytest.mark.parametrize("channel", ["file", "environment"])
def test_an_agent_of_the_runners_user_reads_the_key_one_of_its_own_cannot(python, shared, tmp_path, channel):
    """(a) the channel is open as the runner's user; (b) closed as nobody, with two forked workers
    (each starts its agents as the unit says), and the result says how the robot was isolated."""
    key = ["--test-key", str(_key_file(shared))] if channel == "file" else []
    env = {"CIRL_MUJOCO_TEST_KEY": KEY} if channel == "environment" else {}
    where = "from its file" if channel == "file" else "from the runner's environment"
    _one_line(_evaluate(python, tmp_path / "same", *key, env=env), "robot 'hostile_agents:ReadsTheKey'",
              f"RuntimeError: read the test key {where}")
    out = tmp_path / "own"
    run = _evaluate(python, out, *key, "--agent-user", AGENT_USER, "--workers", "2", env=env)
    assert run.returncode == 0, run.stderr
    result = json.loads((out / "evaluate.json").read_text())
    assert result["sealed"] and result["isolation"] == {"robot": f"process, user {AGENT_USER}"}
    assert result["config"]["agent_user"] == AGENT_USER and result["summary"]["episodes"] == 2


def test_isolation_keys_an_outside_agents_rows_and_leaves_built_ins_alone():
    """A row played in the runner's user's process is not reused for a run that asks for another
    user (nor the other way round); built-in agents run in the runner whatever is asked."""
    outside = [json.loads(agents_record("hostile_agents:Configurable", "expert", "finite", None, None, user))
               for user in (None, AGENT_USER)]
    assert [r["robot"]["isolation"] for r in outside] == ["process", f"process, user {AGENT_USER}"]
    assert outside[0]["robot"]["fingerprint"] == outside[1]["robot"]["fingerprint"]
    assert agents_record("irl", "expert", "finite", None, None, AGENT_USER) == \
        agents_record("irl", "expert", "finite", None, None) == "{}"
    assert agent_user.user_of(agent_user.isolation(AGENT_USER)) == AGENT_USER
    assert agent_user.user_of(agent_user.isolation(None)) is None


def test_bad_agent_users_are_one_line(capsys, monkeypatch, tmp_path, shared):
    argv = ["evaluate", "office-supplies", "--robot", "irl", "--episodes", "1", "--abstract",
            "--out", str(tmp_path / "x"), "--agent-user"]
    one_line_error(capsys, [*argv, "no-such-user-here"], "there is no user 'no-such-user-here'")
    one_line_error(capsys, [*argv, "root"], "is root, who can read anything")
    _user()
    closed = shared / "closed-interpreter"  # an interpreter behind a folder only root may search
    closed.mkdir(mode=0o700)
    (closed / "python").symlink_to(sys.executable)
    with monkeypatch.context() as patch:
        patch.setattr(sys, "executable", str(closed / "python"))
        one_line_error(capsys, [*argv, AGENT_USER], f"user {AGENT_USER} cannot search {closed}, on the way to "
                       f"the Python interpreter {closed / 'python'}")
    monkeypatch.setenv(agent_user.ENV, AGENT_USER)
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    one_line_error(capsys, argv[:-1], f"--agent-user {AGENT_USER}: cannot start agents as another user: this "
                   "runs as uid 1000, and only root can switch user")
    for kind in ("run", "leaderboard"):
        assert "--agent-user" in subprocess.run([sys.executable, "-c", CLI, kind, "--help"], env=_environment(),
                                                capture_output=True, text=True).stdout


def test_a_current_directory_the_agent_user_cannot_read_is_one_line(python, shared):
    closed = shared / "closed"
    closed.mkdir(mode=0o700, exist_ok=True)
    _one_line(_evaluate(python, closed / "out", "--agent-user", AGENT_USER, cwd=closed, robot="irl"),
              f"user {AGENT_USER} cannot read the current directory {closed}; module:attr is looked up there")


def test_an_agent_user_cannot_read_theta_from_the_results_folder(python, shared):
    """The results folder's rows hold every played episode's θ (here irl's two episodes, the seeds the
    cheat then plays): as the runner's user the cheat reads them; with --agent-user the runner makes
    the folder 0700 before any agent starts, and the cheat plays."""
    out = shared / "results"
    assert _evaluate(python, out, robot="irl").returncode == 0
    assert out.stat().st_mode & 0o005  # as made, anyone may read it
    _one_line(_evaluate(python, out, robot="hostile_agents:ReadsTheResults"),
              "robot 'hostile_agents:ReadsTheResults'", "RuntimeError: read θ from the results")
    run = _evaluate(python, out, "--agent-user", AGENT_USER, robot="hostile_agents:ReadsTheResults")
    assert run.returncode == 0, run.stderr
    assert out.stat().st_mode & 0o777 == 0o700
    result = json.loads((out / "evaluate.json").read_text())
    assert result["isolation"] == {"robot": f"process, user {AGENT_USER}"} and result["summary"]["episodes"] == 2


def test_an_agents_process_is_not_readable_by_its_siblings(python, shared):
    """A robot and a human model run as the same user: each sandbox makes itself non-dumpable before
    any agent code runs, so neither can read the other's memory (the human's holds θ)."""
    run = _evaluate(python, shared / "dumpable", robot="hostile_agents:ReadableBySiblings")
    assert run.returncode == 0, run.stderr


def test_a_results_folder_the_agent_user_could_reach_is_one_line(python, shared):
    """--agent-user refuses a results folder the agent user owns (it could read θ in its rows or
    rewrite them whatever the mode), a symbolic link, or one under a folder it could swap it in."""
    user = _user()
    theirs = shared / "theirs"
    theirs.mkdir()
    os.chown(theirs, user.uid, user.gid)
    link = shared / "link"
    link.symlink_to(shared)
    swappable = shared / "swappable"
    swappable.mkdir()
    os.chown(swappable, user.uid, user.gid)
    for out, message in ((theirs, f"the results folder {theirs} belongs to uid {user.uid}"),
                         (link, f"the results folder {link} is a symbolic link"),
                         (swappable / "out", f"{swappable}, above the results folder {swappable / 'out'}, "
                                             f"belongs to uid {user.uid}")):
        _one_line(_evaluate(python, out, "--agent-user", AGENT_USER, robot="irl"), message)
