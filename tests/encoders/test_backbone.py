import pytest
import torch

from hypertasr.config import ParamsError
from hypertasr.config.train import TrainConfig
from hypertasr.encoders.backbone import (
    BackboneConfig,
    MaskedAutoencoder,
    PatchMask,
    RandomCrop,
    ResNetBackbone,
    load_backbone,
    load_torchvision_resnet,
)
from hypertasr.encoders.store import save_encoder
from hypertasr.io.fingerprint import fingerprint
from hypertasr.train.encoders import train_backbone


def tiny_cfg(stride: int = 8, steps: int = 20) -> BackboneConfig:
    return BackboneConfig(width=8, stride=stride, blocks=1, mask_ratio=0.5, mask_patch=8,
                          train=TrainConfig(steps=steps, batch_size=8, optimizer="adamw", lr=3e-3,
                                            weight_decay=0.01, checkpoint_every=100, log_every=5))


@pytest.fixture(scope="module")
def trained(images, tmp_path_factory):
    out = tmp_path_factory.mktemp("backbone_run")
    return train_backbone(images, tiny_cfg(), seed=0, out_dir=out, progress=False), out


@pytest.mark.parametrize("stride,channels", [(4, 8), (8, 16)])
def test_output_shape(stride, channels):
    net = ResNetBackbone(tiny_cfg(stride))
    assert net.stride == stride and net.out_channels == channels
    assert net(torch.rand(2, 3, 32, 48)).shape == (2, channels, 32 // stride, 48 // stride)


def test_frozen_but_differentiable_wrt_input(trained):
    net, out = trained
    assert all(not p.requires_grad for p in net.parameters()) and not net.training
    parent = torch.nn.Sequential(net)
    parent.train()
    assert not net.training  # a policy's .train() does not unfreeze it
    x = torch.rand(2, 3, 32, 32, requires_grad=True)
    net(x).square().sum().backward()
    assert x.grad is not None and x.grad.abs().sum() > 0
    assert all(p.grad is None for p in net.parameters())
    rows = (out / "live/plots/metrics/train/masked_mse.tsv").read_text().splitlines()
    assert float(rows[-1].split("\t")[1]) < float(rows[1].split("\t")[1])


def test_patch_mask_ratio_and_determinism():
    aug = PatchMask(ratio=0.25, patch=8)
    batch = {"rgb": torch.rand(3, 3, 32, 40)}
    m1 = aug(batch, torch.Generator().manual_seed(1))["mask"]
    m2 = aug(batch, torch.Generator().manual_seed(1))["mask"]
    m3 = aug(batch, torch.Generator().manual_seed(2))["mask"]
    assert m1.shape == (3, 1, 32, 40) and torch.equal(m1, m2) and not torch.equal(m1, m3)
    cells = m1[:, 0, ::8, ::8]  # 4 x 5 cells, 5 hidden per image
    assert cells.sum((1, 2)).tolist() == [5.0, 5.0, 5.0]


def test_random_crop_takes_one_window_per_image_then_masks_it():
    rgb = torch.arange(2 * 3 * 16 * 24, dtype=torch.float32).view(2, 3, 16, 24)
    aug = RandomCrop(8, then=PatchMask(ratio=0.5, patch=4))
    out = aug({"rgb": rgb}, torch.Generator().manual_seed(3))
    again = aug({"rgb": rgb}, torch.Generator().manual_seed(3))
    assert out["rgb"].shape == (2, 3, 8, 8) and out["mask"].shape == (2, 1, 8, 8)
    assert torch.equal(out["rgb"], again["rgb"]) and torch.equal(out["mask"], again["mask"])
    for i in range(2):  # a contiguous window of image i: its top-left value fixes the rest
        y, x = divmod(int(out["rgb"][i, 0, 0, 0].item()) - i * 3 * 16 * 24, 24)
        assert torch.equal(out["rgb"][i], rgb[i, :, y:y + 8, x:x + 8])
    with pytest.raises(ValueError, match="exceeds"):
        RandomCrop(32)({"rgb": rgb}, torch.Generator())


def test_masked_loss_ignores_visible_pixels():
    torch.manual_seed(0)
    mae = MaskedAutoencoder(ResNetBackbone(tiny_cfg()))
    rgb = torch.rand(2, 3, 32, 32)
    mask = torch.zeros(2, 1, 32, 32)
    mask[:, :, :8, :8] = 1
    loss = mae.compute_loss({"rgb": rgb, "mask": mask})["total"]
    pred = mae.decoder(mae.backbone(rgb * (1 - mask) + 0.5 * mask))
    assert loss.item() == pytest.approx((pred - rgb)[:, :, :8, :8].square().mean().item(), rel=1e-5)


def test_training_is_deterministic_and_round_trips(images, trained, tmp_path):
    net, _ = trained
    again = train_backbone(images, tiny_cfg(), seed=0, progress=False)
    assert fingerprint(again) == fingerprint(net)
    save_encoder(net, tmp_path / "bb")
    loaded = load_backbone(tmp_path / "bb")
    assert isinstance(loaded, ResNetBackbone) and loaded.frozen and loaded.config == net.config
    x = torch.rand(2, 3, 32, 32)
    assert torch.equal(loaded(x), net(x))
    (tmp_path / "bb/fingerprint.txt").unlink()
    meta = (tmp_path / "bb/config.json").read_text()
    (tmp_path / "bb/config.json").write_text(meta.replace(fingerprint(net), "0" * 64))
    with pytest.raises(ValueError, match="fingerprint"):
        load_backbone(tmp_path / "bb")


def test_rejects_image_size_not_divisible_by_stride(images):
    with pytest.raises(ValueError, match="stride"):
        train_backbone(images[:, :30, :30], tiny_cfg(), seed=0, progress=False)


@pytest.mark.parametrize("kw,key", [({"stride": 16}, "stride"), ({"mask_ratio": 1.0}, "mask_ratio"),
                                    ({"width": 2}, "width")])
def test_config_errors_name_the_key(kw, key):
    with pytest.raises(ParamsError, match=f"backbone.{key}"):
        BackboneConfig(**kw).validate("backbone")


def test_torchvision_resnet_from_local_file(tmp_path):
    torchvision = pytest.importorskip("torchvision")
    torch.manual_seed(0)
    ref = torchvision.models.resnet18(weights=None).eval()
    torch.save(ref.state_dict(), tmp_path / "r18.pth")
    for stride, ch in ((4, 64), (8, 128)):
        net = load_torchvision_resnet(tmp_path / "r18.pth", arch="resnet18", stride=stride)
        assert net.out_channels == ch and all(not p.requires_grad for p in net.parameters())
        x = torch.rand(1, 3, 64, 64, requires_grad=True)
        feats = net(x)
        assert feats.shape == (1, ch, 64 // stride, 64 // stride)
        xn = (x.detach() - net.mean) / net.std
        h = ref.layer1(ref.maxpool(ref.relu(ref.bn1(ref.conv1(xn)))))
        want = ref.layer2(h) if stride == 8 else h
        assert torch.allclose(feats, want, atol=1e-5)
        feats.sum().backward()
        assert x.grad.abs().sum() > 0
    save_encoder(net, tmp_path / "tv")
    assert torch.equal(load_backbone(tmp_path / "tv")(x.detach()), net(x.detach()))
