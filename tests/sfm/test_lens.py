"""Lens distortion: the model against an independent implementation, undistortion, the loaders."""

import numpy as np
import pytest
import torch
from reference import brown_conrady, inverse_brown_conrady

from depthnormal.geometry import inverse_warp, scale_intrinsics
from depthnormal.sfm.data._io import read_image, resize
from depthnormal.sfm.data.frames import FrameFolder
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.lens import (
    as_distortion,
    parse_distortion,
    undistorted_intrinsics,
    undistortion,
)
from depthnormal.sfm.predict import predict_depth, predict_frames
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

H, W = 48, 64
K = torch.tensor([[52.0, 0.0, 31.5], [0.0, 50.0, 24.0], [0.0, 0.0, 1.0]])  # about 63 degrees wide
BARREL = torch.tensor([-0.25, 0.08, 0.0, 0.0], dtype=torch.float64)
SKEWED = torch.tensor([-0.2, 0.05, 0.004, -0.003, 0.01], dtype=torch.float64)
PINCUSHION = torch.tensor([0.15, 0.0, 0.0, 0.0], dtype=torch.float64)


def pixel_grid(h=H, w=W):
    v, u = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
    return u, v


def normalized(u, v, camera):
    camera = camera.double().numpy()
    return (u - camera[0, 2]) / camera[0, 0], (v - camera[1, 2]) / camera[1, 1]


def samples(camera_new, k):
    """Where each pixel of the pinhole view ``camera_new`` samples the recorded frame (numpy)."""
    u, v = pixel_grid()
    xd, yd = brown_conrady(*normalized(u, v, camera_new), k.numpy())
    return K[0, 0].item() * xd + K[0, 2].item(), K[1, 1].item() * yd + K[1, 2].item()


def scene(x, y):
    """A smooth image of the normalized coordinates of a pinhole camera's rays."""
    return 0.5 + 0.3 * np.sin(6 * x + 1) * np.cos(5 * y) + 0.1 * x


@pytest.mark.parametrize("k", [BARREL, SKEWED, PINCUSHION])
def test_sampling_positions_are_opencv_distortion_of_the_pinhole_view(k):
    lens = undistortion(K, k, (H, W))
    got = (lens.grid[0].double() + 1) / 2 * torch.tensor([W - 1.0, H - 1.0], dtype=torch.float64)
    us, vs = samples(lens.intrinsics, k)
    assert np.abs(got[..., 0].numpy() - us).max() < 2e-3
    assert np.abs(got[..., 1].numpy() - vs).max() < 2e-3


@pytest.mark.parametrize("k", [BARREL, SKEWED, PINCUSHION])
def test_focal_scale_is_the_smallest_that_stays_inside_the_frame(k):
    new_K = undistorted_intrinsics(K, k, (H, W))
    assert torch.equal(new_K[:, 2], K[:, 2].double())
    assert new_K[0, 1] == 0
    scale = new_K[0, 0] / K[0, 0]
    assert new_K[1, 1] / K[1, 1] == pytest.approx(float(scale), rel=1e-12)

    def border_inside(camera):
        us, vs = samples(camera, k)
        border = np.zeros((H, W), bool)
        border[[0, -1]], border[:, [0, -1]] = True, True
        u, v = us[border], vs[border]
        return bool(((u >= -1e-9) & (u <= W - 1 + 1e-9) & (v >= -1e-9) & (v <= H - 1 + 1e-9)).all())

    assert border_inside(new_K)
    narrower = new_K.clone()
    narrower[0, 0] *= 1 - 1e-5
    narrower[1, 1] *= 1 - 1e-5
    assert not border_inside(narrower)
    # barrel keeps the corners (a wider view), pincushion needs a narrower one
    assert (scale < 1) if k[0] < 0 else (scale > 1)


def test_undistorted_frame_is_the_pinhole_view_of_the_same_rays():
    # The recorded frame of a smooth scene through the lens, from the inverse model; undistorted,
    # it must be the scene through the pinhole K' up to bilinear interpolation.
    u, v = pixel_grid()
    xd, yd = normalized(u, v, K)
    recorded = scene(*inverse_brown_conrady(xd, yd, BARREL.numpy()))
    lens = undistortion(K, BARREL, (H, W))
    got = lens.image(torch.from_numpy(recorded).float()[None])[0].double().numpy()
    expected = scene(*normalized(u, v, lens.intrinsics))
    assert np.abs(got - expected).max() < 2e-3
    # read as a pinhole frame instead, it is far off: the test can tell
    assert np.abs(recorded - scene(*normalized(u, v, K))).max() > 0.05


def test_depth_is_sampled_at_the_nearest_pixel_and_holes_stay_holes():
    depth = torch.rand(1, H, W, generator=torch.Generator().manual_seed(0)) + 1.0
    depth[:, 10:20, 5:30] = 0.0
    lens = undistortion(K, BARREL, (H, W))
    out = lens.depth(depth)
    values = set(depth.flatten().tolist())
    assert set(out.flatten().tolist()) <= values  # no depth between two pixels is made up
    assert bool((out == 0).any())
    assert bool((out > 0).mean(dtype=torch.float32) > 0.8)
    # nearest of the exact sampling positions
    us, vs = samples(lens.intrinsics, BARREL)
    nearest = depth[0].numpy()[np.rint(vs).astype(int), np.rint(us).astype(int)]
    assert np.mean(out[0].numpy() == nearest) > 0.99  # ties at half pixels may round either way


def test_zero_distortion_leaves_frames_and_intrinsics_unchanged():
    lens = undistortion(K, torch.zeros(4), (H, W))
    assert torch.equal(lens.intrinsics, K)
    assert lens.grid is None
    frames = torch.rand(2, 3, H, W)
    assert torch.equal(lens.image(frames), frames)


def test_a_warp_between_undistorted_views_matches_as_well_as_between_pinhole_views():
    # Two frames of a room recorded through the lens (benchmarks.distorted); undistorted, the
    # true depth and pose warp one onto the other as well as between two frames of a pinhole
    # camera rendered the same way; read as pinhole frames, they do not.
    from benchmarks.distorted import lens_rendering, render_through_lens
    from depthnormal.synthetic import make_scene

    room = make_scene("room", 3).to(torch.float64)
    poses = room.trajectory.world_to_camera(13)[[0, 12]].double()
    target_to_source = poses[1] @ torch.linalg.inv(poses[0])

    def frames(distortion):
        rendering = lens_rendering(K, distortion, (H, W))
        return [render_through_lens(room, pose, rendering) for pose in poses]

    def photometric_error(images, depth, camera):
        warped, valid = inverse_warp(images[1][None], depth[None], target_to_source[None], camera[None])
        assert bool(valid.float().mean() > 0.9)
        return float(((warped - images[0][None]).abs() * valid).sum() / (3 * valid.sum()))

    pinhole = frames((0.0, 0.0, 0.0, 0.0))
    floor = photometric_error([f.image for f in pinhole], pinhole[0].depth, K.double())
    recorded = frames(tuple(BARREL.tolist()))
    raw = photometric_error([f.image for f in recorded], recorded[0].depth, K.double())
    lens = undistortion(K, BARREL, (H, W))
    fixed = photometric_error(
        [lens.image(f.image) for f in recorded], lens.depth(recorded[0].depth), lens.intrinsics.double()
    )
    assert fixed < 1.05 * floor < 1.05 / 1.3 * raw, (fixed, floor, raw)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("-0.2,0.05", "4, 5 or 8 comma-separated numbers, OpenCV's order), got 2 values in '-0.2,0.05'"),
        ("-0.2,,0,0", "k2 is missing in '-0.2,,0,0'"),
        ("-0.2,0.05,x,0", "p1 is not a number, got 'x'"),
        ("-0.2,0.05,0,inf", "p2 must be finite, got inf"),
        ("1,2,3,4,5,6", "got 6 values"),
    ],
)
def test_malformed_coefficients_are_named(text, message):
    with pytest.raises(ValueError, match="distortion") as err:
        parse_distortion(text)
    assert message in str(err.value)


def test_coefficients_that_fold_the_frame_are_refused():
    with pytest.raises(ValueError, match=r"distortion .*check the coefficients"):
        undistortion(K, torch.tensor([-3.0, 0.0, 0.0, 0.0]), (H, W))
    with pytest.raises(ValueError, match="4, 5 or 8 coefficients"):
        as_distortion(torch.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        as_distortion([float("nan"), 0, 0, 0])
    assert as_distortion("0.1, 0, 0, 0").tolist() == [0.1, 0.0, 0.0, 0.0]


# ---------------------------------------------------------------- the loaders


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("video"), render_sequence("room", 1, 4, height=H, width=W))


def test_frame_folder_trains_on_the_undistorted_frames_with_their_intrinsics(video):
    stored = FrameFolderEvaluation(video.frames, video.depth).intrinsics[0]  # calibration.txt
    data = FrameFolder(video.frames, size=(24, 32), distortion="-0.25,0.08,0,0")
    lens = undistortion(stored, BARREL, (H, W))
    first = read_image(video.frames / "000000.png")
    expected = (resize(lens.image(first), (24, 32)).clamp(0, 1) * 255).round() / 255
    assert torch.allclose(data[0]["sources"][0], expected, atol=1e-6)
    assert torch.allclose(data.intrinsics[0], scale_intrinsics(lens.intrinsics, (2.0, 2.0)))
    plain = FrameFolder(video.frames, size=(24, 32))
    assert not torch.allclose(data.intrinsics[0], plain.intrinsics[0])
    same = FrameFolder(video.frames, size=(24, 32), distortion=[0.0, 0.0, 0.0, 0.0])
    assert torch.equal(same[1]["target"], plain[1]["target"])
    assert torch.equal(same.intrinsics[0], plain.intrinsics[0])


def test_evaluation_undistorts_frames_and_depth_alike(video):
    data = FrameFolderEvaluation(video.frames, video.depth, distortion=BARREL)
    plain = FrameFolderEvaluation(video.frames, video.depth)
    lens = undistortion(plain.intrinsics[0], BARREL, (H, W))
    item, raw = data[2], plain[2]
    assert torch.equal(item["intrinsics"], lens.intrinsics)
    assert torch.equal(item["image"], lens.image(raw["image"]))
    assert torch.equal(item["depth"], lens.depth(raw["depth"]))
    assert not torch.equal(item["depth"], raw["depth"])


def test_predict_writes_the_undistorted_view_and_its_intrinsics(video, tmp_path):
    from depthnormal.sfm import DispNet

    net = DispNet(width=0.125).eval()
    done = predict_frames(net, (24, 32), video.frames, tmp_path, distortion="-0.25,0.08,0,0")
    plain = FrameFolderEvaluation(video.frames, video.depth)
    lens = undistortion(plain.intrinsics[0], BARREL, (H, W))
    written = [float(v) for v in (tmp_path / "calibration.txt").read_text().split("\n")[1].split()]
    K2 = lens.intrinsics
    assert written == pytest.approx([K2[0, 0].item(), K2[1, 1].item(), K2[0, 2].item(), K2[1, 2].item()])
    image = read_image(video.frames / "000001.png")
    expected = predict_depth(net, lens.image(image), (24, 32))[0].numpy()
    assert np.allclose(np.load(tmp_path / "depth" / "000001.npy"), expected, rtol=1e-5)
    assert done.frames == 4
    assert (tmp_path / "normals" / "000001.png").is_file()
