import pytest
import torch
from helpers import angle_deg, intrinsics, plane_depth, unit

from depthnormal import depth_to_normal
from depthnormal.formats.kitti import (
    project_velodyne,
    read_kitti_calibration,
    read_velodyne,
    velodyne_to_image,
)
from depthnormal.inpaint import fill_invalid_depth, inpaint_depth
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_kitti_raw


def test_plane_is_filled_exactly_inside_known_samples():
    K = intrinsics(60.0, 55.0, 30.0, 20.0)
    depth = plane_depth(unit([0.2, -0.6, -1.0]), -3.0, K, 40, 60)
    known = torch.zeros_like(depth, dtype=torch.bool)
    known[..., ::5, :] = True
    known[..., :, ::7] = True
    known[..., :, -1] = True
    known[..., -1, :] = True
    filled = inpaint_depth(depth, known, alpha=0.0, iterations=200)
    assert float(((filled - depth).abs() / depth).max()) < 1e-9
    normals = depth_to_normal(filled, K)
    assert float(angle_deg(normals, depth_to_normal(depth, K)).max()) < 1e-5


def test_measured_pixels_are_kept_and_image_edges_stop_the_smoothing():
    K = intrinsics(60.0, 60.0, 29.5, 19.5)
    left = plane_depth(unit([0.3, 0.0, -1.0]), -3.0, K, 40, 60)
    right = plane_depth(unit([-0.3, 0.0, -1.0]), -6.0, K, 40, 60)
    cols = torch.arange(60).view(1, 1, 1, 60)
    depth = torch.where(cols < 30, left, right)
    image = torch.where(cols < 30, 0.2, 0.9).expand(1, 3, 40, 60).double()
    known = torch.zeros_like(depth, dtype=torch.bool)
    known[..., ::6, 2::5] = True  # sparse samples; none on the two columns at the step
    known[..., :, [0, 59]] = True
    blind = inpaint_depth(depth, known, alpha=0.0, iterations=150)
    guided = inpaint_depth(depth, known, image, alpha=50.0, iterations=150)
    assert torch.equal(guided[known], depth[known])
    near = (cols >= 25) & (cols < 35)
    err_blind = ((blind - depth).abs() / depth)[near.expand_as(depth)].mean()
    err_guided = ((guided - depth).abs() / depth)[near.expand_as(depth)].mean()
    assert err_guided < 0.1 * err_blind


def test_velodyne_normals_beat_the_plain_fill_at_kitti_size(tmp_path):
    # The paper's normal ground truth: inpaint the projected Velodyne depth, then take normals.
    seq = render_sequence("street", 1, 2, height=128, width=416)
    drive = write_kitti_raw(tmp_path, [seq])[0]
    calib = read_kitti_calibration(drive.path.parent)
    scan = read_velodyne(drive.path / "velodyne_points" / "data" / "0000000001.bin")
    sparse = torch.from_numpy(project_velodyne(scan, velodyne_to_image(calib), 128, 416)).float()[None, None]
    known = sparse > 0
    K, image, truth = seq.intrinsics.float(), seq.images[1:2], seq.normals[1:2]
    errors = {}
    for name, dense in {
        "inpaint": inpaint_depth(sparse, known, image),
        "fill": fill_invalid_depth(sparse, known),
    }.items():
        errors[name] = float(angle_deg(depth_to_normal(dense, K, image), truth)[:, None][known].median())
    # Measured: 8.5 deg (inpaint) against tens of degrees for the flat plateaus of the fill.
    assert errors["inpaint"] < 12.0
    assert errors["fill"] > 2 * errors["inpaint"]


def test_inpaint_bad_inputs():
    with pytest.raises(ValueError, match="valid"):
        inpaint_depth(torch.ones(1, 1, 4, 4), torch.zeros(1, 1, 4, 4, dtype=torch.bool))
    with pytest.raises(ValueError, match="valid"):
        inpaint_depth(torch.ones(1, 1, 4, 4), torch.ones(1, 1, 4, 5, dtype=torch.bool))
    with pytest.raises(ValueError, match="image"):
        inpaint_depth(
            torch.ones(1, 1, 4, 4), torch.ones(1, 1, 4, 4, dtype=torch.bool), torch.ones(1, 3, 4, 5)
        )
