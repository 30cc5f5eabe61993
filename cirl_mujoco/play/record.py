"""The play record: one JSON line per episode, what a human (a person or a model) and the robot did.

Human models of people are only as good as the data of people they are fitted to, and that data is
only usable if it says exactly which game was played and what each player saw and did. One line
holds one episode (docs/play-format.md describes every field): the task, a hash of its resolved
spec (so a fit refuses play of a game that has since changed), the split and the episode's index in
it, θ, the participant's id, and for every step the observation both players acted on (H also knew
θ), both actions (H's as chosen and as its hand carried it out), what the world showed of H's, the
reward, R's belief where R exposes one, how each plan went (statuses) and the wall-clock time.

JSON lines, not pickles (Overcooked-AI keeps its human data as pickled DataFrames): reading a record
runs no code, any language reads it, and a line that is malformed is refused alone, with the file
and the line named (`read_play`). `FORMAT` and `VERSION` open every line; a reader refuses a
version it does not know rather than guess. Only the wall-clock fields (`started_at`, `wall_seconds`,
each step's `wall`) differ between two plays of the same seed by the same model.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from cirl_mujoco.errors import UserError

FORMAT = "cirl-mujoco-play"
VERSION = 1
MAX_PARTICIPANT_CHARS = 200


class PlayRecordError(UserError):
    """A play file that cannot be read, or a line of it that is not a valid record (file:line: why)."""


def spec_hash(config: dict) -> str:
    """sha256 of a task's resolved config (spec and overrides) as canonical JSON."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def check_participant(name: str) -> str:
    """A participant id: 1 to MAX_PARTICIPANT_CHARS printable characters, not only spaces."""
    if not isinstance(name, str) or not name.strip() or len(name) > MAX_PARTICIPANT_CHARS or not name.isprintable():
        raise UserError(f"--participant must be 1 to {MAX_PARTICIPANT_CHARS} printable characters, got {name!r}")
    return name


def model_participant(human: str, beta: float | None, member: str | None = None) -> str:
    """The participant id of play by a human model when none is given: its name (the population
    member's where one was drawn) and β where it has one, e.g. "model:softmax@beta=3.0"."""
    return f"model:{member or human}" + ("" if beta is None or member else f"@beta={float(beta)!r}")


@dataclass
class PlayCapture:
    """What a task's `run_episode(play=...)` calls when an episode is over: builds its record.

    split, seed (the index in the split), sealed and overrides say which episode of which game it
    was; human, beta and member which human model played (a person: human "person"); participant
    the id the record carries (None: model_participant)."""

    split: str
    seed: int
    sealed: bool
    overrides: dict
    human: str
    beta: float | None = None
    member: str | None = None
    participant: str | None = None
    records: list = field(default_factory=list)

    def __call__(self, task, game, trace, result: dict) -> None:
        self.records.append(episode_record(task, game, trace, result, self))


def _finite_or_none(value):
    return None if value is None else float(value)


def episode_record(task, game, trace, result: dict, capture: PlayCapture) -> dict:
    """The record of one episode (see the module docstring and docs/play-format.md)."""
    started = trace.started_at
    steps, first = [], 0
    for t, count in enumerate(trace.execution_counts):
        executions = trace.executions[first:first + count]
        first += count
        steps.append({
            "t": t,
            "observation": {"state": trace.states[t],
                            "state_name": None if trace.states[t] is None else game.state_names[trace.states[t]],
                            "human_action": None if t == 0 else trace.observed_human_actions[t - 1],
                            "robot_action": None if t == 0 else trace.robot_actions[t - 1]},
            "human_action": trace.human_actions[t],
            "executed_human_action": trace.executed_human_actions[t],
            "robot_action": trace.robot_actions[t],
            "observed_human_action": trace.observed_human_actions[t],
            "exact": bool(trace.exact_states[t]),
            "reward": float(trace.rewards[t]),
            "belief": trace.beliefs[t] if t < len(trace.beliefs) else None,
            "wall": trace.wall_times[t] - started,
            "statuses": [{"actor": e.actor, "action": e.action, "status": e.status, "detail": e.detail,
                          "sim_time": float(e.sim_time), "physics_steps": int(e.physics_steps)} for e in executions],
        })
    theta = result.get(task.theta_option)
    episode = {k: result[k] for k in ("centres",) if k in result}
    if "deployment" in result:
        episode["deploy_start"] = result["deployment"]["start"]
    return {
        "format": FORMAT,
        "version": VERSION,
        "task": task.name,
        "spec_hash": spec_hash(task.config),
        "overrides": capture.overrides,
        "family": task.family,
        "split": capture.split,
        "seed": int(capture.seed),
        "sealed": bool(capture.sealed),
        "theta": theta,
        "theta_index": trace.theta if isinstance(trace.theta, int) else None,
        "participant": capture.participant or model_participant(capture.human, capture.beta, capture.member),
        "human": capture.human,
        "beta": _finite_or_none(capture.beta),
        "member": capture.member,
        "robot": result["robot"],
        "physics": bool(result["physics"]),
        "started_at": datetime.fromtimestamp(started, UTC).isoformat(timespec="microseconds"),
        "wall_seconds": (trace.wall_times[-1] - started) if trace.wall_times else 0.0,
        "return": float(trace.discounted_return),
        "stopped_early": trace.stopped_early,
        "names": {"human_actions": list(game.human_action_names), "robot_actions": list(game.robot_action_names)},
        "episode": episode,
        "steps": steps,
        "final_state": trace.final_state,
    }


def with_participant(record: dict, participant: str | None) -> dict:
    """The record with its participant id replaced (None: as it is)."""
    return record if participant is None else {**record, "participant": participant}


def write_play(path: str | Path, records: list[dict]) -> Path:
    """Write `records` to `path` as JSON lines, atomically (a failed run leaves no half file)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    except OSError as err:
        raise UserError(f"cannot write {path}: {err.strerror or err}") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            for record in records:
                fh.write(json.dumps(record, ensure_ascii=False, allow_nan=False, separators=(",", ":")) + "\n")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# --- reading: every field checked, one line refused with its file and line ------------------------


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return (_is_int(v) or isinstance(v, float)) and math.isfinite(v)


def _index_or_none(v) -> bool:
    return v is None or (_is_int(v) and v >= 0)


def _theta(v) -> bool:
    return _is_number(v) or (isinstance(v, list) and len(v) > 0 and all(_is_number(x) for x in v))


def _iso(v) -> bool:
    try:
        return isinstance(v, str) and datetime.fromisoformat(v) is not None
    except ValueError:
        return False


def _names(v) -> bool:
    return isinstance(v, list) and len(v) > 0 and all(isinstance(x, str) for x in v)


_TOP = {  # field: (check, what it must be)
    "task": (lambda v: isinstance(v, str) and bool(v), "a task name"),
    "spec_hash": (lambda v: isinstance(v, str) and len(v) == 64 and all(c in "0123456789abcdef" for c in v),
                  "64 hex digits"),
    "overrides": (lambda v: isinstance(v, dict), "an object"),
    "family": (lambda v: v in ("finite", "navigation"), '"finite" or "navigation"'),
    "split": (lambda v: v in ("train", "validation", "test"), "train, validation or test"),
    "seed": (lambda v: _is_int(v) and v >= 0, "an integer ≥ 0"),
    "sealed": (lambda v: isinstance(v, bool), "true or false"),
    "theta": (_theta, "a number or a non-empty list of numbers"),
    "theta_index": (_index_or_none, "an integer ≥ 0 or null"),
    "participant": (lambda v: isinstance(v, str) and bool(v.strip()) and len(v) <= MAX_PARTICIPANT_CHARS
                    and v.isprintable(), f"1 to {MAX_PARTICIPANT_CHARS} printable characters"),
    "human": (lambda v: isinstance(v, str) and bool(v), "a human model's name"),
    "beta": (lambda v: v is None or (_is_number(v) and v > 0), "a number > 0 or null"),
    "member": (lambda v: v is None or isinstance(v, str), "a string or null"),
    "robot": (lambda v: isinstance(v, str) and bool(v), "a robot's name"),
    "physics": (lambda v: isinstance(v, bool), "true or false"),
    "started_at": (_iso, "an ISO 8601 time"),
    "wall_seconds": (lambda v: _is_number(v) and v >= 0, "a number ≥ 0"),
    "return": (_is_number, "a finite number"),
    "stopped_early": (lambda v: v is None or isinstance(v, str), "a string or null"),
    "names": (lambda v: isinstance(v, dict) and set(v) == {"human_actions", "robot_actions"}
              and all(_names(x) for x in v.values()), "an object of human_actions and robot_actions name lists"),
    "episode": (lambda v: isinstance(v, dict), "an object"),
    "steps": (lambda v: isinstance(v, list) and len(v) > 0, "a non-empty list"),
    "final_state": (_index_or_none, "an integer ≥ 0 or null"),
}
_STEP = {
    "t": (lambda v: _is_int(v), "the step's index"),
    "observation": (lambda v: isinstance(v, dict) and set(v) == {"state", "state_name", "human_action", "robot_action"}
                    and _index_or_none(v["state"]) and _index_or_none(v["human_action"])
                    and _index_or_none(v["robot_action"])
                    and (v["state_name"] is None or isinstance(v["state_name"], str)),
                    "an object of state, state_name, human_action and robot_action (integers ≥ 0 or null)"),
    "human_action": (lambda v: _is_int(v) and v >= 0, "an integer ≥ 0"),
    "executed_human_action": (lambda v: _is_int(v) and v >= 0, "an integer ≥ 0"),
    "robot_action": (lambda v: _is_int(v) and v >= 0, "an integer ≥ 0"),
    "observed_human_action": (_index_or_none, "an integer ≥ 0 or null"),
    "exact": (lambda v: isinstance(v, bool), "true or false"),
    "reward": (_is_number, "a finite number"),
    "belief": (lambda v: v is None or (isinstance(v, list) and all(_is_number(x) and x >= 0 for x in v)),
               "a list of probabilities or null"),
    "wall": (lambda v: _is_number(v) and v >= 0, "seconds ≥ 0"),
    "statuses": (lambda v: isinstance(v, list) and all(
        isinstance(s, dict) and {"actor", "action", "status", "detail", "sim_time", "physics_steps"} <= set(s)
        and isinstance(s["status"], str) and _index_or_none(s["action"]) and _is_number(s["sim_time"]) for s in v),
        "a list of {actor, action, status, detail, sim_time, physics_steps}"),
}


def _check_fields(table: dict, fields: dict, where: str, also: frozenset | set = frozenset()) -> None:
    """ValueError unless `table` has exactly `fields` (and `also`), each passing its check."""
    missing = [k for k in fields if k not in table]
    if missing:
        raise ValueError(f"{where}missing field{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    unknown = sorted(set(table) - set(fields) - set(also))
    if unknown:
        raise ValueError(f"{where}unknown field{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}")
    for key, (check, what) in fields.items():
        if not check(table[key]):
            raise ValueError(f"{where}'{key}' must be {what}, got {json.dumps(table[key])[:80]}")


def check_record(record) -> None:
    """Raise ValueError (the reason, without a place) unless `record` is a valid version-1 record."""
    if not isinstance(record, dict):
        raise ValueError(f"not a JSON object but {type(record).__name__}")
    if record.get("format") != FORMAT:
        raise ValueError(f"'format' is {record.get('format')!r}, not {FORMAT!r}")
    version = record.get("version")
    if version != VERSION:
        raise ValueError(f"format version {version!r} is not one this reader reads ({VERSION})")
    _check_fields(record, _TOP, "", {"format", "version"})
    num_h, num_r = (len(record["names"][k]) for k in ("human_actions", "robot_actions"))
    for i, step in enumerate(record["steps"]):
        where = f"step {i}: "
        if not isinstance(step, dict):
            raise ValueError(f"{where}not a JSON object")
        _check_fields(step, _STEP, where)
        if step["t"] != i:
            raise ValueError(f"{where}'t' is {step['t']}, not {i}")
        for key, count in (("human_action", num_h), ("executed_human_action", num_h), ("robot_action", num_r),
                           ("observed_human_action", num_h)):
            if step[key] is not None and step[key] >= count:
                raise ValueError(f"{where}'{key}' is {step[key]}, past the game's {count} actions")
    if record["family"] == "finite" and record["theta_index"] is None:
        raise ValueError("'theta_index' is null, but a finite game's θ is an index into its Θ")


def read_play(paths) -> list[tuple[str, dict]]:
    """("file:line", record) for every record of the play files `paths`, in order, each checked
    (check_record); a file that cannot be read, or the first line that is not a valid record, is a
    PlayRecordError naming the file and the line. Later checks name a record by its "file:line"."""
    records = []
    for path in map(Path, [paths] if isinstance(paths, (str, Path)) else paths):
        try:
            data = path.read_bytes()
        except OSError as err:
            raise PlayRecordError(f"cannot read play file {path}: {err.strerror or err}") from None
        lines = data.split(b"\n")
        if data.endswith(b"\n") or not data:
            lines.pop()  # the newline that ends the last line (an empty file holds no episode)
        for number, raw in enumerate(lines, start=1):
            where = f"{path}:{number}"
            try:
                record = json.loads(raw.decode("utf-8"), parse_constant=_no_constant)
                check_record(record)
            except UnicodeDecodeError as err:
                raise PlayRecordError(f"{where}: not UTF-8 (byte {err.start} is 0x{raw[err.start]:02x})") from None
            except json.JSONDecodeError as err:
                raise PlayRecordError(f"{where}: not JSON ({err.msg} at column {err.colno})") from None
            except (ValueError, RecursionError) as err:
                raise PlayRecordError(f"{where}: {err}") from None
            records.append((where, record))
    return records


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number a play record may hold")
