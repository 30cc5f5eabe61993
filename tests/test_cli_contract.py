"""The command line under bad input, interruption, concurrency and reruns: one test per class of input.

Bad input is one line `cirl-mujoco: error: ...` on stderr, exit 2, and nothing left in the output
folder; Ctrl-C is one line and exit 130, SIGTERM the same line and exit 143; a second run on an
output in use is refused naming the first; workers die with their parent; and every results JSON
carries the provenance envelope.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_errors import one_line_error
from rerun.chunk import RrdReader

from cirl_mujoco import __version__, cli
from cirl_mujoco.domains import registry
from cirl_mujoco.paths import tasks_dir
from cirl_mujoco.results import SCHEMA_VERSION, OutputLock

ENVELOPE = {"schema_version", "command", "package_version", "git", "timestamp", "config", "seed", "versions"}
FAST_CV = ["--set", "instructive.validation_samples=2", "--set", "instructive.eta_grid=[0.0, 1.0]"]


@pytest.fixture
def tasks(tmp_path, monkeypatch):
    """A private copy of tasks/ that a test may break."""
    folder = tmp_path / "tasks"
    shutil.copytree(tasks_dir(), folder)
    monkeypatch.setattr(registry, "tasks_dir", lambda: folder)
    return folder


def test_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"cirl-mujoco {__version__}"
    from importlib import metadata

    assert __version__ == metadata.version("cirl-mujoco")


def test_usage_errors_are_one_line(capsys):
    one_line_error(capsys, ["run", "office-supplies", "--seed", "x"], "argument --seed: invalid int value: 'x'")
    one_line_error(capsys, ["nosuch"], "invalid choice: 'nosuch'")


def test_sizes_are_checked_up_front_and_say_the_limit(capsys, tmp_path):
    start = time.perf_counter()
    one_line_error(
        capsys,
        ["reproduce", "office-supplies", "--resolution", "1000000000", "--json", str(tmp_path / "r.json")],
        "'game.theta_resolution' must be at most 1,000,001, got 1,000,000,000",
    )
    assert time.perf_counter() - start < 5  # refused before anything was allocated
    one_line_error(capsys, ["solve", "chef-world-small", "--max-actions", "-1"], "--max-actions must be ≥ 1, got -1")
    one_line_error(capsys, ["solve", "chef-world-small", "--points", "10000000000"],
                    "--points must be at most 100,000")
    one_line_error(capsys, ["solve", "chef-world-large", "--horizon", "501"], "--horizon must be at most 500")
    assert list(tmp_path.iterdir()) == []


def _recipes(count: int) -> str:
    """`count` distinct ChefWorld recipes over 5 ingredients, as a --set value."""
    import itertools

    rows = [list(r) for r in itertools.product(range(2), repeat=5)][1:count + 1]
    return str(rows).replace(" ", "")


def test_chef_world_sizes_are_refused_up_front_saying_the_limit_and_why(capsys, tmp_path):
    """31 recipes and 10,000 units per bin each ran for minutes; both are refused before any work."""
    out = tmp_path / "o"
    start = time.perf_counter()
    one_line_error(capsys, ["evaluate", "chef-world", "--abstract", "--robot", "random", "--episodes", "1",
                             "--set", f"game.recipes={_recipes(31)}", "--out", str(out)],
                    "'game.recipes (their number, |Θ|)' must be at most 16, got 31 (the exact solver's work doubles")
    one_line_error(capsys, ["run", "chef-world-small", "--set", "scene.layout.units_per_bin=10000", "--out", str(out)],
                    "'scene.layout.units_per_bin' must be at most 6, got 10,000 (a bin's row")
    assert time.perf_counter() - start < 10
    assert not out.exists()
    assert cli.main(["evaluate", "chef-world", "--abstract", "--robot", "random", "--episodes", "1",
                     "--set", f"game.recipes={_recipes(16)}", "--set", "game.horizon=2", "--out", str(out)]) == 0


@pytest.mark.parametrize(
    "items, message",
    [
        (["game.horizon=3", "game=2"], "--set game conflicts with the --set of a key inside it"),
        (["game=2", "game.horizon=3"], "--set game.horizon conflicts with --set game: that key is given a value"),
        (["game..horizon=3"], "--set game..horizon: a key is names joined by '.', each non-empty"),
        ([f"game.recipes={'[' * 3000}{']' * 3000}"], "--set game.recipes: the value is nested too deeply"),
        ([f"game.recipes={'[' * 30}1{']' * 30}"], "'game.recipes' is nested too deeply (lists at most 4 deep)"),
    ],
)
def test_set_keys_that_conflict_or_nest_too_deeply_are_one_line(capsys, tmp_path, items, message):
    sets = [arg for item in items for arg in ("--set", item)]
    one_line_error(capsys, ["evaluate", "chef-world-small", "--abstract", "--robot", "random", "--episodes", "1",
                             *sets, "--out", str(tmp_path / "o")], message)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "edit, message",
    [
        ("[scene.physics]\ntimestep = -0.004", "'scene.physics.timestep' must lie in [0.0001, 0.005] s, got -0.004"),
        ("[scene.physics]\ntimestep = 1e9", "'scene.physics.timestep' must lie in [0.0001, 0.005] s, got 1000000000.0"),
        ("[scene.physics]\ncontrol_period = 0.0", "'scene.physics.control_period' must lie in [timestep, 1] s"),
        ('[scene.ik]\nsolver = "nosuch"', "'scene.ik.solver' must be an installed QP solver (daqp"),
        ("[scene.physics]\ntimestep = nan", "'scene.physics.timestep' must be finite, got nan"),
        ("theta_resolution = 10000000", "'game.theta_resolution' must be at most 1,000,001, got 10,000,000"),
        ("theta_resolution = inf", "'game.theta_resolution' must be of type int, got inf"),
        ("theta = nan", "'episode.theta' must be finite, got nan"),
    ],
)
def test_bad_spec_values_are_one_line(tasks, tmp_path, capsys, edit, message):
    """A value replaces the spec's own line where it has one, else its table is appended."""
    spec = tasks / "office-supplies-v1.toml"
    text = spec.read_text()
    key = edit.split(" =")[0]
    lines = [line for line in text.splitlines() if line.split(" =")[0] == key]
    spec.write_text(text.replace(lines[0], edit) if lines else text + "\n" + edit + "\n")
    out = tmp_path / "o"
    one_line_error(capsys, ["run", "office-supplies", "--out", str(out)], message)
    assert not out.exists()


def test_a_spec_that_is_not_utf8_is_one_line_and_list_still_lists_the_others(tasks, capsys, tmp_path):
    (tasks / "broken-v1.toml").write_bytes(b'kind = "office-supplies"\ndescription = "caf\xe9"\n')
    (tasks / "garbled-v1.toml").write_text('kind = "office-supplies\n')
    one_line_error(capsys, ["run", "broken"], "broken-v1.toml: not UTF-8 text (byte 43 is 0xe9)")
    listing = tmp_path / "list.json"
    assert cli.main(["list", "--json", str(listing)]) == 0
    captured = capsys.readouterr()
    assert "office-supplies-v1" in captured.out and "broken" not in captured.out
    warnings = captured.err.splitlines()
    assert len(warnings) == 2 and all(w.startswith("cirl-mujoco: warning: skipped ") for w in warnings)
    assert "broken-v1.toml: not UTF-8" in warnings[0] and "garbled-v1.toml: malformed TOML" in warnings[1]
    written = json.loads(listing.read_text())
    assert [b["name"] for b in written["broken"]] == ["broken-v1", "garbled-v1"]
    assert "office-supplies-v1" in {t["name"] for t in written["tasks"]}


def test_misnamed_or_deeply_nested_spec_files_hide_no_other_task(tasks, capsys, tmp_path):
    """Each bad file is named once by `list` and refused in one line when used; every other task is
    still listed, solved and registered with Gymnasium (which a name without -vN once broke)."""
    from cirl_mujoco.envs.gym_env import register_all

    (tasks / "badname.toml").write_text('kind = "chef-world"\n')
    (tasks / "Bad Name-v1.toml").write_text('kind = "chef-world"\n')
    (tasks / "deep-v1.toml").write_text("a = " + "[" * 3000 + "]" * 3000 + "\n")
    (tasks / "tabled-v1.toml").write_text("kind = {a = 1}\n")
    register_all()
    assert cli.main(["list"]) == 0
    captured = capsys.readouterr()
    warnings = captured.err.splitlines()
    assert len(warnings) == 4 and all(w.startswith("cirl-mujoco: warning: skipped ") for w in warnings), warnings
    assert "chef-world-small-v1" in captured.out and "badname" not in captured.out
    assert cli.main(["solve", "chef-world-small"]) == 0
    capsys.readouterr()
    one_line_error(capsys, ["run", "badname"], "badname.toml: a spec's file name must be lower-case words")
    one_line_error(capsys, ["solve", "deep"], "deep-v1.toml: malformed TOML: nested too deeply")
    one_line_error(capsys, ["solve", "tabled"], "tabled-v1.toml: missing string key 'kind'")
    assert list(tmp_path.glob("*.json")) == []


@pytest.mark.parametrize("name, message", [
    ("", "an agent's name cannot be empty"),
    (" ", "an agent's name cannot be empty"),
    (" random", "' random': an agent's name has no leading or trailing spaces"),
    (":", "':' is not module:attr"),
    ("os:", "'os:' is not module:attr"),
    ("a b:c", "'a b:c' is not module:attr"),
])
@pytest.mark.parametrize("command", [
    ["run", "chef-world-small", "--robot"],
    ["run", "chef-world-small", "--human"],
    ["evaluate", "chef-world-small", "--abstract", "--robot", "random", "--human"],
    ["leaderboard", "--abstract", "--robots"],
    ["leaderboard", "--abstract", "--robots", "random", "--humans", "rational"],
])
def test_a_name_that_cannot_name_an_agent_is_one_line(capsys, tmp_path, command, name, message):
    """An empty name once meant the spec's default silently; ':' and the like gave tracebacks."""
    one_line_error(capsys, [*command, name, "--out", str(tmp_path / "o")], f"{message}")
    assert list(tmp_path.iterdir()) == []


def test_an_outside_agent_whose_factory_fails_is_one_line_on_stderr(capfd, tmp_path):
    """The sandbox child's own stderr counts too: it once added runpy's warning before the error."""
    assert cli.main(["run", "chef-world-small", "--robot", "os:system", "--out", str(tmp_path / "o")]) == 2
    err = capfd.readouterr().err
    assert err.count("\n") == 1 and err.startswith("cirl-mujoco: error: robot 'os:system' failed"), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("robot, message", [
    ("nosuch", "unknown robot 'nosuch' (known: aware, bayes"),
    ("os:system", "no robot × human model × task of this leaderboard can be played (1 tried); os:system × "
                  "rational on chef-world-small-v1: robot 'os:system' failed while being built"),
])
def test_a_leaderboard_with_nothing_to_play_writes_nothing(capsys, tmp_path, robot, message):
    """It once drew an empty figure (a matplotlib traceback) after writing leaderboard.json."""
    out = tmp_path / "lb"
    one_line_error(capsys, ["leaderboard", "--abstract", "--episodes", "1", "--tasks", "chef-world-small",
                             "--robots", robot, "--humans", "rational", "--out", str(out),
                             "--json", str(tmp_path / "lb.json")], message)
    assert list(tmp_path.iterdir()) == []


def test_special_files_are_refused_and_never_replaced(capsys, tmp_path):
    """A result is renamed onto its target: onto /dev/full as root that replaced the device."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in ("/dev/full", "/dev/null", str(fifo)):
        before = os.stat(target)
        one_line_error(capsys, ["list", "--json", target], f"cannot write {target}: it is a device, FIFO or socket")
        after = os.stat(target)
        assert (after.st_ino, after.st_mode, after.st_rdev) == (before.st_ino, before.st_mode, before.st_rdev)
    one_line_error(capsys, ["run", "office-supplies", "--rrd", "/dev/null"], "cannot write /dev/null: it is a device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fifo"]
    assert not [p for p in Path("/dev").iterdir() if p.name.endswith((".lock", ".partial"))]


def test_a_symbolic_link_is_written_through(tmp_path):
    """The file a link points to is replaced, not the link (as /dev/stdout redirected to a file)."""
    target, link = tmp_path / "real.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target)
    assert cli.main(["list", "--json", str(link)]) == 0
    assert link.is_symlink() and json.loads(target.read_text())["schema_version"] == SCHEMA_VERSION


def test_a_path_ending_in_slash_is_not_a_file_name(tmp_path, capsys):
    target = f"{tmp_path}/rec/"
    one_line_error(capsys, ["run", "office-supplies", "--rrd", target], "a path ending in '/' names a directory")
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_default_out_is_one_line(tmp_path, monkeypatch, capsys):
    (tmp_path / "out").write_text("a file where the default out/ folder would go")
    monkeypatch.chdir(tmp_path)
    one_line_error(capsys, ["experiment", "figure0", "--eta", "1"], "is not a writable directory")
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_the_same_outputs_twice_replace_each_other(tmp_path, capsys):
    """`make run` twice: the second run replaces the first's files, leaving no lock or partial file."""
    argv = ["run", "office-supplies", "--theta", "0.3", "--rrd", str(tmp_path / "o/ep.rrd"),
            "--json", str(tmp_path / "o/ep.json")]
    stamps = []
    for _ in range(2):
        assert cli.main(argv) == 0
        stamps.append(json.loads((tmp_path / "o" / "ep.json").read_text()))
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["ep.json", "ep.rrd"]
    result = stamps[1]
    assert ENVELOPE <= set(result) and result["schema_version"] == SCHEMA_VERSION
    assert list(result)[0] == "schema_version"
    assert result["command"] == ["cirl-mujoco", *argv] and result["seed"] == 0
    assert result["package_version"] == __version__ and result["timestamp"].endswith("+00:00")
    assert result["config"]["game"]["theta_resolution"] == 1001 and "torch" in result["versions"]
    assert set(result["git"]) == {"commit", "dirty"}
    # The recording: its id is derived from (task, resolved config, seed), its active timeline is sim_time.
    reader = RrdReader(str(tmp_path / "o" / "ep.rrd"))
    (recording,) = reader.recordings()
    assert recording.recording_id.startswith("office-supplies-v1-") and len(recording.recording_id) == 35
    (blueprint,) = reader.blueprints()
    panel = [c.to_record_batch().to_pydict() for c in reader.stream(store=blueprint)
             if str(c.entity_path) == "/time_panel"]
    assert [row["TimePanelBlueprint:timeline"] for row in panel] == [[["sim_time"]]]


def test_recording_ids_differ_by_config_and_seed():
    from cirl_mujoco.domains.episode_io import recording_id

    base = recording_id("t", {"a": 1}, 0)
    assert base == recording_id("t", {"a": 1}, 0)
    others = [recording_id("t", {"a": 2}, 0), recording_id("t", {"a": 1}, 1), recording_id("u", {"a": 1}, 0)]
    assert len({base, *others}) == 4


def test_solve_and_experiment_json_carry_the_envelope(tmp_path):
    assert cli.main(["solve", "chef-world-small", "--json", str(tmp_path / "s.json")]) == 0
    solved = json.loads((tmp_path / "s.json").read_text())
    assert ENVELOPE <= set(solved) and solved["config"]["game"]["horizon"] == 4
    argv = ["experiment", "figure0", "--eta", "1", "--out", str(tmp_path / "f"), "--json", str(tmp_path / "f.json")]
    assert cli.main(argv) == 0
    for path in (tmp_path / "f.json", tmp_path / "f" / "figure0.json", tmp_path / "f" / "run.json"):
        result = json.loads(path.read_text())
        assert ENVELOPE <= set(result) and result["config"]["eta"] == 1.0 and result["seed"] == 0
    assert not list(tmp_path.glob(".*.lock"))


def test_a_second_run_on_an_output_in_use_is_refused_naming_the_first(tmp_path, capsys):
    holder = OutputLock(tmp_path / "ep.json")
    holder.acquire()
    try:
        one_line_error(capsys, ["solve", "chef-world-small", "--json", str(tmp_path / "ep.json")],
                        f"ep.json is in use by another run (pid {os.getpid()}: ")
    finally:
        holder.release()
    assert list(tmp_path.iterdir()) == []


def _cli(*args, **kwargs):
    code = "import sys; from cirl_mujoco.cli import main; sys.exit(main(sys.argv[1:]))"
    return subprocess.Popen([sys.executable, "-c", code, *args], text=True, **kwargs)


def _workers(pid: int) -> set[int]:
    """Live (not zombie) pool workers of process `pid`: its forked children."""
    found = set()
    for proc in Path("/proc").glob("[0-9]*"):
        try:
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.add(int(proc.name))
    return found


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_for(condition, seconds=90.0):
    deadline = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


EXPERIMENT = ["experiment", "instructive-vs-expert", "--samples", "150", "--features", "2", "--seed", "3",
              "--set", "instructive.validation_samples=50", "--set", "instructive.eta_grid=[0.0, 1.0]"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_concurrent_run_is_refused_and_workers_die_with_a_killed_parent(tmp_path, capsys):
    out = tmp_path / "exp"
    proc = _cli(*EXPERIMENT, "--workers", "2", "--out", str(out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(lambda: len(_workers(proc.pid)) == 2)  # the store is open and locked by now
        one_line_error(capsys, [*EXPERIMENT, "--out", str(out)], f"exp is in use by another run (pid {proc.pid}: ")
        workers = _workers(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        _wait_for(lambda: not any(_alive(pid) for pid in workers), seconds=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    rows = (out / "trials.jsonl").read_text().splitlines() if (out / "trials.jsonl").exists() else []
    assert len(rows) == len(set(rows))  # the refused run wrote nothing into the folder


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_in_an_experiment_keeps_the_rows_and_says_how_to_resume(tmp_path):
    out = tmp_path / "exp"
    proc = _cli(*EXPERIMENT, "--workers", "2", "--out", str(out), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                start_new_session=True)
    rows = out / "trials.jsonl"
    _wait_for(lambda: rows.exists() and rows.read_text().count("\n") >= 1)
    workers = _workers(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    kept = rows.read_text().count("\n")
    assert 1 <= kept < 450
    assert err.strip().splitlines()[-1] == (
        f"cirl-mujoco: interrupted: kept {kept} of 450 trial rows in {out}; rerun the same command to resume"
    )
    assert workers and not any(_alive(pid) for pid in workers)
    assert not list(tmp_path.glob(".*.lock"))
    resumed = _cli(*EXPERIMENT, "--out", str(out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0 and f"resuming {out}: found {kept} of 450 trial rows done" in err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("whole_group", [False, True], ids=["kill-pid", "kill-group"])
def test_sigterm_in_an_experiment_does_what_ctrl_c_does(tmp_path, whole_group):
    """`kill PID` (the parent alone) or a scheduler stopping the group: one line saying what was kept,
    exit 143, the rows kept for a resume, the --json output not written, locks released, workers ended."""
    out, result = tmp_path / "exp", tmp_path / "r.json"
    proc = _cli(*EXPERIMENT, "--workers", "2", "--out", str(out), "--json", str(result), stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, start_new_session=True)
    rows = out / "trials.jsonl"
    _wait_for(lambda: rows.exists() and rows.read_text().count("\n") >= 1)
    workers = _workers(proc.pid)
    (os.killpg if whole_group else os.kill)(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == cli.TERMINATED == 143 and "Traceback" not in err, err
    kept = rows.read_text().count("\n")
    assert err.strip().splitlines()[-1] == (
        f"cirl-mujoco: terminated: kept {kept} of 450 trial rows in {out}; rerun the same command to resume"
    )
    assert workers and not any(_alive(pid) for pid in workers)
    assert not result.exists() and not list(tmp_path.rglob(".*.lock"))


@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_ctrl_c_in_run_writes_nothing(tmp_path, sig, code, word):
    out = tmp_path / "o"
    # The bar on a pipe only when forced: it is what tells the test the cross-validation has begun.
    env = {**os.environ, "CIRL_MUJOCO_CACHE_DIR": str(tmp_path / "cache"), "CIRL_MUJOCO_PROGRESS": "1"}
    proc = _cli("run", "goal-reaching", "--human", "instructive", "--out", str(out), stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, env=env, start_new_session=True)
    stderr = []

    def cross_validating():
        stderr.append(os.read(proc.stderr.fileno(), 4096).decode(errors="replace"))
        return "cross-validating η" in "".join(stderr)

    _wait_for(cross_validating)
    os.killpg(proc.pid, sig)
    _, rest = proc.communicate(timeout=60)
    err = "".join(stderr) + rest
    assert proc.returncode == code and "Traceback" not in err
    assert err.strip().splitlines()[-1].endswith(f"cirl-mujoco: {word}: nothing written")
    assert list(tmp_path.iterdir()) == []  # no out/ (made for the outputs, then removed), no cache
