import importlib.util
import json

import pytest
import torch

from hypertasr.config import ParamsError, from_dict
from hypertasr.config.train import TrainConfig
from hypertasr.encoders.store import load_encoder, save_encoder
from hypertasr.encoders.vae import (
    ProgressVAE,
    VAEConfig,
    load_autoencoder_kl,
    load_progress_encoder,
)
from hypertasr.io.fingerprint import fingerprint
from hypertasr.train.encoders import train_vae


def tiny_cfg(steps: int = 30) -> VAEConfig:
    return VAEConfig(image_size=32, latent_dim=8, channels=(8, 16), kl_weight=0.1,
                     train=TrainConfig(steps=steps, batch_size=8, lr=3e-3, checkpoint_every=100, log_every=10))


@pytest.fixture(scope="module")
def trained(images, tmp_path_factory):
    out = tmp_path_factory.mktemp("vae_run")
    return train_vae(images, tiny_cfg(), seed=0, out_dir=out, progress=False), out


def test_train_and_encode(trained, images):
    vae, out = trained
    assert vae.frozen and not vae.training and all(not p.requires_grad for p in vae.parameters())
    rgb = torch.from_numpy(images[:5]).permute(0, 3, 1, 2).float() / 255
    psi = vae.encode(rgb)
    assert psi.shape == (5, 8) and psi.dtype == torch.float32
    assert not torch.allclose(psi[0], psi[1])  # the latent tracks the scene
    assert vae.encode(torch.nn.functional.interpolate(rgb, size=64)).shape == (5, 8)  # resized inside
    rows = (out / "live/plots/metrics/train/recon.tsv").read_text().splitlines()
    assert float(rows[-1].split("\t")[1]) < float(rows[1].split("\t")[1])
    assert (out / "live/plots/metrics/train/kl.tsv").is_file()
    assert vae.train() is vae and not vae.training  # frozen: .train() is ignored


def test_training_is_deterministic(images, trained):
    vae, _ = trained
    again = train_vae(images, tiny_cfg(), seed=0, progress=False)
    assert fingerprint(again) == fingerprint(vae)
    other = train_vae(images, tiny_cfg(steps=2), seed=1, progress=False)
    assert fingerprint(other) != fingerprint(vae)


def test_loss_components():
    torch.manual_seed(0)
    vae = ProgressVAE(tiny_cfg())
    out = vae.compute_loss({"rgb": torch.rand(2, 3, 32, 32)})
    assert set(out) == {"total", "recon", "kl"}
    assert out["total"].item() == pytest.approx(out["recon"].item() + 0.1 * out["kl"].item() / (3 * 32 * 32),
                                                rel=1e-6)
    assert vae.decode(torch.zeros(2, 8)).shape == (2, 3, 32, 32)


def test_save_load_round_trip(trained, tmp_path):
    vae, _ = trained
    fp = save_encoder(vae, tmp_path / "psi")
    assert fp == fingerprint(vae) == (tmp_path / "psi/fingerprint.txt").read_text().strip()
    meta = json.loads((tmp_path / "psi/config.json").read_text())
    assert meta["kind"] == "vae" and meta["config"]["latent_dim"] == 8
    for loaded in (load_encoder(tmp_path / "psi"), load_progress_encoder(tmp_path / "psi")):
        assert isinstance(loaded, ProgressVAE) and loaded.frozen and loaded.config == vae.config
        x = torch.rand(3, 3, 32, 32)
        assert torch.equal(loaded.encode(x), vae.encode(x))
    first = (tmp_path / "psi/model.safetensors").read_bytes()
    save_encoder(vae, tmp_path / "psi")
    assert (tmp_path / "psi/model.safetensors").read_bytes() == first
    with pytest.raises(ValueError, match="expected an encoder of kind 'resnet_backbone'"):
        load_encoder(tmp_path / "psi", kind="resnet_backbone")


@pytest.mark.parametrize("key,value", [("image_size", 30), ("latent_dim", 0), ("channels", ()),
                                       ("kl_weight", -1.0)])
def test_config_errors_name_the_key(key, value):
    with pytest.raises(ParamsError, match=f"progress_encoder.{key}"):
        VAEConfig(**{key: value}).validate("progress_encoder")


def test_config_from_params_dict():
    cfg = from_dict(VAEConfig, {"latent_dim": 32, "channels": [8, 16], "image_size": 32,
                                "train": {"steps": 5, "optimizer": "lamb", "lr": 5e-4}}, "progress_encoder")
    assert cfg.channels == (8, 16) and cfg.train.optimizer == "lamb"
    with pytest.raises(ParamsError, match="train.optimizer"):
        from_dict(VAEConfig, {"train": {"optimizer": "sgd"}}, "progress_encoder")


def test_autoencoder_kl_loader_fails_clearly(tmp_path):
    with pytest.raises(FileNotFoundError, match="config.json"):
        load_autoencoder_kl(tmp_path)
    (tmp_path / "config.json").write_text(json.dumps({"_class_name": "AutoencoderKL"}))
    with pytest.raises(FileNotFoundError, match="diffusion_pytorch_model"):
        load_autoencoder_kl(tmp_path)
    if importlib.util.find_spec("diffusers") is None:
        (tmp_path / "diffusion_pytorch_model.safetensors").write_bytes(b"")
        with pytest.raises(ImportError, match="diffusers"):
            load_progress_encoder(tmp_path)


def test_autoencoder_kl_round_trip(tmp_path):
    diffusers = pytest.importorskip("diffusers")
    torch.manual_seed(0)
    kl = diffusers.AutoencoderKL(in_channels=3, out_channels=3, down_block_types=("DownEncoderBlock2D",) * 2,
                                 up_block_types=("UpDecoderBlock2D",) * 2, block_out_channels=(8, 16),
                                 layers_per_block=1, latent_channels=4, norm_num_groups=4, sample_size=32)
    kl.save_pretrained(tmp_path / "sd_vae")
    psi = load_progress_encoder(tmp_path / "sd_vae", pool=2)
    assert psi.latent_dim == 16 and all(not p.requires_grad for p in psi.parameters())
    x = torch.rand(2, 3, 32, 32)
    out = psi.encode(x)
    assert out.shape == (2, 16)
    ref = torch.nn.functional.adaptive_avg_pool2d(
        kl.eval().encode(x * 2 - 1).latent_dist.mean * kl.config.scaling_factor, 2).flatten(1)
    assert torch.allclose(out, ref, atol=1e-6)
