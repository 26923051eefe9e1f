"""Drone controllers in Python for the tests (copied beside the test's experiment)."""

import numpy as np


class Square:
    """Flies a square: `side` steps in each direction, by action name."""

    def __init__(self, side=5, first="FRONT"):
        self.order = ["FRONT", "LEFT", "BACK", "RIGHT"]
        self.k = self.order.index(first)
        self.side = side
        self.steps = 0

    def predict(self, observation):
        if self.steps and self.steps % self.side == 0:
            self.k = (self.k + 1) % 4
        self.steps += 1
        return self.order[self.k]


class Greedy:
    """The pooled cell with the most field, by index (numpy's argmax)."""

    def predict(self, observation):
        assert observation.pooled.shape == (9,)
        assert len(observation.position) == 2
        return np.argmax(observation.pooled)


class HillClimber:
    """HillClimbingController's rule in Python (docs/perception.md): STOP on a flat field, else the first
    cell within a part in a million of the largest."""

    def predict(self, observation):
        g = observation.pooled
        if np.all(np.abs(g - g[0]) <= 1e-3 + 1e-5 * abs(g[0])):
            return "STOP"
        best = g.max()
        return int(np.flatnonzero(g >= best - 1e-6 * max(1.0, abs(best)))[0])


class Failing:
    def predict(self, observation):
        raise ValueError("this policy cannot decide")


class BadAction:
    def predict(self, observation):
        return "UPWARDS"


class NeedsArgument:
    def __init__(self, speed):
        self.speed = speed

    def predict(self, observation):
        return "STOP"
