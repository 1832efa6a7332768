"""The re-filmed real scene of the frames study (benchmarks.real_scene)."""

from __future__ import annotations

import math

import pytest
import torch
import torch.nn.functional as F

from benchmarks import depth_ambiguity, frames_study
from benchmarks.hand_held import NOISE, hand_held_video, median_flow
from benchmarks.real_scene import (
    CROP,
    LOOK_AT,
    hand_held_path,
    real_scene,
    refilm_frame,
    refilmed_video,
    surface,
    video_intrinsics,
)
from depthnormal.geometry import inverse_warp, scale_intrinsics
from depthnormal.geometry.pose import euler_to_rotation_matrix

_PHOTO = (60, 80)
_FRAME = (24, 32)
_K = torch.tensor([[100.0, 0.0, 41.0], [0.0, 100.0, 28.5], [0.0, 0.0, 1.0]], dtype=torch.float64)
# The plane n . X = d0 (photograph camera frame): tilted back and to the side, 2 to 3 m away.
_NORMAL = torch.tensor([0.25, -0.3, 1.0], dtype=torch.float64)
_D0 = 2.5


def _pixels(size: tuple[int, int]) -> torch.Tensor:
    v, u = torch.meshgrid(
        torch.arange(size[0], dtype=torch.float64), torch.arange(size[1], dtype=torch.float64), indexing="ij"
    )
    return torch.stack([u, v, torch.ones_like(u)], -1)


def _plane_photo() -> tuple[torch.Tensor, torch.Tensor]:
    """An image whose colour is linear in the photograph's pixel coordinates, and the plane's depth."""
    pixels = _pixels(_PHOTO)
    rays = pixels @ torch.linalg.inv(_K).T
    depth = _D0 / (rays @ _NORMAL)
    u, v = pixels[..., 0], pixels[..., 1]
    image = torch.stack([u / _PHOTO[1], v / _PHOTO[0], 0.5 + 0 * u])
    return image, depth


def _pose(angles: tuple[float, float, float], t: tuple[float, float, float]) -> torch.Tensor:
    T = torch.eye(4, dtype=torch.float64)
    T[:3, :3] = euler_to_rotation_matrix(torch.tensor(angles, dtype=torch.float64))
    T[:3, 3] = torch.tensor(t, dtype=torch.float64)
    return T


def test_the_crop_intrinsics_see_the_central_crop_of_the_photograph() -> None:
    image, depth = _plane_photo()
    K = video_intrinsics(real_scene(image, depth, depth > 0, _K), _FRAME)
    # The frame's corner pixel centres map to the photograph's crop corners (pixel edges at -0.5).
    to_photo = _K @ torch.linalg.inv(K)
    corners = torch.tensor([[-0.5, -0.5, 1.0], [_FRAME[1] - 0.5, _FRAME[0] - 0.5, 1.0]], dtype=torch.float64)
    photo_corners = corners @ to_photo.T
    crop_h, crop_w = CROP * _PHOTO[0], CROP * _PHOTO[0] * _FRAME[1] / _FRAME[0]
    expected = torch.tensor(
        [
            [(_PHOTO[1] - crop_w) / 2 - 0.5, (_PHOTO[0] - crop_h) / 2 - 0.5, 1.0],
            [(_PHOTO[1] + crop_w) / 2 - 0.5, (_PHOTO[0] + crop_h) / 2 - 0.5, 1.0],
        ],
        dtype=torch.float64,
    )
    torch.testing.assert_close(photo_corners, expected, rtol=0, atol=1e-9)
    assert float(K[0, 0]) == float(K[1, 1])


@pytest.mark.parametrize(
    "pose", [_pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), _pose((0.02, -0.015, 0.01), (0.06, -0.02, 0.03))]
)
def test_a_refilmed_plane_has_the_planes_depth_and_colour_in_the_new_view(pose: torch.Tensor) -> None:
    image, depth = _plane_photo()
    scene = real_scene(image, depth, depth > 0, _K)
    K = video_intrinsics(scene, _FRAME)
    frame = refilm_frame(surface(scene), pose, K, _FRAME)
    assert bool(frame.covered.all())
    assert bool((frame.depth > 0).all())
    # Where the target pixel's ray meets the plane: X_s = R^T (z ray - t) with n . X_s = d0.
    R, t = pose[:3, :3], pose[:3, 3]
    rays = _pixels(_FRAME) @ torch.linalg.inv(K).T
    n_target = R @ _NORMAL
    z = (_D0 + n_target @ t) / (rays @ n_target)
    torch.testing.assert_close(frame.depth[0], z, rtol=2e-3, atol=0)
    points = (z[..., None] * rays - t) @ R  # (R^T (X - t)) for each row X
    photo_pixels = points @ _K.T
    u, v = photo_pixels[..., 0] / photo_pixels[..., 2], photo_pixels[..., 1] / photo_pixels[..., 2]
    # The colour of the photograph where the ray meets it, within a quarter of a frame pixel
    # (the mean of the splats a pixel gets is centred on it up to their rounding).
    photo_per_frame = CROP * _PHOTO[0] / _FRAME[0]
    quarter = 0.25 * photo_per_frame
    torch.testing.assert_close(frame.image[0], u / _PHOTO[1], rtol=0, atol=quarter / _PHOTO[1])
    torch.testing.assert_close(frame.image[1], v / _PHOTO[0], rtol=0, atol=quarter / _PHOTO[0])
    assert float((frame.image[0] - u / _PHOTO[1]).abs().mean()) < 0.1 * photo_per_frame / _PHOTO[1]


def _step_scene() -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """A square 2 m away in front of a wall 4 m away, one pixel of the wall unmeasured."""
    depth = torch.full(_PHOTO, 4.0, dtype=torch.float64)
    depth[20:40, 30:50] = 2.0
    valid = torch.ones(_PHOTO, dtype=torch.bool)
    valid[10, 10] = False
    image = torch.rand(3, *_PHOTO, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    return image, depth, valid


def test_a_depth_edge_has_no_ground_truth_between_its_sides() -> None:
    image, depth, valid = _step_scene()
    scene = real_scene(image, depth, valid, _K)
    assert not bool(scene.measured[10, 10])
    assert bool(scene.measured[10, 12])
    assert not bool(scene.measured[20, 40])
    assert not bool(scene.measured[19, 40])
    K = video_intrinsics(scene, _FRAME)
    frame = refilm_frame(surface(scene), _pose((0.0, 0.01, 0.0), (0.1, 0.0, 0.0)), K, _FRAME)
    truth = frame.depth[0][frame.depth[0] > 0]
    # Every pixel with ground truth sees one side: the strip joining them has none.
    on_a_side = ((truth - 2.0).abs() < 0.02 * 2.0) | ((truth - 4.0).abs() < 0.02 * 4.0)
    assert bool(on_a_side.all())
    assert bool(((truth - 2.0).abs() < 0.05).any())
    assert bool(((truth - 4.0).abs() < 0.05).any())
    # The camera moved 10 cm right: the strip left of the square widens into view, pixels without depth.
    assert int((frame.depth[0] == 0).sum()) > 6


def test_pixels_past_the_photograph_have_no_depth_and_a_filled_image() -> None:
    image, depth = _plane_photo()
    scene = real_scene(image, depth, depth > 0, _K)
    K = video_intrinsics(scene, _FRAME)
    frame = refilm_frame(surface(scene), _pose((0.2, 0.0, 0.0), (0.0, 0.0, 0.0)), K, _FRAME)  # 11 deg turned
    assert 0 < int((~frame.covered).sum()) < frame.covered.numel()
    assert bool((frame.depth[0][~frame.covered] == 0).all())
    assert bool((frame.depth[0][frame.covered] > 0).all())
    assert bool(torch.isfinite(frame.image).all())
    assert float(frame.image.min()) >= 0
    assert float(frame.image.max()) <= 1


def test_the_hand_held_path_rests_sways_and_keeps_the_scene_in_view() -> None:
    poses = hand_held_path(3, frames=200, static=20, sway=0.08)
    assert torch.equal(poses[0], poses[19])
    assert not torch.allclose(poses[20], poses[21])
    centres = -(poses[:, :3, :3].transpose(1, 2) @ poses[:, :3, 3:])[..., 0]
    assert float(centres.norm(dim=1).max()) < 0.08 * math.sqrt(1 + 2 * 0.35**2) + 1e-9
    assert float(centres[:, 0].max() - centres[:, 0].min()) > 0.08  # it does sway
    # The look-at point stays within a degree of the optical axis (the tremor's quarter and the
    # small-angle turns' approximation).
    ahead = poses[:, :3, :3] @ torch.tensor([0.0, 0.0, LOOK_AT], dtype=torch.float64) + poses[:, :3, 3]
    off_axis = torch.atan2(ahead[:, :2].norm(dim=1), ahead[:, 2])
    assert float(off_axis.max()) < math.radians(1.0)
    assert torch.equal(hand_held_path(3, 50, 5), hand_held_path(3, 50, 5))
    assert not torch.allclose(hand_held_path(4, 50, 5), hand_held_path(3, 50, 5))


def _centres(poses: torch.Tensor) -> torch.Tensor:
    return -(poses[:, :3, :3].transpose(1, 2) @ poses[:, :3, 3:])[..., 0]


def test_the_forward_share_changes_the_forward_sway_alone() -> None:
    default = hand_held_path(3, frames=400, static=0)
    still = hand_held_path(3, frames=400, static=0, forward=0.0)
    dolly = hand_held_path(3, frames=400, static=0, forward=1.0)
    for path in (still, dolly):  # the turns and the sideways and vertical sway are the default's
        assert torch.allclose(path[:, :3, :3], default[:, :3, :3], atol=1e-12)
        assert torch.allclose(_centres(path)[:, :2], _centres(default)[:, :2], atol=1e-12)
    assert float(_centres(still)[:, 2].abs().max()) < 1e-12
    assert float(_centres(default)[:, 2].abs().max()) < 0.35 * 0.08 + 1e-12  # drawn: a third of the sway
    # 400 frames hold more than two periods of each wave (100 to 160 frames): both reach their amplitude.
    ratio = float(_centres(dolly)[:, 2].abs().max() / _centres(dolly)[:, 0].abs().max())
    assert ratio == pytest.approx(1.0, abs=0.01)


def test_the_forward_share_is_the_motorcycles_alone(capsys) -> None:
    for options in (["--forward", "1"], ["--scene", "motorcycle", "--forward", "-0.5"]):
        with pytest.raises(SystemExit) as stop:
            frames_study.main(["--steps", "1", *options])
        assert stop.value.code == 2
        assert "--forward" in capsys.readouterr().err


def test_a_refilmed_video_is_consistent_with_its_depth_and_poses() -> None:
    pytest.importorskip("skimage")
    video = refilmed_video(1, frames=40, static=4, size=(96, 128), noise=0.0, sway=0.2)
    assert video.family == "motorcycle"
    assert len(video) == 40
    assert torch.equal(video.images[0], video.images[3])  # at rest
    known = video.depth > 0
    assert 0.7 < float(known.float().mean()) < 0.95  # the photograph's holes and edges have none
    assert float(video.depth[known].min()) > 2.0
    assert float(video.depth[known].max()) < 5.1
    assert median_flow(video, start=4) > 0.1
    # Frame 39 warped into frame 20 through frame 20's depth and the true pose reproduces frame 20;
    # through a pose 2 cm off it does not.
    target, source = 20, 39
    K = video.intrinsics[None]
    pose = video.relative_pose(target, source)[None]
    moved = pose.clone()
    moved[:, 0, 3] += 0.02
    errors = []
    for T in (pose, moved):
        warped, valid = inverse_warp(
            video.images[source : source + 1],
            video.depth[target : target + 1],
            T,
            K,
            valid=known[target : target + 1],
        )
        error = (warped - video.images[target : target + 1]).abs().mean(1, keepdim=True)
        errors.append(float(error[valid].mean()))
    assert errors[0] < 0.02
    assert errors[1] > 1.5 * errors[0]


def test_a_noisy_refilmed_video_adds_fresh_noise_to_every_frame() -> None:
    pytest.importorskip("skimage")
    video = refilmed_video(0, frames=3, static=3, size=(24, 32))
    difference = (video.images[0] - video.images[1]).std()
    assert 0.8 * 2**0.5 * NOISE < difference < 1.05 * 2**0.5 * NOISE


def test_the_motorcycle_study_refuses_the_rendered_rooms_options(capsys) -> None:
    for options in (["--speed", "0.3"], ["--exposure", "0.02", "--field-of-view", "80"]):
        with pytest.raises(SystemExit) as stop:
            frames_study.main(["--scene", "motorcycle", "--steps", "1", *options])
        assert stop.value.code == 2
        error = capsys.readouterr().err
        assert "only to --scene room" in error
        assert all(o in error for o in options if o.startswith("--"))


def test_the_ambiguity_snippets_are_the_videos_frames_at_the_training_size() -> None:
    video = hand_held_video(0, frames=30, speed=1.0, static=0, size=(48, 64))
    targets = depth_ambiguity.spaced_targets(video, stride=4, start=2, count=3)
    assert targets == [6, 16, 25]
    batch = depth_ambiguity.snippets(video, 4, targets, size=(24, 32))
    assert batch["sources"].shape == (3, 2, 3, 24, 32)
    torch.testing.assert_close(batch["poses"][1, 1], video.relative_pose(16, 20).double())
    torch.testing.assert_close(batch["intrinsics"][0], scale_intrinsics(video.intrinsics.double(), 2.0))
    torch.testing.assert_close(batch["target"][2], F.avg_pool2d(video.images[25].double(), 2))
    with pytest.raises(ValueError, match="no snippet at stride 16"):
        depth_ambiguity.spaced_targets(video, stride=16, start=0, count=2)


def test_the_mirrored_depth_swaps_near_and_far_about_the_fixation_point() -> None:
    depth = torch.tensor([1.0, 2.0, 2.75, 4.0, 5.0], dtype=torch.float64).view(1, 1, 1, 5)
    candidates = depth_ambiguity.candidate_depths(depth, fixation=2.75)
    mirrored = candidates["mirrored"].flatten()
    assert float(mirrored[2]) == pytest.approx(2.75)  # the fixated point stays
    assert bool((mirrored[1:] < mirrored[:-1]).all())  # order reversed
    inverse = 1.0 / depth.flatten()
    torch.testing.assert_close(1.0 / mirrored[1:], 2.0 / 2.75 - inverse[1:])  # reflected inverse depth
    assert float(mirrored[0]) > 0  # beyond the reflection's reach: clamped, in front of the camera
    assert torch.equal(candidates["flat"], torch.full_like(depth, 2.75))


def test_a_free_pose_helps_a_flat_depth_but_not_past_the_truth() -> None:
    video = hand_held_video(1, frames=24, speed=1.0, static=0, size=(96, 128), noise=0.0)
    batch = depth_ambiguity.snippets(video, 6, [6, 12, 17], size=(48, 64))
    depths = depth_ambiguity.candidate_depths(batch["depth"], float(batch["depth"].median()))
    with torch.no_grad():
        fixed_true = float(depth_ambiguity.photometric(batch, depths["true"]))
        fixed_flat = float(depth_ambiguity.photometric(batch, depths["flat"]))
    fitted_true = depth_ambiguity.fitted_photometric(batch, depths["true"], steps=60)
    fitted_flat = depth_ambiguity.fitted_photometric(batch, depths["flat"], steps=60)
    assert fixed_true < fixed_flat
    assert fitted_flat < fixed_flat  # the pose absorbs part of what the flat depth gets wrong
    assert fitted_true < fitted_flat  # but not all of it: the room's parallax tells the truth apart
    assert fitted_true <= fixed_true


def test_the_training_dynamics_rows_follow_the_sigmoid_head() -> None:
    video = hand_held_video(0, frames=40, speed=1.0, static=4, size=(48, 64))
    rows = depth_ambiguity.dynamics(video, start=4, steps=2, every=1, size=(24, 32))
    assert [row[0] for row in rows] == ["1", "2"]
    for _, mean, cv, at_bound, predicted, true in rows:
        assert 0.01 < float(mean) < 10.01
        assert float(cv) >= 0
        assert 0 <= float(at_bound) <= 1
        assert float(true) > 0
        assert float(predicted) >= 0
