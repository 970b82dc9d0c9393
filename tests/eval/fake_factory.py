"""A picklable runner factory over the fake environment, for the worker-pool tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from fake_env import FakeEnv

from hypertasr.eval.interface import Keypose, Observation

Q = np.array([1.0, 0.0, 0.0, 0.0])


class SeededPolicy:
    """Reads the goal from the observation; per episode (from its seed) it either reaches it,
    aims at an unreachable pose, or dithers until the keypose limit."""

    def __init__(self):
        self.mode = "reach"
        self.step = 0

    def reset(self, seed: int) -> None:
        self.mode = ("reach", "reach", "unreachable", "dither")[int(np.random.default_rng(seed).integers(0, 4))]
        self.step = 0

    def act(self, observation: Observation, instruction: str) -> Keypose:
        self.step += 1
        goal = observation.points[0, 0].astype(np.float64)
        if self.mode == "unreachable":
            return Keypose(np.array([2.0, 0.0, 0.0]), Q, True, True)
        if self.mode == "dither":
            return Keypose(goal + [0.05 * self.step, 0.0, 0.0], Q, True, True)
        if self.step == 1:
            return Keypose(goal, Q, True, True)
        return Keypose(goal, Q, False, True)


@dataclass
class FakeFactory:
    def make_env(self, task: str) -> FakeEnv:
        return FakeEnv()

    def make_policy(self, task, episode) -> SeededPolicy:
        return SeededPolicy()
