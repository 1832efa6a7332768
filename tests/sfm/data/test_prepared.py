import pytest
import torch

from depthnormal.geometry import scale_intrinsics
from depthnormal.sfm.data import KittiPrepared, KittiPreparedEvaluation
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_sfmlearner


def test_sfmlearner_tree_from_the_writer_loads(kitti_size, tmp_path):
    H, W = kitti_size
    seqs = [render_sequence("room", s, 4, height=H, width=W) for s in (0, 1)]
    lines = write_sfmlearner(tmp_path, seqs, val_fraction=0.5, image_format="png")
    train = KittiPrepared(tmp_path, "train", size=(H // 2, W // 2))
    item = train[0]
    assert len(train) == len(lines["train"])
    assert item["target"].shape == (3, H // 2, W // 2)
    assert torch.allclose(item["intrinsics"], scale_intrinsics(seqs[0].intrinsics.float(), 2.0), atol=1e-4)
    at_size = KittiPrepared(tmp_path, "train")[0]
    assert torch.allclose(at_size["target"], seqs[0].images[1], atol=1 / 255 + 1e-6)
    with pytest.raises(ValueError, match=r"no val snippet .* has ground-truth depth"):
        KittiPreparedEvaluation(tmp_path, "val")


def test_prepared_loader_bad_inputs(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"train\.txt not found"):
        KittiPrepared(tmp_path)
    (tmp_path / "train.txt").write_text("folder 000001\n")
    with pytest.raises(ValueError, match="sequence_length must be odd and >= 3, got 2"):
        KittiPrepared(tmp_path, sequence_length=2)
    with pytest.raises(ValueError, match="split must be 'train' or 'val'"):
        KittiPrepared(tmp_path, "test")  # type: ignore[arg-type]
    with pytest.raises(FileNotFoundError, match="no strip folder/000001"):
        KittiPrepared(tmp_path)[0]
