"""The closed-loop keypose executor: one episode of observe -> predict -> move -> gripper.

Each step renders the front view, asks the policy for the next keypose, moves
the arm there (respecting the keypose's ignore-collision flag), then sets the
gripper and checks success.  The episode ends on success, on the first move
that cannot be planned ("no plan found" / "pose unreachable"), after
``max_keyposes`` keyposes ("keypose limit"), or as "stuck" when the policy stops
making progress, by either of two rules:

- it asks twice in a row for a keypose the executor skips, one it is already at
  with the gripper as it is (a deterministic policy sees the same observation
  again and repeats itself until the limit);
- it stalls: each of its last ``STALL_MOVES`` keyposes is within ``STALL_MM`` and
  ``STALL_DEG`` of the one it asked before, with the same gripper state.  No demo
  of the suite makes even one such move (each of the 601 moves that keep the
  gripper in the 250 training and validation demos travels 20 mm or turns 10
  degrees or more), so the rule stops a policy that nudges the gripper in
  place, never a demo's motion.

An exception raised by the environment (a PhysX or planner error) ends the
episode as a recorded "simulator error", never a crash of the evaluation.  An
exception raised by the policy is not caught: a broken model must stop the
run, not score zero quietly.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from hypertasr.eval.interface import (
    FAILURE_REASONS,
    KEYPOSE_LIMIT,
    PHASES,
    SIM_ERROR,
    STUCK,
    EvalEnv,
    Keypose,
    Policy,
)

STUCK_REPEATS = 2
"""Skipped keyposes in a row that end an episode as "stuck"."""
STALL_MOVES = 3
"""Small moves in a row, gripper unchanged, that end an episode as "stuck"."""
STALL_MM = 20.0
"""A move shorter than this (between two asked positions, in mm) is small ..."""
STALL_DEG = 10.0
"""... if it also turns the gripper by less than this (degrees)."""


@dataclass
class EpisodeResult:
    seed: int
    variation: int
    success: bool
    keyposes_used: int
    """Keyposes the policy produced and the executor attempted (a failed move counts)."""
    failure_reason: str
    """One of interface.FAILURE_REASONS; "" on success."""
    wall_time: float
    """Seconds from reset to the end of the episode."""
    times: dict[str, float] = field(default_factory=dict)
    """Seconds per phase (interface.PHASES); their sum is within overheads of wall_time."""
    detail: str = ""
    """Planner status or exception text behind a failure."""
    instruction: str = ""
    planners: list[str] = field(default_factory=list)
    """Per attempted keypose, the planner whose path was executed ("screw", "rrt_connect",
    "none" when already there) or that failed."""

    def __post_init__(self):
        if self.failure_reason not in FAILURE_REASONS:
            raise ValueError(f"unknown failure reason {self.failure_reason!r}; known: {FAILURE_REASONS}")
        if self.success != (self.failure_reason == ""):
            raise ValueError("an episode succeeds exactly when it has no failure reason")

    def to_dict(self) -> dict:
        return asdict(self)


class _EnvError(Exception):
    """Wraps an exception raised by the environment, so policy errors are told apart."""


def _call_env(fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # noqa: BLE001  (any simulator failure ends this episode only)
        raise _EnvError(f"{type(exc).__name__}: {exc}") from exc


def _small_move(a: Keypose, b: Keypose) -> bool:
    """Whether keypose ``b`` is within STALL_MM and STALL_DEG of ``a``, with the same gripper state."""
    if bool(a.open) != bool(b.open):
        return False
    if np.linalg.norm(np.asarray(b.position, float) - np.asarray(a.position, float)) * 1000.0 >= STALL_MM:
        return False
    qa, qb = np.asarray(a.quat_wxyz, float), np.asarray(b.quat_wxyz, float)
    cos_half = abs(float(qa @ qb)) / (np.linalg.norm(qa) * np.linalg.norm(qb))
    return float(np.degrees(2.0 * np.arccos(min(1.0, cos_half)))) < STALL_DEG


def stalled(asked: list[Keypose]) -> bool:
    """Whether each of the last STALL_MOVES asked keyposes is a small move from the one before."""
    if len(asked) <= STALL_MOVES:
        return False
    tail = asked[-STALL_MOVES - 1:]
    return all(_small_move(a, b) for a, b in zip(tail[:-1], tail[1:], strict=True))


def run_episode(env: EvalEnv, policy: Policy, seed: int, max_keyposes: int = 25,
                variation: int | None = None) -> EpisodeResult:
    """Run one episode of ``policy`` in ``env`` from ``env.reset(seed, variation)``."""
    if max_keyposes < 1:
        raise ValueError(f"max_keyposes must be >= 1, got {max_keyposes}")
    t_start = time.perf_counter()
    policy_s = 0.0
    env_before: dict[str, float] = {}
    used, success, reason, detail = 0, False, KEYPOSE_LIMIT, ""
    planners: list[str] = []
    var, instruction = -1 if variation is None else int(variation), ""
    try:
        env_before = dict(_call_env(env.phase_times))
        obs = _call_env(env.reset, seed, variation)
        var, instruction = int(_call_env(lambda: env.variation)), str(_call_env(lambda: env.instruction))
        policy.reset(seed)
        skipped = 0
        asked: list[Keypose] = []
        while used < max_keyposes:
            t = time.perf_counter()
            kp = policy.act(obs, instruction)
            policy_s += time.perf_counter() - t
            used += 1
            asked.append(kp)
            move = _call_env(env.move_to, kp.pose7, kp.ignore_collision)
            planners.append(move.planner)
            if not move.ok:
                reason, detail = move.reason, move.detail
                break
            _call_env(env.set_gripper, kp.open)
            if _call_env(env.success):
                success, reason = True, ""
                break
            skipped = skipped + 1 if move.planner == "none" and kp.open == bool(obs.gripper_open > 0.5) else 0
            if skipped >= STUCK_REPEATS:
                reason, detail = STUCK, f"the last {skipped} keyposes asked for no motion and no gripper change"
                break
            if stalled(asked):
                reason = STUCK
                detail = (f"the last {STALL_MOVES} keyposes each moved under {STALL_MM:g} mm and "
                          f"{STALL_DEG:g} deg with the gripper unchanged")
                break
            if used < max_keyposes:
                obs = _call_env(env.observe)
    except _EnvError as exc:
        success, reason, detail = False, SIM_ERROR, f"{SIM_ERROR}: {exc}"
    times = {"policy": policy_s}
    try:
        after = env.phase_times()
        for k in ("render", "planning", "simulation"):
            times[k] = float(after.get(k, 0.0) - env_before.get(k, 0.0))
    except Exception:  # noqa: BLE001  (a broken env's counters are no reason to lose the result)
        times.update(render=0.0, planning=0.0, simulation=0.0)
    return EpisodeResult(
        seed=int(seed), variation=var, success=success, keyposes_used=used, failure_reason=reason,
        wall_time=time.perf_counter() - t_start, times={k: times[k] for k in PHASES}, detail=detail,
        instruction=instruction, planners=planners,
    )
