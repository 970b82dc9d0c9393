import pytest

from hypertasr.config import ParamsError, VAEConfig, from_dict
from hypertasr.config.train import TrainConfig


def test_defaults_are_valid():
    cfg = TrainConfig()
    assert cfg.optimizer == "adam" and cfg.steps > 0


@pytest.mark.parametrize("key,value", [
    ("steps", 0), ("batch_size", 0), ("optimizer", "sgd"), ("lr", 0.0), ("lr", -1.0),
    ("weight_decay", -0.1), ("schedule", "linear"), ("warmup", 1000), ("warmup", -1), ("grad_clip", -1.0),
    ("checkpoint_every", 0), ("log_every", 0), ("num_threads", 0), ("steps", 1.5), ("lr", float("nan")),
])
def test_bad_values_name_the_key(key, value):
    with pytest.raises(ParamsError, match=f"'train.{key}'"):
        TrainConfig(**{key: value}).validate("train")
    nested = {"train": {key: value}} if key != "steps" or value != 1.5 else {}
    if nested:  # the same check, reached through the params schema, names the full key
        with pytest.raises(ParamsError, match=f"'progress_encoder.train.{key}'"):
            from_dict(VAEConfig, nested, "progress_encoder")


def test_from_dict_coerces_and_rejects_unknown_keys():
    cfg = from_dict(TrainConfig, {"steps": 10, "lr": 1, "optimizer": "lamb"}, "train")
    assert cfg.lr == 1.0 and isinstance(cfg.lr, float) and cfg.optimizer == "lamb"
    with pytest.raises(ParamsError, match="train.lerning_rate"):
        from_dict(TrainConfig, {"lerning_rate": 1e-3}, "train")


def test_frozen():
    with pytest.raises(AttributeError):
        TrainConfig().steps = 3  # type: ignore[misc]
