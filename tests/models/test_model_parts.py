"""Diffusion schedule and sampler, renderer geometry, attention, determinism."""

import numpy as np
import pytest
import torch

from hypertasr.models.builder import build_policy
from hypertasr.models.diffusion import NoiseSchedule, ddim_timesteps, make_betas
from hypertasr.models.layers import Attention
from hypertasr.models.pointcloud_policy import lift_points
from hypertasr.models.renderer import VolumeRenderer
from hypertasr.models.variants import get_variant


def test_schedules():
    for kind in ("scaled_linear", "cosine"):
        betas = make_betas(kind, 100)
        assert betas.shape == (100,) and (betas > 0).all() and (betas < 1).all()
        abar = NoiseSchedule(kind, 100).abar
        assert (abar[1:] < abar[:-1]).all() and abar[-1] < 0.01  # ends at (nearly) pure noise
    # scaled_linear at T = 1000 is diffusers' schedule exactly
    b1000 = make_betas("scaled_linear", 1000)
    assert torch.isclose(b1000[0], torch.tensor(1e-4, dtype=torch.float64))
    assert torch.isclose(b1000[-1], torch.tensor(0.02, dtype=torch.float64))
    with pytest.raises(ValueError, match="known"):
        make_betas("linear", 10)
    assert ddim_timesteps(100, 10) == [99, 89, 79, 69, 59, 49, 39, 29, 19, 9]
    assert ddim_timesteps(100, 1) == [99]


def test_ddim_with_the_true_noise_recovers_the_sample():
    sched = NoiseSchedule("cosine", 100)
    x0 = torch.rand(4, 9) * 2 - 1
    noise = torch.randn(4, 9)
    xt = sched.add_noise(x0, noise, torch.full((4,), 60))
    x_prev = sched.ddim_step(xt, noise, 60, 30)
    assert torch.allclose(x_prev, sched.add_noise(x0, noise, torch.full((4,), 30)), atol=1e-5)
    assert torch.allclose(sched.ddim_step(xt, noise, 60, -1), x0, atol=1e-5)


def test_ddim_from_the_true_sample_matches_the_noise_step():
    sched = NoiseSchedule("scaled_linear", 100)
    x0 = torch.rand(4, 9) * 2 - 1
    noise = torch.randn(4, 9)
    xt = sched.add_noise(x0, noise, torch.full((4,), 60))
    assert torch.allclose(sched.ddim_step_from_sample(xt, x0, 60, 30), sched.ddim_step(xt, noise, 60, 30),
                          atol=1e-5)
    assert torch.allclose(sched.ddim_step_from_sample(xt, x0, 60, -1), x0, atol=1e-6)


@pytest.mark.parametrize("prediction", ["epsilon", "sample"])
def test_pointcloud_prediction_types_train_and_sample(prediction, tiny_cfg, tiny_backbone, tiny_batch):
    import dataclasses

    cfg = dataclasses.replace(tiny_cfg, diffusion_prediction=prediction)
    torch.manual_seed(0)
    policy = build_policy(get_variant("3dda"), cfg, backbone=tiny_backbone)
    losses = policy.compute_loss(tiny_batch)
    assert torch.isfinite(losses["total"])
    losses["total"].backward()
    out = policy.predict(tiny_batch)
    assert out["position"].shape == (2, 3) and out["quat"].shape == (2, 4)
    lo, hi = torch.tensor(cfg.scene_bounds[:3]), torch.tensor(cfg.scene_bounds[3:])
    assert ((out["position"] >= lo) & (out["position"] <= hi)).all()


def test_unknown_prediction_type_names_the_field(tiny_cfg):
    import dataclasses

    from hypertasr.config import ParamsError

    with pytest.raises(ParamsError, match="model.diffusion_prediction"):
        dataclasses.replace(tiny_cfg, diffusion_prediction="v").validate("model")


def test_renderer_rays_cross_the_box_through_the_surface(tiny_cfg, tiny_batch):
    r = VolumeRenderer(4, 3, tiny_cfg.scene_bounds, n_rays=32, n_samples=4)
    torch.manual_seed(0)
    pix = r._pick_pixels(tiny_batch["valid"])
    assert tiny_batch["valid"].flatten(1).gather(1, pix).all()  # valid pixels only
    origin, d, t0, t1 = r.rays(tiny_batch, pix)
    depth = tiny_batch["depth"].flatten(1).gather(1, pix)
    assert ((t0 <= depth + 1e-4) & (depth <= t1 + 1e-4)).all()
    surface = origin + depth[..., None] * d  # the pixel's point, from the ray
    pts = tiny_batch["points"].flatten(2).transpose(1, 2)
    expect = pts.gather(1, pix[..., None].expand(-1, -1, 3))
    assert torch.allclose(surface, expect, atol=1e-4)


def test_lift_points_averages_valid_points_only():
    pts = torch.arange(16.0).reshape(1, 1, 4, 4).expand(1, 3, 4, 4)
    valid = torch.ones(1, 1, 4, 4, dtype=torch.bool)
    valid[0, 0, 0, 0] = False  # drop the value 0 from the first 2x2 cell {0, 1, 4, 5}
    valid[0, 0, 2:, 2:] = False  # the last cell has no valid point
    xyz, ok = lift_points(pts, valid, (2, 2))
    assert torch.allclose(xyz[0, 0], torch.full((3,), 10 / 3))
    assert ok.tolist() == [[True, True, True, False]]


def test_rotary_attention_is_translation_invariant():
    torch.manual_seed(0)
    attn = Attention(12, 2)
    q, kv = torch.randn(1, 3, 12), torch.randn(1, 5, 12)
    qp, kp = torch.rand(1, 3, 3), torch.rand(1, 5, 3)
    shift = torch.tensor([0.3, -0.2, 0.5])
    a = attn(q, kv, None, qp, kp)
    b = attn(q, kv, None, qp + shift, kp + shift)
    assert torch.allclose(a, b, atol=1e-5)
    assert not torch.allclose(a, attn(q, kv, None, qp, kp + shift), atol=1e-3)


@pytest.mark.parametrize("name", ["gnfactor_hypertasr_distill", "3dda_hypertasr_theta_omega",
                                  "3dda_transformer"])
def test_training_uses_only_deterministic_ops(name, tiny_cfg, tiny_backbone, tiny_batch):
    torch.use_deterministic_algorithms(True)
    try:
        torch.manual_seed(0)
        policy = build_policy(get_variant(name), tiny_cfg, tiny_backbone)
        policy.compute_loss(tiny_batch)["total"].backward()
        policy.predict(tiny_batch)
    finally:
        torch.use_deterministic_algorithms(False)


def test_proprio_is_continuous_where_the_quaternion_flips_sign():
    """Top-down grasps have w close to 0: a tilt of a fraction of a degree flips the canonical
    (w >= 0) quaternion's sign; the proprio input (rotation matrix columns) does not jump."""
    from hypertasr.models.policy import PROPRIO_DIM, proprio

    tilt = 0.005  # radians, either side of w = 0
    q = torch.tensor([[np.sin(tilt), 1.0, 0.0, 0.0], [-np.sin(tilt), 1.0, 0.0, 0.0]], dtype=torch.float32)
    q = q / q.norm(dim=-1, keepdim=True)
    canonical = torch.where(q[:, :1] < 0, -q, q)
    assert (canonical[0] - canonical[1]).abs().max() > 1.9  # the raw input jumps
    batch = {"gripper_pose": torch.cat([torch.zeros(2, 3), canonical], dim=-1), "gripper_open": torch.ones(2, 1)}
    p = proprio(batch)
    assert p.shape == (2, PROPRIO_DIM) and (p[0] - p[1]).abs().max() < 0.03


def test_voxel_positions_have_sub_voxel_precision(tiny_cfg, tiny_backbone, tiny_batch):
    """Decoding the argmax voxel alone (decode_radius 0), the position is the voxel centre plus
    the offset head's value there, and the offset loss compares that head with where the target
    lies inside its voxel."""
    from hypertasr.models.voxelize import unflatten_voxel_index, voxel_to_world, world_to_voxel

    torch.manual_seed(0)
    policy = build_policy(get_variant("gnfactor"), tiny_cfg, tiny_backbone).eval()
    policy.decode_radius = 0
    with torch.no_grad():
        policy.offset.weight.zero_()
        policy.offset.bias.copy_(torch.tensor([0.0, 10.0, -10.0]))  # tanh -> 0, +1, -1: offsets 0, +0.5, -0.5
    out = policy.predict(tiny_batch)
    voxel = (torch.tensor(tiny_cfg.scene_bounds[3:]) - torch.tensor(tiny_cfg.scene_bounds[:3])) / tiny_cfg.voxel_size
    with torch.no_grad():
        flat = policy._heads(tiny_batch, policy.representation(tiny_batch))["translation"].argmax(-1)
    centre = voxel_to_world(unflatten_voxel_index(flat, tiny_cfg.voxel_size), tiny_cfg.scene_bounds,
                            tiny_cfg.voxel_size)
    expect = (torch.tensor([0.0, 0.5, -0.5]) * voxel).expand_as(centre)
    torch.testing.assert_close(out["position"] - centre, expect, atol=1e-4, rtol=0)
    losses = policy.compute_loss(tiny_batch)
    target = tiny_batch["target_pos"]
    idx = world_to_voxel(target, tiny_cfg.scene_bounds, tiny_cfg.voxel_size)
    true = ((target - voxel_to_world(idx, tiny_cfg.scene_bounds, tiny_cfg.voxel_size)) / voxel).clamp(-0.5, 0.5)
    expect = (torch.tensor([0.0, 0.5, -0.5]) - true).abs().mean()
    torch.testing.assert_close(losses["offset"], expect, atol=1e-4, rtol=0)


def test_point_cloud_positions_are_relative_to_the_gripper(tiny_cfg, tiny_backbone, tiny_batch):
    """The action position is the target's offset from the gripper; the world position comes back
    exactly, and the absolute frame (3DDA's) is still there for ablations."""
    import dataclasses

    torch.manual_seed(0)
    rel = build_policy(get_variant("3dda"), tiny_cfg, tiny_backbone)
    grip, target = tiny_batch["gripper_pose"][:, :3], tiny_batch["target_pos"]
    a = rel._action_pos(target, grip)
    torch.testing.assert_close(rel._world_pos(a, grip), target, atol=1e-6, rtol=0)
    moved = rel._action_pos(target + 0.05, grip + 0.05)
    torch.testing.assert_close(moved, a, atol=1e-6, rtol=0)  # the same offset wherever it happens
    torch.manual_seed(0)
    absolute = build_policy(get_variant("3dda"), dataclasses.replace(tiny_cfg, pc_position="absolute"), tiny_backbone)
    assert not torch.allclose(absolute._action_pos(target + 0.05, grip + 0.05), absolute._action_pos(target, grip))


def _pointer_policy(tiny_cfg, tiny_backbone, position="pointer"):
    import dataclasses

    cfg = dataclasses.replace(tiny_cfg, pc_position=position, diffusion_prediction="sample")
    torch.manual_seed(0)
    return build_policy(get_variant("3dda"), cfg, backbone=tiny_backbone)


def test_pointer_position_is_a_choice_among_the_scene_points(tiny_cfg, tiny_backbone, tiny_batch):
    """With its offset zeroed, the pointer's clean position is a weighted mean of the context tokens'
    positions: inside their bounding box, wherever the noisy action put the query."""
    policy = _pointer_policy(tiny_cfg, tiny_backbone)
    with torch.no_grad():
        last = policy.pos_head[-1]
        last.weight.zero_()
        last.bias.zero_()
    c = policy._context(tiny_batch)
    far = torch.full((2, 9), 5.0)  # a noisy action far outside the workspace
    out, logits = policy._denoise(far, torch.full((2,), 99), c)
    world = policy._world_pos(out[:, :3], c["grip_pos"][:, 0])
    lo = c["pos"].masked_fill(~c["mask"][..., None], float("inf")).amin(1)
    hi = c["pos"].masked_fill(~c["mask"][..., None], float("-inf")).amax(1)
    assert ((world >= lo - 1e-5) & (world <= hi + 1e-5)).all()
    assert logits.shape == c["mask"].shape and torch.isinf(logits[~c["mask"]]).all()


def test_pointer_loss_aims_at_the_token_nearest_the_target(tiny_cfg, tiny_backbone, tiny_batch):
    policy = _pointer_policy(tiny_cfg, tiny_backbone)
    c = policy._context(tiny_batch)
    target = tiny_batch["target_pos"]
    d = (c["pos"] - target[:, None]).norm(dim=-1).masked_fill(~c["mask"], float("inf"))
    nearest, farthest = d.argmin(-1), d.masked_fill(~c["mask"], -1.0).argmax(-1)
    one_hot = torch.full_like(d, -30.0).masked_fill(~c["mask"], float("-inf"))
    at_nearest = one_hot.scatter(1, nearest[:, None], 30.0)
    at_farthest = one_hot.scatter(1, farthest[:, None], 30.0)
    assert policy._pointer_loss(at_nearest, c, target) < policy._pointer_loss(at_farthest, c, target)
    losses = policy.compute_loss(tiny_batch)
    assert set(losses) >= {"pointer", "position", "total"} and torch.isfinite(losses["total"])
    losses["total"].backward()
    assert policy.point_query.weight.grad.abs().sum() > 0
    out = policy.predict(tiny_batch)
    lo, hi = torch.tensor(tiny_cfg.scene_bounds[:3]), torch.tensor(tiny_cfg.scene_bounds[3:])
    assert ((out["position"] >= lo) & (out["position"] <= hi)).all()


def test_pointer_vertical_weight_aims_a_raised_target_at_the_surface_under_it():
    """A target 10 cm above token A, and token B 6 cm to its side at its height: the plain 3D aim
    prefers B; at weight 0.25 the height counts less, and the aim prefers A, under the target."""
    import types

    from hypertasr.models.pointcloud_policy import PointCloudPolicy

    c = {"cand_pos": torch.tensor([[[0.0, 0.0, 0.0], [0.06, 0.0, 0.1], [0.5, 0.5, 0.5]]]),
         "cand_mask": torch.tensor([[True, True, True]])}
    target = torch.tensor([[0.0, 0.0, 0.1]])
    at_a, at_b = torch.tensor([[8.0, 0.0, 0.0]]), torch.tensor([[0.0, 8.0, 0.0]])
    loss = {}
    for weight in (1.0, 0.25):
        fake = types.SimpleNamespace(cfg=types.SimpleNamespace(pointer_sigma=0.02, pointer_vertical_weight=weight))
        loss[weight] = [PointCloudPolicy._pointer_loss(fake, lg, c, target).item() for lg in (at_a, at_b)]
    assert loss[1.0][1] < loss[1.0][0]
    assert loss[0.25][0] < loss[0.25][1]


def test_pointer_radius_anchors_on_one_cluster_not_between_two():
    """Two clusters of tokens, 0.3 m apart, with the scores split almost evenly: the soft anchor
    lands between them, the radius-limited one on the top-scoring cluster."""
    import types

    from hypertasr.models.pointcloud_policy import PointCloudPolicy

    pos = torch.tensor([[[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.3, 0.0, 0.0], [0.31, 0.0, 0.0], [9.0, 9.0, 9.0]]])
    c = {"cand_pos": pos, "cand_mask": torch.tensor([[True, True, True, True, False]])}
    logits = torch.tensor([[1.0, 1.0, 1.1, 1.0, float("-inf")]])
    anchor = {}
    for radius in (0.0, 0.05):
        fake = types.SimpleNamespace(cfg=types.SimpleNamespace(pointer_radius=radius))
        w = PointCloudPolicy._anchor_weights(fake, logits, c)
        assert torch.allclose(w.sum(-1), torch.ones(1)) and w[0, 4] == 0
        anchor[radius] = (w[..., None] * pos).sum(1)[0, 0].item()
    assert 0.1 < anchor[0.0] < 0.2
    assert 0.3 <= anchor[0.05] <= 0.31


def test_pointer_needs_the_sample_prediction(tiny_cfg):
    import dataclasses

    from hypertasr.config import ParamsError

    with pytest.raises(ParamsError, match="model.pc_position"):
        dataclasses.replace(tiny_cfg, pc_position="pointer", diffusion_prediction="epsilon").validate("model")


def test_ghost_grid_covers_the_workspace():
    from hypertasr.models.ghost import ghost_grid

    bounds = (-0.4, -0.3, 0.0, 0.2, 0.3, 0.6)
    g = ghost_grid(bounds, 4)
    assert g.shape == (64, 3)
    lo, hi = torch.tensor(bounds[:3]), torch.tensor(bounds[3:])
    assert torch.allclose(g.amin(0), lo + 0.075) and torch.allclose(g.amax(0), hi - 0.075)
    # every point of the workspace is within half a cell's diagonal of a ghost point
    p = lo + torch.rand(500, 3, generator=torch.Generator().manual_seed(0)) * (hi - lo)
    assert torch.cdist(p, g).amin(-1).max() <= (0.15 * 3 ** 0.5 / 2) + 1e-6


def test_ghost_points_give_a_target_in_the_air_a_candidate_near_it(tiny_cfg, tiny_backbone, tiny_batch):
    """A target far above every scene token: with "ghost", a candidate lies within half a grid
    cell of it, and the pointer's loss, logits, gradients and prediction cover the ghost points."""
    from hypertasr.models.ghost import GHOST_PER_AXIS

    policy = _pointer_policy(tiny_cfg, tiny_backbone, "ghost")
    c = policy._context(tiny_batch)
    n_scene, n_ghost = c["pos"].shape[1], GHOST_PER_AXIS ** 3
    assert c["cand_pos"].shape[1] == n_scene + n_ghost and c["cand_mask"][:, n_scene:].all()
    lo, hi = torch.tensor(tiny_cfg.scene_bounds[:3]), torch.tensor(tiny_cfg.scene_bounds[3:])
    target = torch.stack([(lo + hi) / 2 * torch.tensor([1.0, 1.0, 0.0]) + hi * torch.tensor([0.0, 0.0, 0.9])] * 2)
    cell = ((hi - lo) / GHOST_PER_AXIS).norm() / 2
    assert (torch.cdist(target[:, None], c["cand_pos"])[:, 0].amin(-1) <= cell + 1e-6).all()
    out, logits = policy._denoise(torch.zeros(2, 9), torch.full((2,), 99), c)
    assert logits.shape == c["cand_mask"].shape and torch.isfinite(logits[:, n_scene:]).all()
    losses = policy.compute_loss(tiny_batch)
    losses["total"].backward()
    assert policy.ghost_query.grad.abs().sum() > 0
    pred = policy.predict(tiny_batch)
    assert ((pred["position"] >= lo) & (pred["position"] <= hi)).all()


def test_ghost_leaves_the_pointer_weights_unchanged(tiny_cfg, tiny_backbone):
    """The ghost modules are created after the others: the shared parameters' initial values are
    the pointer's, so adding the choice changed no existing run."""
    pointer = _pointer_policy(tiny_cfg, tiny_backbone, "pointer").state_dict()
    ghost = _pointer_policy(tiny_cfg, tiny_backbone, "ghost").state_dict()
    assert set(ghost) - set(pointer) and all(torch.equal(pointer[k], ghost[k]) for k in pointer)


def test_local_soft_argmax_weighs_the_window_around_the_argmax_only():
    from hypertasr.models.voxel_policy import local_soft_argmax
    from hypertasr.models.voxelize import flat_voxel_index

    v = 6
    pos = torch.randn(2, v ** 3, 3)
    heat = torch.full((2, v ** 3), -30.0)
    a, b, far = (torch.tensor(i) for i in ([2, 2, 2], [2, 3, 2], [5, 5, 5]))
    heat[:, flat_voxel_index(a, v)] = 5.0
    heat[:, flat_voxel_index(b, v)] = 5.0 - np.log(3.0)  # a third of a's weight
    heat[:, flat_voxel_index(far, v)] = 4.9  # outside the window: no weight
    fa, fb = flat_voxel_index(a, v), flat_voxel_index(b, v)
    got = local_soft_argmax(heat, pos, v, radius=1)
    torch.testing.assert_close(got, 0.75 * pos[:, fa] + 0.25 * pos[:, fb], atol=1e-5, rtol=0)
    torch.testing.assert_close(local_soft_argmax(heat, pos, v, radius=0), pos[:, fa])
    # at the grid's corner the window is cut, not wrapped
    corner = torch.full((1, v ** 3), -30.0)
    corner[0, 0] = 5.0
    out = local_soft_argmax(corner, pos[:1], v, radius=2)
    assert torch.isfinite(out).all()
    torch.testing.assert_close(out, pos[:1, 0], atol=1e-5, rtol=0)


def test_voxel_policy_rejects_a_negative_decode_radius():
    from hypertasr.config.model import ModelConfig
    from hypertasr.models.voxel_policy import VoxelPolicy

    with pytest.raises(ValueError, match="decode_radius"):
        VoxelPolicy(ModelConfig(), torch.nn.Identity(), decode_radius=-1)


def _coarse_to_fine_policy(tiny_cfg, tiny_backbone, position="pointer"):
    import dataclasses

    cfg = dataclasses.replace(tiny_cfg, pc_position=position, diffusion_prediction="sample", pc_token_pool=2)
    torch.manual_seed(0)
    return build_policy(get_variant("3dda"), cfg, backbone=tiny_backbone)


def test_coarse_to_fine_attends_over_pooled_tokens_and_points_among_the_fine_ones(tiny_cfg, tiny_backbone,
                                                                                   tiny_batch):
    """pc_token_pool 2: the scene layers see a quarter of the feature pixels (and the gripper), the
    pointer chooses among every feature pixel, each at its own lifted point, and training reaches
    the fine candidates' features."""
    from hypertasr.models.pointcloud_policy import lift_points

    policy = _coarse_to_fine_policy(tiny_cfg, tiny_backbone)
    c = policy._context(tiny_batch)
    h = tiny_cfg.image_size // tiny_backbone.stride
    assert c["ctx"].shape[1] == (h // 2) ** 2 + 1 and c["cand"].shape[1] == h * h + 1
    xyz, _ = lift_points(tiny_batch["points"], tiny_batch["valid"], (h, h))
    assert torch.equal(c["cand_pos"][:, :-1], xyz) and torch.equal(c["cand_pos"][:, -1], c["pos"][:, -1])
    out, logits = policy._denoise(torch.zeros(2, 9), torch.full((2,), 99), c)
    assert logits.shape == c["cand_mask"].shape and out.shape == (2, 9)
    losses = policy.compute_loss(tiny_batch)
    assert torch.isfinite(losses["total"])
    losses["total"].backward()
    assert policy.point_key.weight.grad.abs().sum() > 0
    assert all(p.grad is not None for p in policy.refine_block.parameters())
    pred = policy.predict(tiny_batch)
    lo, hi = torch.tensor(tiny_cfg.scene_bounds[:3]), torch.tensor(tiny_cfg.scene_bounds[3:])
    assert ((pred["position"] >= lo) & (pred["position"] <= hi)).all()


def test_coarse_to_fine_reads_the_rotation_at_the_anchor(tiny_cfg, tiny_backbone, tiny_batch):
    """With pooling the rotation comes from the refine query at the anchor: changing the features of
    the fine candidates alone (the coarse scene unchanged) changes the predicted rotation."""
    policy = _coarse_to_fine_policy(tiny_cfg, tiny_backbone)
    c = policy._context(tiny_batch)
    x, t = torch.zeros(2, 9), torch.full((2,), 50)
    out, _ = policy._denoise(x, t, c)
    moved = {**c, "cand": c["cand"] + torch.randn_like(c["cand"])}
    out2, _ = policy._denoise(x, t, moved)
    assert not torch.allclose(out[:, 3:], out2[:, 3:])


def test_coarse_to_fine_leaves_the_pointer_weights_unchanged(tiny_cfg, tiny_backbone):
    """Pooling adds no parameter: the same initial weights as the plain pointer."""
    pointer = _pointer_policy(tiny_cfg, tiny_backbone, "pointer").state_dict()
    pooled = _coarse_to_fine_policy(tiny_cfg, tiny_backbone).state_dict()
    assert set(pooled) == set(pointer) and all(torch.equal(pointer[k], pooled[k]) for k in pointer)


def test_coarse_to_fine_with_ghost_points_keeps_the_fine_candidates(tiny_cfg, tiny_backbone, tiny_batch):
    from hypertasr.models.ghost import GHOST_PER_AXIS

    policy = _coarse_to_fine_policy(tiny_cfg, tiny_backbone, "ghost")
    c = policy._context(tiny_batch)
    h = tiny_cfg.image_size // tiny_backbone.stride
    assert c["cand"].shape[1] == h * h + 1 + GHOST_PER_AXIS ** 3


def test_coarse_to_fine_needs_a_pointer(tiny_cfg):
    import dataclasses

    from hypertasr.config import ParamsError

    with pytest.raises(ParamsError, match="model.pc_token_pool"):
        dataclasses.replace(tiny_cfg, pc_position="relative", pc_token_pool=2).validate("model")
