"""Whether a trained policy turns the gripper where its demos do: the rotation it predicts at the
keyposes where the demo turns (a grasp's approach, mostly keypose 0), on the training samples
(the fit) and on the held-out validation samples, beside the turn itself.

A sample "turns" when its target rotation is more than ``--turn-deg`` from the current gripper
rotation (the gripper's 180-degree symmetry allowed for, as in the offline metric).  A policy that
keeps its current rotation there has an error equal to the turn; one that aligns with the object
has an error near 0.  Printed per run and split: the turn samples, the median turn, the median
error of the prediction there, how many are within ``--hit-deg`` (the offline metric's rotation
bound), and the median error on the samples that do not turn.

With ``--oracle``, every validation demo's seed also runs in closed loop twice through the
evaluation executor: as the policy acts, and with the rotation of the policy's first keypose
replaced by the demo's first keypose rotation (its position, gripper state and every later
keypose are the policy's own).  The difference is what a right first turn would be worth.

A diagnostic beside the ``offline@`` and ``eval@`` stages, not a stage: it reads ``params.yaml``,
the training and validation keyposes and demos, the frozen encoders and ``runs/train/<run>`` (or
``--runs-root``), never an eval seed.

    python scripts/probe_rotation.py 3dda-0 gnfactor-0 --oracle
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from probe_common import (
    checked_params,
    demo_episodes,
    policy_factory,
    runs_paradigm,
    trained_policy,
)

from hypertasr.config.params import Params
from hypertasr.data.dataset import KeyposeDataset, build_dataset
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.eval.executor import run_episode
from hypertasr.eval.interface import Keypose, Observation, Policy
from hypertasr.eval.offline import predict_samples, rotation_error_deg

SPLITS = {"train": "data/keyposes", "validation": "data/val/keyposes"}


@dataclasses.dataclass(frozen=True)
class TurnStats:
    turns: int
    samples: int
    median_turn: float
    median_error: float
    within: int
    """Turn samples whose prediction is within the hit bound."""
    median_error_still: float
    """Median error on the samples that do not turn."""


def turn_stats(pred_quat: np.ndarray, target_quat: np.ndarray, current_quat: np.ndarray,
               turn_deg: float, hit_deg: float) -> TurnStats:
    """Rotation errors split by whether the demo turns the gripper (all (N, 4) wxyz)."""
    turn = rotation_error_deg(current_quat, target_quat)
    err = rotation_error_deg(pred_quat, target_quat)
    t = turn > turn_deg

    def med(x: np.ndarray) -> float:
        return float(np.median(x)) if len(x) else float("nan")

    return TurnStats(int(t.sum()), len(t), med(turn[t]), med(err[t]), int((err[t] <= hit_deg).sum()), med(err[~t]))


def split_stats(policy: torch.nn.Module, dataset: KeyposeDataset, root: str, tasks: Sequence[str],
                turn_deg: float, hit_deg: float) -> TurnStats:
    """:func:`turn_stats` of ``policy`` on ``dataset`` (the samples of ``root``, task by task, as the
    offline stage orders them)."""
    p = predict_samples(policy, dataset)
    current = np.concatenate([np.load(Path(root) / t / "gripper_pose.npy")[:, 3:7] for t in tasks])
    return turn_stats(p.quat, p.target_quat, current, turn_deg, hit_deg)


class FirstRotation:
    """A policy whose first keypose takes the rotation ``quat_wxyz``; everything else passes through."""

    def __init__(self, policy: Policy, quat_wxyz: np.ndarray) -> None:
        self.policy, self.quat, self.acted = policy, np.asarray(quat_wxyz, dtype=np.float64), 0

    def reset(self, seed: int) -> None:
        self.acted = 0
        self.policy.reset(seed)

    def act(self, observation: Observation, instruction: str) -> Keypose:
        kp = self.policy.act(observation, instruction)
        if self.acted == 0:
            kp = dataclasses.replace(kp, quat_wxyz=self.quat)
        self.acted += 1
        return kp


def oracle_run(params: Params, run: str, runs_root: str) -> dict[str, tuple[int, int, int]]:
    """Per task: (successes as the policy acts, with the demo's first rotation, episodes)."""
    factory = policy_factory(params, run, runs_root)
    counts = collections.defaultdict(lambda: [0, 0, 0])
    for task, demo, env, spec in demo_episodes(params, factory, list(params.tasks), run):
        c = counts[task]
        c[0] += run_episode(env, factory.make_policy(task, spec), spec.seed, spec.max_keyposes).success
        first = FirstRotation(factory.make_policy(task, spec), demo["keyposes"][0].quat_wxyz)
        c[1] += run_episode(env, first, spec.seed, spec.max_keyposes).success
        c[2] += 1
    return {t: tuple(c) for t, c in counts.items()}


def format_stats(run: str, split: str, s: TurnStats, turn_deg: float, hit_deg: float) -> str:
    return (f"{run} {split}: {s.turns} of {s.samples} samples turn more than {turn_deg:g} degrees (median turn "
            f"{s.median_turn:.1f}); prediction error there: median {s.median_error:.1f}, within {hit_deg:g} degrees "
            f"in {s.within}; on the other samples: median {s.median_error_still:.1f}")


def format_oracle(run: str, res: dict[str, tuple[int, int, int]]) -> str:
    tot = [sum(v[i] for v in res.values()) for i in range(3)]
    lines = [f"{run} closed loop on the validation demos' seeds: {tot[0]}/{tot[2]} as the policy acts, "
             f"{tot[1]}/{tot[2]} with the demo's first rotation"]
    lines += [f"  {t}: {a} -> {b} of {n}" for t, (a, b, n) in res.items()]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", nargs="+", help="trained runs, <variant>-<seed> (runs/train/<run>)")
    parser.add_argument("--turn-deg", type=float, default=5.0, help="a target this far from the current rotation turns")
    parser.add_argument("--hit-deg", type=float, default=None,
                        help="rotation bound of a hit (default: params.offline.hit_deg)")
    parser.add_argument("--oracle", action="store_true",
                        help="also run the validation demos' seeds in closed loop with the demo's first rotation")
    parser.add_argument("--runs-root", default="runs/train", help="folder of the trained runs")
    args = parser.parse_args(argv)
    params = checked_params(parser, args.runs)
    if not 0 <= args.turn_deg < 90:
        parser.error("--turn-deg must be in [0, 90)")
    hit_deg = args.hit_deg if args.hit_deg is not None else params.offline.hit_deg
    torch.set_num_threads(1)
    backbone, progress = load_frozen_encoders("data/encoders")
    paradigm = runs_paradigm(parser, params, args.runs)
    datasets = {s: build_dataset(params, progress, root, "data/language", paradigm=paradigm) for s, root in SPLITS.items()}
    for run in args.runs:
        policy = trained_policy(params, run, backbone, args.runs_root)
        for split, ds in datasets.items():
            stats = split_stats(policy, ds, SPLITS[split], list(params.tasks), args.turn_deg, hit_deg)
            print(format_stats(run, split, stats, args.turn_deg, hit_deg), flush=True)
        if args.oracle:
            print(format_oracle(run, oracle_run(params, run, args.runs_root)), flush=True)


if __name__ == "__main__":
    main()
