"""A robot defined outside the package, for the `module:attr` plug-in tests.

It runs in a sandbox (agents/sandbox.py), so what it was told is written to a file the test names
(`record=PATH`), one pickled (method, argument) pair per call."""

import pickle


class FirstActionRobot:
    """Always plays action 0; with `record`, appends what it was told to that file."""

    def __init__(self, tag: str = "plain", record: str | None = None):
        self.tag, self.record = tag, record

    def _keep(self, method, value):
        if self.record:
            with open(self.record, "ab") as fh:
                pickle.dump((method, self.tag, value), fh)

    def reset(self, info):
        self._keep("reset", info)

    def act(self, observation):
        self._keep("act", observation)
        return 0


def recorded(path) -> list[tuple]:
    """Every (method, tag, argument) FirstActionRobot wrote to `path`."""
    calls = []
    with open(path, "rb") as fh:
        while True:
            try:
                calls.append(pickle.load(fh))
            except EOFError:
                return calls


class FixedPlan:
    """Plays `plan` (comma-separated actions) whatever it observes: the θ-blind plan an audit found
    scoring 0.55 on chef-world-trio before the floor held the best fixed plan."""

    def __init__(self, plan: str = "0"):
        self.plan = [int(a) for a in plan.split(",")]

    def reset(self, info):
        pass

    def act(self, observation):
        return self.plan[min(observation.t, len(self.plan) - 1)]
