import pytest
import torch
import torch.nn.functional as F
from torch import nn

from hypertasr.models.hypertasr import ConditionEncoder, HyperTASRAdapter, UNetLayout, unet_forward
from hypertasr.models.hypertasr.unet import LEAKY_SLOPE, LowRankWeight

B = 3


def make_adapter(dim: int, channels: int, width: int, generate_decoder: bool = False,
                 step_init: float = 0.05, inputs: tuple[str, ...] = ("tau", "psi")
                 ) -> HyperTASRAdapter:
    torch.manual_seed(0)
    cond = ConditionEncoder(inputs, {"tau": 384, "psi": 8}, 16)
    return HyperTASRAdapter(channels, dim, width, cond, generate_decoder=generate_decoder,
                            steps=8, rank=4, hidden=16, step_init=step_init)


def cond_batch(n: int = B, seed: int = 1) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {"lang_emb": torch.randn(n, 384, generator=g), "psi": torch.randn(n, 8, generator=g)}


def reference_unet(a: HyperTASRAdapter) -> nn.Module:
    """The static UNet with theta_0 and omega, rebuilt from ordinary torch layers."""
    d, c = a.layout.dim, a.layout.channels
    conv = nn.Conv2d if d == 2 else nn.Conv3d
    conv_t = nn.ConvTranspose2d if d == 2 else nn.ConvTranspose3d
    norm = nn.InstanceNorm2d if d == 2 else nn.InstanceNorm3d
    p = a.static_params()

    class Ref(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.enc = nn.ModuleList()
            for i in range(3):
                c3 = conv(c[i], c[i + 1], 3, stride=2, padding=1, bias=False)
                c1 = conv(c[i + 1], c[i + 1], 1, bias=False)
                n = norm(c[i + 1], affine=True)
                c3.weight.data.copy_(p[f"enc{i}_conv3"])
                c1.weight.data.copy_(p[f"enc{i}_conv1"])
                n.weight.data.copy_(p[f"enc{i}_gain"])
                n.bias.data.copy_(p[f"enc{i}_shift"])
                self.enc.append(nn.ModuleList([c3, c1, n]))
            self.dec = nn.ModuleList()
            for j in range(3):
                t = conv_t(c[3 - j], c[2 - j], 3, stride=2, padding=1, bias=False)
                n = norm(c[2 - j], affine=True)
                t.weight.data.copy_(p[f"dec{j}_convT"])
                n.weight.data.copy_(p[f"dec{j}_gain"])
                n.bias.data.copy_(p[f"dec{j}_shift"])
                self.dec.append(nn.ModuleList([t, n]))

        def forward(self, x: torch.Tensor) -> torch.Tensor:
            h = a.in_proj(x)
            skips = [h]
            for c3, c1, n in self.enc:
                h = F.leaky_relu(n(c1(c3(h))), LEAKY_SLOPE)
                skips.append(h)
            h = skips.pop()
            for t, n in self.dec:
                s = skips.pop()
                h = F.leaky_relu(n(t(h, output_size=s.shape[2:])), LEAKY_SLOPE) + s
            return a.out_proj(h)

    return Ref()


@pytest.mark.parametrize("dim,channels,width,size", [(2, 12, 8, 16), (2, 8, 8, 13), (3, 6, 4, 12),
                                                     (3, 4, 4, 9)])
def test_adapter_preserves_shape(dim: int, channels: int, width: int, size: int):
    a = make_adapter(dim, channels, width)
    x = torch.randn(B, channels, *([size] * dim))
    assert a(x, cond_batch()).shape == x.shape
    assert a(x, zero_updates=True).shape == x.shape
    assert isinstance(a.in_proj, nn.Identity) == (channels == width)


@pytest.mark.parametrize("dim,generate_decoder", [(2, False), (3, False), (2, True), (3, True)])
def test_generated_weight_shapes(dim: int, generate_decoder: bool):
    a = make_adapter(dim, 8, 4, generate_decoder)
    w = a.generate(cond_batch(), materialize=True)
    layout = UNetLayout(dim, 4)
    expect = layout.encoder_specs() + (layout.decoder_specs() if generate_decoder else [])
    assert set(w) == {s.name for s in expect}
    for s in expect:
        assert w[s.name].shape == (B, *s.shape)


@pytest.mark.parametrize("dim,size", [(2, 16), (3, 12)])
def test_zero_updates_equal_static_unet(dim: int, size: int):
    a = make_adapter(dim, 6, 4, generate_decoder=True)
    x = torch.randn(B, 6, *([size] * dim))
    ref = reference_unet(a)
    assert torch.equal(a(x, zero_updates=True), ref(x))
    # a hypernet whose steps are all zero leaves theta_0 as it is (factored path)
    with torch.no_grad():
        a.hypernet.step_sizes.zero_()
    assert torch.allclose(a(x, cond_batch()), ref(x), atol=1e-5)


@pytest.mark.parametrize("dim,generate_decoder", [(2, True), (3, True), (3, False)])
def test_factored_equals_grouped_conv_with_materialised_weights(dim: int, generate_decoder: bool):
    a = make_adapter(dim, 6, 4, generate_decoder, step_init=0.5)
    x = torch.randn(B, 6, *([11] * dim))
    batch = cond_batch()
    params = {**a.static_params(), **a.generate(batch, materialize=True)}
    grouped = a.out_proj(unet_forward(a.in_proj(x), params, a.layout))
    assert torch.allclose(a(x, batch), grouped, atol=1e-4)


def test_per_sample_weights_follow_the_condition():
    a = make_adapter(2, 8, 4, generate_decoder=True)
    batch = cond_batch(4)
    batch["lang_emb"][2] = batch["lang_emb"][0]  # samples 0 and 2 share their condition
    batch["psi"][2] = batch["psi"][0]
    w = a.generate(batch, materialize=True)
    for name, t in w.items():
        assert not torch.allclose(t[0], t[1]), name
        assert torch.allclose(t[0], t[2], atol=1e-6), name
    # and they differ from theta_0
    assert not torch.allclose(w["enc0_conv3"][0], a.theta0["enc0_conv3"])


def test_condition_inputs_are_respected():
    a = make_adapter(2, 8, 4, inputs=("tau",))
    batch = cond_batch(2)
    batch["lang_emb"][1] = batch["lang_emb"][0]  # same tau, different psi
    w = a.generate(batch, materialize=True)
    assert torch.allclose(w["enc2_conv3"][0], w["enc2_conv3"][1], atol=1e-6)


def test_gradients_reach_the_hypernet_and_theta0():
    a = make_adapter(3, 4, 4)
    x = torch.randn(B, 4, 12, 12, 12)
    a(x, cond_batch()).square().mean().backward()
    for name in ("step_sizes", "embed.weight", "step_w", "dec_out_w"):
        g = a.hypernet.get_parameter(name).grad
        assert g is not None and g.abs().sum() > 0, name
    assert a.theta0["enc0_conv3"].grad.abs().sum() > 0
    assert a.omega["dec0_convT"].grad.abs().sum() > 0
    assert a.condition.proj["psi"][1].weight.grad.abs().sum() > 0


def test_low_rank_weight_materialize():
    base = torch.randn(5, 3, 3, 3)
    left, core, right = torch.randn(5, 2), torch.randn(4, 2, 2), torch.randn(27, 2)
    w = LowRankWeight(base, left, core, right).materialize()
    for b in range(4):
        assert torch.allclose(w[b].reshape(5, 27), base.reshape(5, 27) + left @ core[b] @ right.T,
                              atol=1e-5)


@pytest.mark.parametrize("dim,generate_decoder", [(2, False), (3, False), (3, True)])
def test_channels_last_input_gives_the_same_map(dim: int, generate_decoder: bool):
    # the voxel paradigm feeds channels_last_3d volumes: same values and gradients
    # as the standard layout, and the output keeps the input's memory format
    fmt = torch.channels_last if dim == 2 else torch.channels_last_3d
    a = make_adapter(dim, 6, 4, generate_decoder, step_init=0.5)
    x = torch.randn(B, 6, *([11] * dim))
    g = torch.randn_like(x)
    out, grads = {}, {}
    for name, xin in (("std", x.clone()), ("last", x.contiguous(memory_format=fmt))):
        xin.requires_grad_(True)
        a.zero_grad(set_to_none=True)
        y = a(xin, cond_batch())
        (y * g).sum().backward()
        out[name], grads[name] = y, (xin.grad, a.theta0["enc0_conv3"].grad.clone())
    assert torch.allclose(out["last"], out["std"], atol=1e-5)
    for got, want in zip(grads["last"], grads["std"], strict=True):
        assert torch.allclose(got, want, atol=1e-4)
    # the UNet itself keeps the layout (the 1x1 projections around it may not:
    # torch picks their kernel, and so their output layout, by thread count)
    h = a.in_proj(x).contiguous(memory_format=fmt)
    params = {**a.static_params(), **a.generate(cond_batch())}
    y = unet_forward(h, params, a.layout)
    assert y.is_contiguous(memory_format=fmt) and not y.is_contiguous()


def test_contiguous_input_runs_the_standard_layout_ops_bit_identically():
    # the 2D (point-cloud) adapter sees contiguous maps; its results must not
    # depend on the channels-last code paths (trained weights stay reproducible)
    a = make_adapter(2, 6, 4, step_init=0.5)
    x = torch.randn(B, 6, 12, 12)
    params = {**a.static_params(), **a.generate(cond_batch())}
    y = unet_forward(a.in_proj(x), params, a.layout)
    assert y.is_contiguous()
    assert torch.equal(a(x, cond_batch()), a.out_proj(y))
