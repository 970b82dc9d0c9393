import math

import pytest
import torch

from hypertasr.config.train import TrainConfig
from hypertasr.train.optim import Lamb, LRFactor, build_optimizer, build_scheduler


def _one_lamb_step(p0, g, **kw):
    p = torch.nn.Parameter(torch.tensor(p0, dtype=torch.float64))
    opt = Lamb([p], **kw)
    p.grad = torch.tensor(g, dtype=torch.float64)
    opt.step()
    return p.detach().tolist(), opt


def test_lamb_first_step_without_bias_correction_by_hand():
    # m = 0.1 g, v = 0.001 g^2, u = m / (sqrt(v) + eps); trust = ||p|| / ||u||; p -= lr * trust * u
    p0, g, lr, eps = [3.0, 4.0], [1.0, 2.0], 0.1, 1e-6
    m = [0.1 * x for x in g]
    v = [0.001 * x * x for x in g]
    u = [mi / (math.sqrt(vi) + eps) for mi, vi in zip(m, v, strict=True)]
    trust = 5.0 / math.hypot(*u)
    expected = [p - lr * trust * ui for p, ui in zip(p0, u, strict=True)]
    got, opt = _one_lamb_step(p0, g, lr=lr, eps=eps)
    assert got == pytest.approx(expected, abs=1e-12)
    # u ~ [sqrt(10), sqrt(10)], so the step is lr * 5 / sqrt(2) along [1, 1]
    assert got == pytest.approx([3 - 0.5 / math.sqrt(2), 4 - 0.5 / math.sqrt(2)], abs=1e-5)
    assert opt.state[opt.param_groups[0]["params"][0]]["step"] == 1


def test_lamb_bias_correction_and_weight_decay_by_hand():
    # bias-corrected first step: m_hat = g, v_hat = g^2 -> u = g / (|g| + eps) + wd * p
    p0, g, lr, wd, eps = [3.0, 4.0], [1.0, -2.0], 0.1, 0.5, 1e-6
    u = [gi / (abs(gi) + eps) + wd * p for gi, p in zip(g, p0, strict=True)]   # ~ [2.5, 1.0]
    trust = 5.0 / math.hypot(*u)
    expected = [p - lr * trust * ui for p, ui in zip(p0, u, strict=True)]
    got, _ = _one_lamb_step(p0, g, lr=lr, eps=eps, weight_decay=wd, bias_correction=True)
    assert got == pytest.approx(expected, abs=1e-12)
    assert got == pytest.approx([3 - 0.1 * 5 / math.hypot(2.5, 1.0) * 2.5, 4 - 0.1 * 5 / math.hypot(2.5, 1.0)],
                                abs=1e-5)


def test_lamb_clamps_weight_norm_and_handles_zero_weights():
    # ||p|| = 50 is clamped to 10
    got, _ = _one_lamb_step([30.0, 40.0], [1.0, 1.0], lr=0.1, bias_correction=True)
    assert got == pytest.approx([30 - 0.1 * 10 / math.sqrt(2), 40 - 0.1 * 10 / math.sqrt(2)], abs=1e-5)
    # zero weights: trust ratio 1, so the step is a plain lr * u
    got, _ = _one_lamb_step([0.0, 0.0], [1.0, -1.0], lr=0.1, bias_correction=True)
    assert got == pytest.approx([-0.1, 0.1], abs=1e-6)


def test_lamb_skips_params_without_grad_and_rejects_bad_args():
    a, b = torch.nn.Parameter(torch.ones(2)), torch.nn.Parameter(torch.ones(2))
    opt = Lamb([a, b], lr=0.1)
    a.grad = torch.ones(2)
    opt.step()
    assert torch.equal(b.detach(), torch.ones(2)) and not torch.equal(a.detach(), torch.ones(2))
    with pytest.raises(ValueError):
        Lamb([a], lr=0.0)


def test_lamb_trust_ratio_is_per_tensor():
    # layer-wise: each tensor's step is scaled by its own ||p|| / ||u||, in one step
    # over several tensors of different shapes (the foreach path batches them)
    torch.manual_seed(0)
    ps = [torch.nn.Parameter(torch.randn(*s, dtype=torch.float64)) for s in [(3,), (2, 4), (2, 1, 3)]]
    ps[1].data.mul_(100.0)  # ||p|| > 10: clamped
    grads = [torch.randn_like(p) for p in ps]
    ref = []
    for p, g in zip(ps, grads, strict=True):
        m, v = 0.1 * g, 0.001 * g * g
        u = m / (v.sqrt() + 1e-6) + 0.01 * p.detach()
        trust = min(p.detach().norm().item(), 10.0) / u.norm().item()
        ref.append(p.detach() - 0.05 * trust * u)
    opt = Lamb(ps, lr=0.05, weight_decay=0.01)
    for p, g in zip(ps, grads, strict=True):
        p.grad = g
    opt.step()
    for p, want in zip(ps, ref, strict=True):
        assert torch.allclose(p.detach(), want, atol=1e-12, rtol=0)


@pytest.mark.parametrize("name,cls", [("adam", torch.optim.Adam), ("adamw", torch.optim.AdamW), ("lamb", Lamb)])
def test_build_optimizer(name, cls):
    p = torch.nn.Parameter(torch.ones(3))
    opt = build_optimizer([p], TrainConfig(optimizer=name, lr=5e-4, weight_decay=0.01))
    assert isinstance(opt, cls) and opt.param_groups[0]["lr"] == 5e-4
    assert opt.param_groups[0]["weight_decay"] == 0.01


def test_lr_factor_warmup_constant_and_cosine():
    const = LRFactor("constant", warmup=4, steps=10)
    assert [const(s) for s in range(6)] == [0.25, 0.5, 0.75, 1.0, 1.0, 1.0]
    cos = LRFactor("cosine", warmup=2, steps=10)
    assert cos(0) == 0.5 and cos(1) == 1.0 and cos(2) == 1.0
    assert cos(6) == pytest.approx(0.5) and cos(10) == pytest.approx(0.0)
    assert LRFactor("cosine", 0, 4)(0) == 1.0


def test_scheduler_state_round_trip():
    cfg = TrainConfig(steps=10, warmup=2, schedule="cosine", lr=1.0)
    p = torch.nn.Parameter(torch.ones(1))
    opt = build_optimizer([p], cfg)
    sched = build_scheduler(opt, cfg)
    lrs = []
    for _ in range(5):
        lrs.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    assert lrs[:3] == [0.5, 1.0, 1.0]
    opt2 = build_optimizer([p], cfg)
    sched2 = build_scheduler(opt2, cfg)
    sched2.load_state_dict(sched.state_dict())
    opt2.load_state_dict(opt.state_dict())
    assert opt2.param_groups[0]["lr"] == opt.param_groups[0]["lr"]
