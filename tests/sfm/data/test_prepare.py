"""prepare-kitti on KITTI-raw-like trees written from synthetic scenes."""

import numpy as np
import pytest
import torch

from depthnormal.geometry import scale_intrinsics
from depthnormal.sfm.data import KittiPrepared, KittiPreparedEvaluation, prepare_kitti, projection_for_size
from depthnormal.synthetic import render_sequence


def test_prepare_kitti_strips_intrinsics_splits_and_exclusions(raw_tree, kitti_size, tmp_path):
    H, W = kitti_size
    root, sequences, drives = raw_tree
    out = tmp_path / "prepared"
    summary = prepare_kitti(root, out, height=H, width=W, val_fraction=0.3, image_format="png")
    assert summary.skipped_test_drives == ["2011_09_26_drive_0002"]
    assert summary.folders == ["2011_09_26_drive_0001_sync_02", "2011_09_26_drive_0003_sync_02"]
    # Each drive holds 7 frames (frame 2 written twice, the copy at zero speed); 5 targets,
    # of which the static copy is left out.
    assert summary.skipped_static == 2
    assert summary.train + summary.val == 2 * 4
    train = (out / "train.txt").read_text().split("\n")[:-1]
    val = (out / "val.txt").read_text().split("\n")[:-1]
    assert not set(train) & set(val)
    assert len(val) >= 1
    # Strips hold source, target, source side by side in time order; cam.txt holds K.
    folder, frame = train[0].split()
    drive = next(d for d in drives if d.path.name in folder)
    seq = sequences[int(drive.path.name[-9:-5]) - 1]
    t = int(frame)
    data = KittiPrepared(out, "train")
    item = data[0]
    assert item["target"].shape == (3, H, W)
    assert item["sources"].shape == (2, 3, H, W)
    source_frames = [drive.frames[t - 1], drive.frames[t + 1]]
    assert torch.allclose(item["target"], seq.images[drive.frames[t]], atol=1 / 255 + 1e-6)
    for k, f in enumerate(source_frames):
        assert torch.allclose(item["sources"][k], seq.images[f], atol=1 / 255 + 1e-6)
    assert torch.allclose(item["intrinsics"], seq.intrinsics.float(), atol=1e-4)


def test_prepare_kitti_rescales_intrinsics_and_validation_ground_truth(raw_tree, kitti_size, tmp_path):
    H, W = kitti_size
    root, sequences, drives = raw_tree
    out = tmp_path / "half"
    prepare_kitti(root, out, height=H // 2, width=W // 2, val_fraction=0.5)
    data = KittiPrepared(out, "train")
    expected = scale_intrinsics(sequences[0].intrinsics.float(), 2.0)
    assert torch.allclose(data[0]["intrinsics"], expected, atol=1e-4)
    # The validation ground truth at the output size: the Velodyne depth of points that land
    # on a pixel of the half-size image, against a render at that size.
    evaluation = KittiPreparedEvaluation(out, "val")
    item = evaluation[0]
    folder, frame = evaluation.snippets.items[evaluation.indices[0]]
    drive = next(d for d in drives if d.path.name in folder)
    seq = sequences[int(drive.path.name[-9:-5]) - 1]
    small = render_sequence("street", seq.seed, 6, height=H // 2, width=W // 2, intrinsics=expected.double())
    truth = small.depth[drive.frames[int(frame)]]
    mask = item["valid"]
    assert int(mask.sum()) > 20
    rel = ((item["depth"][mask] - truth[mask]).abs() / truth[mask]).numpy()
    # A laser point lands within half a pixel of a pixel center: at 16 x 52 pixels that
    # offset alone changes the depth of the ground by a few per cent.
    assert np.median(rel) < 0.05
    assert bool((item["depth"][~mask] == 0).all())


def test_projection_for_size_matches_the_resize_rule():
    g = np.random.default_rng(0)
    K = np.array([[120.0, 0, 51.3, 0], [0, 118.0, 15.2, 0], [0, 0, 1, 0]])
    K[0, 3] = 120.0 * 0.06  # a baseline term, as KITTI's camera 2
    points = np.c_[g.uniform(-3, 3, (50, 2)), g.uniform(2, 30, 50), np.ones(50)]
    full = points @ K.T
    small = points @ projection_for_size(K, (32, 104), (16, 52)).T
    np.testing.assert_allclose(small[:, 2], full[:, 2])  # depth unchanged
    np.testing.assert_allclose(small[:, 0] / small[:, 2], (full[:, 0] / full[:, 2] + 0.5) * 0.5 - 0.5)
    np.testing.assert_allclose(small[:, 1] / small[:, 2], (full[:, 1] / full[:, 2] + 0.5) * 0.5 - 0.5)
    # For the intrinsics block it is the library's scale_intrinsics.
    expected = scale_intrinsics(torch.from_numpy(K[:, :3]), 2.0).numpy()
    np.testing.assert_allclose(projection_for_size(K, (32, 104), (16, 52))[:, :3], expected)
    # Unequal factors per axis, upsampling too.
    up = projection_for_size(K, (32, 104), (48, 208))
    np.testing.assert_allclose(
        up[:, :3], scale_intrinsics(torch.from_numpy(K[:, :3]), (32 / 48, 0.5)).numpy()
    )


def test_prepare_kitti_bad_inputs(tmp_path):
    with pytest.raises(FileNotFoundError, match="no KITTI drives"):
        prepare_kitti(tmp_path, tmp_path / "out")
    with pytest.raises(ValueError, match="sequence_length must be odd and >= 3, got 4"):
        prepare_kitti(tmp_path, tmp_path / "out", sequence_length=4)
    with pytest.raises(ValueError, match="image_format"):
        prepare_kitti(tmp_path, tmp_path / "out", image_format="gif")
    with pytest.raises(ValueError, match="val_fraction"):
        prepare_kitti(tmp_path, tmp_path / "out", val_fraction=1.0)
