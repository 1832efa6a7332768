import pytest
import torch
from torch.utils.data import DataLoader

from depthnormal import inverse_warp
from depthnormal.synthetic import (
    EVAL_SEED_OFFSET,
    SyntheticEvaluation,
    SyntheticSnippets,
    eval_seeds,
    render_sequence,
    train_seeds,
)

H, W = 32, 104


@pytest.fixture(scope="module")
def snippets():
    return SyntheticSnippets(2, 6, sequence_length=5, height=H, width=W, base_seed=7)


def test_snippet_layout_and_contents(snippets):
    assert len(snippets) == 2 * (6 - 4)
    item = snippets[3]  # sequence 1, center frame 3
    assert item["seed"] == 8
    assert item["frame"] == 3
    seq = render_sequence("room", 8, 6, H, W)  # families alternate: sequence 1 is a room
    assert torch.equal(item["target"], seq.images[3])
    assert torch.equal(item["sources"], seq.images[torch.tensor([1, 2, 4, 5])])
    assert torch.equal(item["depth"], seq.depth[3])
    assert torch.equal(item["normals"], seq.normals[3])
    assert torch.equal(item["intrinsics"], seq.intrinsics)
    for k, s in enumerate((1, 2, 4, 5)):
        assert torch.allclose(item["poses"][k], seq.relative_pose(3, s), atol=1e-6)
    assert item["sources"].shape == (4, 3, H, W)
    assert item["poses"].shape == (4, 4, 4)
    assert torch.equal(snippets[-1]["target"], snippets[len(snippets) - 1]["target"])


def test_snippet_poses_warp_sources_onto_the_target(snippets):
    item = snippets[0]
    for k in (1, 2):  # the nearest neighbors
        warped, valid = inverse_warp(
            item["sources"][k : k + 1], item["depth"][None], item["poses"][k : k + 1], item["intrinsics"]
        )
        error = (warped - item["target"][None]).abs().mean(1, keepdim=True)[valid]
        assert valid.double().mean().item() > 0.5
        assert error.median().item() < 0.01


def test_snippets_are_reproducible_and_batch(snippets):
    again = SyntheticSnippets(2, 6, sequence_length=5, height=H, width=W, base_seed=7)
    for key in ("target", "sources", "poses", "depth"):
        assert torch.equal(again[2][key], snippets[2][key])
    batch = next(iter(DataLoader(snippets, batch_size=3)))
    assert batch["sources"].shape == (3, 4, 3, H, W)
    assert batch["seed"].tolist() == [7, 7, 8]


def test_evaluation_set_is_held_out():
    data = SyntheticEvaluation(3, frames_per_scene=2, height=16, width=52, families=("street",))
    assert len(data) == 6
    assert [data[i]["seed"] for i in range(0, 6, 2)] == [
        EVAL_SEED_OFFSET,
        EVAL_SEED_OFFSET + 1,
        EVAL_SEED_OFFSET + 2,
    ]
    item = data[3]
    seq = render_sequence("street", EVAL_SEED_OFFSET + 1, 2, 16, 52)
    assert item["frame"] == 1
    assert torch.equal(item["image"], seq.images[1])
    assert torch.equal(item["depth"], seq.depth[1])
    assert item["planar"].dtype == torch.bool
    assert item["normals"].shape == (3, 16, 52)


def test_train_and_eval_seed_ranges_never_overlap():
    assert set(train_seeds(1000, base_seed=0)).isdisjoint(eval_seeds(1000, base_seed=0))
    for base in (0, 17, 999_000):
        train = train_seeds(1000, base_seed=base)
        assert max(train) < EVAL_SEED_OFFSET <= min(eval_seeds(1000, base_seed=base))
    with pytest.raises(ValueError, match="disjoint"):
        train_seeds(10, base_seed=EVAL_SEED_OFFSET - 5)
    with pytest.raises(ValueError, match="base_seed"):
        eval_seeds(2, base_seed=-1)


def test_frame_stride_skips_frames_and_keeps_the_poses_exact():
    strided = SyntheticSnippets(1, 9, sequence_length=3, height=H, width=W, base_seed=8, frame_stride=3)
    assert len(strided) == 9 - 2 * 3
    item = strided[1]  # center frame 3 + 1
    seq = render_sequence("street", 8, 9, H, W)
    assert item["frame"] == 4
    assert torch.equal(item["target"], seq.images[4])
    assert torch.equal(item["sources"], seq.images[torch.tensor([1, 7])])
    for k, s in enumerate((1, 7)):
        assert torch.allclose(item["poses"][k], seq.relative_pose(4, s), atol=1e-6)
    with pytest.raises(ValueError, match=r"frames_per_sequence must be >= \(sequence_length - 1\) \* frame_"):
        SyntheticSnippets(1, 6, sequence_length=3, height=8, width=8, frame_stride=3)
    with pytest.raises(ValueError, match="frame_stride"):
        SyntheticSnippets(1, 6, sequence_length=3, height=8, width=8, frame_stride=0)


def test_dataset_checks():
    with pytest.raises(ValueError, match="sequence_length"):
        SyntheticSnippets(1, 5, sequence_length=4, height=8, width=8)
    with pytest.raises(ValueError, match="frames_per_sequence"):
        SyntheticSnippets(1, 2, sequence_length=3, height=8, width=8)
    with pytest.raises(ValueError, match="families"):
        SyntheticSnippets(1, 3, height=8, width=8, families=("moon",))
    with pytest.raises(ValueError, match="num_scenes"):
        SyntheticEvaluation(0, height=8, width=8)
    data = SyntheticEvaluation(1, height=8, width=26)
    with pytest.raises(IndexError, match="index"):
        data[1]


def test_progress_bar_does_not_change_the_data(capsys):
    quiet = SyntheticEvaluation(2, height=8, width=26)
    loud = SyntheticEvaluation(2, height=8, width=26, progress=True)
    assert "rendering evaluation scenes" in capsys.readouterr().err
    assert torch.equal(quiet[1]["image"], loud[1]["image"])
