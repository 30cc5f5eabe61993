"""Outside agents started as an OS user of their own: `--agent-user USER` (or $CIRL_MUJOCO_AGENT_USER).

An outside agent's process (agents/sandbox.py) is otherwise the runner's user: it can read every file
the runner can, the sealed test key's file included (its path is in the runner's command line, which
/proc shows to anyone), and, where the runner is root, the runner's memory and environment as well.
Started as another, unprivileged user (its primary group only, no supplementary groups, HOME its
own), the kernel refuses it the key's file (mode 0600), a non-dumpable runner's /proc memory and
environment, the results folder and signals to the runner. Only root can start a process as another
user, so the option needs a runner running as root.

The agent user must still run the interpreter and import cirl_mujoco, and read the current directory,
where `module:attr` is looked up: `check` tries exactly that as the user before any work, and names
the path it cannot reach instead of letting every agent's process die obscurely. How outside agents
ran is part of their record (`isolation`: "process", or "process, user NAME"), which keys their rows.
"""

from __future__ import annotations

import os
import pwd
import stat
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from cirl_mujoco.errors import UserError

ENV = "CIRL_MUJOCO_AGENT_USER"
PROCESS = "process"
_USER_PREFIX = PROCESS + ", user "
# What the agent's process does first (agents/sandbox.py), after listing the directory it starts in.
_PROBE = "import os; os.listdir('.'); import cirl_mujoco.agents.sandbox_child"
_PROBE_TIMEOUT = 60.0


@dataclass(frozen=True)
class AgentUser:
    """The OS user outside agents run as."""

    name: str
    uid: int
    gid: int
    home: str

    def popen_options(self) -> dict:
        """subprocess.Popen's arguments that start the process as this user, its primary group only
        (the kernel then clears any PR_SET_PDEATHSIG set before: set it in preexec_fn, which runs after)."""
        return {"user": self.uid, "group": self.gid, "extra_groups": []}

    def environment(self, env: dict[str, str]) -> dict[str, str]:
        """`env` with HOME, USER and LOGNAME this user's, as `su` sets them."""
        return {**env, "HOME": self.home, "USER": self.name, "LOGNAME": self.name}


def lookup(name: str) -> AgentUser:
    """The user `name`, refused with one line where outside agents cannot be started as it: no such
    user, root (nothing would be closed), or a runner that is not root (it cannot switch user)."""
    try:
        entry = pwd.getpwnam(name)
    except KeyError:
        raise UserError(f"--agent-user: there is no user '{name}' on this machine") from None
    if entry.pw_uid == 0:
        raise UserError(f"--agent-user {name} is root, who can read anything; name an unprivileged user")
    if os.geteuid() != 0:
        raise UserError(f"--agent-user {name}: cannot start agents as another user: this runs as uid "
                        f"{os.geteuid()}, and only root can switch user")
    return AgentUser(entry.pw_name, entry.pw_uid, entry.pw_gid, entry.pw_dir)


def from_args(given: str | None) -> str | None:
    """The agent user a command was given (--agent-user, else $CIRL_MUJOCO_AGENT_USER), checked
    (lookup, then check), or None: outside agents run as the runner's user."""
    name = given if given is not None else os.environ.get(ENV) or None
    if name is None:
        return None
    check(lookup(name))
    return name


def check(user: AgentUser, executable: str | None = None, env: dict[str, str] | None = None) -> None:
    """UserError naming what `user` cannot reach, unless it can start as an agent's process does:
    run `executable` (this interpreter), list the current directory and import cirl_mujoco's
    sandbox child, with the environment an agent gets."""
    from cirl_mujoco.splits import scrubbed_environment

    executable = executable or sys.executable
    env = user.environment(scrubbed_environment() if env is None else env)
    try:
        probe = subprocess.run([executable, "-c", _PROBE], env=env, stdin=subprocess.DEVNULL, capture_output=True,
                               text=True, timeout=_PROBE_TIMEOUT, **user.popen_options())
    except PermissionError:
        failure = "cannot execute it"
    except subprocess.TimeoutExpired:
        raise UserError(f"--agent-user {user.name}: importing cirl_mujoco as {user.name} took over "
                        f"{_PROBE_TIMEOUT:g} s") from None
    else:
        if probe.returncode == 0:
            return
        lines = probe.stderr.strip().splitlines()
        failure = lines[-1] if lines else f"exit status {probe.returncode}"
    raise UserError(f"--agent-user {user.name}: {_unreachable(user, executable) or failure}")


def _unreachable(user: AgentUser, executable: str) -> str | None:
    """Which path `user` cannot reach, judged by mode bits (ACLs aside), of those an agent's process
    needs; None when none is closed by them (the probe's own error then says what failed)."""
    import cirl_mujoco

    here = "; module:attr is looked up there: run from a directory it can read"
    needed = [
        ("the Python interpreter", Path(executable), os.X_OK, ""),
        ("the Python interpreter", Path(os.path.realpath(executable)), os.X_OK, ""),
        ("the standard library", Path(os.__file__).parent, os.R_OK | os.X_OK, ""),
        ("the package", Path(cirl_mujoco.__file__).parent, os.R_OK | os.X_OK, ""),
        ("the current directory", Path.cwd(), os.R_OK | os.X_OK, here),
    ]
    for what, path, mode, note in needed:
        path = path.absolute()
        for place in (*reversed(path.parents), path):
            final = place == path
            if not _allowed(user, place, mode if final else os.X_OK):
                if not final:
                    return f"user {user.name} cannot search {place}, on the way to {what} {path}{note}"
                return f"user {user.name} cannot {'execute' if mode == os.X_OK else 'read'} {what} {path}{note}"
    return None


def _allowed(user: AgentUser, path: Path, want: int) -> bool:
    """Whether the mode bits of `path` give `user` (its primary group only) the access `want`."""
    try:
        st = os.stat(path)
    except OSError:
        return True  # not ours to judge: the probe's error says what happened
    shift = 6 if st.st_uid == user.uid else 3 if st.st_gid == user.gid else 0
    granted = (stat.S_IMODE(st.st_mode) >> shift) & 0o7
    return granted & want == want


def keep_results_private(folder: Path) -> None:
    """Make the results folder `folder` (created if need be) mode 0700 before any agent starts. Its
    rows hold every played episode's θ, and a leaderboard or an evaluation plays the same seeds with
    every robot and reference, so an agent user that could list it would read the θ of its own
    episode from another robot's row. The runner (root) still reads and writes it; share a copy.

    The mode protects only a folder that is the runner's own and that nobody else can swap: a folder
    made beforehand by the agent user (in /tmp, say) stays open to its owner whatever its mode (an
    audit read θ from one and rewrote evaluate.json in it). So the folder must be the runner's, not a
    symbolic link, and every folder above it the runner's or root's and writable by no one else,
    unless sticky (as /tmp is, where nobody may rename another's entry); else one line."""
    folder.mkdir(parents=True, exist_ok=True)
    mine = {0, os.geteuid()}
    st = os.lstat(folder)
    if stat.S_ISLNK(st.st_mode):
        raise UserError(f"--agent-user: the results folder {folder} is a symbolic link; give a real folder")
    if st.st_uid not in mine:
        raise UserError(f"--agent-user: the results folder {folder} belongs to uid {st.st_uid}, who could read "
                        "θ in its rows or rewrite them; give a folder of the runner's own")
    for above in folder.absolute().parents:
        st = os.stat(above)
        if st.st_uid not in mine:
            raise UserError(f"--agent-user: {above}, above the results folder {folder}, belongs to uid "
                            f"{st.st_uid}, who could swap the folder; put the results elsewhere")
        if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH) and not st.st_mode & stat.S_ISVTX:
            raise UserError(f"--agent-user: {above}, above the results folder {folder}, may be written by "
                            "others, who could swap the folder; put the results elsewhere")
    folder.chmod(0o700)


def isolation(user: str | None) -> str:
    """How an outside agent runs, as its record says: in a process of its own, as `user` if given."""
    return PROCESS if user is None else _USER_PREFIX + user


def user_of(record: str) -> str | None:
    """The user an `isolation` record names (None: the runner's own); ValueError for anything else."""
    if record == PROCESS:
        return None
    if record.startswith(_USER_PREFIX) and record[len(_USER_PREFIX):]:
        return record[len(_USER_PREFIX):]
    raise ValueError(f"not an isolation record: {record!r}")
