"""The oracle: replay each demo's ground-truth keyposes through the executor, on the demo's seed.

It measures the executor, not a policy: every failure of the oracle is a
failure of motion execution (a plan the executor cannot find, a grasp it
executes differently from the demo), so the evaluation of trained policies
is only as trustworthy as the oracle's success rate.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from hypertasr.eval.executor import EpisodeResult, run_episode
from hypertasr.eval.interface import SIM_ERROR, EvalEnv, Keypose, Observation
from hypertasr.io import read_json

log = logging.getLogger(__name__)


class OraclePolicy:
    """Returns one demo's keyposes in order; once they run out, it holds the last one."""

    def __init__(self, keyposes: list[Keypose]):
        if not keyposes:
            raise ValueError("an oracle needs at least one keypose")
        self.keyposes = list(keyposes)
        self._next = 0

    def reset(self, seed: int) -> None:
        self._next = 0

    def act(self, observation: Observation, instruction: str) -> Keypose:
        kp = self.keyposes[min(self._next, len(self.keyposes) - 1)]
        self._next += 1
        return kp


def load_demo_keyposes(keyposes_dir: str | Path, demos_dir: str | Path) -> list[dict]:
    """Per demo, in order: ``{"episode", "seed", "variation", "keyposes": [Keypose, ...]}``.

    Keyposes come from the keypose stage's ``target_pose`` / ``target_open`` /
    ``target_ignore_collision`` (ordered by ``keypose_index``); seeds and variations from the
    demos' ``episodes.json``, checked against the keypose stage's ``meta.json``.
    """
    keyposes_dir, demos_dir = Path(keyposes_dir), Path(demos_dir)
    meta = read_json(keyposes_dir / "meta.json")
    demos = read_json(demos_dir / "episodes.json")["episodes"]
    arr = {k: np.load(keyposes_dir / f"{k}.npy", mmap_mode="r")
           for k in ("episode", "keypose_index", "target_pose", "target_open", "target_ignore_collision")}
    out = []
    for m in meta["episodes"]:
        ep = int(m["episode"])
        demo = demos[ep]
        if int(demo["seed"]) != int(m["seed"]) or int(demo["variation"]) != int(m["variation"]):
            raise ValueError(f"{keyposes_dir}: episode {ep} has seed/variation {m['seed']}/{m['variation']} "
                             f"but {demos_dir} says {demo['seed']}/{demo['variation']}")
        rows = np.where(np.asarray(arr["episode"]) == ep)[0]
        rows = rows[np.argsort(np.asarray(arr["keypose_index"])[rows], kind="stable")]
        kps = [
            Keypose(position=arr["target_pose"][i][:3], quat_wxyz=arr["target_pose"][i][3:],
                    open=bool(arr["target_open"][i] > 0.5), ignore_collision=bool(arr["target_ignore_collision"][i] > 0.5))
            for i in rows
        ]
        out.append(dict(episode=ep, seed=int(demo["seed"]), variation=int(demo["variation"]), keyposes=kps))
    return out


def run_oracle_episodes(env: EvalEnv, demos: list[dict], max_keyposes: int = 25) -> list[EpisodeResult]:
    """Run the oracle of each demo (as returned by ``load_demo_keyposes``) in ``env``."""
    results = []
    for d in demos:
        # The demo's own reset: forcing its variation would draw the rest of the scene (the
        # distractors) from a different RNG stream than the demo's reset(seed) did.
        res = run_episode(env, OraclePolicy(d["keyposes"]), d["seed"], max_keyposes)
        if res.failure_reason != SIM_ERROR and res.variation != d["variation"]:
            raise ValueError(f"seed {d['seed']} reset to variation {res.variation}, but its demo has "
                             f"variation {d['variation']}: the env does not reproduce the demo's scene")
        log.info("oracle seed %d: success=%s keyposes=%d/%d %s", d["seed"], res.success, res.keyposes_used,
                 len(d["keyposes"]), res.failure_reason)
        results.append(res)
    return results


def run_oracle(task: str, keyposes_dir: str | Path, demos_dir: str | Path, *, episodes: int | None = None,
               image_size: int | None = None, max_keyposes: int = 25, motion=None) -> list[EpisodeResult]:
    """Oracle results for the first ``episodes`` demos of ``task`` (all when None).

    image_size defaults to the keypose stage's (meta.json), so the oracle renders what the
    policies will see; ``motion`` is a ``maniskill_env.MotionParams``.
    """
    from hypertasr.eval.maniskill_env import ManiSkillEvalEnv

    demos = load_demo_keyposes(keyposes_dir, demos_dir)
    if episodes is not None:
        demos = demos[:episodes]
    size = image_size or int(read_json(Path(keyposes_dir) / "meta.json")["image_size"])
    env = ManiSkillEvalEnv(task, image_size=size, motion=motion)
    try:
        return run_oracle_episodes(env, demos, max_keyposes)
    finally:
        env.close()
