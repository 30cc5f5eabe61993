"""Errors that are the user's to fix; the CLI prints them as one line and exits non-zero."""

from __future__ import annotations


class UserError(Exception):
    """Bad input: an unknown name, a malformed spec, a value out of range, a missing file."""


class SpecError(UserError):
    """A task spec (tasks/*.toml or an override) has an unknown key or a bad value."""


class UnknownNameError(UserError):
    """A task, human model, robot policy, solver or experiment name that does not exist."""


class OtherFamilyError(UserError):
    """A robot or human model of one game family (finite CIRL, navigation) named for a task of another."""


class Interrupted(KeyboardInterrupt):
    """Ctrl-C, carrying what the interrupted command kept (the CLI prints it in one line, exit 130).

    A plain KeyboardInterrupt means the command kept nothing: its outputs are removed on the way out.
    """


class AgentFault(UserError):
    """A robot or human model that broke the protocol: it raised (in its factory, reset or act),
    returned something that is not an action, exited, or did not answer in time. The fault is the
    agent's, so the CLI reports it as one line (agent, seed, step, cause), exit 2, rows kept."""

    def __init__(self, agent: str, step, cause: str, seed: str | None = None):
        self.agent, self.step, self.cause, self.seed = agent, step, cause, seed
        where = f" at {seed}," if seed is not None else ""
        when = f"step {step}" if isinstance(step, int) else str(step)
        super().__init__(f"{agent} failed{where} {when}: {cause}")

    def at(self, seed: str) -> AgentFault:
        """The same fault, naming the episode it happened in."""
        return AgentFault(self.agent, self.step, self.cause, seed)

    def __reduce__(self):  # raised in worker processes and Ray tasks, re-raised in the parent
        return AgentFault, (self.agent, self.step, self.cause, self.seed)
