"""The slow hand-held videos of the frames study, and the study's own bookkeeping."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import torch
from reference import inverse_brown_conrady

from benchmarks import frames_study, frames_variants
from benchmarks.hand_held import (
    NOISE,
    exposure_gains,
    hand_held_video,
    median_flow,
    phone_intrinsics,
    slowed,
)
from depthnormal.sfm.calibration import parse_intrinsics
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.synthetic import SyntheticSequence, make_scene


def test_a_slowed_path_passes_the_same_poses_later() -> None:
    # At half the pace, frame 2k is where the original camera was at frame k.
    trajectory = make_scene("room", 3).trajectory
    centers, angles = trajectory.centers_and_angles(20)
    slow_centers, slow_angles = slowed(trajectory, 0.5).centers_and_angles(40)
    torch.testing.assert_close(slow_centers[::2], centers, rtol=0, atol=1e-12)
    torch.testing.assert_close(slow_angles[::2], angles, rtol=0, atol=1e-12)
    assert not torch.allclose(slow_centers[1:40:2], centers)  # the frames between are new poses


def test_a_hand_held_video_rests_then_moves_under_sensor_noise() -> None:
    video = hand_held_video(5, frames=6, speed=0.25, static=3, size=(24, 32))
    poses = video.world_to_camera
    assert torch.equal(poses[0], poses[1])
    assert torch.equal(poses[1], poses[2])
    assert not torch.allclose(poses[3], poses[4])
    assert torch.equal(video.depth[0], video.depth[2])  # one rendering behind the frames at rest
    # Frames at rest differ only by the noise of each (clamped at 0 and 1, so a little less).
    difference = (video.images[0] - video.images[1]).std()
    assert 0.8 * 2**0.5 * NOISE < difference < 1.05 * 2**0.5 * NOISE


def test_exposure_gains_walk_in_log_gain_about_one() -> None:
    gains = exposure_gains(3, 20000, 0.02).double()
    log_gains = gains.log()
    assert abs(float(log_gains.mean())) < 1e-6  # centred: a geometric mean of 1
    for lag in (1, 25, 100):  # independent steps: the log ratio n frames apart has std step sqrt(n)
        ratio = log_gains[lag:] - log_gains[:-lag]
        assert float(ratio.std()) == pytest.approx(0.02 * lag**0.5, rel=0.06)
    assert torch.equal(exposure_gains(3, 50, 0.0), torch.ones(50))
    assert not torch.equal(exposure_gains(4, 50, 0.02), exposure_gains(3, 50, 0.02))


def test_an_exposed_video_is_the_rendering_times_its_gains() -> None:
    kwargs = {"frames": 5, "speed": 0.25, "static": 1, "size": (24, 32)}
    plain = hand_held_video(2, noise=0.0, **kwargs)
    exposed = hand_held_video(2, noise=0.0, exposure=0.1, **kwargs)
    gains = exposure_gains(2, 5, 0.1).view(-1, 1, 1, 1)
    torch.testing.assert_close(exposed.images, (plain.images * gains).clamp(0, 1), rtol=0, atol=1e-6)
    assert torch.equal(exposed.depth, plain.depth)
    # The noise draws do not depend on the exposure: the noisy frames differ by the gain only.
    noisy, noisy_exposed = hand_held_video(2, **kwargs), hand_held_video(2, exposure=0.1, **kwargs)
    noise = noisy.images - plain.images
    inside = (noisy.images > 0) & (noisy.images < 1) & (noisy_exposed.images > 0) & (noisy_exposed.images < 1)
    torch.testing.assert_close(
        noisy_exposed.images[inside], (plain.images * gains + noise)[inside], rtol=0, atol=1e-6
    )


def test_median_flow_of_a_camera_sliding_past_a_wall() -> None:
    # A fronto-parallel wall at depth Z and a camera translating sideways by b a frame:
    # every pixel moves by fx * b / Z, whatever its position.
    frames, h, w, depth, step = 4, 12, 16, 2.5, 0.05
    K = phone_intrinsics(h, w)
    poses = torch.eye(4, dtype=torch.float64).repeat(frames, 1, 1)
    poses[:, 0, 3] = -step * torch.arange(frames, dtype=torch.float64)
    video = SyntheticSequence(
        images=torch.zeros(frames, 3, h, w),
        depth=torch.full((frames, 1, h, w), depth),
        normals=torch.zeros(frames, 3, h, w),
        labels=torch.zeros(frames, 1, h, w, dtype=torch.int64),
        planar=torch.ones(frames, 1, h, w, dtype=torch.bool),
        world_to_camera=poses,
        intrinsics=K,
        family="room",
        seed=0,
    )
    expected = float(K[0, 0]) * step / depth
    assert median_flow(video, width=w) == pytest.approx(expected, rel=1e-9)
    assert median_flow(video, width=2 * w) == pytest.approx(2 * expected, rel=1e-9)


def test_the_study_counts_the_snippets_it_trains_on(tmp_path, capsys) -> None:
    frames_study.main(
        ["--steps", "2", "--frames", "20", "--out", str(tmp_path), "--variants", "strides 1, 2, 4"]
    )
    printed = capsys.readouterr().out
    # 20 frames at strides 1, 2 and 4: 18 + 16 + 12 snippets of 3 frames.
    rows = re.findall(r"\| strides 1, 2, 4 +\| 46 \(20 of 20 frames\) +\| ([0-9.]+) ", printed)
    assert len(rows) == 2  # the held-out video and the training video
    constants = re.findall(r"\| constant depth +\| +\| ([0-9.]+) ", printed)
    assert len(constants) == 2
    assert constants[0] != constants[1]


def test_export_only_writes_the_studys_videos_for_the_commands(tmp_path, capsys) -> None:
    frames_study.main(["--frames", "8", "--out", str(tmp_path), "--export-only"])
    assert "wrote" in capsys.readouterr().out
    video = hand_held_video(0, 8, 0.25, 8 // 3)  # what the study trains on: the same frames
    folder = tmp_path / "train_video"
    evaluation = FrameFolderEvaluation(folder / "frames", folder / "depth")
    assert len(evaluation) == 8
    torch.testing.assert_close(evaluation[5]["depth"], video.depth[5], rtol=0, atol=0)
    torch.testing.assert_close(evaluation[5]["intrinsics"], video.intrinsics.float(), rtol=1e-6, atol=0)
    assert len(list((tmp_path / "test_video" / "frames").glob("*.png"))) == 2  # --frames / 4
    assert not (tmp_path / "runs").exists()  # nothing trained
    with pytest.raises(SystemExit):
        frames_study.main(["--export-only"])
    assert "--export-only needs --out" in capsys.readouterr().err


def test_a_rough_calibration_scales_the_focal_lengths_only() -> None:
    K = phone_intrinsics(192, 256)
    assert frames_study.rough_intrinsics(K, 0.0) is None  # the folder's own calibration.txt
    rough = parse_intrinsics(frames_study.rough_intrinsics(K, 0.15))
    expected = K.clone()
    expected[:2, :2] *= 1.15
    torch.testing.assert_close(rough, expected.float(), rtol=1e-7, atol=0)


def test_the_undistorted_variants_need_a_lens(capsys) -> None:
    undistorted = [name for name, options in frames_variants.VARIANTS.items() if options.get("undistort")]
    assert undistorted == [f"{frames_variants.EARLIER_RECIPE}, undistorted"]
    with pytest.raises(SystemExit) as stop:
        frames_study.main(["--variants", undistorted[0], "--steps", "1"])
    assert stop.value.code == 2
    assert "need --distortion" in capsys.readouterr().err


def test_a_lens_video_images_each_ray_where_opencvs_model_puts_it() -> None:
    # Points back-projected through the inverse of the written-out model lie on the room's
    # large planar faces; through the pinhole K they bend off them.
    size = (96, 128)
    lens = (-0.25, 0.08, 0.0, 0.0)
    video = hand_held_video(3, frames=1, speed=0.25, static=0, size=size, noise=0.0, distortion=lens)
    K = video.intrinsics.double().numpy()
    v, u = np.meshgrid(np.arange(float(size[0])), np.arange(float(size[1])), indexing="ij")
    xd, yd = (u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]
    depth, labels = video.depth[0, 0].double().numpy(), video.labels[0, 0].numpy()
    planar = video.planar[0, 0].numpy()
    faces = [labels == label for label in np.unique(labels[planar]) if (labels == label).sum() >= 800]
    assert len(faces) >= 3

    def plane_residuals(x, y):
        points = np.stack([x * depth, y * depth, depth], axis=-1)
        centred = [points[face] - points[face].mean(0) for face in faces]
        return np.array([np.linalg.svd(c, compute_uv=False)[-1] / np.sqrt(len(c)) for c in centred])

    through_model = plane_residuals(*inverse_brown_conrady(xd, yd, lens))
    through_pinhole = plane_residuals(xd, yd)
    assert (through_model < 0.006).all()  # metres: the nearest-pixel sampling of the rendering
    assert (through_model < through_pinhole / 3).all(), (through_model, through_pinhole)


def test_the_tutorials_hand_held_recipe_is_the_studys() -> None:
    # The command the own-video tutorial gives for hand-held footage trains what the
    # study measured as HAND_HELD_RECIPE.
    page = (Path(__file__).resolve().parents[1] / "docs" / "tutorials" / "own_video.rst").read_text()
    block = page.split("**For a hand-held video**")[1].split("depthnormal train")[1].split("\n\n")[0]
    options = block.replace("\\\n", " ").split()
    strides = options[options.index("--frame-strides") + 1 : options.index("--prior-sequences")]
    recipe = frames_variants.VARIANTS[frames_variants.HAND_HELD_RECIPE]
    assert tuple(int(s) for s in strides) == recipe["strides"]
    assert int(options[options.index("--prior-sequences") + 1]) == recipe["prior"]
    assert options[options.index("--prior-scenes") + 1] == recipe["prior_scenes"]


def test_a_variant_sets_trainer_fields_through_its_config_key(tmp_path, monkeypatch) -> None:
    name = f"{frames_variants.HAND_HELD_RECIPE}, no explainability mask"
    assert frames_variants.VARIANTS[name] == {**frames_variants.RECIPE, "config": {"explainability": False}}
    quick = {"strides": 1, "config": {"explainability": False}}  # the same key on a variant that trains fast
    monkeypatch.setitem(frames_variants.VARIANTS, "no mask", quick)
    frames_study.main(["--steps", "1", "--frames", "8", "--out", str(tmp_path), "--variants", "no mask"])
    config = json.loads((tmp_path / "runs" / "no_mask" / "config.json").read_text())
    assert config["explainability"] is False
    assert quick == {"strides": 1, "config": {"explainability": False}}  # the study did not consume it
