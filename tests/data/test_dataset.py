"""KeyposeDataset and the translation augmentation on a tiny fake keyposes folder.

The folder is written in keyposes.py's format (one .npy per field + meta.json)
with points back-projected by ``geometry.depth_to_world``, and the language
table by the real ``write_embeddings`` with a fake, instant encoder.
"""

import hashlib
import shutil

import numpy as np
import pytest
import torch

from hypertasr.data.augment import augment_translation, augment_yaw
from hypertasr.data.dataset import BATCH_KEYS, DEFAULT_SCENE_BOUNDS, KeyposeDataset
from hypertasr.encoders.language import DIM, EmbeddingTable, write_embeddings
from hypertasr.geometry import depth_to_world
from hypertasr.io import write_json
from hypertasr.seeding import make_generator
from hypertasr.train.loop import collate

HW = 8
BOUNDS = DEFAULT_SCENE_BOUNDS  # (-0.7, -0.5, 0.0, 0.3, 0.5, 1.0)
# task -> [(instruction, samples)] per episode
TASKS = {
    "PickCube": [("pick up the red cube", 2), ("pick up the blue cube", 3)],
    "StackCube": [("stack the blue cube on the green cube", 2)],
}
EXTRA = "an instruction no sample uses"

CONTRACT = {  # key: (shape without B, dtype), from docs/contracts.md
    "rgb": ((3, HW, HW), torch.float32), "depth": ((1, HW, HW), torch.float32),
    "points": ((3, HW, HW), torch.float32), "valid": ((1, HW, HW), torch.bool),
    "intrinsics": ((3, 3), torch.float32), "extrinsics": ((4, 4), torch.float32),
    "gripper_pose": ((7,), torch.float32), "gripper_open": ((1,), torch.float32),
    "lang_tokens": ((6, DIM), torch.float32), "lang_mask": ((6,), torch.bool),
    "lang_emb": ((DIM,), torch.float32), "target_pos": ((3,), torch.float32),
    "target_quat": ((4,), torch.float32), "target_open": ((1,), torch.float32),
    "target_ignore_collision": ((1,), torch.float32), "task_index": ((), torch.int64),
    "progress": ((), torch.int64),
}


# --------------------------------------------------------------------------- fixtures
class FakeEncoder:
    """The LanguageEncoder interface write_embeddings needs, without MiniLM."""

    fingerprint = "fake"

    def __init__(self, max_length: int) -> None:
        self.max_length = max_length

    def num_tokens(self, text: str) -> int:
        return len(text.split()) + 2

    def embed(self, instructions):
        n, L = len(instructions), self.max_length
        tokens, mask, pooled = torch.zeros(n, L, DIM), torch.zeros(n, L, dtype=torch.bool), torch.zeros(n, DIM)
        for i, s in enumerate(instructions):
            g = torch.Generator().manual_seed(int(hashlib.sha256(s.encode()).hexdigest()[:8], 16))
            k = min(self.num_tokens(s), L)
            tokens[i, :k] = torch.randn(k, DIM, generator=g)
            mask[i, :k] = True
            pooled[i] = torch.nn.functional.normalize(torch.randn(DIM, generator=g), dim=0)
        return tokens, mask, pooled


def look_at(eye: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World -> camera 4x4, OpenCV axes (x right, y down, z forward)."""
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    ext = np.eye(4)
    ext[:3, :3] = np.stack([x, y, z])
    ext[:3, 3] = -ext[:3, :3] @ eye
    return ext


def camera() -> tuple[np.ndarray, np.ndarray]:
    k = np.array([[10.0, 0.0, 3.5], [0.0, 10.0, 3.5], [0.0, 0.0, 1.0]])
    return k, look_at(np.array([0.2, 0.0, 0.8]), np.array([-0.2, 0.0, 0.05]))


def table_depth(k: np.ndarray, ext: np.ndarray, hw: int) -> np.ndarray:
    """(hw, hw) depth of the plane z = 0.05 seen by the camera (pixel centres at integers)."""
    v, u = np.meshgrid(np.arange(hw, dtype=np.float64), np.arange(hw, dtype=np.float64), indexing="ij")
    d_cam = np.stack([(u - k[0, 2]) / k[0, 0], (v - k[1, 2]) / k[1, 1], np.ones_like(u)], -1)
    rot_c2w = ext[:3, :3].T
    eye = -rot_c2w @ ext[:3, 3]
    d = d_cam @ rot_c2w.T
    return (0.05 - eye[2]) / d[..., 2]


def write_task(folder, episodes, seed: int, hw: int = HW, drop: tuple[str, ...] = ()) -> None:
    """A sample folder in keyposes.py's format."""
    rng = np.random.default_rng(seed)
    k, ext = camera()
    cols = {f: [] for f in ("rgb", "depth", "points", "intrinsics", "extrinsics", "gripper_pose",
                            "gripper_open", "target_pose", "target_open", "target_ignore_collision",
                            "episode", "frame", "keypose_index", "variation")}
    lo, hi = np.array(BOUNDS[:3]), np.array(BOUNDS[3:])
    meta_eps = []
    for ep, (text, n) in enumerate(episodes):
        meta_eps.append(dict(episode=ep, seed=100 + ep, variation=ep, instruction=text,
                             keyframes=list(range(1, n + 1)), planner_steps=[], num_frames=10 * n))
        for i in range(n):
            depth = table_depth(k, ext, hw)
            depth[0, :2] = 0.0  # no return
            depth[1, 0] *= 3.0  # far: below the table, outside the bounds (z < 0)
            quats = rng.normal(size=(2, 4))
            quats /= np.linalg.norm(quats, axis=1, keepdims=True)
            quats[0] *= np.sign(quats[0, 0])  # gripper stored canonical (w >= 0) ...
            quats[1] *= -np.sign(quats[1, 0])  # ... a target with w < 0 to be canonicalised
            cols["rgb"].append(rng.integers(0, 256, (hw, hw, 3)))
            cols["depth"].append(depth)
            cols["points"].append(depth_to_world(depth.astype(np.float32), k, ext))
            cols["intrinsics"].append(k)
            cols["extrinsics"].append(ext)
            cols["gripper_pose"].append(np.concatenate([lo + (hi - lo) * rng.random(3), quats[0]]))
            cols["target_pose"].append(np.concatenate([lo + (hi - lo) * rng.random(3), quats[1]]))
            cols["gripper_open"].append(float(i % 2 == 0))
            cols["target_open"].append(float(i % 2 == 1))
            cols["target_ignore_collision"].append(float(i == 0))
            cols["episode"].append(ep)
            cols["frame"].append(10 * i)
            cols["keypose_index"].append(i)
            cols["variation"].append(ep)
    folder.mkdir(parents=True)
    dtypes = dict(rgb=np.uint8, episode=np.int64, frame=np.int64, keypose_index=np.int64, variation=np.int64)
    for f, v in cols.items():
        if f not in drop:
            np.save(folder / f"{f}.npy", np.stack(v).astype(dtypes.get(f, np.float32)))
    write_json(folder / "meta.json", dict(task=folder.name, image_size=hw, num_samples=len(cols["rgb"]),
                                          quaternion_convention="wxyz", episodes=meta_eps))


def write_language(out, instructions) -> None:
    write_embeddings(list(instructions), out, max_length=6, encoder=FakeEncoder(6))


def all_instructions() -> list[str]:
    return [text for eps in TASKS.values() for text, _ in eps] + [EXTRA]


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    for s, (task, eps) in enumerate(TASKS.items()):
        write_task(root / "keyposes" / task, eps, seed=s)
    write_language(root / "language", all_instructions())
    return root / "keyposes", root / "language"


@pytest.fixture(scope="module")
def ds(folders):
    return KeyposeDataset(folders[0], list(TASKS), folders[1])


@pytest.fixture()
def work(tmp_path, folders):
    """A private, writable copy of the fake folders for the error tests."""
    shutil.copytree(folders[0], tmp_path / "keyposes")
    shutil.copytree(folders[1], tmp_path / "language")
    return tmp_path / "keyposes", tmp_path / "language"


def tiny_vae():
    from hypertasr.encoders.vae import ProgressVAE, VAEConfig

    torch.manual_seed(0)
    return ProgressVAE(VAEConfig(image_size=8, latent_dim=5, channels=(4,)))


# --------------------------------------------------------------------------- the batch
def test_batch_matches_contract(ds):
    assert len(ds) == 7
    batch = ds.get_batch([0, 6, 3])
    assert set(batch) == set(BATCH_KEYS) == set(CONTRACT)  # no psi without an encoder
    for key, (shape, dtype) in CONTRACT.items():
        assert batch[key].shape == (3, *shape), key
        assert batch[key].dtype == dtype, key
    assert 0.0 <= batch["rgb"].min() and batch["rgb"].max() <= 1.0
    q = batch["target_quat"]
    assert torch.allclose(q.norm(dim=-1), torch.ones(3)) and bool((q[:, 0] >= 0).all())


def test_values_follow_task_order_and_indices(ds, folders):
    root = folders[0]
    idx = [6, 0, 5, 0]  # any order, repeats allowed
    batch = ds.get_batch(idx)
    assert batch["task_index"].tolist() == [1, 0, 1, 0]
    files = {t: {f: np.load(root / t / f"{f}.npy") for f in ("rgb", "gripper_pose", "target_pose", "target_open",
                                                           "gripper_open", "target_ignore_collision")}
             for t in TASKS}
    where = [("StackCube", 1), ("PickCube", 0), ("StackCube", 0), ("PickCube", 0)]
    for b, (task, i) in enumerate(where):
        f = files[task]
        assert torch.equal(batch["rgb"][b], torch.from_numpy(f["rgb"][i]).permute(2, 0, 1).float() / 255)
        assert torch.equal(batch["gripper_pose"][b], torch.from_numpy(f["gripper_pose"][i]))
        assert torch.equal(batch["target_pos"][b], torch.from_numpy(f["target_pose"][i, :3]))
        assert torch.allclose(batch["target_quat"][b], -torch.from_numpy(f["target_pose"][i, 3:]))  # w<0 flipped
        assert batch["target_open"][b, 0] == f["target_open"][i]
        assert batch["gripper_open"][b, 0] == f["gripper_open"][i]
        assert batch["target_ignore_collision"][b, 0] == f["target_ignore_collision"][i]
    # the training loop hands over a tensor of indices
    looped = collate(ds, torch.tensor(idx))
    assert all(torch.equal(looped[k], batch[k]) for k in batch)
    one = ds[6]
    assert one["rgb"].shape == (3, HW, HW) and torch.equal(one["target_pos"], batch["target_pos"][0])


def test_instruction_mapping(ds, folders):
    table = EmbeddingTable(folders[1])
    batch = ds.get_batch(list(range(len(ds))))
    expected = ["pick up the red cube"] * 2 + ["pick up the blue cube"] * 3 + ["stack the blue cube on the green cube"] * 2
    tokens, mask, pooled = table.lookup(expected)
    assert torch.equal(batch["lang_emb"], pooled)
    assert torch.equal(batch["lang_tokens"], tokens)
    assert torch.equal(batch["lang_mask"], mask)
    # 'pick up the red cube' = 5 words + [CLS] [SEP]; the stack one is cut at max_length 6
    assert batch["lang_mask"].sum(1).tolist() == [6, 6, 6, 6, 6, 6, 6]
    assert not torch.equal(batch["lang_emb"][0], batch["lang_emb"][2])


def test_valid_mask(ds, folders):
    batch = ds.get_batch([0, 5])
    raw_depth = torch.from_numpy(np.load(folders[0] / "PickCube" / "depth.npy")[0])
    raw_pts = torch.from_numpy(np.load(folders[0] / "PickCube" / "points.npy")[0])
    valid = batch["valid"][0, 0]
    # the two no-return pixels and the far one (below the table, z < 0) are invalid; the rest is table
    assert not valid[0, 0] and not valid[0, 1] and not valid[1, 0]
    assert raw_pts[1, 0, 2] < 0 and raw_depth[1, 0] > 0
    assert int(valid.sum()) == HW * HW - 3
    lo, hi = torch.tensor(BOUNDS[:3]), torch.tensor(BOUNDS[3:])
    inside = ((raw_pts >= lo) & (raw_pts <= hi)).all(-1)
    assert torch.equal(valid, (raw_depth > 0) & inside)
    # invalid means zero points and depth; valid pixels keep the stored values
    assert torch.all(batch["points"][~batch["valid"].expand(-1, 3, -1, -1)] == 0)
    assert torch.all(batch["depth"][~batch["valid"]] == 0)
    assert torch.equal(batch["points"][0].permute(1, 2, 0)[valid], raw_pts[valid])
    assert torch.equal(batch["depth"][0, 0][valid], raw_depth[valid])
    # a smaller workspace invalidates more
    tight = KeyposeDataset(folders[0], list(TASKS), folders[1], scene_bounds=(-0.2, -0.5, 0.0, 0.3, 0.5, 1.0))
    t = tight.get_batch([0])["valid"]
    assert t.sum() < valid.sum() and torch.all(t[0, 0] <= valid)


def test_psi_on_the_fly_and_cached(folders):
    vae = tiny_vae()  # not frozen: psi must still carry no graph
    ds = KeyposeDataset(folders[0], list(TASKS), folders[1], progress_encoder=vae)
    batch = ds.get_batch([1, 6])
    assert batch["psi"].shape == (2, 5) and batch["psi"].dtype == torch.float32
    assert not batch["psi"].requires_grad
    with torch.no_grad():
        assert torch.allclose(batch["psi"], vae.encode(batch["rgb"]), atol=1e-6)
    assert ds.describe()["psi"] == "on the fly"
    cache = ds.precompute_psi(batch_size=3)
    assert cache.shape == (7, 5) and not cache.requires_grad and ds.psi_cached
    assert torch.equal(ds.precompute_psi(batch_size=3), cache)  # deterministic
    assert torch.equal(ds.get_batch([1, 6])["psi"], cache[[1, 6]])
    assert torch.allclose(cache[[1, 6]], batch["psi"], atol=1e-5)
    assert ds.describe()["psi"] == "cached"
    plain = KeyposeDataset(folders[0], list(TASKS), folders[1])
    with pytest.raises(ValueError, match="no progress_encoder"):
        plain.precompute_psi()


def test_backbone_features_cached(folders):
    """precompute_features stores the frozen backbone's output per sample; batches carry it, and
    the scene augmentation (which moves points, never pixels) leaves it as it is."""
    torch.manual_seed(0)
    net = torch.nn.Conv2d(3, 4, 2, stride=2)  # any (B, 3, H, W) -> (B, C, h, w) module
    ds = KeyposeDataset(folders[0], list(TASKS), folders[1])
    assert "backbone_features" not in ds.get_batch([0]) and ds.describe()["backbone_features"] == "on the fly"
    cache = ds.precompute_features(net, batch_size=3)
    assert cache.shape == (7, 4, HW // 2, HW // 2) and not cache.requires_grad and ds.features_cached
    assert torch.equal(ds.precompute_features(net, batch_size=3), cache)  # deterministic
    batch = ds.get_batch([1, 6])
    with torch.no_grad():
        assert torch.allclose(batch["backbone_features"], net(batch["rgb"]), atol=1e-6)
    moved = ds.augmentation(0.05, 20.0)(batch, make_generator(3, 0, "augment"))
    assert torch.equal(moved["backbone_features"], batch["backbone_features"])
    assert not torch.equal(moved["points"], batch["points"])
    assert ds.describe()["backbone_features"] == "cached"


def test_image_size_downsamples_consistently(ds, folders):
    small = KeyposeDataset(folders[0], list(TASKS), folders[1], image_size=4)
    b, full = small.get_batch([0, 6]), ds.get_batch([0, 6])
    assert b["rgb"].shape == (2, 3, 4, 4) and b["points"].shape == (2, 3, 4, 4) and b["valid"].shape == (2, 1, 4, 4)
    # stride 2, the pixel (1, 1) of every 2 x 2 block, for every field alike
    for key in ("rgb", "depth", "points", "valid"):
        assert torch.equal(b[key], full[key][..., 1::2, 1::2]), key
    # the rescaled intrinsics back-project the picked depth onto the picked points exactly
    k = b["intrinsics"][0].double().numpy()
    assert np.allclose(k, [[5.0, 0, 1.5], [0, 5.0, 1.5], [0, 0, 1]])
    pts = depth_to_world(b["depth"][0, 0].numpy(), k, b["extrinsics"][0].double().numpy())
    assert np.allclose(pts, b["points"][0].permute(1, 2, 0).numpy(), atol=1e-5)
    assert small.describe()["image_size"] == [4, 4]
    with pytest.raises(ValueError, match="must divide the stored resolution 8x8"):
        KeyposeDataset(folders[0], list(TASKS), folders[1], image_size=3)


def test_describe(ds):
    d = ds.describe()
    assert d["num_samples"] == 7
    assert {t: v["samples"] for t, v in d["tasks"].items()} == {"PickCube": 5, "StackCube": 2}
    assert d["tasks"]["PickCube"]["instructions"] == 2 and d["tasks"]["StackCube"]["episodes"] == 1
    assert list(d["tasks"]) == list(TASKS)
    assert ds.task_range("StackCube") == range(5, 7)


def test_default_bounds_match_model_config():
    from hypertasr.config.model import ModelConfig

    assert DEFAULT_SCENE_BOUNDS == ModelConfig().scene_bounds


# --------------------------------------------------------------------------- augmentation
def test_augmentation_is_deterministic_and_pure(ds):
    batch = ds.get_batch([0, 2, 4, 6])
    before = {k: v.clone() for k, v in batch.items()}
    aug = ds.augmentation(0.1)
    a = aug(batch, make_generator(0, 5, "augment"))
    b = aug(batch, make_generator(0, 5, "augment"))
    c = aug(batch, make_generator(0, 6, "augment"))
    assert set(a) == set(batch)
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not torch.equal(a["target_pos"], c["target_pos"])
    assert all(torch.equal(batch[k], before[k]) for k in batch)  # input untouched
    zero = augment_translation(batch, make_generator(0, 5, "augment"), 0.0)
    assert all(torch.equal(zero[k], batch[k]) for k in batch)


def test_augmentation_moves_scene_points_and_targets_together(ds):
    batch = ds.get_batch([0, 2, 4, 6])
    out = augment_translation(batch, make_generator(1, 0, "augment"), (0.1, 0.1, 0.05), BOUNDS)
    shift = out["target_pos"] - batch["target_pos"]  # (B, 3)
    assert bool((shift[:, :2].abs() <= 0.1 + 1e-6).all()) and bool((shift[:, 2].abs() <= 0.05 + 1e-6).all())
    assert shift.abs().sum() > 0
    assert torch.allclose(out["gripper_pose"][:, :3] - batch["gripper_pose"][:, :3], shift, atol=1e-6)
    assert torch.equal(out["gripper_pose"][:, 3:], batch["gripper_pose"][:, 3:])
    for key in ("rgb", "target_quat", "target_open", "lang_emb", "task_index", "intrinsics"):
        assert torch.equal(out[key], batch[key]), key
    v = out["valid"]
    assert bool((v <= batch["valid"]).all())
    moved = (out["points"] - batch["points"]).permute(0, 2, 3, 1)  # (B, H, W, 3)
    for i in range(4):
        assert torch.allclose(moved[i][v[i, 0]], shift[i].expand(int(v[i].sum()), 3), atol=1e-5)
        # the camera moved with the scene: the kept depth back-projects onto the shifted points
        pts = depth_to_world(out["depth"][i, 0].numpy(), out["intrinsics"][i].double().numpy(),
                             out["extrinsics"][i].double().numpy())
        assert np.allclose(pts, out["points"][i].permute(1, 2, 0).numpy(), atol=1e-5)
    lo, hi = torch.tensor(BOUNDS[:3]), torch.tensor(BOUNDS[3:])
    assert bool(((out["target_pos"] >= lo) & (out["target_pos"] <= hi)).all())


def test_augmentation_invalidates_points_leaving_bounds_and_keeps_targets_inside():
    bounds = (0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    b = 64
    pts = torch.full((b, 3, 1, 2), 0.5)
    pts[:, 0, 0, 0], pts[:, 0, 0, 1] = 0.001, 0.999  # one point at each x face
    target = torch.tensor([0.99, 0.5, 2.0]).expand(b, 3).clone()  # z outside: that axis is not shifted
    batch = {"points": pts, "valid": torch.ones(b, 1, 1, 2, dtype=torch.bool), "depth": torch.ones(b, 1, 1, 2),
             "target_pos": target, "gripper_pose": torch.zeros(b, 7), "extrinsics": torch.eye(4).expand(b, 4, 4)}
    out = augment_translation(batch, make_generator(3, 0, "augment"), 0.3, bounds)
    u = torch.rand(b, 3, generator=make_generator(3, 0, "augment"))
    sx = -0.3 + u[:, 0] * (0.01 + 0.3)  # allowed x interval: [max(-0.3, 0 - 0.99), min(0.3, 1 - 0.99)]
    assert torch.allclose(out["target_pos"][:, 0] - 0.99, sx, atol=1e-6)
    assert bool((out["target_pos"][:, 0] <= 1.0).all())
    assert torch.equal(out["target_pos"][:, 2], target[:, 2])
    expect = torch.stack([0.001 + sx >= 0, 0.999 + sx <= 1], -1)  # (B, 2)
    assert torch.equal(out["valid"][:, 0, 0], expect)
    assert 0 < int(expect.sum()) < 2 * b  # some points left, some stayed
    assert torch.all(out["points"][:, :, 0][~expect[:, None].expand(-1, 3, -1)] == 0)
    assert torch.all(out["depth"][:, 0, 0][~expect] == 0)
    with pytest.raises(ValueError, match="max_shift"):
        augment_translation(batch, make_generator(3, 0, "augment"), (0.1, 0.1), bounds)


def test_batch_feeds_voxelize(ds):
    from hypertasr.models.voxelize import voxelize

    batch = ds.augmentation(0.05)(ds.get_batch([0, 6]), make_generator(0, 0, "augment"))
    grid = voxelize(batch["points"], batch["rgb"], batch["valid"], BOUNDS, 4)
    assert grid.shape == (2, 10, 4, 4, 4)
    assert torch.equal(grid[:, 6].flatten(1).sum(1) > 0, torch.tensor([True, True]))


# --------------------------------------------------------------------------- errors
def test_error_missing_task_folder(work):
    with pytest.raises(FileNotFoundError, match=r"task 'PushCube'.*keyposes/PushCube"):
        KeyposeDataset(work[0], ["PickCube", "PushCube"], work[1])


def test_error_missing_field(work):
    (work[0] / "StackCube" / "depth.npy").unlink()
    with pytest.raises(FileNotFoundError, match=r"task 'StackCube'.*StackCube/depth\.npy"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_missing_meta(work):
    (work[0] / "PickCube" / "meta.json").unlink()
    with pytest.raises(FileNotFoundError, match=r"task 'PickCube'.*meta\.json"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_field_length(work):
    np.save(work[0] / "PickCube" / "target_open.npy", np.zeros(4, dtype=np.float32))
    with pytest.raises(ValueError, match=r"task 'PickCube'.*target_open\.npy has shape \(4,\), expected \(5,\)"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_instruction_not_in_table(work):
    shutil.rmtree(work[1])
    write_language(work[1], [s for s in all_instructions() if s != "pick up the blue cube"])
    with pytest.raises(KeyError, match=r"task 'PickCube', episode 1: instruction 'pick up the blue cube'.*index\.json"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_episode_not_in_meta(work):
    np.save(work[0] / "StackCube" / "episode.npy", np.array([0, 3], dtype=np.int64))
    with pytest.raises(KeyError, match=r"task 'StackCube': samples of episode 3.*meta\.json"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_mixed_resolutions(work):
    shutil.rmtree(work[0] / "StackCube")
    write_task(work[0] / "StackCube", TASKS["StackCube"], seed=1, hw=4)
    with pytest.raises(ValueError, match=r"task 'StackCube': images are 4x4 but task 'PickCube' has 8x8"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_missing_language_table(work):
    (work[1] / "pooled.npy").unlink()
    with pytest.raises(FileNotFoundError, match=r"pooled\.npy is missing"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def test_error_bad_arguments(ds, folders):
    with pytest.raises(IndexError, match="sample index 7 out of range for 7"):
        ds.get_batch([0, 7])
    with pytest.raises(ValueError, match="scene_bounds"):
        KeyposeDataset(folders[0], list(TASKS), folders[1], scene_bounds=(0, 0, 0, 1, 1))
    with pytest.raises(TypeError, match="list of task names"):
        KeyposeDataset(folders[0], "PickCube", folders[1])


def test_error_non_unit_quaternion(work):
    pose = np.load(work[0] / "StackCube" / "target_pose.npy")
    pose[1, 3:] *= 2.0
    np.save(work[0] / "StackCube" / "target_pose.npy", pose)
    with pytest.raises(ValueError, match=r"task 'StackCube'.*target_pose\.npy sample 1 has a quaternion of norm 2"):
        KeyposeDataset(work[0], list(TASKS), work[1])


def _camera_coords(batch):
    """Each pixel's point in camera coordinates: what the camera sees, wherever the world is."""
    ext, pts = batch["extrinsics"], batch["points"]
    return torch.einsum("bij,bjhw->bihw", ext[:, :3, :3], pts) + ext[:, :3, 3, None, None]


def test_yaw_turns_the_scene_the_camera_and_the_poses_together(ds):
    from hypertasr.geometry import quat_multiply

    batch = ds.get_batch([0, 1, 6])
    out = augment_yaw(batch, make_generator(2, 0, "augment"), 30.0, BOUNDS)
    turned = ~torch.isclose(out["target_pos"], batch["target_pos"]).all(-1)
    assert turned.any()
    both = batch["valid"] & out["valid"]
    torch.testing.assert_close(_camera_coords(out)[both.expand(-1, 3, -1, -1)],
                               _camera_coords(batch)[both.expand(-1, 3, -1, -1)], atol=1e-5, rtol=0)
    # distances between the gripper, the target and the scene's points are kept
    d = lambda b: (b["target_pos"] - b["gripper_pose"][:, :3]).norm(dim=-1)  # noqa: E731
    torch.testing.assert_close(d(out), d(batch), atol=1e-5, rtol=0)
    # orientations turn by the same angle about z and stay canonical (w >= 0)
    assert (out["target_quat"][:, 0] >= 0).all() and (out["gripper_pose"][:, 3] >= 0).all()
    rel = lambda b: quat_multiply(b["gripper_pose"][:, 3:] * torch.tensor([1, -1, -1, -1]), b["target_quat"])  # noqa: E731
    torch.testing.assert_close(rel(out).abs(), rel(batch).abs(), atol=1e-5, rtol=0)
    assert torch.equal(augment_yaw(batch, make_generator(2, 0, "augment"), 30.0, BOUNDS)["points"], out["points"])
    for k in ("rgb", "lang_emb", "target_open", "progress"):
        assert torch.equal(out[k], batch[k])


def test_yaw_keeps_targets_inside_and_zero_is_identity(ds):
    batch = ds.get_batch([0, 1])
    same = augment_yaw(batch, make_generator(0, 0, "augment"), 0.0, BOUNDS)
    for k in ("points", "extrinsics", "gripper_pose", "target_pos", "target_quat"):
        torch.testing.assert_close(same[k], batch[k], atol=1e-6, rtol=0)
    lo = torch.minimum(batch["target_pos"][0], batch["gripper_pose"][0, :3]) - 1e-4
    hi = torch.maximum(batch["target_pos"][0], batch["gripper_pose"][0, :3]) + 1e-4
    tight = (*lo.tolist(), *hi.tolist())  # a box just around one sample's gripper and target
    out = augment_yaw(batch, make_generator(0, 0, "augment"), 90.0, tight)
    torch.testing.assert_close(out["target_pos"][0], batch["target_pos"][0])  # a turn would leave the box
    with pytest.raises(ValueError, match="max_yaw_deg"):
        augment_yaw(batch, make_generator(0, 0, "augment"), 200.0, BOUNDS)
