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

SEEDS_LIMIT = 1000
"""Eval seeds are in [0, SEEDS_LIMIT)."""
EPISODES_PER_SEED = 1000
"""Episodes per (eval seed, task) are at most this (the size of an eval seed's block)."""


def task_offset(task: str) -> int:
    return zlib.crc32(task.encode("utf-8")) % EPISODES_PER_SEED


def episode_seed(eval_seed: int, task: str, episode: int) -> int:
    """The environment seed of episode ``episode`` of ``task`` under eval seed ``eval_seed``."""
    if not 0 <= eval_seed < SEEDS_LIMIT:
        raise ValueError(f"eval seed must be in [0, {SEEDS_LIMIT}), got {eval_seed}")
    if not 0 <= episode < EPISODES_PER_SEED:
        raise ValueError(f"episode must be in [0, {EPISODES_PER_SEED}), got {episode}")
    return EPISODES_PER_SEED * int(eval_seed) + (int(episode) + task_offset(task)) % EPISODES_PER_SEED


def max_episode_seed(eval_seeds: Sequence[int], episodes_per_task: int) -> int:
    """An upper bound of every seed ``episode_seed`` gives for these eval seeds (any task)."""
    if not eval_seeds:
        return -1
    return EPISODES_PER_SEED * max(int(s) for s in eval_seeds) + EPISODES_PER_SEED - 1
