"""What every task's `run_episode` does around its episode: options, the .rrd, the results JSON.

One place for the contract the CLI promises: an option a task does not take is one line; a failed
episode leaves no .rrd behind (the recording is abandoned, its partial file removed); a finished one
is written atomically inside the provenance envelope (results.stamp): resolved config, seed, command
line, versions. Each recording's id is derived from the task, its resolved config and the seed, so
recordings of different tasks or configs opened together in the Rerun viewer do not merge, and the
same episode run twice keeps its id.
"""

from __future__ import annotations

import hashlib
import json
from contextlib import contextmanager

from cirl_mujoco.errors import UserError
from cirl_mujoco.results import stamp, write_json


def reject_unknown_options(task_name: str, options: dict) -> None:
    if options:
        raise UserError(f"{task_name} does not take --{', --'.join(sorted(options))}")


def recording_id(task_name: str, config: dict, seed: int) -> str:
    """`<task>-<hash>`: a hash of the task's name, its resolved config and the seed."""
    key = json.dumps([task_name, config, seed], sort_keys=True)
    return f"{task_name}-{hashlib.sha256(key.encode()).hexdigest()[:16]}"


def start_recording(rrd, model, task, blueprint=None, config=None):
    """An `EpisodeRecording` of `model` at `rrd`, or None when no .rrd was asked for. `config` is the
    configuration as run (the spec with the episode's options); default: the task's."""
    if not rrd:
        return None
    from cirl_mujoco.viz.rerun import EpisodeRecording

    rid = recording_id(task.name, task.config if config is None else config, task.seed)
    return EpisodeRecording(rrd, model, recording_id=rid, blueprint=blueprint)


@contextmanager
def abandoned_on_failure(recording):
    """Run the episode; if it raises, drop the recording's partial file before re-raising."""
    try:
        yield recording
    except BaseException:
        if recording:
            recording.abandon()
        raise


def finish(result: dict, config: dict, json_path) -> dict:
    """The episode's result in the provenance envelope; written to `json_path` if asked."""
    result = stamp(result, config, result.get("seed"))
    if json_path:
        write_json(json_path, result)
    return result
