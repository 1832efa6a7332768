import dataclasses
import json
import re

import pytest
import torch

import depthnormal
from depthnormal.sfm import CHECKPOINT_FORMAT, load_checkpoint, load_config, save_checkpoint, train
from depthnormal.sfm.checkpoint import check_resumable
from depthnormal.sfm.cli import main

VERSION = depthnormal.__version__


def refusal(path, by: str, written: str, use: str) -> str:
    return (
        f"{path} was written by {by} ({written}); this is depthnormal {VERSION} "
        f"(format {CHECKPOINT_FORMAT}): retrain, or use {use} to evaluate it"
    )


def test_resume_reproduces_the_uninterrupted_losses(tiny, straight_run, tmp_path):
    first = train(tiny(tmp_path, stage1_steps=5, stage2_steps=0), progress=False)
    resumed = train(tiny(tmp_path), resume=first.checkpoint, progress=False)
    assert len(straight_run.losses) == 10
    assert first.losses + resumed.losses == straight_run.losses
    a = load_checkpoint(straight_run.checkpoint)
    b = load_checkpoint(resumed.checkpoint)
    assert a["step"] == b["step"] == 10
    for key in a["disp_net"]:
        assert torch.equal(a["disp_net"][key], b["disp_net"][key])


def test_resume_refuses_a_different_configuration(tiny, stage1_run, tmp_path):
    with pytest.raises(ValueError, match=r"different configuration: \['net_width'\]"):
        train(tiny(tmp_path, net_width=0.25), resume=stage1_run.checkpoint, progress=False)
    with pytest.raises(ValueError, match=r"different configuration: \['normalize_depth', 'seed'\]"):
        train(tiny(tmp_path, seed=1, normalize_depth=False), resume=stage1_run.checkpoint, progress=False)


def test_ablations_can_share_stage_one_exactly(tiny, stage1_run, tmp_path):
    base = tiny(tmp_path).objective
    ablation = dataclasses.replace(base, layer_alpha=0.0, normal_smoothness=False)
    straight = train(tiny(tmp_path / "a", objective=ablation), progress=False)
    forked = train(tiny(tmp_path / "c", objective=ablation), resume=stage1_run.checkpoint, progress=False)
    assert stage1_run.losses + forked.losses == straight.losses
    # Options that act in stage 1, or a checkpoint already in stage 2, may not change.
    with pytest.raises(ValueError, match="objective"):
        train(
            tiny(tmp_path / "d", objective=dataclasses.replace(ablation, smoothness_alpha=0.0)),
            resume=stage1_run.checkpoint,
            progress=False,
        )
    with pytest.raises(ValueError, match="objective"):
        train(tiny(tmp_path / "e", stage1_steps=3), resume=forked.checkpoint, progress=False)


def test_fields_that_cannot_change_the_results_may_differ(tiny, tmp_path):
    saved = tiny(tmp_path, stage2_steps=0)
    free = dataclasses.replace(
        saved,
        out_dir="elsewhere",
        log_every=1,
        val_every=3,
        val_batches=2,
        preview_every=7,
        checkpoint_every=9,
        max_minutes=1.0,
        num_workers=1,
        stage1_steps=8,
        stage2_steps=5,
    )
    check_resumable(saved, free, step=6)
    with pytest.raises(ValueError, match=r"\['learning_rate'\]"):
        check_resumable(saved, dataclasses.replace(free, learning_rate=1e-4), step=6)


def test_checkpoint_and_config_json_carry_the_format_and_the_version(stage1_run):
    state = load_checkpoint(stage1_run.checkpoint)
    assert state["format"] == CHECKPOINT_FORMAT
    assert isinstance(CHECKPOINT_FORMAT, int)
    assert state["depthnormal_version"] == VERSION
    assert {"step", "disp_net", "pose_net", "optimizer", "rng", "config"} <= set(state)
    path = stage1_run.checkpoint.parent / "config.json"
    saved = json.loads(path.read_text())
    assert (saved["format"], saved["depthnormal_version"]) == (CHECKPOINT_FORMAT, VERSION)
    assert load_config(path).to_dict() == state["config"]


@pytest.mark.parametrize(
    ("header", "by", "written", "use"),
    [
        (
            {"format": 1, "depthnormal_version": "0.1.0"},
            "depthnormal 0.1.0",
            "checkpoint format 1",
            "depthnormal 0.1.0",
        ),
        (
            {"format": CHECKPOINT_FORMAT + 1, "depthnormal_version": "9.0.0"},
            "depthnormal 9.0.0",
            f"checkpoint format {CHECKPOINT_FORMAT + 1}",
            "depthnormal 9.0.0",
        ),
        (  # the pre-release checkpoints
            {"format": "depthnormal-train-1"},
            "an earlier depthnormal",
            "checkpoint format depthnormal-train-1",
            "the depthnormal that wrote it",
        ),
        ({}, "an earlier depthnormal", "no checkpoint format", "the depthnormal that wrote it"),
    ],
)
def test_a_checkpoint_of_another_format_is_refused_in_one_line(
    stage1_run, tiny, tmp_path, capsys, header, by, written, use
):
    state = load_checkpoint(stage1_run.checkpoint)
    del state["format"], state["depthnormal_version"]
    old = tmp_path / "old.pt"
    torch.save({**state, **header}, old)
    expected = refusal(old, by, written, use)
    with pytest.raises(ValueError, match=f"^{re.escape(expected)}$"):
        load_checkpoint(old)
    with pytest.raises(ValueError, match=re.escape(expected)):
        train(tiny(tmp_path), resume=old, progress=False)
    assert main(["evaluate", str(old)]) == 2
    err = capsys.readouterr().err
    assert err == f"depthnormal evaluate: error: {expected}\n"


def test_an_old_config_json_is_refused(tmp_path, capsys):
    old = tmp_path / "config.json"
    old.write_text(json.dumps({"height": 64, "width": 208, "objective": {}}))
    expected = refusal(old, "an earlier depthnormal", "no checkpoint format", "the depthnormal that wrote it")
    with pytest.raises(ValueError, match=f"^{re.escape(expected)}$"):
        load_config(old)
    assert main(["train", "--config", str(old), "--out-dir", str(tmp_path / "run")]) == 2
    assert capsys.readouterr().err == f"depthnormal train: error: {expected}\n"
    assert not (tmp_path / "run").exists()


def test_a_checkpoint_missing_a_field_is_an_error_not_a_default(tiny, stage1_run, tmp_path):
    state = load_checkpoint(stage1_run.checkpoint)
    del state["config"]["normalize_depth"]
    edited = save_checkpoint(tmp_path / "edited.pt", state)
    with pytest.raises(ValueError, match=r"TrainConfig options missing: \['normalize_depth'\]"):
        train(tiny(tmp_path), resume=edited, progress=False)


def test_interrupted_checkpoint_write_leaves_the_previous_file(tmp_path, monkeypatch):
    path = tmp_path / "ckpt.pt"
    save_checkpoint(path, {"step": 1, "weights": torch.ones(3)})

    def broken_save(obj, f, *args, **kwargs):
        f.write(b"partial bytes")
        raise KeyboardInterrupt("killed while writing")

    monkeypatch.setattr(torch, "save", broken_save)
    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(path, {"step": 2, "weights": torch.zeros(3)})
    monkeypatch.undo()
    assert load_checkpoint(path)["step"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt.pt"]  # no temporary file left behind


def test_unreadable_files_are_one_line_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="checkpoint not found"):
        load_checkpoint(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="is not a PyTorch checkpoint file"):
        load_checkpoint(tmp_path / "junk.pt")
    torch.save([1, 2], tmp_path / "list.pt")
    with pytest.raises(ValueError, match=r"is not a depthnormal checkpoint \(it holds a list, not a dict\)"):
        load_checkpoint(tmp_path / "list.pt")
    (tmp_path / "config.json").write_text("{")
    with pytest.raises(ValueError, match="is not JSON"):
        load_config(tmp_path / "config.json")
