import torch
from torch import nn

from hypertasr.io.fingerprint import fingerprint, param_counts


def test_fingerprint_is_canonical():
    a = {"w": torch.arange(6.0).view(2, 3), "b": torch.zeros(3)}
    b = {"b": torch.zeros(3), "w": torch.arange(6.0).view(2, 3).t().contiguous().t()}  # other order, strides
    assert fingerprint(a) == fingerprint(b)
    assert len(fingerprint(a)) == 64


def test_fingerprint_sees_bits_dtype_shape_and_names():
    base = {"w": torch.ones(4)}
    fp = fingerprint(base)
    flipped = torch.ones(4)
    flipped.view(torch.int32)[2] += 1  # one ulp
    assert fingerprint({"w": flipped}) != fp
    assert fingerprint({"w": torch.ones(4, dtype=torch.float64)}) != fp
    assert fingerprint({"w": torch.ones(2, 2)}) != fp
    assert fingerprint({"v": torch.ones(4)}) != fp


def test_fingerprint_module_equals_state_dict_and_handles_odd_dtypes():
    m = nn.Sequential(nn.Linear(2, 3), nn.BatchNorm1d(3))
    assert fingerprint(m) == fingerprint(m.state_dict())
    odd = {"b": torch.tensor([True, False]), "h": torch.ones(2, dtype=torch.bfloat16), "s": torch.tensor(3),
           "e": torch.zeros(0)}
    assert fingerprint(odd) == fingerprint(dict(odd))
    nested = {"state": {0: {"step": torch.tensor(1.0)}}, "param_groups": [{"lr": 0.1, "params": [0]}]}
    assert fingerprint(nested) != fingerprint({**nested, "param_groups": [{"lr": 0.2, "params": [0]}]})


def test_param_counts():
    m = nn.Sequential(nn.Linear(2, 3), nn.Linear(3, 1))
    m[0].requires_grad_(False)
    assert param_counts(m) == (9 + 4, 4)
