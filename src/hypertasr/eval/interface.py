"""What the closed-loop executor talks to: an environment and a policy.

The executor (``executor.py``) only sees these two interfaces, so it runs the
same against the ManiSkill suite (``maniskill_env.py``) and against a fake
environment in the tests.  Nothing here imports SAPIEN.

Conventions are those of docs/contracts.md: metres, world frame, quaternions
wxyz with w >= 0, camera extrinsics world -> camera (OpenCV).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

# Failure reasons of an episode (EpisodeResult.failure_reason); "" is success.
NO_PLAN = "no plan found"
UNREACHABLE = "pose unreachable"
KEYPOSE_LIMIT = "keypose limit"
SIM_ERROR = "simulator error"
STUCK = "stuck"
"""The policy asked, twice in a row, for a keypose the executor skips (already there, gripper
unchanged): from an unchanged state a deterministic policy cannot get out of that loop."""
FAILURE_REASONS = ("", NO_PLAN, UNREACHABLE, KEYPOSE_LIMIT, SIM_ERROR, STUCK)

# Phases an episode's time is split into (EpisodeResult.times).
PHASES = ("render", "policy", "planning", "simulation")


@dataclass(frozen=True)
class Observation:
    """One front-camera view and the gripper state: the observation fields of a keypose sample."""

    rgb: np.ndarray
    """(H, W, 3) uint8."""
    depth: np.ndarray
    """(H, W) float32 metres, 0 where invalid or beyond the keypose stage's depth_max."""
    points: np.ndarray
    """(H, W, 3) float32 world-frame xyz of each pixel, 0 where depth is 0."""
    intrinsics: np.ndarray
    """(3, 3) float32 OpenCV K."""
    extrinsics: np.ndarray
    """(4, 4) float32 world -> camera (OpenCV)."""
    gripper_pose: np.ndarray
    """(7,) float32 TCP pose: xyz + quaternion wxyz, w >= 0."""
    gripper_open: float
    """1.0 when the gripper command in force is open, 0.0 when closed."""


@dataclass(frozen=True)
class Keypose:
    """A policy's action: the next gripper pose, its open state and the collision flag of the move."""

    position: np.ndarray
    """(3,) metres, world frame."""
    quat_wxyz: np.ndarray
    """(4,) unit quaternion wxyz."""
    open: bool
    """Gripper state to apply once the arm is at the pose."""
    ignore_collision: bool
    """True: plan the move without scene collision geometry (grasping, pushing, carrying)."""

    def __post_init__(self):
        p = np.asarray(self.position, dtype=np.float64).reshape(-1)
        q = np.asarray(self.quat_wxyz, dtype=np.float64).reshape(-1)
        if p.shape != (3,) or q.shape != (4,):
            raise ValueError(f"Keypose needs a (3,) position and a (4,) quaternion, got {p.shape} and {q.shape}")
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(q)) and np.linalg.norm(q) > 1e-6):
            raise ValueError(f"Keypose has a non-finite position or a zero quaternion: {p}, {q}")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quat_wxyz", q / np.linalg.norm(q))
        object.__setattr__(self, "open", bool(self.open))
        object.__setattr__(self, "ignore_collision", bool(self.ignore_collision))

    @property
    def pose7(self) -> np.ndarray:
        """(7,) xyz + wxyz."""
        return np.concatenate([self.position, self.quat_wxyz])


@dataclass(frozen=True)
class MoveResult:
    """Outcome of one arm move."""

    ok: bool
    reason: str = ""
    """"" when ok, else NO_PLAN or UNREACHABLE."""
    planner: str = ""
    """Which planner produced the executed path: "screw", "rrt_connect", or "none" (already there)."""
    steps: int = 0
    """Control steps executed."""
    detail: str = ""
    """The planner's own status message, for logs."""

    def __post_init__(self):
        if self.ok and self.reason:
            raise ValueError(f"a successful move has no failure reason, got {self.reason!r}")
        if not self.ok and self.reason not in (NO_PLAN, UNREACHABLE):
            raise ValueError(f"a failed move's reason must be {NO_PLAN!r} or {UNREACHABLE!r}, got {self.reason!r}")


@runtime_checkable
class EvalEnv(Protocol):
    """An environment the executor can run keypose episodes in.

    ``phase_times`` returns cumulative seconds the environment itself spent
    rendering ("render"), motion planning ("planning") and stepping physics
    ("simulation") since it was built; the executor takes differences around an
    episode, so an implementation only ever adds to the counters.
    """

    def reset(self, seed: int, variation: int | None = None) -> Observation:
        """Start the episode of ``seed`` (forcing ``variation`` if given); seeds every RNG the
        episode uses, so the same seed and the same actions give the same episode."""
        ...

    def observe(self) -> Observation:
        ...

    def move_to(self, pose7: np.ndarray, ignore_collision: bool) -> MoveResult:
        """Plan to the TCP pose (7,) xyz + wxyz and execute the path."""
        ...

    def set_gripper(self, open: bool) -> None:
        """Command the gripper and let the scene settle."""
        ...

    def success(self) -> bool:
        ...

    @property
    def instruction(self) -> str:
        ...

    @property
    def variation(self) -> int:
        ...

    def phase_times(self) -> dict[str, float]:
        ...


@runtime_checkable
class Policy(Protocol):
    """Maps an observation and the instruction to the next keypose."""

    def reset(self, seed: int) -> None:
        """Called once before each episode (a stateless policy ignores it)."""
        ...

    def act(self, observation: Observation, instruction: str) -> Keypose:
        ...
