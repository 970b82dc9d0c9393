"""The offline keypose metric: scoring rules, the gripper's symmetry, summaries, determinism."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hypertasr.config import OfflineParams
from hypertasr.eval.offline import (
    Predictions,
    predict_samples,
    rotation_error_deg,
    score,
    summarise,
)
from hypertasr.geometry import quat_multiply

Q0 = np.array([0.0, 1.0, 0.0, 0.0])  # top-down grasp: w = 0 (where raw quaternions flip sign)


def _rotz(deg: float) -> np.ndarray:
    h = np.radians(deg) / 2
    return np.array([np.cos(h), 0.0, 0.0, np.sin(h)])


def test_rotation_error_allows_the_grippers_half_turn():
    turned = quat_multiply(Q0, _rotz(180.0))
    assert rotation_error_deg(turned[None], Q0[None])[0] == pytest.approx(0.0, abs=1e-6)
    assert rotation_error_deg((-Q0)[None], Q0[None])[0] == pytest.approx(0.0, abs=1e-6)  # q and -q
    assert rotation_error_deg(quat_multiply(Q0, _rotz(90.0))[None], Q0[None])[0] == pytest.approx(90.0)
    assert rotation_error_deg(quat_multiply(Q0, _rotz(170.0))[None], Q0[None])[0] == pytest.approx(10.0)
    # about another axis the half turn is a different grasp
    flip_x = quat_multiply(Q0, np.array([0.0, 1.0, 0.0, 0.0]))
    assert rotation_error_deg(flip_x[None], Q0[None])[0] == pytest.approx(180.0)


def _preds(pos, target, current, open_, target_open, current_open, quat=None) -> Predictions:
    n = len(pos)
    q = np.tile(Q0, (n, 1)) if quat is None else np.asarray(quat, dtype=np.float64)
    return Predictions(position=np.asarray(pos, float), quat=q, open=np.asarray(open_),
                       target_position=np.asarray(target, float), target_quat=np.tile(Q0, (n, 1)),
                       target_open=np.asarray(target_open), current_position=np.asarray(current, float),
                       current_open=np.asarray(current_open))


def test_hits_use_the_tighter_tolerance_where_the_gripper_changes():
    cfg = OfflineParams()
    t = [0.1, 0.0, 0.2]
    p = _preds(pos=[[0.12, 0.0, 0.2], [0.12, 0.0, 0.2], [0.135, 0.0, 0.2], [0.12, 0.0, 0.2]],
               target=[t] * 4, current=[[0.3, 0.0, 0.3]] * 4,
               open_=[True, False, True, True], target_open=[True, False, True, False],
               current_open=[True, True, True, True])
    s = score(p, cfg)
    np.testing.assert_allclose(s["pos_err_cm"], [2.0, 2.0, 3.5, 2.0], atol=1e-9)
    assert s["gripper_change"].tolist() == [False, True, False, True]
    # 2 cm: a hit without a gripper change, a miss at a grasp (1.5 cm), a miss beyond 3 cm,
    # and a miss with the wrong gripper state
    assert s["hit"].tolist() == [True, False, False, False]
    assert s["gripper_ok"].tolist() == [True, True, True, False]
    rotated = _preds(pos=[t], target=[t], current=[[0.3, 0.0, 0.3]], open_=[True], target_open=[True],
                     current_open=[True], quat=[quat_multiply(Q0, _rotz(20.0))])
    assert not score(rotated, cfg)["hit"][0]


def test_noop_is_staying_put_while_the_target_is_far():
    cfg = OfflineParams()
    cur = [0.0, 0.0, 0.3]
    p = _preds(pos=[[0.005, 0.0, 0.3], [0.005, 0.0, 0.3], [0.05, 0.0, 0.3]],
               target=[[0.1, 0.0, 0.3], [0.02, 0.0, 0.3], [0.1, 0.0, 0.3]], current=[cur] * 3,
               open_=[True] * 3, target_open=[True] * 3, current_open=[True] * 3)
    assert score(p, cfg)["noop"].tolist() == [True, False, False]


def test_summary_per_task_and_open_loop_demo_success():
    scores = {"hit": np.array([1, 1, 1, 0, 1, 1], bool), "gripper_ok": np.ones(6, bool),
              "noop": np.array([0, 0, 0, 1, 0, 0], bool), "pos_err_cm": np.arange(6.0),
              "rot_err_deg": np.full(6, 4.0), "gripper_change": np.zeros(6, bool)}
    task = np.array(["a", "a", "a", "a", "b", "b"])
    episode = np.array([0, 0, 1, 1, 0, 0])
    out = summarise(scores, task, episode, ["a", "b"])
    assert out["tasks"]["a"] == {"samples": 4, "demos": 2, "hit_rate": 0.75, "gripper_accuracy": 1.0,
                                 "noop_rate": 0.25, "pos_err_cm_median": 1.5, "pos_err_cm_mean": 1.5,
                                 "rot_err_deg_median": 4.0, "rot_err_deg_mean": 4.0, "open_loop_success": 0.5}
    assert out["tasks"]["b"]["open_loop_success"] == 1.0
    assert out["mean"]["hit_rate"] == 0.875 and out["mean"]["samples"] == 6  # task means, unweighted
    with pytest.raises(ValueError, match="no validation samples of task 'c'"):
        summarise(scores, task, episode, ["a", "c"])


class _Data:
    """What predict_samples reads of a KeyposeDataset."""

    def __len__(self) -> int:
        return 5

    def get_batch(self, idx):
        i = int(idx[0])
        return {"target_pos": torch.tensor([[0.1 * i, 0.0, 0.2]]), "target_quat": torch.tensor([Q0.tolist()]),
                "target_open": torch.tensor([[1.0]]), "gripper_pose": torch.tensor([[0.0, 0.0, 0.3, *Q0]]),
                "gripper_open": torch.tensor([[0.0]]), "rgb": torch.zeros(1, 3, 4, 4)}


class _NoisyPolicy(torch.nn.Module):
    """Draws its prediction from torch's global generator, as the diffusion policies do."""

    def predict(self, batch):
        return {"position": batch["target_pos"] + 0.01 * torch.randn(1, 3), "quat": batch["target_quat"],
                "open": torch.ones(1, 1), "ignore_collision": torch.zeros(1, 1)}


def test_predictions_are_a_function_of_weights_and_data():
    torch.manual_seed(123)
    a = predict_samples(_NoisyPolicy(), _Data(), progress=False)
    torch.manual_seed(456)  # whatever the caller's RNG state
    b = predict_samples(_NoisyPolicy(), _Data(), progress=False)
    np.testing.assert_array_equal(a.position, b.position)
    assert a.position.shape == (5, 3) and a.open.dtype == bool and a.current_open.tolist() == [False] * 5
    assert not np.array_equal(a.position, predict_samples(_NoisyPolicy(), _Data(), seed=1, progress=False).position)
