"""Starting a run from another run's weights (``init_from``, ``depthnormal train --init-from``)."""

import dataclasses

import pytest
import torch

from depthnormal.sfm import build_models, load_checkpoint, train
from depthnormal.sfm import trainer as trainer_module
from depthnormal.sfm.cli import build_parser, main
from depthnormal.sfm.commands import _config_from_args


def _first_step_weights(monkeypatch):
    """Record the networks' weights as they enter the first training step."""
    seen = {}
    real = trainer_module.training_step

    def recording(disp_net, pose_net, *args, **kwargs):
        if not seen:
            seen["disp_net"] = {k: v.clone() for k, v in disp_net.state_dict().items()}
            seen["pose_net"] = {k: v.clone() for k, v in pose_net.state_dict().items()}
        return real(disp_net, pose_net, *args, **kwargs)

    monkeypatch.setattr(trainer_module, "training_step", recording)
    return seen


def _equal(a, b):
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_run_starts_from_the_checkpoints_weights_with_a_fresh_schedule(
    tiny, stage1_run, tmp_path, monkeypatch
):
    seen = _first_step_weights(monkeypatch)
    source = load_checkpoint(stage1_run.checkpoint)
    config = tiny(tmp_path, init_from=str(stage1_run.checkpoint), stage1_steps=2, stage2_steps=1, seed=7)
    result = train(config, progress=False)
    assert _equal(seen["disp_net"], source["disp_net"])
    assert _equal(seen["pose_net"], source["pose_net"])
    fresh_disp, _ = build_models(config)  # what the run would have started from without init_from
    assert not _equal(seen["disp_net"], fresh_disp.state_dict())
    # The step counter and the schedule start at 0: 2 + 1 steps, not 6 + 2 + 1.
    assert result.steps == 3
    assert len(result.losses) == 3
    saved = load_checkpoint(result.checkpoint)
    assert saved["step"] == 3
    assert saved["config"]["init_from"] == str(stage1_run.checkpoint)


def test_resuming_a_fine_tuning_run_takes_the_weights_from_the_resumed_checkpoint(
    tiny, stage1_run, tmp_path, monkeypatch
):
    first = tmp_path / "first"
    config = tiny(first, init_from=str(stage1_run.checkpoint), stage1_steps=2, stage2_steps=0)
    partial = train(config, progress=False)
    kept = load_checkpoint(partial.checkpoint)["disp_net"]  # the resumed run overwrites the file
    seen = _first_step_weights(monkeypatch)
    longer = dataclasses.replace(config, stage2_steps=2)
    resumed = train(longer, resume=partial.checkpoint, progress=False)
    assert _equal(seen["disp_net"], kept)
    assert resumed.steps == 4  # the run's step count, not 6 + 4
    assert len(resumed.losses) == 2


def test_a_checkpoint_of_other_networks_is_refused_before_any_work(tiny, stage1_run, tmp_path):
    config = tiny(tmp_path, init_from=str(stage1_run.checkpoint), net_width=0.25)
    with pytest.raises(ValueError, match=r"^init_from: the networks of .* do not fit this run: "
                       r"net_width=0.125 there, 0.25 here$"):  # fmt: skip
        train(config, progress=False)
    assert not (tmp_path / "run").exists()
    config = tiny(tmp_path, init_from=str(stage1_run.checkpoint), sequence_length=5, explainability=False)
    with pytest.raises(
        ValueError, match=r"sequence_length=3 there, 5 here; explainability=True there, False here"
    ):
        train(config, progress=False)


def test_a_missing_or_damaged_checkpoint_is_one_line_from_the_cli(tiny_train, tmp_path, one_line_error):
    run = tmp_path / "run"
    assert main(tiny_train(run, "--init-from", str(tmp_path / "none.pt"))) == 2
    assert one_line_error() == f"depthnormal train: error: init_from: {tmp_path / 'none.pt'} does not exist"
    text = tmp_path / "notes.pt"
    text.write_text("not a checkpoint")
    assert main(tiny_train(run, "--init-from", str(text))) == 2
    assert one_line_error().startswith(f"depthnormal train: error: init_from: {text}")
    assert main(tiny_train(run, "--init-from", str(tmp_path))) == 2
    assert one_line_error().endswith(f"init_from: {tmp_path} is not a file")
    assert not run.exists()


def test_the_cli_option_sets_the_field():
    args = build_parser().parse_args(["train", "--init-from", "runs/main/checkpoint.pt"])
    assert _config_from_args(args).init_from == "runs/main/checkpoint.pt"
    args = build_parser().parse_args(["train"])
    assert _config_from_args(args).init_from is None
