"""Where a trained policy's closed-loop episodes leave the demonstration: each validation demo's
own seed is run in closed loop through the evaluation executor, and the policy's keyposes are
compared in order with the demo's.

An episode on a demo's seed starts from the demo's initial state, so its first observation is the
demo's first sample: the first keypose a policy asks for is exactly what the offline metric scores
there.  Later keyposes see the states the policy's own moves made.  For each episode the probe
finds the first keypose that leaves the demo: its position more than ``--tolerance-cm`` from the
demo's keypose of the same index, or the other gripper state.  Failed episodes are then counted by
where that happened:

- ``first, far``: keypose 0 more than ``--far-cm`` off (the first move goes to another object);
- ``first, near``: keypose 0 off by less than that (the right object, missed);
- ``later, far`` / ``later, near``: a later keypose, by the same split;
- ``gripper``: a later keypose whose gripper state is not the demo's (a release not made, say);
- ``never``: every keypose within the tolerance (the miss is in rotation or in execution).

A diagnostic beside the ``eval@`` stage, not a stage: it reads ``params.yaml``, the validation
demos and keyposes (``data/val``), the frozen encoders and ``runs/train/<run>`` (or ``--runs-root``), never an eval
seed.  It prints one block per run and, with ``--out``, writes every episode's keyposes as JSON.

    python scripts/probe_closed_loop.py 3dda-0 gnfactor_hypertasr-0 --out /tmp/closed_loop.json
"""

from __future__ import annotations

import argparse
import collections
import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from probe_common import checked_params, demo_episodes, policy_factory

from hypertasr.eval.executor import run_episode
from hypertasr.eval.interface import Keypose
from hypertasr.eval.offline import rotation_error_deg
from hypertasr.eval.runner import _Recorder  # what the eval workers record

KINDS = ("first, far", "first, near", "later, far", "later, near", "gripper", "never")


@dataclass(frozen=True)
class Divergence:
    """The first keypose (``index``; None when none) that leaves the demo, its position error (cm)
    and whether its gripper state differs."""

    index: int | None
    error_cm: float
    gripper: bool


def keypose_rows(keyposes: Sequence[Keypose]) -> np.ndarray:
    """(K, 9) rows [position, quat_wxyz, open, ignore_collision], as the eval workers record them."""
    return np.array([np.concatenate([k.position, k.quat_wxyz, [float(k.open), float(k.ignore_collision)]])
                     for k in keyposes], dtype=np.float64).reshape(-1, 9)


def first_divergence(asked: np.ndarray, demo: np.ndarray, tolerance_cm: float) -> Divergence:
    """Compare the keyposes a policy asked for with the demo's (both :func:`keypose_rows`), index by
    index."""
    n = min(len(asked), len(demo))
    err = 100 * np.linalg.norm(asked[:n, :3] - demo[:n, :3], axis=1)
    gripper = asked[:n, 7] != demo[:n, 7]
    off = np.flatnonzero((err > tolerance_cm) | gripper)
    if not len(off):
        return Divergence(None, 0.0, False)
    i = int(off[0])
    return Divergence(i, float(err[i]), bool(gripper[i]))


def kind_of(div: Divergence, far_cm: float) -> str:
    """One of :data:`KINDS` for a failed episode's divergence."""
    if div.index is None:
        return "never"
    if div.index > 0 and div.gripper:
        return "gripper"
    return f"{'first' if div.index == 0 else 'later'}, {'far' if div.error_cm > far_cm else 'near'}"


def _pose_rows(rows: np.ndarray) -> list[dict]:
    return [{"position": [round(float(x), 5) for x in r[:3]], "quat_wxyz": [round(float(x), 5) for x in r[3:7]],
             "open": bool(r[7])} for r in rows]


def probe_run(params, run: str, tasks: Sequence[str], tolerance_cm: float, runs_root: str = "runs/train") -> list[dict]:
    """Every validation demo of ``tasks`` in closed loop with ``<runs_root>/<run>``'s policy."""
    factory = policy_factory(params, run, runs_root)
    episodes = []
    for task, demo, env, spec in demo_episodes(params, factory, tasks, run):
        policy = _Recorder(factory.make_policy(task, spec))
        result = run_episode(env, policy, spec.seed, spec.max_keyposes)
        asked, wanted = policy.rollout().keyposes, keypose_rows(demo["keyposes"])
        n = min(len(asked), len(wanted))
        rot = rotation_error_deg(asked[:n, 3:7], wanted[:n, 3:7]) if n else []
        episodes.append({"task": task, "seed": demo["seed"], "success": bool(result.success),
                         "failure_reason": result.failure_reason, "keyposes_used": result.keyposes_used,
                         "divergence": first_divergence(asked, wanted, tolerance_cm).__dict__,
                         "rotation_error_deg": [round(float(e), 2) for e in rot],
                         "asked": _pose_rows(asked), "demo": _pose_rows(wanted)})
    return episodes


def summary(run: str, episodes: Sequence[dict], far_cm: float) -> str:
    """A run's block: success, failures by kind, and per task."""
    failed = [e for e in episodes if not e["success"]]
    kind = {id(e): kind_of(Divergence(**e["divergence"]), far_cm) for e in failed}
    kinds = collections.Counter(kind.values())
    never = [max(e["rotation_error_deg"], default=0.0) for e in failed if kind[id(e)] == "never"]
    lines = [f"{run}: {len(episodes) - len(failed)}/{len(episodes)} validation demos succeeded in closed loop; "
             f"failures by where they first left the demo: "
             + ", ".join(f"{k} {kinds[k]}" for k in KINDS)
             + (f" (never: largest rotation error, median {np.median(never):.0f} degrees)" if never else "")]
    for task in dict.fromkeys(e["task"] for e in episodes):
        eps = [e for e in episodes if e["task"] == task]
        per = collections.Counter(kind[id(e)] for e in eps if not e["success"])
        lines.append(f"  {task}: {sum(e['success'] for e in eps)}/{len(eps)}"
                     + "".join(f"; {k} {n}" for k, n in per.items()))
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="trained runs, <variant>-<seed> (runs/train/<run>)")
    parser.add_argument("--tasks", nargs="+", help="a subset of params.yaml's tasks (default: all)")
    parser.add_argument("--tolerance-cm", type=float, default=3.0, help="position error that leaves the demo")
    parser.add_argument("--far-cm", type=float, default=6.0, help="position error counted as another place")
    parser.add_argument("--runs-root", default="runs/train",
                        help="folder of the trained runs (a development run's weights, say)")
    parser.add_argument("--out", help="write every episode's keyposes and divergence here (JSON)")
    args = parser.parse_args()

    params = checked_params(parser, args.runs)
    tasks = args.tasks or list(params.tasks)
    bad = [t for t in tasks if t not in params.tasks]
    if bad:
        parser.error(f"unknown tasks {bad}; params.yaml has: {', '.join(params.tasks)}")
    if not 0 < args.tolerance_cm <= args.far_cm:
        parser.error("--tolerance-cm must be > 0 and at most --far-cm")
    torch.set_num_threads(1)
    out = {}
    for run in args.runs:
        out[run] = probe_run(params, run, tasks, args.tolerance_cm, args.runs_root)
        print(summary(run, out[run], args.far_cm), flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f)


if __name__ == "__main__":
    main()
