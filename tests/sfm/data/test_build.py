import dataclasses

from depthnormal.sfm import QUICK
from depthnormal.sfm.data import KittiPrepared, build_datasets
from depthnormal.synthetic import SyntheticEvaluation, SyntheticSnippets, render_sequence
from depthnormal.synthetic.export import write_sfmlearner


def test_synthetic_data_of_a_configuration():
    small = {"train_sequences": 2, "frames_per_sequence": 5, "height": 16, "width": 48}
    config = dataclasses.replace(QUICK, family="mixed", frame_stride=2, val_sequences=1, **small)
    train_set, val_set = build_datasets(config)
    assert isinstance(train_set, SyntheticSnippets)
    assert isinstance(val_set, SyntheticEvaluation)
    assert train_set.families == ("street", "room")
    assert len(train_set) == 2  # one snippet of stride 2 per 5-frame sequence
    assert len(val_set) == 1
    _, none = build_datasets(dataclasses.replace(config, val_sequences=0))
    assert none is None


def test_kitti_data_of_a_configuration(tmp_path):
    seqs = [render_sequence("street", s, 3, height=16, width=48) for s in (0, 1)]
    write_sfmlearner(tmp_path, seqs, val_fraction=0.5)
    config = dataclasses.replace(QUICK, data="kitti", data_dir=str(tmp_path), height=8, width=24)
    train_set, val_set = build_datasets(config)
    assert isinstance(train_set, KittiPrepared)
    assert train_set[0]["target"].shape == (3, 8, 24)
    assert val_set is None  # val.txt lists snippets, but none with ground truth
