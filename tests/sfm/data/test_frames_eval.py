"""Evaluation on a frames folder: items against the rendered ground truth, and malformed depth folders."""

import shutil

import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.formats import DataFileError
from depthnormal.sfm.data import size_batches
from depthnormal.sfm.data._io import evaluation_item
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames
from depthnormal.synthetic.export.frames import depth_to_png16
from depthnormal.viz import to_uint8

H, W = 16, 48


@pytest.fixture(scope="module")
def street():
    """A street: its far background lies beyond what a millimetre PNG holds (65.5 m)."""
    return render_sequence("street", 0, 3, height=H, width=W)


@pytest.fixture(scope="module")
def video(street, tmp_path_factory):
    return write_frames(tmp_path_factory.mktemp("video"), street)


def _uint8(image):
    return torch.from_numpy(to_uint8(image)).permute(2, 0, 1).float() / 255.0


def test_npy_items_are_the_rendered_ground_truth(street, video):
    data = FrameFolderEvaluation(video.frames, video.depth)
    assert len(data) == 3
    assert [f.name for f, _ in data.pairs] == ["000000.png", "000001.png", "000002.png"]
    item = data[1]
    assert torch.equal(item["image"], _uint8(street.images[1]))
    assert torch.equal(item["depth"], street.depth[1])
    assert bool(item["valid"].all())
    assert torch.allclose(item["intrinsics"], street.intrinsics.float(), rtol=1e-6)
    # Dense ground truth: the normals of the inpainting path, exactly.
    reference = evaluation_item(item["image"], item["depth"], item["intrinsics"])
    assert torch.equal(item["normals"], reference["normals"])
    assert size_batches(data, 2) == [[0, 1], [2]]


def test_png_items_divide_by_the_scale_and_mark_holes(street, video):
    data = FrameFolderEvaluation(video.frames, video.depth_png, depth_scale=1000.0)
    item = data[0]
    stored = depth_to_png16(street.depth[0, 0].numpy(), 1000.0)
    far = stored == 0
    assert far.any()  # the sky and far facades do not fit in 16 bits at mm
    assert torch.equal(item["depth"][0], torch.from_numpy((stored / 1000.0).astype(np.float32)))
    assert torch.equal(item["valid"][0], torch.from_numpy(~far))
    near = torch.from_numpy(~far)
    assert torch.allclose(item["depth"][0][near], street.depth[0, 0][near], atol=5e-4)
    assert torch.isfinite(item["normals"]).all()


def test_frames_without_ground_truth_are_not_evaluated(video, tmp_path):
    depth = tmp_path / "depth"
    depth.mkdir()
    shutil.copy(video.depth / "000002.npy", depth)
    data = FrameFolderEvaluation(video.frames, depth)
    assert [(f.name, d.name) for f, d in data.pairs] == [("000002.png", "000002.npy")]


def test_several_sequences_match_by_sub_folder(street, video, tmp_path):
    frames, depth = tmp_path / "frames", tmp_path / "depth"
    for name in ("a", "b"):
        shutil.copytree(video.frames, frames / name)
    shutil.copytree(video.depth, depth / "b")
    data = FrameFolderEvaluation(frames, depth)
    assert [f.parent.name for f, _ in data.pairs] == ["b", "b", "b"]
    (depth / "c").mkdir()
    with pytest.raises(DataFileError, match=r"depth/c: matches no sequence folder"):
        FrameFolderEvaluation(frames, depth)


# Malformed ground truth.


@pytest.fixture
def copy(video, tmp_path):
    """A writable copy of the depth folder."""
    depth = tmp_path / "depth"
    shutil.copytree(video.depth, depth)
    return depth


def test_a_map_of_the_wrong_shape_is_named(video, copy):
    np.save(copy / "000001.npy", np.ones((H, W - 1), dtype=np.float32))
    with pytest.raises(
        DataFileError, match=r"000001\.npy: ground-truth depth must have its frame's shape \(16, 48\)"
    ):
        FrameFolderEvaluation(video.frames, copy)


def test_a_map_without_a_frame_and_two_maps_of_one_frame(video, copy):
    np.save(copy / "000009.npy", np.ones((H, W), dtype=np.float32))
    with pytest.raises(DataFileError, match=r"000009\.npy: matches no frame: no 000009\.png"):
        FrameFolderEvaluation(video.frames, copy)
    (copy / "000009.npy").unlink()
    shutil.copy(video.depth_png / "000001.png", copy)
    with pytest.raises(DataFileError, match=r"000001\.png: and 000001\.npy are both ground truth"):
        FrameFolderEvaluation(video.frames, copy, depth_scale=1000.0)


def test_the_depth_scale_is_needed_for_png_maps_only(video):
    with pytest.raises(ValueError, match=r"000000\.png: a 16-bit PNG depth map needs a depth scale"):
        FrameFolderEvaluation(video.frames, video.depth_png)
    with pytest.raises(ValueError, match="depth_scale applies to 16-bit PNG depth maps"):
        FrameFolderEvaluation(video.frames, video.depth, depth_scale=1000.0)
    with pytest.raises(ValueError, match="depth_scale must be a finite number > 0"):
        FrameFolderEvaluation(video.frames, video.depth_png, depth_scale=0.0)


def test_bad_png_and_npy_maps(video, tmp_path, copy):
    png = tmp_path / "png"
    shutil.copytree(video.depth_png, png)
    Image.new("L", (W, H)).save(png / "000001.png")
    with pytest.raises(
        DataFileError, match=r"000001\.png: must be a 16-bit greyscale PNG depth map, got .* 'L'"
    ):
        FrameFolderEvaluation(video.frames, png, depth_scale=1000.0)
    Image.fromarray(np.zeros((H, W), dtype=np.uint16)).save(png / "000001.png")
    data = FrameFolderEvaluation(video.frames, png, depth_scale=1000.0)
    with pytest.raises(DataFileError, match=r"000001\.png: ground-truth depth is 0 everywhere"):
        data[1]
    (copy / "000000.npy").write_bytes(b"garbage")
    with pytest.raises(DataFileError, match=r"000000\.npy: is not a NumPy \.npy array"):
        FrameFolderEvaluation(video.frames, copy)
    bad = np.ones((H, W), dtype=np.float32)
    bad[2, 3] = np.nan
    np.save(copy / "000000.npy", bad)
    data = FrameFolderEvaluation(video.frames, copy)
    with pytest.raises(DataFileError, match=r"000000\.npy: ground-truth depth holds NaN or inf"):
        data[0]


def test_empty_or_missing_depth_folders(video, tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFileError, match=r"empty: holds no ground-truth depth maps"):
        FrameFolderEvaluation(video.frames, tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="nowhere not found"):
        FrameFolderEvaluation(video.frames, tmp_path / "nowhere")
