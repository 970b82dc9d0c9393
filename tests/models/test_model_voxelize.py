import torch

from hypertasr.models.voxelize import (
    flat_voxel_index,
    trilinear_voxel_target,
    unflatten_voxel_index,
    voxel_to_world,
    voxelize,
    world_to_voxel,
)

BOUNDS = (0.0, 0.0, 0.0, 1.0, 1.0, 1.0)


def test_voxelize_by_hand():
    # V = 2: voxels of 0.5 m.  Sample 0 has 6 points, sample 1 one point.
    pts0 = [[0.1, 0.1, 0.1], [0.2, 0.3, 0.4], [0.9, 0.1, 0.6], [1.0, 1.0, 1.0],
            [1.5, 0.0, 0.0], [0.1, 0.1, 0.1]]
    rgb0 = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [1, 1, 1], [9, 9, 9]]
    ok0 = [True, True, True, True, True, False]  # point 4 is outside, point 5 invalid
    pts1 = [[0.7, 0.2, 0.3]] + [[0.0, 0.0, 0.0]] * 5
    rgb1 = [[0.5, 0.5, 0.5]] + [[0, 0, 0]] * 5
    ok1 = [True] + [False] * 5
    points = torch.tensor([pts0, pts1]).transpose(1, 2)  # (2, 3, 6)
    rgb = torch.tensor([rgb0, rgb1], dtype=torch.float32).transpose(1, 2)
    valid = torch.tensor([ok0, ok1])[:, None]
    g = voxelize(points, rgb, valid, BOUNDS, 2)
    assert g.shape == (2, 10, 2, 2, 2)
    # channels innermost in memory (channels_last_3d), for oneDNN's fast 3D convs
    assert g.is_contiguous(memory_format=torch.channels_last_3d)
    # voxel (0,0,0) of sample 0: points 0 and 1
    assert torch.allclose(g[0, :7, 0, 0, 0], torch.tensor([0.5, 0.5, 0.0, 0.15, 0.2, 0.25, 1.0]))
    # voxel (1,0,1): point 2; voxel (1,1,1): point 3 on the upper bound
    assert torch.allclose(g[0, :7, 1, 0, 1], torch.tensor([0.0, 0.0, 1.0, 0.9, 0.1, 0.6, 1.0]))
    assert torch.allclose(g[0, :7, 1, 1, 1], torch.tensor([1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]))
    assert g[0, 6].sum() == 3  # three occupied voxels; the outside and invalid points are gone
    # sample 1: one point in voxel (1,0,0); nothing leaks across the batch
    assert torch.allclose(g[1, :7, 1, 0, 0], torch.tensor([0.5, 0.5, 0.5, 0.7, 0.2, 0.3, 1.0]))
    assert g[1, 6].sum() == 1
    # empty voxels are zero in the feature channels
    assert g[0, :7, 0, 1, 0].abs().sum() == 0
    # index channels: i / (V - 1) everywhere
    assert torch.equal(g[1, 7:, 1, 0, 1], torch.tensor([1.0, 0.0, 1.0]))


def test_voxelize_image_layout_and_gradient():
    torch.manual_seed(0)
    pts = torch.rand(1, 3, 4, 5)
    rgb = torch.rand(1, 3, 4, 5, requires_grad=True)
    valid = torch.ones(1, 1, 4, 5, dtype=torch.bool)
    g = voxelize(pts, rgb, valid, BOUNDS, 4)
    assert g[0, 6].sum() <= 20 and g[0, 6].sum() > 0
    g[:, :3].sum().backward()  # RGB means are differentiable (saliency maps need it)
    assert rgb.grad is not None and rgb.grad.abs().sum() > 0


def test_index_helpers():
    pos = torch.tensor([[0.0, 0.49, 0.51], [0.999, 1.0, 1.2], [-0.1, 0.25, 0.75]])
    idx = world_to_voxel(pos, BOUNDS, 2)
    assert idx.tolist() == [[0, 0, 1], [1, 1, 1], [0, 0, 1]]  # clamped into the grid
    assert torch.allclose(voxel_to_world(idx, BOUNDS, 2)[0], torch.tensor([0.25, 0.25, 0.75]))
    centres = voxel_to_world(world_to_voxel(torch.rand(50, 3), BOUNDS, 8), BOUNDS, 8)
    flat = flat_voxel_index(world_to_voxel(centres, BOUNDS, 8), 8)
    assert torch.equal(unflatten_voxel_index(flat, 8), world_to_voxel(centres, BOUNDS, 8))
    p = torch.rand(50, 3)
    assert (voxel_to_world(world_to_voxel(p, BOUNDS, 8), BOUNDS, 8) - p).abs().max() <= 1 / 16


def test_trilinear_target_by_hand():
    # V = 4 over the unit cube: voxel centres at 0.125, 0.375, 0.625, 0.875 per axis
    pos = torch.tensor([[0.25, 0.375, 0.5], [0.05, 0.99, 0.625]])
    t = trilinear_voxel_target(pos, BOUNDS, 4)
    assert t.shape == (2, 64) and torch.allclose(t.sum(1), torch.ones(2))
    w0 = {tuple(unflatten_voxel_index(i, 4).tolist()): round(float(t[0, i]), 6)
          for i in t[0].nonzero()[:, 0]}
    # x halfway between centres 0 and 1, y on centre 1, z halfway between 1 and 2
    assert w0 == {(0, 1, 1): 0.25, (0, 1, 2): 0.25, (1, 1, 1): 0.25, (1, 1, 2): 0.25}
    # beyond the outermost centres (x below 0.125, y above 0.875) the weight stays on the last voxel
    w1 = {tuple(unflatten_voxel_index(i, 4).tolist()): round(float(t[1, i]), 6)
          for i in t[1].nonzero()[:, 0]}
    assert w1 == {(0, 3, 2): 1.0}


def test_trilinear_target_mean_is_the_position():
    g = torch.Generator().manual_seed(0)
    bounds = (-0.4, -0.3, 0.0, 0.2, 0.3, 0.6)
    pos = torch.rand(200, 3, generator=g) * 0.5 + torch.tensor([-0.35, -0.25, 0.05])
    t = trilinear_voxel_target(pos, bounds, 8)
    centres = voxel_to_world(unflatten_voxel_index(torch.arange(8 ** 3), 8), bounds, 8)
    assert torch.allclose(t @ centres, pos, atol=1e-6)
    assert int((t > 0).sum(1).max()) <= 8 and bool((t >= 0).all())
