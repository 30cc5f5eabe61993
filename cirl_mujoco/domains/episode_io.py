"""What every task's `run_episode` does around its episode: options, the .rrd, the results JSON.

One place for the contract the CLI promises: an option a task does not take is one line; a failed
episode leaves no .rrd behind (the recording is abandoned, its partial file removed); a finished one
records its resolved config and package versions beside its figures and is written atomically.
"""

from __future__ import annotations

from contextlib import contextmanager

from cirl_mujoco.errors import UserError
from cirl_mujoco.results import package_versions, write_json


def reject_unknown_options(task_name: str, options: dict) -> None:
    if options:
        raise UserError(f"{task_name} does not take --{', --'.join(sorted(options))}")


def start_recording(rrd, model, task, blueprint=None):
    """An `EpisodeRecording` of `model` at `rrd`, or None when no .rrd was asked for."""
    if not rrd:
        return None
    from cirl_mujoco.viz.rerun import EpisodeRecording

    return EpisodeRecording(rrd, model, recording_id=f"{task.name}-seed{task.seed}", blueprint=blueprint)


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
    """Add the episode's resolved config and the package versions; write the JSON if asked."""
    result = {**result, "config": config, "versions": package_versions()}
    if json_path:
        write_json(json_path, result)
    return result
