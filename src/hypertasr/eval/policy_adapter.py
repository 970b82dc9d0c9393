"""A trained keypose policy (``hypertasr.models.policy.Policy``) as the executor's ``Policy``.

Each ``act`` turns one :class:`~hypertasr.eval.interface.Observation` into a
batch of one built the way ``KeyposeDataset.get_batch`` builds training
batches (``dataset.image_batch`` for the images, the canonical w >= 0 gripper
quaternion, the language stage's embeddings of the instruction, psi from the
frozen progress encoder, the task's index in ``tasks``, the count of keyposes
asked for since ``reset`` as ``progress``), calls
``predict`` and reads its first row back as a :class:`Keypose`.

Determinism: the diffusion policies draw their sampling noise from torch's
global generator, so ``reset(seed)`` reseeds it; an episode is then a function
of its seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from hypertasr.config.params import Params
from hypertasr.data.dataset import image_batch, read_at
from hypertasr.devices import module_device, resolve_device, to_device
from hypertasr.encoders.frozen import load_frozen_encoders
from hypertasr.encoders.language import EmbeddingTable
from hypertasr.eval.checks import check_run
from hypertasr.eval.interface import EvalEnv, Keypose, Observation
from hypertasr.eval.maniskill_env import ManiSkillEvalEnv
from hypertasr.eval.runner import EpisodeSpec
from hypertasr.geometry import quat_canonical
from hypertasr.io.weights import load_weights
from hypertasr.models.builder import build_policy
from hypertasr.models.variants import get_variant


class PolicyAdapter:
    """``interface.Policy`` around a trained model for one task.

    Args:
        model: a ``models.policy.Policy`` (put in eval mode here).
        table: the language stage's embeddings.
        progress_encoder: the frozen psi encoder, ``encode(rgb (B, 3, H, W)) -> (B, P)``.
        scene_bounds: workspace box of the training batches (invalid-pixel masking).
        task_index: the task's position in the training ``tasks`` list.
        image_size: the size the model reads the rendered images at (``Params.image_size``):
            every field at the training dataset's stride (``dataset.read_at``); ``None`` as rendered.
    """

    def __init__(self, model: nn.Module, table: EmbeddingTable, progress_encoder: nn.Module | None,
                 scene_bounds: Sequence[float], task_index: int, image_size: int | None = None) -> None:
        self.model = model.eval()
        self.device = module_device(model)
        """Where the model is (``load_trained_policy``): inputs go there, outputs come back to the cpu."""
        self.table = table
        self.progress_encoder = progress_encoder
        self.scene_bounds = tuple(float(x) for x in scene_bounds)
        self.task_index = int(task_index)
        self.image_size = image_size
        self.keyposes_done = 0
        """Keyposes asked for since ``reset``: the progress input (a sample's ``keypose_index``)."""

    def reset(self, seed: int) -> None:
        torch.manual_seed(int(seed))
        self.keyposes_done = 0

    def batch(self, obs: Observation, instruction: str) -> dict[str, Tensor]:
        """The model's input batch (B = 1) for ``obs`` under ``instruction``."""
        row = self.table.rows.get(instruction)
        if row is None:
            raise KeyError(f"instruction {instruction!r} is not in the language table (rerun the language "
                           f"stage over every task's instructions)")
        pose = torch.from_numpy(np.asarray(obs.gripper_pose, dtype=np.float32).reshape(1, 7).copy())
        pose[:, 3:] = quat_canonical(pose[:, 3:], normalize=False)
        rgb, depth, points, k = read_at(self.image_size, obs.rgb, obs.depth, obs.points, obs.intrinsics)
        batch = {
            **image_batch(rgb[None], depth[None], points[None], self.scene_bounds),
            "intrinsics": torch.from_numpy(np.asarray(k, dtype=np.float32)[None].copy()),
            "extrinsics": torch.from_numpy(np.asarray(obs.extrinsics, dtype=np.float32)[None].copy()),
            "gripper_pose": pose,
            "gripper_open": torch.tensor([[float(obs.gripper_open)]], dtype=torch.float32),
            "lang_tokens": self.table.tokens[[row]].float(),
            "lang_mask": self.table.mask[[row]].bool(),
            "lang_emb": self.table.pooled[[row]].float(),
            "task_index": torch.tensor([self.task_index], dtype=torch.int64),
            "progress": torch.tensor([self.keyposes_done], dtype=torch.int64),
        }
        if self.progress_encoder is not None:
            with torch.no_grad():
                batch["psi"] = self.progress_encoder.encode(batch["rgb"]).detach().float()
        return to_device(batch, self.device)

    @torch.no_grad()
    def act(self, observation: Observation, instruction: str) -> Keypose:
        out = to_device(self.model.predict(self.batch(observation, instruction)), torch.device("cpu"))
        self.keyposes_done += 1
        return Keypose(position=out["position"][0].double().numpy(), quat_wxyz=out["quat"][0].double().numpy(),
                       open=bool(out["open"][0, 0] > 0.5),
                       ignore_collision=bool(out["ignore_collision"][0, 0] > 0.5))


def load_trained_policy(params: Params, variant: str, run_dir: str | Path, backbone: nn.Module,
                        device: torch.device | None = None) -> nn.Module:
    """The trained policy of ``run_dir`` (a ``train@`` output), in eval mode on ``device`` (default
    cpu): built for ``variant`` around the frozen ``backbone``, then loaded with its fingerprint
    checked.  The one loader of evaluation, the offline metric and saliency.  A missing checkpoint
    is an InputError naming the file."""
    run_dir = check_run(run_dir)
    spec = get_variant(variant)
    model = build_policy(spec, params.model_config(spec.paradigm), backbone=backbone)
    load_weights(model, run_dir)
    return model.to(device or torch.device("cpu")).eval()


@dataclass
class TrainedPolicyFactory:
    """Environments of the suite and the adapter around one trained run, built in each worker
    (picklable: the model is loaded by each worker, not sent)."""

    params: Params
    variant: str
    run_dir: str
    encoders_root: str
    language_dir: str
    _cache: dict = field(default_factory=dict, repr=False)

    def make_env(self, task: str) -> EvalEnv:
        return ManiSkillEvalEnv(task, image_size=self.params.keyposes.image_size)

    def make_policy(self, task: str, episode: EpisodeSpec) -> PolicyAdapter:
        if "model" not in self._cache:
            backbone, progress = load_frozen_encoders(self.encoders_root)
            self._cache["model"] = load_trained_policy(self.params, self.variant, self.run_dir, backbone,
                                                       resolve_device(self.params.device))
            self._cache["progress"] = progress
            self._cache["table"] = EmbeddingTable(self.language_dir)
        if task not in self._cache:
            self._cache[task] = PolicyAdapter(self._cache["model"], self._cache["table"], self._cache["progress"],
                                              self.params.scene_bounds, self.params.tasks.index(task),
                                              self.params.image_size(get_variant(self.variant).paradigm))
        return self._cache[task]

    def __getstate__(self):
        return {**self.__dict__, "_cache": {}}  # workers load the model themselves
