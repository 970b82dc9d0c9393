"""The policy adapter builds the training batch of an observation (KeyposeDataset.get_batch)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import torch
from torch import nn

from hypertasr.data.dataset import KeyposeDataset
from hypertasr.encoders.language import EmbeddingTable
from hypertasr.eval.interface import Keypose, Observation
from hypertasr.eval.policy_adapter import PolicyAdapter


def _dataset_fixtures():
    """tests/data/test_dataset.py's tiny keypose folders (one writer for both tests)."""
    path = Path(__file__).resolve().parents[1] / "data" / "test_dataset.py"
    spec = importlib.util.spec_from_file_location("dataset_fixtures", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


F = _dataset_fixtures()


class Recording(nn.Module):
    """A stand-in model: remembers its batch, predicts fixed values with torch's global RNG."""

    def __init__(self):
        super().__init__()
        self.batch = None

    def predict(self, batch):
        self.batch = batch
        noise = torch.randn(1, 3)
        return {"position": noise * 0.01, "quat": torch.tensor([[-1.0, 0.0, 0.0, 0.0]]),
                "open": torch.tensor([[1.0]]), "ignore_collision": torch.tensor([[0.0]])}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("adapter")
    for s, (task, eps) in enumerate(F.TASKS.items()):
        F.write_task(root / "keyposes" / task, eps, seed=s)
    F.write_language(root / "language", F.all_instructions())
    return root / "keyposes", root / "language"


def observation(folder: Path, i: int) -> Observation:
    a = {k: np.load(folder / f"{k}.npy")[i] for k in ("rgb", "depth", "points", "intrinsics", "extrinsics",
                                                       "gripper_pose", "gripper_open")}
    return Observation(**{k: v for k, v in a.items() if k != "gripper_open"}, gripper_open=float(a["gripper_open"]))


def test_batch_equals_the_datasets(data):
    keys, lang = data
    vae = F.tiny_vae()
    ds = KeyposeDataset(keys, list(F.TASKS), lang, progress_encoder=vae, scene_bounds=F.BOUNDS)
    task = list(F.TASKS)[1]
    i = ds.task_range(task).start
    instruction = F.TASKS[task][0][0]
    model = Recording()
    ad = PolicyAdapter(model, EmbeddingTable(lang), vae, F.BOUNDS, task_index=1)
    ad.reset(0)
    kp = ad.act(observation(keys / task, 0), instruction)
    ref = ds.get_batch([i])
    got = model.batch
    assert set(got) == set(ref) - {"target_pos", "target_quat", "target_open", "target_ignore_collision"}
    for k, v in got.items():
        assert v.dtype == ref[k].dtype and torch.equal(v, ref[k]), k
    assert isinstance(kp, Keypose) and kp.open and not kp.ignore_collision


def test_batch_at_a_smaller_image_size_equals_the_datasets(data):
    """A policy that reads every second pixel (the voxel paradigm's model.voxel_image_size) gets the
    observation exactly as its training dataset read that sample: every field, and the intrinsics."""
    keys, lang = data
    vae = F.tiny_vae()
    ds = KeyposeDataset(keys, list(F.TASKS), lang, progress_encoder=vae, scene_bounds=F.BOUNDS, image_size=4)
    task = list(F.TASKS)[0]
    model = Recording()
    ad = PolicyAdapter(model, EmbeddingTable(lang), vae, F.BOUNDS, task_index=0, image_size=4)
    ad.reset(0)
    ad.act(observation(keys / task, 0), F.TASKS[task][0][0])
    ref = ds.get_batch([ds.task_range(task).start])
    assert model.batch["rgb"].shape[-2:] == (4, 4)
    for k, v in model.batch.items():
        assert v.dtype == ref[k].dtype and torch.equal(v, ref[k]), k


def test_reset_makes_sampling_deterministic(data):
    keys, lang = data
    task = list(F.TASKS)[0]
    ad = PolicyAdapter(Recording(), EmbeddingTable(lang), None, F.BOUNDS, task_index=0)
    obs, text = observation(keys / task, 0), F.TASKS[task][0][0]
    ad.reset(5)
    a = ad.act(obs, text)
    ad.reset(5)
    b = ad.act(obs, text)
    ad.reset(6)
    c = ad.act(obs, text)
    np.testing.assert_array_equal(a.pose7, b.pose7)
    assert not np.array_equal(a.pose7, c.pose7)
    assert "psi" not in ad.batch(obs, text)


def test_unknown_instruction_is_named(data):
    keys, lang = data
    ad = PolicyAdapter(Recording(), EmbeddingTable(lang), None, F.BOUNDS, task_index=0)
    with pytest.raises(KeyError, match="fold the towel"):
        ad.act(observation(keys / list(F.TASKS)[0], 0), "fold the towel")


def test_progress_counts_the_keyposes_of_the_episode_like_the_samples(data):
    """The k-th keypose an episode asks for gets the progress input of a demo's k-th sample."""
    keys, lang = data
    task = list(F.TASKS)[1]
    ds = KeyposeDataset(keys, list(F.TASKS), lang, scene_bounds=F.BOUNDS)
    model = Recording()
    ad = PolicyAdapter(model, EmbeddingTable(lang), None, F.BOUNDS, task_index=1)
    text = F.TASKS[task][0][0]
    ad.reset(0)
    first = ds.task_range(task).start
    for k in range(F.TASKS[task][0][1]):  # the samples of its first demo
        ad.act(observation(keys / task, k), text)
        assert model.batch["progress"].tolist() == ds.get_batch([first + k])["progress"].tolist() == [k]
    ad.reset(1)
    ad.act(observation(keys / task, 0), text)
    assert model.batch["progress"].tolist() == [0]
