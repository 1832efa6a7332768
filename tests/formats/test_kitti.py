import numpy as np
import pytest
import torch

from depthnormal.formats import DataFileError
from depthnormal.formats.kitti import (
    KittiCalibration,
    format_calib_value,
    project_velodyne,
    read_calib_file,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
    write_calib_file,
    write_velodyne,
)

# Camera = Velodyne frame, fx = fy = 10, principal point (2, 1): pixel u = 10 x / z + 2.
P = np.array([[10.0, 0.0, 2.0, 0.0], [0.0, 10.0, 1.0, 0.0], [0.0, 0.0, 1.0, 0.0]])


def test_projection_rounds_to_the_nearest_pixel_center_and_keeps_the_nearest_point():
    points = np.array(
        [
            [0.0, 0.0, 2.0],  # (2, 1)
            [0.049, 0.0, 1.0],  # u = 2.49 -> 2, nearer: wins pixel (2, 1)
            [0.051, 0.0, 1.0],  # u = 2.51 -> 3
            [0.0, 0.0, 5.0],  # (2, 1) again, farther
        ]
    )
    depth = project_velodyne(points, P, 3, 5)
    assert depth[1, 2] == 1.0
    assert depth[1, 3] == 1.0
    assert int((depth > 0).sum()) == 2
    assert torch.is_tensor(torch.from_numpy(depth))
    assert depth.dtype == np.float64
    assert np.array_equal(project_velodyne(torch.from_numpy(points), P, 3, 5), depth)


def test_projection_drops_points_behind_and_outside():
    points = np.array(
        [
            [0.0, 0.0, -2.0],  # behind
            [0.0, 0.0, 0.0],  # on the camera center
            [1.0, 0.0, 1.0],  # u = 12: right of the image
            [-0.26, 0.0, 1.0],  # u = -0.6 -> -1: left of the image
            [0.0, 0.16, 1.0],  # v = 2.6 -> 3: below a 3-row image
            [0.0, 0.14, 1.0],  # v = 2.4 -> 2: last row, kept
            [-0.24, -0.14, 1.0],  # u = -0.4 -> 0, v = -0.4 -> 0: kept
        ]
    )
    depth = project_velodyne(points, P, 3, 5)
    assert np.argwhere(depth > 0).tolist() == [[0, 0], [2, 2]]
    with_reflectance = np.column_stack([points, np.full(len(points), 0.7)])
    assert np.array_equal(project_velodyne(with_reflectance, P, 3, 5), depth)


def test_legacy_mode_reproduces_the_public_export_scripts():
    g = np.random.default_rng(0)
    points = np.column_stack([g.uniform(-0.2, 0.2, 200), g.uniform(-0.1, 0.1, 200), g.uniform(1, 5, 200)])
    points[:, 0] = np.abs(points[:, 0])  # Velodyne x >= 0: legacy keeps them all
    default = project_velodyne(points, P, 6, 8)
    legacy = project_velodyne(points, P, 6, 8, legacy=True)
    # round(u) - 1: the map shifted one pixel up and left.
    assert default[1:, 1:].any()
    assert np.array_equal(legacy[:-1, :-1], default[1:, 1:])
    assert not legacy[-1].any()
    assert not legacy[:, -1].any()
    # Legacy drops Velodyne x < 0 before projecting, even when the point is in front.
    x_negative = np.array([[-0.1, 0.0, 2.0]])
    assert project_velodyne(x_negative, P, 6, 8).any()
    assert not project_velodyne(x_negative, P, 6, 8, legacy=True).any()


def test_calib_files_round_trip(tmp_path):
    R = np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6], [0.7, 0.8, 0.9]])
    write_calib_file(
        tmp_path / "c.txt", {"calib_time": "09-Jan-2012 13:57:47", "R": R, "T": [1.5, -2e-3, 7.0]}
    )
    text = (tmp_path / "c.txt").read_text()
    assert text.splitlines()[1] == "R: " + format_calib_value(R)
    data = read_calib_file(tmp_path / "c.txt")
    assert set(data) == {"R", "T"}
    assert np.array_equal(data["R"].reshape(3, 3), R)
    assert np.array_equal(data["T"], [1.5, -2e-3, 7.0])
    assert format_calib_value(721.5377) == "7.215377e+02"


def test_read_kitti_calibration_and_the_velodyne_to_image_chain(tmp_path):
    P_rect = np.array([[100.0, 0.0, 50.0, 6.0], [0.0, 100.0, 20.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    R_rect = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    velo_R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    write_calib_file(
        tmp_path / "calib_cam_to_cam.txt", {"S_rect_02": [104, 32], "R_rect_00": R_rect, "P_rect_02": P_rect}
    )
    write_calib_file(tmp_path / "calib_velo_to_cam.txt", {"R": velo_R, "T": [0.1, 0.2, 0.3]})
    calib = read_kitti_calibration(tmp_path, camera=2)
    assert calib.image_size == (32, 104)
    assert np.array_equal(calib.intrinsics, P_rect[:, :3])
    x = np.array([2.0, 1.0, 0.5])  # a Velodyne point
    expected = P_rect @ np.append(R_rect @ (velo_R @ x + [0.1, 0.2, 0.3]), 1.0)
    assert np.allclose(velodyne_to_image(calib) @ np.append(x, 1.0), expected)
    with pytest.raises(DataFileError, match=r"calib_cam_to_cam\.txt: has no S_rect_03 entry"):
        read_kitti_calibration(tmp_path, camera=3)


def test_velodyne_bin_is_float32_n_by_4(tmp_path):
    points = np.arange(12, dtype=np.float64).reshape(3, 4) / 7
    write_velodyne(tmp_path / "scan.bin", points)
    raw = (tmp_path / "scan.bin").read_bytes()
    assert len(raw) == 3 * 4 * 4
    assert np.array_equal(np.frombuffer(raw, dtype="<f4").reshape(3, 4), points.astype(np.float32))
    assert np.array_equal(read_velodyne(tmp_path / "scan.bin"), points.astype(np.float32))
    with pytest.raises(ValueError, match="points"):
        write_velodyne(tmp_path / "bad.bin", np.zeros((3, 3)))


def test_projection_checks():
    with pytest.raises(ValueError, match="points"):
        project_velodyne(np.zeros((4, 2)), P, 3, 5)
    with pytest.raises(ValueError, match="velo_to_image"):
        project_velodyne(np.zeros((4, 3)), np.eye(3), 3, 5)
    calib = KittiCalibration(P, np.eye(3), np.eye(4), (3, 5))
    assert np.array_equal(velodyne_to_image(calib), P)
    points = np.array([[0.0, 0.0, 2.0], [0.1, 0.0, 1.0]])
    assert np.array_equal(project_velodyne(points, calib), project_velodyne(points, P, 3, 5))
    with pytest.raises(ValueError, match="height and width"):
        project_velodyne(points, P)
