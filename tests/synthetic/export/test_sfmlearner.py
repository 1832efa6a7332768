import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import sfmlearner_folder, write_sfmlearner
from depthnormal.viz import to_uint8

H, W = 32, 104


@pytest.mark.parametrize("image_format", ["png", "jpg"])
def test_sfmlearner_tree(tmp_path, export_sequences, image_format):
    lists = write_sfmlearner(tmp_path, export_sequences, image_format=image_format, val_fraction=0.34)
    folders = [sfmlearner_folder(s) for s in export_sequences]
    assert folders == ["street_0000000", "room_0000001", "street_0000002"]
    expected = {f"{f} {t:06d}" for f in folders for t in (1, 2)}
    train = (tmp_path / "train.txt").read_text().splitlines()
    val = (tmp_path / "val.txt").read_text().splitlines()
    assert train == lists["train"]
    assert val == lists["val"]
    assert set(train).isdisjoint(val)
    assert set(train) | set(val) == expected
    assert {line.split()[0] for line in val} == {folders[-1]}  # whole export_sequences, the last ones
    for seq, folder in zip(export_sequences, folders, strict=True):
        for t in (1, 2):
            strip = np.asarray(Image.open(tmp_path / folder / f"{t:06d}.{image_format}"))
            assert strip.shape == (H, 3 * W, 3)
            frames = np.concatenate([to_uint8(seq.images[i]) for i in (t - 1, t, t + 1)], axis=1)
            error = np.abs(strip.astype(float) - frames).mean()
            assert error == 0 if image_format == "png" else error < 4.0
            cam = (tmp_path / folder / f"{t:06d}_cam.txt").read_text().strip().split(",")
            assert len(cam) == 9
            assert torch.equal(torch.tensor([float(v) for v in cam]).view(3, 3), seq.intrinsics.double())
    assert not list(tmp_path.glob("*/000000.*"))
    assert not list(tmp_path.glob("*/000003.*"))


def test_sfmlearner_longer_snippets_and_checks(tmp_path, export_sequences):
    lists = write_sfmlearner(
        tmp_path, export_sequences[:1], sequence_length=3, val_fraction=0.5, image_format="png"
    )
    assert lists["val"] == []  # one sequence stays in training
    seq5 = render_sequence("room", 3, 5, 8, 26)
    write_sfmlearner(tmp_path / "five", [seq5], sequence_length=5, image_format="png")
    assert np.asarray(Image.open(tmp_path / "five" / "room_0000003" / "000002.png")).shape == (8, 5 * 26, 3)
    with pytest.raises(ValueError, match="sequence_length"):
        write_sfmlearner(tmp_path, export_sequences, sequence_length=4)
    with pytest.raises(ValueError, match="fewer than sequence_length"):
        write_sfmlearner(tmp_path, export_sequences, sequence_length=5)
    with pytest.raises(ValueError, match="distinct"):
        write_sfmlearner(tmp_path, [export_sequences[0], export_sequences[0]])
    with pytest.raises(ValueError, match="image_format"):
        write_sfmlearner(tmp_path, export_sequences, image_format="bmp")
