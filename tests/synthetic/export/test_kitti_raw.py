import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.formats.kitti import read_calib_file, read_kitti_calibration
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import OXTS_FIELDS, write_kitti_raw

H, W = 32, 104


def test_kitti_tree_layout(kitti_tree):
    root, drives = kitti_tree
    date = root / "2011_09_26"
    assert [d.path.name for d in drives] == ["2011_09_26_drive_0005_sync", "2011_09_26_drive_0006_sync"]
    for name in ("calib_cam_to_cam.txt", "calib_velo_to_cam.txt", "calib_imu_to_velo.txt"):
        assert (date / name).is_file()
    for drive in drives:
        assert drive.frames == (0, 1, 1, 2, 3)
        for sub, ext in (("image_02", "png"), ("velodyne_points", "bin"), ("oxts", "txt")):
            files = sorted((drive.path / sub / "data").iterdir())
            assert [f.name for f in files] == [f"{k:010d}.{ext}" for k in range(5)]
            stamps = (drive.path / sub / "timestamps.txt").read_text().splitlines()
            assert len(stamps) == 5
            assert stamps[0] == "2011-09-26 13:02:25.964389000"
            assert stamps[1] == "2011-09-26 13:02:26.064389000"
        assert (drive.path / "oxts" / "dataformat.txt").read_text().split() == list(OXTS_FIELDS)
        image = np.asarray(Image.open(drive.path / "image_02" / "data" / "0000000000.png"))
        assert image.shape == (H, W, 3)
        assert image.dtype == np.uint8


def test_kitti_calibration_parses_back(kitti_tree, export_sequences):
    root, _ = kitti_tree
    K = export_sequences[0].intrinsics.double().numpy()
    cam = read_calib_file(root / "2011_09_26" / "calib_cam_to_cam.txt")
    P = cam["P_rect_02"].reshape(3, 4)
    assert np.allclose(P[:, :3], K, rtol=1e-6, atol=1e-6)
    assert P[0, 3] == pytest.approx(K[0, 0] * 0.06, rel=1e-6)
    assert P[1, 3] == 0
    assert P[2, 3] == 0
    assert cam["S_rect_02"].tolist() == [W, H]
    assert np.allclose(cam["K_02"].reshape(3, 3), K, rtol=1e-6)
    R_rect = cam["R_rect_00"].reshape(3, 3)
    assert np.allclose(R_rect @ R_rect.T, np.eye(3), atol=1e-6)
    assert not np.allclose(R_rect, np.eye(3))
    velo = read_calib_file(root / "2011_09_26" / "calib_velo_to_cam.txt")
    R = velo["R"].reshape(3, 3)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-6)
    assert np.allclose(R @ [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], atol=0.02)  # Velodyne forward = camera z
    assert np.allclose(R @ [0.0, 0.0, 1.0], [0.0, -1.0, 0.0], atol=0.02)  # Velodyne up = camera -y
    assert velo["T"].shape == (3,)
    calib = read_kitti_calibration(root / "2011_09_26")
    assert calib.image_size == (H, W)


def test_kitti_writer_checks(tmp_path, export_sequences):
    with pytest.raises(ValueError, match="sequences"):
        write_kitti_raw(tmp_path, [])
    K = torch.tensor([[30.0, 0.0, 51.5], [0.0, 30.0, 15.5], [0.0, 0.0, 1.0]])
    other = render_sequence("street", 0, 2, H, W, intrinsics=K)
    with pytest.raises(ValueError, match="intrinsics"):
        write_kitti_raw(tmp_path, [export_sequences[0], other])
    with pytest.raises(ValueError, match="beam_spacing"):
        write_kitti_raw(tmp_path, export_sequences[:1], beam_spacing=0)
