"""Fault injection: run directories, kills, diverging runs.

A used run directory is never rewritten by accident, a refused run changes
nothing, a run killed with SIGKILL (mid-step or mid-checkpoint) resumes with each
step logged once, an unusable output folder is one line before any work, and a
diverging run stops with TrainingDivergedError naming the step and the term,
keeping the last good checkpoint.
"""

import csv
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import torch

from depthnormal.sfm import TrainingDivergedError, load_checkpoint, train
from depthnormal.sfm import trainer as trainer_module
from depthnormal.sfm.cli import main
from depthnormal.sfm.restore import read_run_checkpoint


def snapshot(folder):
    """Every file under ``folder`` with its bytes."""
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def logged_steps(run):
    with open(run / "train.csv") as f:
        return [int(row["step"]) for row in csv.DictReader(f)]


def logged_totals(run):
    with open(run / "train.csv") as f:
        return [np.float32(float(row["total"])) for row in csv.DictReader(f)]


# ---------------------------------------------------------------- run directories


def test_a_used_out_dir_is_refused_without_resume_or_overwrite(tiny_train, tmp_path, one_line_error):
    run = tmp_path / "run"
    assert main(tiny_train(run)) == 0
    (run / "notes.txt").write_text("mine")
    before = snapshot(run)
    assert len(logged_steps(run)) == 10
    assert main(tiny_train(run, "--stage1-steps", "2", "--stage2-steps", "1")) == 2
    line = one_line_error()
    assert (
        f"{run} already holds a run (config.json, checkpoint.pt, train.csv, val.csv, preview_000010.png)"
        in line
    )
    assert f"continue it with --resume {run / 'checkpoint.pt'}" in line
    assert "pass --overwrite to replace it" in line
    assert snapshot(run) == before  # not a byte changed
    # --overwrite replaces the run, and only the run's files.
    assert main(tiny_train(run, "--stage1-steps", "2", "--stage2-steps", "1", "--overwrite")) == 0
    assert logged_steps(run) == [1, 2, 3]
    assert sorted(p.name for p in run.glob("preview_*.png")) == ["preview_000003.png"]
    assert (run / "notes.txt").read_text() == "mine"
    assert load_checkpoint(run / "checkpoint.pt")["step"] == 3


def test_the_library_refuses_a_used_out_dir_too(tiny, straight_run, tmp_path):
    with pytest.raises(ValueError, match="already holds a run"):
        train(tiny(straight_run.checkpoint.parent.parent), progress=False)


def test_a_rejected_resume_changes_nothing(tiny_train, tmp_path, one_line_error):
    run = tmp_path / "run"
    assert main(tiny_train(run, "--stage2-steps", "0")) == 0
    before = snapshot(run)
    checkpoint = str(run / "checkpoint.pt")
    assert main(tiny_train(run, "--resume", checkpoint, "--net-width", "0.25")) == 2
    assert "different configuration: ['net_width']" in one_line_error()
    assert snapshot(run) == before  # config.json included
    # A checkpoint resumed into the folder of another run is refused as well.
    other = tmp_path / "other"
    assert main(tiny_train(other, "--stage1-steps", "1", "--stage2-steps", "0")) == 0
    theirs = snapshot(other)
    assert main(tiny_train(other, "--resume", checkpoint)) == 2
    assert f"{other} holds another run" in one_line_error()
    assert snapshot(other) == theirs


WORKER = r"""
import os, signal, sys
import torch
from depthnormal.sfm import TrainConfig, runlog, train

out, mode = sys.argv[1], sys.argv[2]
if mode == "mid-step":  # killed right after step 7 was logged; the checkpoint holds step 4
    real_log = runlog.RunLogger.log_step

    def log_step(self, step, *args, **kwargs):
        real_log(self, step, *args, **kwargs)
        if step == 7:
            os.kill(os.getpid(), signal.SIGKILL)

    runlog.RunLogger.log_step = log_step
else:  # killed while writing the checkpoint of step 8: a partial temporary file is left
    real_save = torch.save

    def save(obj, f, *args, **kwargs):
        if obj.get("step") == 8:
            f.write(b"PK partial")
            f.flush()
            os.kill(os.getpid(), signal.SIGKILL)
        return real_save(obj, f, *args, **kwargs)

    torch.save = save
config = TrainConfig(height=32, width=104, train_sequences=2, frames_per_sequence=6, val_sequences=1,
                     net_width=0.125, stage1_steps=6, stage2_steps=4, val_every=0, preview_every=0,
                     checkpoint_every=4, log_every=1, out_dir=out)
train(config, progress=False)
"""


@pytest.mark.parametrize("when", ["mid-step", "mid-save"])
def test_after_kill_9_and_resume_train_csv_holds_each_step_once(when, straight_run, tiny_train, tmp_path):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    run = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, str(script), str(run), when],
        capture_output=True,
        text=True,
        # The same thread count as this process: float sums must run in the same order.
        env=dict(os.environ, OMP_NUM_THREADS=str(torch.get_num_threads())),
        timeout=300,
    )
    assert done.returncode == -9, done.stderr[-2000:]
    stale = sorted(p.name for p in run.glob(".checkpoint.pt.*.tmp"))
    assert load_checkpoint(run / "checkpoint.pt")["step"] == 4
    if when == "mid-step":
        assert logged_steps(run) == [1, 2, 3, 4, 5, 6, 7]  # 5-7 will be trained again
        assert not stale
    else:
        assert logged_steps(run) == list(range(1, 9))  # every step up to the checkpoint is on disk
        assert len(stale) == 1
    argv = tiny_train(run, "--resume", str(run / "checkpoint.pt"), "--checkpoint-every", "4")
    assert main(argv) == 0
    assert logged_steps(run) == list(range(1, 11))
    # ... with the losses of the run that was never interrupted.
    assert logged_totals(run) == [np.float32(v) for v in straight_run.losses]
    assert not list(run.glob(".checkpoint.pt.*.tmp"))  # the stale temporary file is gone


def test_a_stale_temporary_checkpoint_is_removed_at_the_next_start(tiny, tmp_path):
    first = train(tiny(tmp_path, stage1_steps=5, stage2_steps=0), progress=False)
    stale = first.checkpoint.parent / ".checkpoint.pt.k1ll3d.tmp"
    stale.write_bytes(b"PK\x03\x04 torn")
    train(tiny(tmp_path, stage2_steps=0), resume=first.checkpoint, progress=False)
    assert not stale.exists()


@pytest.mark.parametrize("where", ["a file", "under a file", "not writable"])
def test_an_unusable_out_dir_is_one_line_before_any_work(
    where, tiny_train, tmp_path, monkeypatch, one_line_error
):
    def no_work(*args, **kwargs):
        raise AssertionError("work started before the out-dir was checked")

    monkeypatch.setattr(trainer_module, "build_datasets", no_work)
    blocker = tmp_path / "blocker"
    blocker.write_text("a file")
    if where == "a file":
        out, expected = blocker, f"out_dir {blocker} is a file, not a folder"
    elif where == "under a file":
        out = blocker / "runs" / "a"
        expected = f"out_dir {out} cannot be created: {blocker} is a file, not a folder"
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        out, expected = locked / "run", f"out_dir {locked / 'run'} is not writable ({locked} is not writable)"
        if os.geteuid() == 0:  # root writes anywhere: pretend the folder is read-only
            real_access = os.access
            monkeypatch.setattr(os, "access", lambda p, mode: False if p == locked else real_access(p, mode))
        else:
            locked.chmod(0o500)
    assert main(tiny_train(out)) == 2
    assert one_line_error() == f"depthnormal train: error: {expected}"
    assert blocker.read_text() == "a file"


def test_evaluate_and_render_check_their_output_folder_first(stage1_run, tmp_path, one_line_error):
    blocker = tmp_path / "blocker"
    blocker.write_text("a file")
    assert main(["evaluate", str(stage1_run.checkpoint), "--out", str(blocker)]) == 2
    assert f"cannot be created: {blocker} is a file" in one_line_error()
    assert main(["render", "--frames", "1", "--height", "16", "--width", "48", "--out", str(blocker)]) == 2
    assert f"--out {blocker} is a file, not a folder" in one_line_error()


def test_a_run_that_fails_its_data_checks_writes_nothing(tiny_train, tmp_path, one_line_error):
    prepared = tmp_path / "prepared"
    prepared.mkdir()
    (prepared / "train.txt").write_text("")
    run = tmp_path / "run"
    assert main(["train", "--data", "kitti", "--data-dir", str(prepared), "--out-dir", str(run)]) == 2
    assert "lists no snippets" in one_line_error()
    assert not run.exists()
    assert main(tiny_train(run, "--batch-size", "64")) == 2  # 8 snippets, fewer than one step needs
    assert "fewer than one step needs" in one_line_error()
    assert not run.exists()


# ---------------------------------------------------------------- divergence

DIVERGED = re.compile(
    r"^depthnormal train: error: training diverged: step (\d+) \(stage 1\): (.*); stopping: "
    r"(the last checkpoint, (.*) \(step (\d+)\), is kept|no checkpoint was written)$"
)


@pytest.mark.parametrize("lr", ["1e4", "1e10", "1e30"])
@pytest.mark.parametrize("every_step", [True, False], ids=["validating", "not validating"])
def test_a_diverging_run_names_the_step_and_the_term_and_keeps_the_last_good_checkpoint(
    lr, every_step, tiny_train, tmp_path, one_line_error
):
    run = tmp_path / "run"
    # Checkpoints every step, and validation and previews every step or never: none of them may
    # see a diverged network, and no checkpoint may hold one.
    often = "1" if every_step else "0"
    argv = tiny_train(
        run, "--learning-rate", lr, "--checkpoint-every", "1", "--val-every", often, "--preview-every", often
    )
    assert main(argv) == 1
    line = one_line_error()
    found = DIVERGED.match(line)
    assert found, line
    step, what = int(found.group(1)), found.group(2)
    before_update = re.fullmatch(
        r"loss term '\w+' is (nan|inf|-inf)"
        r"|the gradient of (disp|pose)_net is (nan|inf) \(every loss term finite\)",
        what,
    )
    after_update = re.fullmatch(
        r"the update made the weights of (disp|pose)_net non-finite \(loss terms and gradients finite\)"
        r"|after the update (disp|pose)_net predicts non-finite values \(loss terms, gradients and weights "
        r"finite\)|the depth network predicts non-finite values on the validation images",
        what,
    )
    assert before_update or after_update, what
    if found.group(3).startswith("no checkpoint"):
        assert step == 1
        assert not (run / "checkpoint.pt").exists()
    else:
        assert found.group(4) == str(run / "checkpoint.pt")
        kept = read_run_checkpoint(run / "checkpoint.pt", resume=True)  # finite weights, complete
        assert kept.step == int(found.group(5)) == step - 1
    # A step whose loss was finite is logged (the checks after the update see it).
    assert logged_steps(run) == list(range(1, step if before_update else step + 1))


def test_the_library_raises_training_diverged_error(tiny, tmp_path):
    with pytest.raises(TrainingDivergedError, match=r"^step \d+ \(stage 1\): "):
        train(tiny(tmp_path, learning_rate=1e30), progress=False)


def test_a_non_finite_gradient_stops_the_run_before_the_update(tiny, tmp_path, monkeypatch):
    real = trainer_module.training_step
    calls = []

    def poisoned(disp_net, *args, **kwargs):
        total, terms, predictions = real(disp_net, *args, **kwargs)
        calls.append(1)
        if len(calls) == 3:  # every term finite, the gradient NaN: d sqrt(x) / dx at 0, times 0
            total = total + torch.sqrt(next(disp_net.parameters()).sum() * 0.0)
        return total, terms, predictions

    monkeypatch.setattr(trainer_module, "training_step", poisoned)
    config = tiny(tmp_path, checkpoint_every=1)
    expected = (
        r"^step 3 \(stage 1\): the gradient of disp_net is nan \(every loss term finite\); "
        rf"stopping: the last checkpoint, {re.escape(config.out_dir)}/checkpoint.pt \(step 2\), is kept$"
    )
    with pytest.raises(TrainingDivergedError, match=expected):
        train(config, progress=False)
    assert read_run_checkpoint(tmp_path / "run" / "checkpoint.pt", resume=True).step == 2
