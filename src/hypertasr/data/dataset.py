"""Keypose samples of several tasks as one training dataset (the batch of docs/contracts.md).

:class:`KeyposeDataset` reads the per-task sample folders written by
``keyposes@<task>`` (``data/keyposes/<task>/<field>.npy`` + ``meta.json``, see
:mod:`hypertasr.data.keyposes`) and the instruction table written by the
``language`` stage (:class:`hypertasr.encoders.language.EmbeddingTable`).
Samples are numbered task by task in the order of ``tasks``; ``task_index`` is
the position of a sample's task in that list.  Images stay memory-mapped; the
small per-sample vectors are loaded once.

Invalid pixels: a pixel is ``valid`` when its depth is > 0 and its world point
lies inside ``scene_bounds`` (bounds inclusive, as in ``models.voxelize``);
``points`` and ``depth`` are 0 wherever ``valid`` is False, so "invalid"
means one thing throughout a batch.

:func:`~hypertasr.data.augment.augment_scene` is the PerAct/GNFactor scene augmentation,
shaped for the training loop's ``augment(batch, generator)`` hook.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from hypertasr.config.params import Params
from hypertasr.data.augment import augment_scene
from hypertasr.data.bounds import DEFAULT_SCENE_BOUNDS, check_bounds, inside_bounds
from hypertasr.encoders.language import EmbeddingTable
from hypertasr.geometry import quat_canonical
from hypertasr.io.jsonfile import read_json

__all__ = [
    "BATCH_KEYS",
    "DEFAULT_SCENE_BOUNDS",
    "REQUIRED_FIELDS",
    "KeyposeDataset",
    "image_batch",
    "read_at",
    "resize_plan",
]

REQUIRED_FIELDS = (
    "rgb", "depth", "points", "intrinsics", "extrinsics", "gripper_pose", "gripper_open",
    "target_pose", "target_open", "target_ignore_collision", "episode", "keypose_index",
)
"""The sample files a task folder must hold (keyposes.py also writes frame and variation,
which a batch does not need)."""

_IMAGE_FIELDS = {"rgb": (3,), "depth": (), "points": (3,)}  # field -> trailing shape

BATCH_KEYS = (
    "rgb", "depth", "points", "valid", "intrinsics", "extrinsics", "gripper_pose", "gripper_open",
    "lang_tokens", "lang_mask", "lang_emb", "target_pos", "target_quat", "target_open",
    "target_ignore_collision", "task_index", "progress",
)
"""Every key of a batch except ``psi`` (present only with a progress encoder) and
``backbone_features`` (only after :meth:`KeyposeDataset.precompute_features`)."""


class KeyposeDataset:
    """Keypose samples of ``tasks`` with their instruction embeddings.

    Args:
        keyposes_root: folder holding one ``<task>/`` sample folder per task.
        tasks: task names; the order fixes sample numbering and ``task_index``.
        language_dir: the ``language`` stage's output (``index.json``, ``tokens.npy``, ...).
        progress_encoder: frozen psi encoder with ``encode(rgb (B, 3, H, W)) -> (B, P)``;
            without one, batches have no ``psi``.
        scene_bounds: workspace (x_min, y_min, z_min, x_max, y_max, z_max), metres.
        image_size: output resolution; ``None`` keeps the stored one.  It must divide the
            stored height and width: every field is then read at the same stride-``k``
            pixels (rgb included, so each colour stays paired with its point) and the
            intrinsics are rescaled to match exactly (pixel centres at +0.5).
    """

    def __init__(
        self,
        keyposes_root: str | Path,
        tasks: Sequence[str],
        language_dir: str | Path,
        progress_encoder: nn.Module | None = None,
        scene_bounds: Sequence[float] = DEFAULT_SCENE_BOUNDS,
        image_size: int | None = None,
    ) -> None:
        if isinstance(tasks, str):
            raise TypeError("tasks must be a list of task names, not a string")
        self.tasks = list(tasks)
        if not self.tasks:
            raise ValueError("KeyposeDataset: no tasks given")
        if len(set(self.tasks)) != len(self.tasks):
            raise ValueError(f"KeyposeDataset: duplicate tasks in {self.tasks}")
        self.root = Path(keyposes_root)
        self.language_dir = Path(language_dir)
        self.scene_bounds = check_bounds(scene_bounds)
        self.progress_encoder = progress_encoder
        self.table = _load_table(self.language_dir)

        self._images: list[dict[str, np.ndarray]] = []
        small: dict[str, list[np.ndarray]] = {}
        lang_rows, counts, self._task_meta = [], [], []
        stored_hw: tuple[int, int] | None = None
        for task in self.tasks:
            arrays, meta = _load_task(self.root / task, task)
            hw = arrays["rgb"].shape[1:3]
            if stored_hw is None:
                stored_hw = hw
            elif hw != stored_hw:
                raise ValueError(f"task '{task}': images are {hw[0]}x{hw[1]} but task '{self.tasks[0]}' has "
                                 f"{stored_hw[0]}x{stored_hw[1]}; all tasks must share one resolution")
            self._images.append({k: arrays[k] for k in _IMAGE_FIELDS})
            for k in REQUIRED_FIELDS:
                if k not in _IMAGE_FIELDS:
                    small.setdefault(k, []).append(np.asarray(arrays[k]))
            lang_rows.append(self._instruction_rows(task, meta, arrays["episode"]))
            counts.append(len(arrays["rgb"]))
            self._task_meta.append(meta)

        self.counts = counts
        self._offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self._stored_hw = stored_hw
        self._stride, self._pick = resize_plan(stored_hw, image_size)
        self.image_hw = (stored_hw[0] // self._stride[0], stored_hw[1] // self._stride[1])

        cat = {k: np.concatenate(v) for k, v in small.items()}
        self._intrinsics = torch.from_numpy(cat["intrinsics"].astype(np.float32))
        if self._stride != (1, 1):
            self._intrinsics = _rescale_intrinsics(self._intrinsics, self._stride, self._pick)
        self._extrinsics = torch.from_numpy(cat["extrinsics"].astype(np.float32))
        self._gripper_pose = torch.from_numpy(cat["gripper_pose"].astype(np.float32))
        self._gripper_pose[:, 3:] = quat_canonical(self._gripper_pose[:, 3:], normalize=False)
        self._gripper_open = torch.from_numpy(cat["gripper_open"].astype(np.float32))[:, None]
        target = torch.from_numpy(cat["target_pose"].astype(np.float32))
        self._target_pos = target[:, :3].contiguous()
        self._target_quat = quat_canonical(target[:, 3:], normalize=False).contiguous()
        self._target_open = torch.from_numpy(cat["target_open"].astype(np.float32))[:, None]
        self._target_ignore = torch.from_numpy(cat["target_ignore_collision"].astype(np.float32))[:, None]
        self._task_index = torch.from_numpy(
            np.repeat(np.arange(len(self.tasks), dtype=np.int64), counts))
        self._progress = torch.from_numpy(cat["keypose_index"].astype(np.int64))
        self._lang_row = torch.from_numpy(np.concatenate(lang_rows))
        self._psi: Tensor | None = None
        self._features: Tensor | None = None

    # ------------------------------------------------------------------ loading helpers
    def _instruction_rows(self, task: str, meta: dict, episodes: np.ndarray) -> np.ndarray:
        """(N,) int64 language-table row of each sample of ``task``."""
        meta_path = self.root / task / "meta.json"
        by_episode = {int(e["episode"]): e["instruction"] for e in meta.get("episodes", [])}
        rows = np.empty(len(episodes), dtype=np.int64)
        for ep in np.unique(episodes):
            if int(ep) not in by_episode:
                raise KeyError(f"task '{task}': samples of episode {int(ep)} but {meta_path} lists no such "
                               f"episode (known: {sorted(by_episode)[:10]})")
            text = by_episode[int(ep)]
            if text not in self.table.rows:
                raise KeyError(f"task '{task}', episode {int(ep)}: instruction {text!r} is not in the "
                               f"language table {self.language_dir / 'index.json'}; rerun the language stage "
                               f"over every task's instructions")
            rows[episodes == ep] = self.table.rows[text]
        return rows

    # ------------------------------------------------------------------ dataset protocol
    def __len__(self) -> int:
        return int(self._offsets[-1])

    def get_batch(self, indices: Sequence[int] | Tensor | np.ndarray) -> dict[str, Tensor]:
        """The contract batch of samples ``indices`` (B,), in that order (repeats allowed)."""
        idx = self._as_indices(indices)
        rgb, depth, points = (self._gather(k, idx) for k in _IMAGE_FIELDS)

        ti = torch.from_numpy(idx)
        rows = self._lang_row[ti]
        batch = {
            **image_batch(rgb, depth, points, self.scene_bounds),
            "intrinsics": self._intrinsics[ti],
            "extrinsics": self._extrinsics[ti],
            "gripper_pose": self._gripper_pose[ti],
            "gripper_open": self._gripper_open[ti],
            "lang_tokens": self.table.tokens[rows].float(),
            "lang_mask": self.table.mask[rows].bool(),
            "lang_emb": self.table.pooled[rows].float(),
            "target_pos": self._target_pos[ti],
            "target_quat": self._target_quat[ti],
            "target_open": self._target_open[ti],
            "target_ignore_collision": self._target_ignore[ti],
            "task_index": self._task_index[ti],
            "progress": self._progress[ti],
        }
        if self._psi is not None:
            batch["psi"] = self._psi[ti]
        elif self.progress_encoder is not None:
            batch["psi"] = self._encode(batch["rgb"])
        if self._features is not None:
            batch["backbone_features"] = self._features[ti]
        return batch

    def __getitem__(self, i: int) -> dict[str, Tensor]:
        """One sample: the batch of ``[i]`` without its leading dimension."""
        return {k: v[0] for k, v in self.get_batch([i]).items()}

    def _as_indices(self, indices: Sequence[int] | Tensor | np.ndarray) -> np.ndarray:
        if isinstance(indices, Tensor):
            indices = indices.detach().cpu().numpy()
        idx = np.asarray(indices)
        if idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
            raise TypeError(f"indices must be a 1-D sequence of integers, got {idx.dtype} {idx.shape}")
        idx = idx.astype(np.int64)
        n = len(self)
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            bad = idx[(idx < 0) | (idx >= n)]
            raise IndexError(f"sample index {int(bad[0])} out of range for {n} samples")
        return idx

    # ------------------------------------------------------------------ psi
    @torch.no_grad()
    def _encode(self, rgb: Tensor) -> Tensor:
        enc = self.progress_encoder
        param = next(iter(enc.parameters()), None)
        x = rgb if param is None else rgb.to(param.device)
        return enc.encode(x).detach().float().cpu()

    def precompute_psi(self, batch_size: int = 64) -> Tensor:
        """Encode every sample once; later batches read psi from this (N, P) cache.

        The frozen encoder sees the samples in index order, in chunks of
        ``batch_size``, so the cache is the same on every call and run (and may
        differ in the last bits from encoding another batch composition).
        """
        if self.progress_encoder is None:
            raise ValueError("precompute_psi: the dataset has no progress_encoder")
        if batch_size <= 0:
            raise ValueError(f"batch_size must be positive, got {batch_size}")
        self._psi = None  # encode images, not an older cache
        self._psi = self._over_images(self._encode, batch_size)
        return self._psi

    def _over_images(self, fn, batch_size: int) -> Tensor:
        """``fn`` (float rgb (B, 3, H, W) -> (B, ...)) over every sample's image, in index order and
        chunks of ``batch_size``, concatenated (N, ...): the same on every call."""
        chunks = [fn(_float_rgb(self._gather("rgb", np.arange(start, min(start + batch_size, len(self))))))
                  for start in range(0, len(self), batch_size)]
        return torch.cat(chunks).contiguous()

    @torch.no_grad()
    def precompute_features(self, backbone: nn.Module, batch_size: int = 64) -> Tensor:
        """Run the frozen 2D ``backbone`` ((B, 3, H, W) -> (B, C, h, w)) over every sample once;
        later batches carry its output as ``backbone_features`` (N, C, h, w), which policies use
        instead of running the backbone again.  The scene augmentation moves points, extrinsics,
        poses and targets but never the image, so the features stay valid under it.  Chunks of
        ``batch_size`` in index order, as :meth:`precompute_psi`."""
        if batch_size <= 0:
            raise ValueError(f"batch_size must be positive, got {batch_size}")
        param = next(iter(backbone.parameters()), None)
        self._features = self._over_images(
            lambda rgb: backbone(rgb if param is None else rgb.to(param.device)).detach().float().cpu(), batch_size)
        return self._features

    @property
    def features_cached(self) -> bool:
        return self._features is not None

    def _gather(self, field: str, idx: np.ndarray) -> np.ndarray:
        """Image field ``field`` of samples ``idx`` (B,), read at the output resolution."""
        task_of = np.searchsorted(self._offsets, idx, side="right") - 1
        (sh, sw), (ph, pw) = self._stride, self._pick
        out = np.empty((len(idx), *self.image_hw, *_IMAGE_FIELDS[field]), dtype=np.uint8 if field == "rgb"
                       else np.float32)
        for t in np.unique(task_of):
            sel = np.nonzero(task_of == t)[0]
            out[sel] = self._images[t][field][idx[sel] - self._offsets[t]][:, ph::sh, pw::sw]
        return out

    @property
    def psi_cached(self) -> bool:
        return self._psi is not None

    # ------------------------------------------------------------------ augmentation, summary
    def augmentation(self, max_shift: float | Sequence[float], max_yaw_deg: float = 0.0):
        """:func:`~hypertasr.data.augment.augment_scene` bound to this dataset's scene bounds: the
        loop's ``augment``."""
        return functools.partial(augment_scene, max_shift=max_shift, max_yaw_deg=max_yaw_deg,
                                 scene_bounds=self.scene_bounds)

    def groups(self) -> np.ndarray:
        """(N,) int64: each sample's task index, the groups of task-balanced sampling."""
        return self._task_index.numpy()

    def task_range(self, task: str) -> range:
        """Sample indices of ``task``."""
        t = self.tasks.index(task)
        return range(int(self._offsets[t]), int(self._offsets[t + 1]))

    def describe(self) -> dict[str, Any]:
        """Sizes for logs and reports: total and per-task sample, episode and instruction counts."""
        per_task = {}
        for t, task in enumerate(self.tasks):
            rows = self._lang_row[int(self._offsets[t]):int(self._offsets[t + 1])]
            eps = self._task_meta[t].get("episodes", [])
            per_task[task] = {"samples": self.counts[t], "episodes": len(eps),
                              "instructions": int(torch.unique(rows).numel())}
        return {
            "num_samples": len(self), "tasks": per_task, "image_size": list(self.image_hw),
            "stored_image_size": list(self._stored_hw), "scene_bounds": list(self.scene_bounds),
            "lang_max_length": int(self.table.tokens.shape[1]),
            "psi": None if self.progress_encoder is None else ("cached" if self.psi_cached else "on the fly"),
            "backbone_features": "cached" if self.features_cached else "on the fly",
        }


def image_batch(rgb: np.ndarray, depth: np.ndarray, points: np.ndarray,
                scene_bounds: Sequence[float]) -> dict[str, Tensor]:
    """The image keys of a batch (rgb, depth, points, valid) from stored arrays.

    rgb (B, H, W, 3) uint8, depth (B, H, W) metres, points (B, H, W, 3) world xyz ->
    rgb (B, 3, H, W) float in [0, 1], depth (B, 1, H, W), points (B, 3, H, W) and valid
    (B, 1, H, W) bool, with depth and points zeroed where not valid.  The evaluation's
    policy adapter builds its observations with this too, so a policy sees at test time
    exactly what it was trained on.
    """
    depth_t = torch.from_numpy(np.ascontiguousarray(depth, dtype=np.float32))[:, None]
    points_t = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32)).permute(0, 3, 1, 2).contiguous()
    valid = (depth_t > 0) & inside_bounds(points_t, scene_bounds)
    return {
        "rgb": _float_rgb(np.ascontiguousarray(rgb)),
        "depth": torch.where(valid, depth_t, torch.zeros(())),
        "points": torch.where(valid, points_t, torch.zeros(())),
        "valid": valid,
    }


def _float_rgb(rgb: np.ndarray) -> Tensor:
    """uint8 (B, H, W, 3) -> float32 (B, 3, H, W) in [0, 1]."""
    return torch.from_numpy(rgb).permute(0, 3, 1, 2).contiguous().float().div_(255.0)


def _load_table(language_dir: Path) -> EmbeddingTable:
    for name in ("index.json", "tokens.npy", "mask.npy", "pooled.npy"):
        if not (language_dir / name).is_file():
            raise FileNotFoundError(f"language table: {language_dir / name} is missing (run the language stage)")
    return EmbeddingTable(language_dir)


def _load_task(folder: Path, task: str) -> tuple[dict[str, np.ndarray], dict]:
    """Memory-mapped sample arrays and meta.json of one task, with shapes checked."""
    if not folder.is_dir():
        raise FileNotFoundError(f"task '{task}': keypose folder {folder} does not exist "
                                f"(run the keyposes@{task} stage)")
    meta_path = folder / "meta.json"
    if not meta_path.is_file():
        raise FileNotFoundError(f"task '{task}': {meta_path} is missing")
    meta = read_json(meta_path)
    arrays = {}
    for k in REQUIRED_FIELDS:
        path = folder / f"{k}.npy"
        if not path.is_file():
            raise FileNotFoundError(f"task '{task}': sample field file {path} is missing")
        arrays[k] = np.load(path, mmap_mode="r")
    n = len(arrays["rgb"])
    if n == 0:
        raise ValueError(f"task '{task}': {folder / 'rgb.npy'} holds no samples")
    h, w = arrays["rgb"].shape[1:3] if arrays["rgb"].ndim == 4 else (-1, -1)
    expected = {
        "rgb": (n, h, w, 3), "depth": (n, h, w), "points": (n, h, w, 3), "intrinsics": (n, 3, 3),
        "extrinsics": (n, 4, 4), "gripper_pose": (n, 7), "gripper_open": (n,), "target_pose": (n, 7),
        "target_open": (n,), "target_ignore_collision": (n,), "episode": (n,),
        "keypose_index": (n,),
    }
    for k, shape in expected.items():
        if arrays[k].shape != shape:
            raise ValueError(f"task '{task}': {folder / (k + '.npy')} has shape {arrays[k].shape}, "
                             f"expected {shape} (N = {n} from rgb.npy)")
    if arrays["rgb"].dtype != np.uint8:
        raise ValueError(f"task '{task}': {folder / 'rgb.npy'} must be uint8, got {arrays['rgb'].dtype}")
    for k in ("gripper_pose", "target_pose"):
        norm = np.linalg.norm(np.asarray(arrays[k][:, 3:], dtype=np.float64), axis=1)
        if not np.allclose(norm, 1.0, atol=1e-3):
            i = int(np.argmax(np.abs(norm - 1.0)))
            raise ValueError(f"task '{task}': {folder / (k + '.npy')} sample {i} has a quaternion of norm "
                             f"{norm[i]:.4f}; expected unit wxyz quaternions")
    if "num_samples" in meta and int(meta["num_samples"]) != n:
        raise ValueError(f"task '{task}': {meta_path} says num_samples={meta['num_samples']} "
                         f"but the sample files hold {n}")
    return arrays, meta


def resize_plan(hw: tuple[int, int], image_size: int | None) -> tuple[tuple[int, int], tuple[int, int]]:
    """(stride, pick): images of ``hw`` read at ``image_size`` keep pixels ``pick + stride * i``, the
    middle pixel of each stride x stride block (the upper-middle for an even stride).  ``None``
    keeps every pixel.  The training dataset and the eval policy read images through this one plan."""
    if image_size is None:
        return (1, 1), (0, 0)
    if not isinstance(image_size, int) or image_size <= 0:
        raise ValueError(f"image_size must be a positive integer or None, got {image_size!r}")
    if hw[0] % image_size or hw[1] % image_size:
        raise ValueError(f"image_size {image_size} must divide the stored resolution {hw[0]}x{hw[1]} "
                         f"(only integer downsampling keeps points, depth and intrinsics exact)")
    stride = (hw[0] // image_size, hw[1] // image_size)
    return stride, (stride[0] // 2, stride[1] // 2)


def read_at(image_size: int | None, rgb: np.ndarray, depth: np.ndarray, points: np.ndarray,
            intrinsics: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One observation's rgb (H, W, 3), depth (H, W), points (H, W, 3) and K (3, 3) read at
    ``image_size`` by :func:`resize_plan`, as :class:`KeyposeDataset` reads its samples."""
    stride, (ph, pw) = resize_plan(tuple(rgb.shape[:2]), image_size)
    if stride == (1, 1):
        return rgb, depth, points, intrinsics
    sh, sw = stride
    k = _rescale_intrinsics(torch.from_numpy(np.asarray(intrinsics, dtype=np.float32)[None].copy()), stride, (ph, pw))
    return (np.ascontiguousarray(rgb[ph::sh, pw::sw]), np.ascontiguousarray(depth[ph::sh, pw::sw]),
            np.ascontiguousarray(points[ph::sh, pw::sw]), k[0].numpy())


def _rescale_intrinsics(k: Tensor, stride: tuple[int, int], pick: tuple[int, int]) -> Tensor:
    """K for images read at pixels ``pick + stride * i`` (pixel centres at +0.5, as SAPIEN's K).

    Pixel i of the new image is old pixel pick + stride * i, whose centre is at old coordinate
    pick + stride * i + 0.5 and new coordinate i + 0.5; so u_old = stride * u_new + pick + 0.5 -
    stride / 2, fx' = fx / stride and cx' = (cx - pick - 0.5 + stride / 2) / stride.
    """
    (sh, sw), (ph, pw) = stride, pick
    out = k.clone()
    out[:, 0, :] = torch.stack([k[:, 0, 0] / sw, k[:, 0, 1] / sw, (k[:, 0, 2] - pw - 0.5 + sw / 2) / sw], dim=-1)
    out[:, 1, :] = torch.stack([k[:, 1, 0] / sh, k[:, 1, 1] / sh, (k[:, 1, 2] - ph - 0.5 + sh / 2) / sh], dim=-1)
    return out


# --------------------------------------------------------------------------- augmentation
def build_dataset(params: Params, progress_encoder: nn.Module | None, keyposes_root: str | Path = "data/keyposes",
                  language_dir: str | Path = "data/language", backbone: nn.Module | None = None,
                  paradigm: str | None = None) -> KeyposeDataset:
    """The training dataset of ``params``: every task's keypose samples, read at the image size of
    ``paradigm`` (``Params.image_size``), with psi precomputed by the frozen ``progress_encoder``,
    and, given the frozen 2D ``backbone``, its features too."""
    ds = KeyposeDataset(keyposes_root, params.tasks, language_dir, progress_encoder=progress_encoder,
                        scene_bounds=params.scene_bounds, image_size=params.image_size(paradigm))
    ds.precompute_psi()
    if backbone is not None:
        ds.precompute_features(backbone)
    return ds


def keyframe_images(tasks: Sequence[str], keyposes_root: str | Path) -> np.ndarray:
    """(N, H, W, 3) uint8: every keyframe observation of every task, in task order."""
    return np.concatenate([np.load(Path(keyposes_root) / t / "rgb.npy") for t in tasks])
