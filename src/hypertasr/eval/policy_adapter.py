"""A trained keypose policy (``hypertasr.models.policy.Policy``) as the executor's ``Policy``.

Each ``act`` turns one :class:`~hypertasr.eval.interface.Observation` into a
batch of one built the way ``KeyposeDataset.get_batch`` builds training
batches (``dataset.image_batch`` for the images, the canonical w >= 0 gripper
quaternion, the language stage's embeddings of the instruction, psi from the
frozen progress encoder, the task's index in ``tasks``), calls
``predict`` and reads its first row back as a :class:`Keypose`.

Determinism: the diffusion policies draw their sampling noise from torch's
global generator, so ``reset(seed)`` reseeds it; an episode is then a function
of its seed.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from hypertasr.data.dataset import canonical_quat, image_batch
from hypertasr.encoders.language import EmbeddingTable
from hypertasr.eval.interface import Keypose, Observation


class PolicyAdapter:
    """``interface.Policy`` around a trained model for one task.

    Args:
        model: a ``models.policy.Policy`` (put in eval mode here).
        table: the language stage's embeddings.
        progress_encoder: the frozen psi encoder, ``encode(rgb (B, 3, H, W)) -> (B, P)``.
        scene_bounds: workspace box of the training batches (invalid-pixel masking).
        task_index: the task's position in the training ``tasks`` list.
    """

    def __init__(self, model: nn.Module, table: EmbeddingTable, progress_encoder: nn.Module | None,
                 scene_bounds: Sequence[float], task_index: int) -> None:
        self.model = model.eval()
        self.table = table
        self.progress_encoder = progress_encoder
        self.scene_bounds = tuple(float(x) for x in scene_bounds)
        self.task_index = int(task_index)

    def reset(self, seed: int) -> None:
        torch.manual_seed(int(seed))

    def batch(self, obs: Observation, instruction: str) -> dict[str, Tensor]:
        """The model's input batch (B = 1) for ``obs`` under ``instruction``."""
        row = self.table.rows.get(instruction)
        if row is None:
            raise KeyError(f"instruction {instruction!r} is not in the language table (rerun the language "
                           f"stage over every task's instructions)")
        pose = torch.from_numpy(np.asarray(obs.gripper_pose, dtype=np.float32).reshape(1, 7).copy())
        pose[:, 3:] = canonical_quat(pose[:, 3:])
        batch = {
            **image_batch(obs.rgb[None], obs.depth[None], obs.points[None], self.scene_bounds),
            "intrinsics": torch.from_numpy(np.asarray(obs.intrinsics, dtype=np.float32)[None].copy()),
            "extrinsics": torch.from_numpy(np.asarray(obs.extrinsics, dtype=np.float32)[None].copy()),
            "gripper_pose": pose,
            "gripper_open": torch.tensor([[float(obs.gripper_open)]], dtype=torch.float32),
            "lang_tokens": self.table.tokens[[row]].float(),
            "lang_mask": self.table.mask[[row]].bool(),
            "lang_emb": self.table.pooled[[row]].float(),
            "task_index": torch.tensor([self.task_index], dtype=torch.int64),
        }
        if self.progress_encoder is not None:
            with torch.no_grad():
                batch["psi"] = self.progress_encoder.encode(batch["rgb"]).detach().float()
        return batch

    @torch.no_grad()
    def act(self, observation: Observation, instruction: str) -> Keypose:
        out = self.model.predict(self.batch(observation, instruction))
        return Keypose(position=out["position"][0].double().numpy(), quat_wxyz=out["quat"][0].double().numpy(),
                       open=bool(out["open"][0, 0] > 0.5),
                       ignore_collision=bool(out["ignore_collision"][0, 0] > 0.5))


def load_trained_policy(params, variant: str, run_dir: str | Path, encoders_root: str | Path = "data/encoders"):
    """(model, progress_encoder): the trained policy of ``run_dir`` (``train@`` output) with its
    frozen encoders.  A missing checkpoint is a FileNotFoundError naming the file."""
    from hypertasr.models.builder import build_policy
    from hypertasr.models.variants import get_variant
    from hypertasr.pipeline.train import load_frozen_encoders
    from hypertasr.train.loop import load_trained

    run_dir = Path(run_dir)
    for name in ("model.safetensors", "fingerprint.txt"):
        if not (run_dir / name).is_file():
            raise FileNotFoundError(f"checkpoint {run_dir / name} is missing (run the train stage of {run_dir.name})")
    backbone, progress = load_frozen_encoders(encoders_root)
    model = build_policy(get_variant(variant), params.model_config(), backbone=backbone)
    load_trained(model, run_dir)
    return model.eval(), progress
