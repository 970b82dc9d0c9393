"""Episode seeds of the evaluation: a fixed function of (eval seed, task, episode).

``episode_seed(s, task, e) = 1000 * s + (e + offset(task)) % 1000`` with
``offset(task) = crc32(task) % 1000``.  Eval seed ``s`` owns the block
``[1000 s, 1000 s + 1000)``; inside it a task's episodes are distinct (the map
``e -> (e + offset) % 1000`` is one-to-one for ``e < 1000``), and different
tasks start at different places in the block so their episode lists are not
the same numbers.  With ``s < 1000`` every seed is below 1e6, and demo seeds
start at ``demos.seed_start >= 1e6`` (``DemoParams.validate``): evaluation
never replays a scene a policy was trained on.

crc32, not ``hash()``: Python salts string hashes per process.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

from hypertasr.config.sections import EPISODES_PER_SEED, SEEDS_LIMIT, EvalParams, max_episode_seed
from hypertasr.eval.runner import EpisodeSpec, Job

__all__ = ["EPISODES_PER_SEED", "SEEDS_LIMIT", "episode_seed", "eval_jobs", "max_episode_seed", "task_offset"]


def task_offset(task: str) -> int:
    return zlib.crc32(task.encode("utf-8")) % EPISODES_PER_SEED


def episode_seed(eval_seed: int, task: str, episode: int) -> int:
    """The environment seed of episode ``episode`` of ``task`` under eval seed ``eval_seed``."""
    if not 0 <= eval_seed < SEEDS_LIMIT:
        raise ValueError(f"eval seed must be in [0, {SEEDS_LIMIT}), got {eval_seed}")
    if not 0 <= episode < EPISODES_PER_SEED:
        raise ValueError(f"episode must be in [0, {EPISODES_PER_SEED}), got {episode}")
    return EPISODES_PER_SEED * int(eval_seed) + (int(episode) + task_offset(task)) % EPISODES_PER_SEED


def eval_jobs(ev: EvalParams, tasks: Sequence[str]) -> list[Job]:
    """The evaluation's jobs in canonical order: per task (in ``tasks`` order), one job per eval seed
    with its ``episodes_per_task`` episodes, each with budget ``max_keyposes``."""
    return [Job(task=t, block=s, episodes=tuple(EpisodeSpec(e, episode_seed(s, t, e), ev.max_keyposes)
                                                for e in range(ev.episodes_per_task)))
            for t in tasks for s in ev.seeds]
