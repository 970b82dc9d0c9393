"""A fake keypose environment (no SAPIEN) that satisfies ``interface.EvalEnv``.

A point gripper moves in a unit box; the goal is a seed-dependent point, and
the task succeeds when the gripper is at the goal with the gripper closed.
Poses with |x| > 1 are unreachable; a wall at x = 0.5 (for |y| < 0.2) blocks
collision-aware moves that cross it.  The goal is written into the
observation's ``points[0, 0]`` so a scripted policy can read it.
"""

from __future__ import annotations

import numpy as np

from hypertasr.eval.interface import NO_PLAN, UNREACHABLE, MoveResult, Observation


class FakeEnv:
    def __init__(self, raise_in: str = "", raise_after: int = 0):
        self.raise_in, self.raise_after = raise_in, raise_after
        self.calls = 0
        self.pos = np.zeros(3)
        self.goal = np.zeros(3)
        self.open = True
        self._variation = 0
        self.steps = 0
        self._times = {"render": 0.0, "planning": 0.0, "simulation": 0.0}

    def _maybe_raise(self, where: str) -> None:
        if self.raise_in == where:
            self.calls += 1
            if self.calls > self.raise_after:
                raise RuntimeError(f"PhysX exploded in {where}")

    def reset(self, seed: int, variation: int | None = None) -> Observation:
        self._maybe_raise("reset")
        rng = np.random.default_rng(seed)
        self.goal = np.array([rng.uniform(-0.3, 0.3), rng.uniform(0.3, 0.6), rng.uniform(0.0, 0.3)])
        self.pos = np.zeros(3)
        self.open = True
        self._variation = int(rng.integers(0, 4)) if variation is None else int(variation)
        self._times["simulation"] += 1e-3
        return self.observe()

    def observe(self) -> Observation:
        self._maybe_raise("observe")
        self._times["render"] += 1e-3
        points = np.zeros((4, 4, 3), dtype=np.float32)
        points[0, 0] = self.goal
        return Observation(
            rgb=np.zeros((4, 4, 3), np.uint8), depth=np.ones((4, 4), np.float32), points=points,
            intrinsics=np.eye(3, dtype=np.float32), extrinsics=np.eye(4, dtype=np.float32),
            gripper_pose=np.array([*self.pos, 1, 0, 0, 0], np.float32), gripper_open=float(self.open),
        )

    def move_to(self, pose7: np.ndarray, ignore_collision: bool) -> MoveResult:
        self._maybe_raise("move_to")
        self._times["planning"] += 1e-3
        target = np.asarray(pose7[:3], dtype=np.float64)
        if abs(target[0]) > 1:
            return MoveResult(ok=False, reason=UNREACHABLE, detail="IK Failed")
        crosses = (self.pos[0] - 0.5) * (target[0] - 0.5) <= 0 and abs(target[1]) < 0.2
        if crosses and not ignore_collision:
            return MoveResult(ok=False, reason=NO_PLAN, detail="RRT Failed. Timeout")
        if np.allclose(target, self.pos, atol=1e-9):
            return MoveResult(ok=True, planner="none")  # already there: the executor skips the move
        self.pos = target
        self.steps += 10
        self._times["simulation"] += 1e-3
        return MoveResult(ok=True, planner="screw", steps=10)

    def set_gripper(self, open: bool) -> None:
        self._maybe_raise("set_gripper")
        self.open = bool(open)
        self.steps += 6

    def success(self) -> bool:
        return bool(np.linalg.norm(self.pos - self.goal) < 1e-6 and not self.open)

    @property
    def instruction(self) -> str:
        return "reach the goal and close"

    @property
    def variation(self) -> int:
        return self._variation

    def phase_times(self) -> dict[str, float]:
        return dict(self._times)
