"""Every registered variant: builds, trains a step, predicts, saves/loads, is seeded."""

import dataclasses
import io

import pytest
import torch
from model_testkit import TinyBackbone
from torch import nn

from hypertasr.config import ModelConfig, ParamsError, from_dict
from hypertasr.models.builder import build_policy
from hypertasr.models.policy import FrozenBackbone, count_parameters
from hypertasr.models.variants import VariantSpec, get_variant, variant_names

EXPECTED = [
    "gnfactor", "gnfactor_hypertasr", "gnfactor_hypertasr_distill", "gnfactor_hypertasr_tau",
    "gnfactor_hypertasr_theta_omega", "3dda", "3dda_transformer", "3dda_hypertasr",
    "3dda_hypertasr_tau", "3dda_hypertasr_theta_omega",
]
PREDICT_KEYS = {"position": 3, "quat": 4, "open": 1, "ignore_collision": 1}


def build(name: str, cfg: ModelConfig, backbone: nn.Module, seed: int = 0):
    torch.manual_seed(seed)
    return build_policy(get_variant(name), cfg, backbone)


def seeded_loss(policy, batch, seed: int = 5) -> dict[str, torch.Tensor]:
    torch.manual_seed(seed)  # the diffusion noise and the rendered pixels are drawn here
    return policy.compute_loss(batch)


def test_registry_has_the_ten_variants():
    assert variant_names() == EXPECTED
    assert get_variant("3dda_transformer").awareness == "cross_attention"


def test_unknown_variant_lists_known_names():
    with pytest.raises(KeyError) as err:
        get_variant("gnfactor_hypertasr_psi")
    for name in EXPECTED:
        assert name in str(err.value)


@pytest.mark.parametrize("fields,msg", [
    (dict(paradigm="pointcloud", awareness="none", condition=(), distillation=True), "distillation"),
    (dict(paradigm="voxel", awareness="cross_attention", condition=("tau",)), "cross_attention"),
    (dict(paradigm="voxel", awareness="hypernet", condition=()), "non-empty condition"),
    (dict(paradigm="voxel", awareness="none", condition=("tau",)), "no condition"),
    (dict(paradigm="voxel", awareness="none", condition=(), generate_decoder=True), "generate_decoder"),
    (dict(paradigm="voxel", awareness="hypernet", condition=("goal",)), "unknown inputs"),
    (dict(paradigm="image", awareness="none", condition=()), "paradigm"),
    (dict(paradigm="voxel", awareness="hypernet", condition=("tau", "tau")), "twice"),
])
def test_inconsistent_spec_fails_at_construction(fields: dict, msg: str):
    with pytest.raises(ValueError, match=msg):
        VariantSpec(name="bad", **fields)


def test_config_validation_names_the_field():
    for values, key in ((dict(voxel_size=10), "model.voxel_size"), (dict(pc_dim=64, pc_heads=2), "model.pc_heads"),
                        (dict(scene_bounds=[0, 0, 0, 1, -1, 1]), "model.scene_bounds"),
                        (dict(sampling_steps=200), "model.sampling_steps")):
        with pytest.raises(ParamsError, match=f"params key '{key}'"):
            from_dict(ModelConfig, values, "model")
    with pytest.raises(ParamsError, match="params key 'model.voxel_size'"):  # built in code: checked by the builder
        build_policy(get_variant("gnfactor"), ModelConfig(voxel_size=10))


def test_builder_composes_from_fields_not_names(tiny_cfg, tiny_backbone):
    """A spec under a new name with the fields of a registered one builds the same model."""
    for name in ("gnfactor_hypertasr_distill", "3dda_transformer"):
        twin = dataclasses.replace(get_variant(name), name="some_new_name")
        a = build(name, tiny_cfg, tiny_backbone)
        b = build_policy(twin, tiny_cfg, tiny_backbone)
        assert [k for k, _ in a.named_parameters()] == [k for k, _ in b.named_parameters()]


def test_backbone_is_required_where_needed(tiny_cfg):
    with pytest.raises(ValueError, match="backbone"):
        build_policy(get_variant("3dda"), tiny_cfg, None)
    with pytest.raises(ValueError, match="backbone"):
        build_policy(get_variant("gnfactor"), tiny_cfg, None)
    build_policy(get_variant("gnfactor_hypertasr"), tiny_cfg, None)  # no distillation: fine


def test_count_parameters():
    lin = nn.Linear(3, 4)  # 12 + 4
    shared = nn.Sequential(lin, lin)
    assert count_parameters(shared) == 16
    frozen = FrozenBackbone(TinyBackbone(out_channels=2, stride=1))  # one 1x1 conv: 6 + 2
    assert count_parameters(frozen) == 8 and count_parameters(frozen, trainable_only=True) == 0


@pytest.mark.parametrize("name", EXPECTED)
def test_variant(name: str, tiny_cfg, tiny_backbone, tiny_batch):
    spec = get_variant(name)
    policy = build(name, tiny_cfg, tiny_backbone)
    policy.train()

    # forward + backward: a finite loss whose gradient reaches the trainable parameters
    losses = seeded_loss(policy, tiny_batch)
    assert torch.isfinite(losses["total"])
    losses["total"].backward()
    trainable = [p for p in policy.parameters() if p.requires_grad]
    assert sum(p.grad is not None and p.grad.abs().sum() > 0 for p in trainable) > 0.8 * len(trainable)
    if spec.awareness == "hypernet":
        assert policy.awareness.hypernet.step_sizes.grad.abs().sum() > 0
    if spec.distillation:
        assert {"render_rgb", "render_feat"} <= set(losses)
    backbone = getattr(policy, "backbone", None)
    if backbone is not None:
        assert all(p.grad is None for p in backbone.parameters())
        assert not backbone.net.training  # frozen: stays in eval mode

    # cached backbone features (what the training dataset supplies) give the same loss
    if backbone is not None:
        with torch.no_grad():
            cached = {**tiny_batch, "backbone_features": backbone(tiny_batch["rgb"])}
            assert torch.allclose(seeded_loss(policy, cached)["total"], seeded_loss(policy, tiny_batch)["total"],
                                  rtol=1e-5, atol=1e-6)

    # the representation is differentiable with respect to the image (saliency maps)
    rgb = tiny_batch["rgb"].clone().requires_grad_(True)
    rep = policy.representation({**tiny_batch, "rgb": rgb})
    rep.square().sum().backward()
    assert rgb.grad is not None and rgb.grad.abs().sum() > 0

    # predict: contract shapes and values, deterministic given the seed
    policy.eval()
    torch.manual_seed(11)
    out = policy.predict(tiny_batch)
    assert {k: v.shape for k, v in out.items()} == {k: (2, d) for k, d in PREDICT_KEYS.items()}
    assert torch.allclose(out["quat"].norm(dim=-1), torch.ones(2), atol=1e-5)
    assert (out["quat"][:, 0] >= 0).all()
    for key in ("open", "ignore_collision"):
        assert set(out[key].unique().tolist()) <= {0.0, 1.0}
    lo, hi = torch.tensor(tiny_cfg.scene_bounds[:3]), torch.tensor(tiny_cfg.scene_bounds[3:])
    assert ((out["position"] >= lo - 1e-6) & (out["position"] <= hi + 1e-6)).all()
    torch.manual_seed(11)
    again = policy.predict(tiny_batch)
    assert all(torch.equal(out[k], again[k]) for k in out)

    # state_dict: save -> load into a differently seeded model gives the same parameters and loss
    buf = io.BytesIO()
    torch.save(policy.state_dict(), buf)
    other = build(name, tiny_cfg, tiny_backbone, seed=1)
    buf.seek(0)
    other.load_state_dict(torch.load(buf))
    assert all(torch.equal(a, b) for a, b in zip(policy.state_dict().values(),
                                                 other.state_dict().values(), strict=True))
    policy.train()
    other.train()
    assert torch.equal(seeded_loss(policy, tiny_batch)["total"], seeded_loss(other, tiny_batch)["total"])

    # same seed -> bit-identical loss from a fresh build
    fresh_a = seeded_loss(build(name, tiny_cfg, tiny_backbone), tiny_batch)["total"]
    fresh_b = seeded_loss(build(name, tiny_cfg, tiny_backbone), tiny_batch)["total"]
    assert torch.equal(fresh_a, fresh_b)
