"""A robot defined outside the package, for the `module:attr` plug-in test."""


class FirstActionRobot:
    """Always plays action 0; remembers what it was told, to check what R may know."""

    def __init__(self, tag: str = "plain"):
        self.tag = tag
        self.infos, self.observations = [], []

    def reset(self, info):
        self.infos.append(info)

    def act(self, observation):
        self.observations.append(observation)
        return 0
