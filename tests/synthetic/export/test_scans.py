import numpy as np

from depthnormal.formats.kitti import (
    project_velodyne,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)

H, W = 32, 104


def test_kitti_velodyne_round_trip_reproduces_the_rendered_depth(kitti_tree, export_sequences):
    root, drives = kitti_tree
    calib = read_kitti_calibration(root / "2011_09_26", camera=2)
    P = velodyne_to_image(calib)
    for drive, seq in zip(drives, export_sequences, strict=False):
        for k, t in enumerate(drive.frames):
            scan = read_velodyne(drive.path / "velodyne_points" / "data" / f"{k:010d}.bin")
            assert scan.dtype == np.float32
            assert scan.shape[1] == 4
            sparse = project_velodyne(scan, P, H, W)
            assert np.array_equal(sparse, project_velodyne(scan, calib))  # size from S_rect_02
            hit = sparse > 0
            assert int(hit.sum()) == drive.points_in_view[k]  # every sampled point lands, nothing else
            assert 0.01 < hit.mean() < 0.1  # a few percent of the pixels, like KITTI's scans
            truth = seq.depth[t, 0].double().numpy()
            assert np.all(np.abs(sparse[hit] - truth[hit]) / truth[hit] < 1e-4)
            # The scan also has points outside the view: behind the Velodyne and beyond the image.
            assert len(scan) > drive.points_in_view[k] + 100
            assert (scan[:, 0] < 0).sum() > 50
            rows = np.nonzero(hit.any(axis=1))[0]
            assert len(rows) >= H // 5  # scan lines spread over the image
            assert np.all((scan[:, 3] >= 0) & (scan[:, 3] <= 1))
