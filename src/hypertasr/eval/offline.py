"""The offline keypose metric: a trained policy's next-keypose predictions on held-out demos.

For every keypose sample of the validation demos (``val_keyposes@<task>``) the policy
predicts the next keypose from the sample's observation, exactly as the closed-loop
adapter asks it (a batch of one, torch reseeded per sample), and each prediction is
scored against the demo's own next keypose:

- ``pos_err_cm``: distance between predicted and target position;
- ``rot_err_deg``: angle between predicted and target orientation, the smaller of the two
  for the target and the target turned 180 degrees about the gripper's approach axis
  (local z): a parallel gripper is the same gripper after that turn;
- ``gripper_ok``: the predicted open/closed state is the target's;
- ``hit``: within ``offline.hit_cm_gripper_change`` at keyposes where the gripper opens or
  closes (a grasp or a release must be placed precisely) and ``offline.hit_cm`` elsewhere,
  within ``offline.hit_deg``, and the gripper right;
- ``noop``: the prediction is within ``offline.noop_cm`` of the current gripper position
  while the target is farther than ``offline.noop_target_cm``: the policy would not move
  (what makes a closed-loop episode repeat itself until its keypose limit).

Per task it also reports **open-loop demo success**: the fraction of validation demos
whose every keypose is a hit, i.e. that the policy would reproduce from the demo's own
observations.  Nothing here runs the simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from hypertasr.config.sections import OfflineParams
from hypertasr.data.dataset import KeyposeDataset
from hypertasr.devices import module_device, to_device
from hypertasr.geometry import quat_angle, quat_multiply
from hypertasr.seeding import step_seed

FLIP_Z = np.array([0.0, 0.0, 0.0, 1.0])
"""180 degrees about the local z axis (wxyz): the gripper's symmetry."""

SAMPLE_COLUMNS = ("task", "episode", "keypose_index", "pos_err_cm", "rot_err_deg", "gripper_ok",
                  "gripper_change", "hit", "noop")


@dataclass(frozen=True)
class Predictions:
    """Per sample, in dataset order: the policy's next keypose and the demo's."""

    position: np.ndarray
    """(N, 3) predicted position, metres."""
    quat: np.ndarray
    """(N, 4) predicted orientation, wxyz."""
    open: np.ndarray
    """(N,) bool, predicted gripper open."""
    target_position: np.ndarray
    target_quat: np.ndarray
    target_open: np.ndarray
    current_position: np.ndarray
    """(N, 3) the gripper's position when the sample was observed."""
    current_open: np.ndarray


def predict_samples(policy: nn.Module, dataset: KeyposeDataset, seed: int = 0,
                    progress: bool = True) -> Predictions:
    """``policy.predict`` on every sample of ``dataset``, one at a time; before sample ``i``,
    torch is reseeded from ``(seed, i)`` (the diffusion policies draw their sampling noise from
    it), so the predictions are a function of the weights and the data alone."""
    policy.eval()
    device = module_device(policy)
    cols: dict[str, list[np.ndarray]] = {k: [] for k in Predictions.__dataclass_fields__}
    for i in tqdm(range(len(dataset)), desc="offline", disable=not progress, unit="sample"):
        batch = dataset.get_batch([i])
        torch.manual_seed(step_seed(seed, i, "offline"))
        with torch.no_grad():
            out = policy.predict(to_device(batch, device))
        out = to_device(out, torch.device("cpu"))
        for key, value in (("position", out["position"]), ("quat", out["quat"]), ("open", out["open"][:, 0] > 0.5),
                           ("target_position", batch["target_pos"]), ("target_quat", batch["target_quat"]),
                           ("target_open", batch["target_open"][:, 0] > 0.5),
                           ("current_position", batch["gripper_pose"][:, :3]),
                           ("current_open", batch["gripper_open"][:, 0] > 0.5)):
            v = value[0].detach()
            cols[key].append(v.numpy() if v.dtype == torch.bool else v.double().numpy())
    return Predictions(**{k: np.stack(v) for k, v in cols.items()})


def rotation_error_deg(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(N,) degrees between ``pred`` and ``target`` (N, 4) wxyz, allowing the 180-degree turn of
    the target about its own z axis."""
    flipped = quat_multiply(target, np.broadcast_to(FLIP_Z, np.shape(target)))
    return np.degrees(np.minimum(quat_angle(pred, target), quat_angle(pred, flipped)))


def score(p: Predictions, cfg: OfflineParams) -> dict[str, np.ndarray]:
    """Per-sample scores (SAMPLE_COLUMNS less the sample's identity) of predictions ``p``."""
    pos_cm = 100.0 * np.linalg.norm(p.position - p.target_position, axis=-1)
    rot = rotation_error_deg(p.quat, p.target_quat)
    gripper_ok = p.open == p.target_open
    change = p.target_open != p.current_open
    tol = np.where(change, cfg.hit_cm_gripper_change, cfg.hit_cm)
    hit = (pos_cm <= tol) & (rot <= cfg.hit_deg) & gripper_ok
    still = 100.0 * np.linalg.norm(p.position - p.current_position, axis=-1) <= cfg.noop_cm
    far = 100.0 * np.linalg.norm(p.target_position - p.current_position, axis=-1) > cfg.noop_target_cm
    return {"pos_err_cm": pos_cm, "rot_err_deg": rot, "gripper_ok": gripper_ok, "gripper_change": change,
            "hit": hit, "noop": still & far}


def summarise(scores: dict[str, np.ndarray], task: np.ndarray, episode: np.ndarray,
              tasks: Sequence[str]) -> dict:
    """Per task and over the tasks (their unweighted mean, as success is averaged): hit rate,
    gripper accuracy, no-op rate, median and mean position and rotation errors, open-loop demo
    success; rates in [0, 1], rounded so that last-bit noise never reaches the bytes."""
    per_task = {}
    for t in tasks:
        m = task == t
        if not m.any():
            raise ValueError(f"offline metric: no validation samples of task '{t}'")
        eps = sorted(set(episode[m].tolist()))
        demo_ok = [bool(scores["hit"][m & (episode == e)].all()) for e in eps]
        per_task[t] = {
            "samples": int(m.sum()), "demos": len(eps),
            "hit_rate": _r(scores["hit"][m].mean()), "gripper_accuracy": _r(scores["gripper_ok"][m].mean()),
            "noop_rate": _r(scores["noop"][m].mean()),
            "pos_err_cm_median": _r(np.median(scores["pos_err_cm"][m])),
            "pos_err_cm_mean": _r(scores["pos_err_cm"][m].mean()),
            "rot_err_deg_median": _r(np.median(scores["rot_err_deg"][m])),
            "rot_err_deg_mean": _r(scores["rot_err_deg"][m].mean()),
            "open_loop_success": _r(np.mean(demo_ok)),
        }
    keys = [k for k in next(iter(per_task.values())) if k not in ("samples", "demos")]
    overall = {k: _r(np.mean([v[k] for v in per_task.values()])) for k in keys}
    overall["samples"] = int(sum(v["samples"] for v in per_task.values()))
    return {"tasks": per_task, "mean": overall}


def _r(x: float) -> float:
    return float(f"{float(x):.4f}")
