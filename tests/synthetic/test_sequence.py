import pytest
import torch

from depthnormal import depth_to_normal, inverse_warp, pixel_rays
from depthnormal.geometry import back_project
from depthnormal.synthetic import default_intrinsics, planar_interior, relative_pose, render_sequence

H, W = 64, 208
FAMILIES = ("street", "room")


def angle_deg(a, b):
    cross = torch.linalg.cross(a, b, dim=1).norm(dim=1)
    return torch.rad2deg(torch.atan2(cross, (a * b).sum(1)))


def test_shapes_dtypes_and_value_ranges(float32_sequences):
    for seq in float32_sequences.values():
        assert seq.images.shape == (3, 3, H, W)
        assert seq.images.dtype == torch.float32
        assert seq.depth.shape == (3, 1, H, W)
        assert seq.normals.shape == (3, 3, H, W)
        assert seq.labels.dtype == torch.int64
        assert seq.planar.dtype == torch.bool
        assert seq.world_to_camera.shape == (3, 4, 4)
        assert seq.intrinsics.shape == (3, 3)
        assert seq.images.min().item() >= 0.0
        assert seq.images.max().item() <= 1.0
        assert bool(torch.isfinite(seq.depth).all())
        assert bool((seq.depth > 0).all())
        assert torch.allclose(seq.normals.norm(dim=1), torch.ones(3, H, W), atol=1e-5)
        rays = pixel_rays(seq.intrinsics, H, W)
        assert bool(((seq.normals * rays).sum(1) < 0).all()), "normals must face the camera"


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_depth_to_normal_of_gt_depth_equals_gt_normals_on_planar_interiors(dtype, request):
    sequences = request.getfixturevalue(f"{dtype}_sequences")
    worst, covered = 0.0, []
    for seq in sequences.values():
        interior = planar_interior(seq.labels, seq.planar)[:, 0]
        normals = depth_to_normal(seq.depth, seq.intrinsics)
        worst = max(worst, angle_deg(normals, seq.normals)[interior].max().item())
        covered.append(interior.double().mean().item())
    # float64: exact up to rounding (measured ~1e-12 deg). float32: the depth itself is
    # rounded to 2^-24 relative (measured ~1e-3 deg).
    assert worst < (1e-6 if dtype == "float64" else 0.05), worst
    assert min(covered) > 0.4  # most of each image is planar interior


def target_points_in_source(depth, pose, K):
    points = back_project(depth, K)
    return (torch.einsum("bij,bjhw->bihw", pose[:, :3, :3], points) + pose[:, :3, 3, None, None])[:, 2:3]


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_warping_neighbors_with_gt_depth_and_pose_reproduces_the_target(dtype, request):
    sequences = request.getfixturevalue(f"{dtype}_sequences")
    for (family, seed), seq in sequences.items():
        errors, same_surface = [], []
        t = 1
        for s in (0, 2):
            pose = seq.relative_pose(t, s)[None]
            depth, K = seq.depth[t : t + 1], seq.intrinsics
            warped, valid = inverse_warp(seq.images[s : s + 1], depth, pose, K)
            # Occlusion: the source depth sampled at the projection must be the point's own z there.
            source_depth, _ = inverse_warp(seq.depth[s : s + 1], depth, pose, K)
            z = target_points_in_source(depth, pose, K)
            visible = valid & ((source_depth - z).abs() < 0.01 * z)
            # Stricter: all four bilinear taps on the target's own surface.
            labels, _ = inverse_warp(
                seq.labels[s : s + 1].double(), depth.double(), pose.double(), K.double()
            )
            same = visible & ((labels - seq.labels[t : t + 1].double()).abs() < 1e-6)
            error = (warped - seq.images[t : t + 1]).abs().mean(1, keepdim=True)
            assert visible.double().mean().item() > 0.6
            errors.append(error[visible])
            same_surface.append(error[same])
        e, e_same = torch.cat(errors).double(), torch.cat(same_surface).double()
        message = f"{family} {seed}: mean {e.mean():.4f} p99 {e.quantile(0.99):.4f}"
        assert e.mean().item() < 0.01, message
        assert e.quantile(0.99).item() < 0.15, message
        assert e_same.mean().item() < 0.006, message
        assert e_same.quantile(0.99).item() < 0.08, message


def test_same_seed_identical_different_seeds_differ():
    a = render_sequence("street", 5, 2, 32, 104)
    b = render_sequence("street", 5, 2, 32, 104)
    for name in ("images", "depth", "normals", "labels", "planar", "world_to_camera", "intrinsics"):
        assert torch.equal(getattr(a, name), getattr(b, name)), name
    for family in FAMILIES:
        x = render_sequence(family, 5, 2, 32, 104)
        y = render_sequence(family, 6, 2, 32, 104)
        assert (x.images - y.images).abs().mean().item() > 0.03
        assert (x.depth - y.depth).abs().div(x.depth).mean().item() > 0.05


def test_threads_do_not_change_the_result():
    serial = render_sequence("street", 2, 4, 32, 104, workers=1)
    threaded = render_sequence("street", 2, 4, 32, 104, workers=3)
    for name in ("images", "depth", "normals", "labels"):
        assert torch.equal(getattr(serial, name), getattr(threaded, name)), name
    with pytest.raises(ValueError, match="workers"):
        render_sequence("street", 2, 1, 8, 8, workers=0)


def test_rendering_uses_no_global_random_state():
    torch.manual_seed(123)
    state = torch.get_rng_state()
    a = render_sequence("room", 3, 2, 16, 52)
    assert torch.equal(torch.get_rng_state(), state)
    torch.manual_seed(999)
    b = render_sequence("room", 3, 2, 16, 52)
    assert torch.equal(a.images, b.images)


def test_shorter_sequences_are_prefixes():
    for family in FAMILIES:
        short = render_sequence(family, 4, 2, 16, 52)
        long = render_sequence(family, 4, 5, 16, 52)
        assert torch.equal(short.images, long.images[:2])
        assert torch.equal(short.world_to_camera, long.world_to_camera[:2])


def test_default_intrinsics_are_kitti_camera_2_rescaled():
    K = default_intrinsics(128, 416)
    assert K[0, 0].item() == pytest.approx(721.5377 * 416 / 1242)
    assert K[1, 1].item() == pytest.approx(721.5377 * 128 / 375)
    assert K[0, 2].item() == pytest.approx((609.5593 + 0.5) * 416 / 1242 - 0.5)
    assert K[1, 2].item() == pytest.approx((172.854 + 0.5) * 128 / 375 - 0.5)
    assert torch.equal(
        render_sequence("room", 0, 1, 8, 26).intrinsics, default_intrinsics(8, 26, torch.float32)
    )
    custom = torch.tensor([[20.0, 0.0, 12.5], [0.0, 20.0, 4.0], [0.0, 0.0, 1.0]])
    seq = render_sequence("room", 0, 1, 8, 26, intrinsics=custom)
    assert torch.equal(seq.intrinsics, custom)


def test_relative_pose_maps_target_points_into_the_source_camera(float64_sequences):
    seq = float64_sequences[("street", 0)]
    world_point = torch.tensor([2.0, 0.5, 12.0, 1.0], dtype=torch.float64)
    in_target = seq.world_to_camera[1] @ world_point
    in_source = seq.world_to_camera[2] @ world_point
    assert torch.allclose(seq.relative_pose(1, 2) @ in_target, in_source)
    batch = relative_pose(seq.world_to_camera, torch.tensor([1, 1]), torch.tensor([0, 2]))
    assert torch.allclose(batch[1], seq.relative_pose(1, 2))
    with pytest.raises(ValueError, match="world_to_camera"):
        relative_pose(torch.eye(4), 0, 1)


def test_textures_have_low_texture_and_high_contrast_regions(float32_sequences):
    for (family, seed), seq in float32_sequences.items():
        image = seq.images[0]
        interior = planar_interior(seq.labels[:1], seq.planar[:1])[0, 0, 1:-1, 1:-1]
        gx = (image[:, 1:-1, 1:-1] - image[:, 1:-1, :-2]).abs().mean(0)
        gy = (image[:, 1:-1, 1:-1] - image[:, :-2, 1:-1]).abs().mean(0)
        grad = torch.maximum(gx, gy)[interior]  # inside surfaces: texture only, no silhouettes
        low, high = (grad < 0.005).double().mean().item(), (grad > 0.05).double().mean().item()
        assert 0.1 < low < 0.95, (family, seed, low)  # nearly uniform areas, but not everywhere
        assert high > 0.01, (family, seed, high)  # sharp texture edges


def test_color_edges_both_on_and_off_depth_edges(float32_sequences):
    totals = {family: [0.0, 0.0] for family in FAMILIES}
    for (family, _), seq in float32_sequences.items():
        for t in range(3):
            image, labels, depth = seq.images[t], seq.labels[t, 0], seq.depth[t, 0]
            color_edge = (image[:, :, 1:] - image[:, :, :-1]).abs().mean(0) > 0.1
            same_surface = labels[:, 1:] == labels[:, :-1]
            depth_edge = (~same_surface) & ((depth[:, 1:] - depth[:, :-1]).abs() > 0.05 * depth[:, 1:])
            off = (color_edge & same_surface).double().mean().item()
            on = (color_edge & depth_edge).double().mean().item()
            assert off > 5e-4, (family, off)
            assert on > 5e-3, (family, on)
            totals[family][0] += off / 9
            totals[family][1] += on / 9
    for family, (off, on) in totals.items():
        assert off > 2e-3, (family, off)
        assert on > 1e-2, (family, on)


def test_planar_interior_and_labels():
    labels = torch.zeros(1, 1, 6, 7, dtype=torch.int64)
    labels[..., :, 4:] = 9
    planar = torch.ones_like(labels, dtype=torch.bool)
    planar[..., 0, 1] = False
    interior = planar_interior(labels, planar)[0, 0]
    assert not bool(interior[0].any())
    assert not bool(interior[-1].any())
    assert not bool(interior[1, :3].any())  # next to the non-planar pixel
    assert interior[2, 1:3].all()
    assert not bool(interior[2, 3:5].any())
    assert bool(interior[2, 5])


def test_render_checks():
    with pytest.raises(ValueError, match="family"):
        render_sequence("forest", 0, 1)
    with pytest.raises(ValueError, match="frames"):
        render_sequence("street", 0, 0)
    with pytest.raises(ValueError, match="seed"):
        render_sequence("street", -1, 1)
    with pytest.raises(TypeError, match="seed"):
        render_sequence("street", 1.5, 1)
    with pytest.raises(ValueError, match="height"):
        render_sequence("street", 0, 1, 0, 10)
    with pytest.raises(TypeError, match="dtype"):
        render_sequence("street", 0, 1, 8, 8, dtype=torch.float16)
    with pytest.raises(ValueError, match="intrinsics"):
        render_sequence("street", 0, 1, 8, 8, intrinsics=torch.eye(4))
