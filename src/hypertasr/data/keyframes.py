"""Keyframe discovery with the PerAct / GNFactor heuristic.

A frame t (t >= 1) is a keyframe when

- the gripper command changes at t (``open[t] != open[t-1]``), or
- the arm is stopped: every joint speed is within ``velocity_threshold``, the
  gripper state is unchanged over frames t-2 .. t+1, t is not the
  second-to-last frame, and at least ``stop_buffer`` frames have passed since
  the previous stop (the buffer keeps one long pause from yielding many
  keyframes);
- or t is the last frame.

Then duplicates are removed.  The raw heuristic flags the first frames (the
arm has not started moving) and the end of a motion several times (the
planner's last step, the settled frame after it, the final frame).  A keyframe
is a duplicate of the previous one (or of frame 0) when the two are adjacent
frames, or when the arm configuration differs by at most ``same_config_tol``
radians in every joint; duplicates are merged into the later frame, so the kept
frame is the settled one.

The gripper state may differ between the previous keyframe and the next one:
an arm that stops at the grasp pose before the gripper closes (or at the place
pose before it opens) yields the same keypose, "move there and actuate", as an
arm that arrives and actuates at once.  Whether the planner's arrival was slow
enough to count as a stop is timing noise, and without this merge it split the
demos of one task into keypose sequences of different lengths (3 of 20
pick_cube demos, 7 of 20 stack_cube): the same observation then had two targets
(the grasp pose with the gripper open, or closed) and the keypose index, the
policies' progress input, meant different phases.  Against frame 0 the gripper
state must match: a gripper that acts before the arm moves is a keypose.
"""

from __future__ import annotations

import numpy as np


def discover_keyframes(
    gripper_open: np.ndarray,
    joint_velocities: np.ndarray,
    velocity_threshold: float = 0.1,
    stop_buffer: int = 4,
    joint_positions: np.ndarray | None = None,
    same_config_tol: float = 0.02,
) -> list[int]:
    """Keyframe indices of one demo.

    gripper_open: (T,) bool or {0, 1}; joint_velocities: (T, J) rad/s;
    joint_positions: (T, J) rad, used to drop keyframes that repeat the previous
    configuration (None: only adjacent frames are merged).
    Returns sorted frame indices in [1, T-1]; the last frame is always included.
    """
    g = np.asarray(gripper_open).astype(bool)
    qvel = np.asarray(joint_velocities, dtype=np.float64)
    n = len(g)
    if n == 0:
        return []
    if qvel.shape[0] != n:
        raise ValueError(f"gripper_open has {n} frames but joint_velocities has {qvel.shape[0]}")
    keys: list[int] = []
    cooldown = 0
    for t in range(n):
        small = bool(np.all(np.abs(qvel[t]) <= velocity_threshold))
        steady = 2 <= t < n - 2 and g[t] == g[t + 1] == g[t - 1] == g[t - 2]
        stopped = cooldown <= 0 and small and t != n - 2 and steady
        cooldown = stop_buffer if stopped else cooldown - 1
        changed = t > 0 and g[t] != g[t - 1]
        if t > 0 and (changed or stopped or t == n - 1):
            keys.append(t)
    return dedupe(keys, g, joint_positions, same_config_tol)


def dedupe(
    keys: list[int],
    gripper_open: np.ndarray,
    joint_positions: np.ndarray | None = None,
    tol: float = 0.02,
) -> list[int]:
    """Merge each keyframe into the next one when they are duplicates (see module doc)."""
    def same(a: int, b: int) -> bool:
        if b - a == 1:
            return True
        if joint_positions is None or (a == 0 and gripper_open[a] != gripper_open[b]):
            return False
        return bool(np.all(np.abs(joint_positions[a] - joint_positions[b]) <= tol))

    out: list[int] = []
    for k in keys:
        prev = out[-1] if out else 0
        if same(prev, k):
            if out:
                out[-1] = k
            elif joint_positions is None:
                out.append(k)
            # else: k repeats the start configuration; it is no keypose at all
        else:
            out.append(k)
    return out


def match_keyframes(found: list[int], reference: list[int], tolerance: int = 3) -> dict[str, float]:
    """Agreement between two keyframe sets: a found keyframe matches a reference one
    within ``tolerance`` frames, each matched at most once (greedy in time order)."""
    ref = list(reference)
    used = [False] * len(ref)
    hits = 0
    for f in found:
        best, best_d = -1, tolerance + 1
        for i, r in enumerate(ref):
            d = abs(f - r)
            if not used[i] and d < best_d:
                best, best_d = i, d
        if best >= 0:
            used[best] = True
            hits += 1
    precision = hits / len(found) if found else 1.0
    recall = hits / len(ref) if ref else 1.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": precision, "recall": recall, "f1": f1, "matched": hits,
            "found": len(found), "reference": len(ref)}
