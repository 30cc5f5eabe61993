"""Errors that are the user's to fix; the CLI prints them as one line and exits non-zero."""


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
