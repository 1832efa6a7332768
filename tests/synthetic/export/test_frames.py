"""The frames-folder writer: frames, calibration and ground truth as written."""

import numpy as np
import pytest
from PIL import Image

from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames
from depthnormal.synthetic.export.frames import depth_to_png16
from depthnormal.viz import to_uint8


@pytest.fixture(scope="module")
def street():
    return render_sequence("street", 2, 3, height=16, width=48)


def test_frames_calibration_and_depth_as_written(street, tmp_path):
    written = write_frames(tmp_path, street, depth_scale=256.0)
    assert written.names == ("000000", "000001", "000002")
    for t, name in enumerate(written.names):
        assert np.array_equal(
            np.asarray(Image.open(written.frames / f"{name}.png")), to_uint8(street.images[t])
        )
        assert np.array_equal(np.load(written.depth / f"{name}.npy"), street.depth[t, 0].numpy())
        with Image.open(written.depth_png / f"{name}.png") as im:
            assert im.mode == "I;16"
            stored = np.asarray(im)
        assert np.array_equal(stored, depth_to_png16(street.depth[t, 0].numpy(), 256.0))
    lines = written.calibration.read_text().splitlines()
    assert lines[0].startswith("#")
    K = street.intrinsics.double()
    assert [float(v) for v in lines[1].split()] == [
        float(K[0, 0]),
        float(K[1, 1]),
        float(K[0, 2]),
        float(K[1, 2]),
    ]
    assert written.calibration.parent == written.frames


def test_jpeg_frames_and_no_ground_truth(street, tmp_path):
    written = write_frames(tmp_path, street, depth=False, depth_png=False, image_format="jpg", quality=90)
    assert written.depth is None
    assert written.depth_png is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames"]
    with Image.open(written.frames / "000001.jpg") as im:
        assert im.format == "JPEG"
        frame = np.asarray(im, dtype=np.float64)
    assert np.abs(frame - to_uint8(street.images[1])).mean() < 10  # lossy, but the same picture


def test_depth_to_png16_rounds_and_leaves_what_does_not_fit_empty():
    depth = np.array([[0.0006, 0.0004, 1.2345], [65.535, 65.5356, -1.0], [np.nan, np.inf, 3.0]])
    assert depth_to_png16(depth, 1000.0).tolist() == [[1, 0, 1234], [65535, 0, 0], [0, 0, 3000]]


def test_bad_options(street, tmp_path):
    with pytest.raises(ValueError, match="image_format must be 'png' or 'jpg'"):
        write_frames(tmp_path, street, image_format="bmp")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="depth_scale must be a finite number > 0"):
        write_frames(tmp_path, street, depth_scale=0.0)
