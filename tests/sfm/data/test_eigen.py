import pytest
import torch

from depthnormal.sfm.data import EIGEN_TEST_SCENES, KittiEigenTest


def test_eigen_test_scene_list():
    assert len(EIGEN_TEST_SCENES) == 28
    assert "2011_09_26_drive_0002" in EIGEN_TEST_SCENES
    assert "2011_09_26_drive_0001" not in EIGEN_TEST_SCENES


def test_eigen_ground_truth_is_the_rendered_depth_at_laser_pixels(raw_tree, kitti_size):
    H, W = kitti_size
    root, sequences, drives = raw_tree
    lines = [f"2011_09_26/2011_09_26_drive_0002_sync/image_02/data/{i:010d}.png" for i in (1, 3)]
    lines.append("2011_09_26/2011_09_26_drive_0002_sync 0000000004")  # the other list format
    test_set = KittiEigenTest(root, lines)
    assert len(test_set) == 3
    seq, drive = sequences[1], drives[1]
    for index, written in enumerate((1, 3, 4)):
        item = test_set[index]
        truth = seq.depth[drive.frames[written]]
        mask = item["valid"]
        assert int(mask.sum()) > 50
        assert torch.allclose(item["depth"][mask], truth[mask].float(), rtol=1e-5)
        assert torch.allclose(item["image"], seq.images[drive.frames[written]], atol=1 / 255 + 1e-6)
        # Normals of the inpainted sparse ground truth, as the paper builds them (their accuracy
        # at a realistic size is measured in test_inpaint.py).
        assert torch.allclose(item["normals"].norm(dim=0), torch.ones(H, W), atol=1e-5)


def test_eigen_file_list_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="file list not found"):
        KittiEigenTest(tmp_path, tmp_path / "missing.txt")
    (tmp_path / "empty.txt").write_text("\n")
    with pytest.raises(ValueError, match="the Eigen file list is empty"):
        KittiEigenTest(tmp_path, tmp_path / "empty.txt")
