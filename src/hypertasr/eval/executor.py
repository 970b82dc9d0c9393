"""The closed-loop keypose executor: one episode of observe -> predict -> move -> gripper.

Each step renders the front view, asks the policy for the next keypose, moves
the arm there (respecting the keypose's ignore-collision flag), then sets the
gripper and checks success.  The episode ends on success, on the first move
that cannot be planned ("no plan found" / "pose unreachable"), after
``max_keyposes`` keyposes ("keypose limit"), or when the policy asks twice in a row
for a keypose the executor skips, one it is already at with the gripper as it is
("stuck": a deterministic policy sees the same observation again and repeats
itself until the limit).

An exception raised by the environment (a PhysX or planner error) ends the
episode as a recorded "simulator error", never a crash of the evaluation.  An
exception raised by the policy is not caught: a broken model must stop the
run, not score zero quietly.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

from hypertasr.eval.interface import (
    FAILURE_REASONS,
    KEYPOSE_LIMIT,
    PHASES,
    SIM_ERROR,
    STUCK,
    EvalEnv,
    Policy,
)

STUCK_REPEATS = 2
"""Skipped keyposes in a row that end an episode as "stuck"."""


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
        while used < max_keyposes:
            t = time.perf_counter()
            kp = policy.act(obs, instruction)
            policy_s += time.perf_counter() - t
            used += 1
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
