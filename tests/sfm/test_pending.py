"""A training step without host syncs: values are read every ``log_every`` steps; the guard names the step."""

import csv
import itertools
import re

import pytest
import torch
from helpers import counting_host_reads
from torch import nn

from depthnormal.losses import TERMS
from depthnormal.sfm import TrainingDivergedError, train
from depthnormal.sfm import trainer as trainer_module
from depthnormal.sfm.pending import PendingSteps

# Host reads that never wait for a GPU: the data pipeline's CPU tensors (batch indices, the
# synthetic scenes) and Adam's step counter, which torch keeps on the host.
HOST_SIDE = ("torch/utils/data/", "torch/optim/")


def device_reads(reads):
    return [
        name for name, stack in reads if not any(h in frame.filename for frame in stack for h in HOST_SIDE)
    ]


@pytest.mark.parametrize("log_every", [3, 4])
def test_the_training_loop_reads_values_only_every_log_every_steps(log_every, tiny, tmp_path, monkeypatch):
    real = trainer_module.training_step
    reads_at_step: list[int] = []

    def marking(*args, **kwargs):
        reads_at_step.append(len(device_reads(reads)))
        return real(*args, **kwargs)

    monkeypatch.setattr(trainer_module, "training_step", marking)
    config = tiny(tmp_path, log_every=log_every, val_every=0, preview_every=0, checkpoint_every=0)
    with counting_host_reads(stacks=True) as reads:
        result = train(config, progress=False)
    # reads[k]: the reads between the start of step k + 1 and that of step k + 2.
    between = [b - a for a, b in itertools.pairwise(reads_at_step)]
    for step, count in enumerate(between, start=1):
        if step % log_every:
            assert count == 0, f"step {step}: {count} host reads"
        else:
            assert count > 0, f"step {step}: the pending steps were not read"
    assert len(result.losses) == result.steps == config.total_steps


def test_a_non_finite_step_between_reads_is_named_and_the_steps_before_it_logged(tiny, tmp_path, monkeypatch):
    real = trainer_module.training_step
    calls = []

    def poisoned(*args, **kwargs):
        total, terms, predictions = real(*args, **kwargs)
        calls.append(1)
        if len(calls) == 5:  # read at step 8 (log_every 4), not at step 5
            terms = {**terms, "smoothness": terms["smoothness"] * float("inf")}
            total = sum(terms.values())
        return total, terms, predictions

    monkeypatch.setattr(trainer_module, "training_step", poisoned)
    config = tiny(tmp_path, log_every=4, val_every=0, preview_every=0, checkpoint_every=4)
    with pytest.raises(TrainingDivergedError) as caught:
        train(config, progress=False)
    assert re.fullmatch(
        r"step 5 \(stage 1\): loss term 'smoothness' is (inf|nan); stopping: "
        r"the last checkpoint, .*checkpoint.pt \(step 4\), is kept",
        str(caught.value),
    ), str(caught.value)
    with open(tmp_path / "run" / "train.csv") as f:
        assert [int(row["step"]) for row in csv.DictReader(f)] == [1, 2, 3, 4]


def test_pending_steps_name_the_first_non_finite_gradient_after_finite_losses():
    net = nn.Linear(2, 1)
    pending = PendingSteps(["disp_net", "pose_net"])
    finite = {name: torch.tensor(0.5) for name in TERMS}
    for step in (1, 2, 3):
        net.zero_grad()
        (net(torch.ones(1, 2)).sum() * (float("nan") if step == 2 else 1.0)).backward()
        pending.record(
            step, 1, torch.tensor(2.5), finite, {"disp_net": nn.Linear(1, 1), "pose_net": net}, 0.1 * step
        )
    steps, error = pending.drain()
    assert [s.step for s in steps] == [1]
    assert steps[0].terms == (0.5,) * len(TERMS)
    assert steps[0].total == 2.5
    assert steps[0].seconds == 0.1
    assert str(error) == "step 2 (stage 1): the gradient of pose_net is nan (every loss term finite)"
    assert len(pending) == 0


def test_unchecked_gradients_are_not_reported():
    pending = PendingSteps(["disp_net"])
    pending.record(1, 2, torch.tensor(1.0), {name: torch.tensor(0.2) for name in TERMS}, None, 0.0)
    steps, error = pending.drain()
    assert error is None
    assert [(s.step, s.stage) for s in steps] == [(1, 2)]
