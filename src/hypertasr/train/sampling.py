"""Which samples each training step sees: a pure function of ``(seed, step)``.

Nothing is carried from step to step, so the indices of any step can be computed without
replaying the ones before it (what makes a resumed run bit-identical to an uninterrupted one).

- :class:`BatchOrder` (``train.sampling: uniform``): consecutive slices of per-epoch
  permutations; every sample once per epoch, so a task gets updates in proportion to its
  samples (stack_pyramid's long demos take several times pick_cube's share).
- :class:`BalancedBatchOrder` (``task_balanced``): the batch slots cycle through the groups
  (tasks), and each group walks through its own per-epoch permutations; every task gets the
  same number of updates, whatever its demos' length.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from torch import Tensor

from hypertasr.config.train import TrainConfig
from hypertasr.seeding import make_generator


class BatchOrder:
    """Sample indices for each step: consecutive slices of per-epoch permutations.

    Every sample is seen once per epoch; epoch ``e``'s permutation depends only on
    ``(seed, e)``, so the indices of any step can be computed without replaying.
    """

    def __init__(self, n: int, batch_size: int, seed: int) -> None:
        if n <= 0:
            raise ValueError("BatchOrder: the dataset is empty")
        self.n, self.batch_size, self.seed = n, batch_size, seed
        self._cache: dict[int, Tensor] = {}

    def _perm(self, epoch: int) -> Tensor:
        if epoch not in self._cache:
            if len(self._cache) > 4:
                self._cache.pop(min(self._cache))
            self._cache[epoch] = torch.randperm(self.n, generator=make_generator(self.seed, epoch, "order"))
        return self._cache[epoch]

    def indices(self, step: int) -> Tensor:
        """(B,) int64 dataset indices for step ``step``."""
        pos = torch.arange(step * self.batch_size, (step + 1) * self.batch_size)
        epochs, within = pos // self.n, pos % self.n
        return torch.stack([self._perm(int(e))[int(i)] for e, i in zip(epochs, within, strict=True)])


class BalancedBatchOrder:
    """Sample indices for each step with every group (task) drawn equally often.

    Batch position ``p = step * batch_size + slot`` draws from group ``p % G``; that group's
    ``k``-th draw (``k = p // G``) is entry ``k % n_g`` of its epoch-``k // n_g`` permutation,
    seeded from ``(seed, epoch, group)``.
    """

    def __init__(self, groups: np.ndarray, batch_size: int, seed: int) -> None:
        groups = np.asarray(groups)
        if groups.size == 0:
            raise ValueError("BalancedBatchOrder: the dataset is empty")
        self.batch_size, self.seed = batch_size, seed
        self.members = [torch.from_numpy(np.flatnonzero(groups == g).astype(np.int64)) for g in np.unique(groups)]
        self._cache: dict[tuple[int, int], Tensor] = {}

    def _perm(self, group: int, epoch: int) -> Tensor:
        key = (group, epoch)
        if key not in self._cache:
            if len(self._cache) > 8 * len(self.members):
                self._cache.pop(min(self._cache, key=lambda k: k[1]))
            n = len(self.members[group])
            self._cache[key] = torch.randperm(n, generator=make_generator(self.seed, epoch, f"order-group-{group}"))
        return self._cache[key]

    def indices(self, step: int) -> Tensor:
        """(B,) int64 dataset indices for step ``step``."""
        n_groups = len(self.members)
        out = []
        for p in range(step * self.batch_size, (step + 1) * self.batch_size):
            g, k = p % n_groups, p // n_groups
            n = len(self.members[g])
            out.append(self.members[g][self._perm(g, k // n)[k % n]])
        return torch.stack(out)


def batch_order(dataset: Any, cfg: TrainConfig, seed: int) -> BatchOrder | BalancedBatchOrder:
    """The order ``cfg.sampling`` asks for; task-balanced needs ``dataset.groups()``."""
    if cfg.sampling == "task_balanced":
        if not hasattr(dataset, "groups"):
            raise ValueError(f"train.sampling 'task_balanced' needs a dataset with groups(); "
                             f"{type(dataset).__name__} has none")
        return BalancedBatchOrder(dataset.groups(), cfg.batch_size, seed)
    return BatchOrder(len(dataset), cfg.batch_size, seed)
