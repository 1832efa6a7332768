import json
import re
from pathlib import Path

import pytest
import torch

from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import (
    TrainConfig,
    TrainingDivergedError,
    build_models,
    learning_rate_at,
    train,
    training_step,
)
from depthnormal.sfm import trainer as trainer_module
from depthnormal.sfm.pending import PendingSteps


def test_smoke_run_lowers_the_loss_and_writes_its_outputs(tiny, tmp_path):
    # The loss first rises for a few steps (near-identity warps sample every source at
    # pixel centers, kinks of the bilinear interpolant, so first steps overshoot), then falls.
    # Un-normalized depth: at this tiny size its loss falls faster in 60 steps (mostly the
    # explainability term); the loop is what is tested here.
    config = tiny(tmp_path, stage1_steps=60, stage2_steps=10, train_sequences=1, normalize_depth=False)
    result = train(config, progress=False)
    assert result.steps == 70
    first, last = sum(result.losses[:5]) / 5, sum(result.losses[55:60]) / 5  # both in stage 1
    assert last < 0.9 * first
    run = Path(config.out_dir)
    assert json.loads((run / "config.json").read_text())["stage1_steps"] == 60
    rows = (run / "train.csv").read_text().splitlines()
    assert rows[0].startswith("step,stage,total,photometric")
    assert len(rows) == 71
    stages = [int(r.split(",")[1]) for r in rows[1:]]
    assert stages[:60] == [1] * 60
    assert stages[60:] == [2] * 10
    # Stage 1 is Eq. 7: no gradient-matching or normal-smoothness term; stage 2 has them.
    gradient = [float(r.split(",")[6]) for r in rows[1:]]
    assert all(g == 0 for g in gradient[:60])
    assert all(g > 0 for g in gradient[60:])
    assert (run / "checkpoint.pt").is_file()
    assert list(run.glob("preview_*.png"))
    assert set(result.validation) >= {"abs_rel", "a1", "normal_mean"}


def test_warmup_ramps_the_learning_rate_and_clipping_bounds_the_step(tiny, tmp_path, monkeypatch):
    rates, norms = [], []
    real_step = torch.optim.Adam.step

    def spy(self, *args, **kwargs):
        rates.append(self.param_groups[0]["lr"])
        grads = [p.grad for group in self.param_groups for p in group["params"] if p.grad is not None]
        norms.append(torch.linalg.vector_norm(torch.stack([g.norm() for g in grads])).item())
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.Adam, "step", spy)
    train(
        tiny(
            tmp_path,
            stage1_steps=5,
            stage2_steps=1,
            warmup_steps=4,
            max_grad_norm=1e-3,
            lr_decay_fraction=0.0,
        ),
        progress=False,
    )
    assert rates == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3])
    assert max(norms) <= 1e-3 * (1 + 1e-4)
    # Resuming mid-warm-up continues the same ramp: the rate is a function of the step.
    rates.clear()
    first = train(
        tiny(tmp_path / "b", stage1_steps=2, stage2_steps=0, warmup_steps=4, lr_decay_fraction=0.0),
        progress=False,
    )
    train(
        tiny(tmp_path / "b", stage1_steps=5, stage2_steps=1, warmup_steps=4, lr_decay_fraction=0.0),
        resume=first.checkpoint,
        progress=False,
    )
    assert rates == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3])


def test_learning_rate_without_warmup_or_decay_is_constant():
    config = TrainConfig(learning_rate=3e-4, lr_decay_fraction=0.0)
    assert [learning_rate_at(config, s) for s in (0, 1, 1000, 1799)] == [3e-4] * 4


@pytest.mark.parametrize("stage2_steps", [0, 300, 5000])
def test_the_learning_rate_decays_from_the_end_of_stage_1_whatever_stage_2(stage2_steps):
    config = TrainConfig(
        learning_rate=1e-3, stage1_steps=1000, stage2_steps=stage2_steps, lr_decay_fraction=0.2
    )
    rates = [learning_rate_at(config, s) for s in range(config.total_steps)]
    assert rates[:800] == [1e-3] * 800
    assert rates[800:] == pytest.approx([1e-4] * (config.total_steps - 800), rel=1e-12)


def test_normalized_depth_makes_the_loss_blind_to_the_depth_scale():
    torch.manual_seed(0)
    config = TrainConfig(height=32, width=104, net_width=0.125)
    disp_net, pose_net = build_models(config)
    batch = {
        "target": torch.rand(2, 3, 32, 104),
        "sources": torch.rand(2, 2, 3, 32, 104),
        "intrinsics": torch.tensor([[60.0, 0, 52], [0, 60.0, 16], [0, 0, 1]]).expand(2, 3, 3),
    }

    class Scaled(torch.nn.Module):  # the same network with every disparity times 3
        def forward(self, image):
            return [3.0 * d for d in disp_net(image)]

    objective = DepthNormalLoss(config.stage_objective(2))
    for normalize, same in ((True, True), (False, False)):
        a, _, _ = training_step(disp_net, pose_net, objective, batch, normalize_depth=normalize)
        b, _, _ = training_step(Scaled(), pose_net, objective, batch, normalize_depth=normalize)
        assert torch.allclose(a, b, rtol=1e-5) is same
    _, _, predictions = training_step(disp_net, pose_net, objective, batch, normalize_depth=True)
    for depth in predictions["depths"]:
        assert torch.allclose(depth.mean(dim=(-2, -1)), torch.ones(2, 1))


def test_models_follow_the_configuration():
    config = TrainConfig(sequence_length=5, net_width=0.125, explainability=False, translation_scale=0.1)
    disp_net, pose_net = build_models(config)
    assert (disp_net.width, pose_net.width) == (0.125, 0.125)
    assert (pose_net.num_sources, pose_net.explainability) == (4, False)
    assert pose_net.output_scale.tolist() == pytest.approx([0.1] * 3 + [0.01] * 3)
    again, _ = build_models(config)  # seeded by config.seed
    assert all(torch.equal(a, b) for a, b in zip(disp_net.parameters(), again.parameters(), strict=True))


def test_nan_guard_names_the_step_and_the_term(tiny, tmp_path, monkeypatch):
    real = trainer_module.training_step

    def poisoned(*args, **kwargs):
        total, terms, predictions = real(*args, **kwargs)
        terms = dict(terms, smoothness=terms["smoothness"] * float("nan"))
        return total, terms, predictions

    monkeypatch.setattr(trainer_module, "training_step", poisoned)
    # Steps are counted as train.csv counts them: the first is step 1.
    with pytest.raises(TrainingDivergedError, match=r"^step 1 \(stage 1\): loss term 'smoothness' is nan"):
        train(tiny(tmp_path), progress=False)


def test_a_network_that_outputs_nan_is_reported_by_the_guard_not_by_an_input_check():
    disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
    with torch.no_grad():
        next(disp_net.parameters()).fill_(float("nan"))
    K = torch.tensor([[30.0, 0.0, 35.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])
    images = {"target": torch.rand(1, 3, 24, 72), "sources": torch.rand(1, 2, 3, 24, 72)}
    batch = {**images, "intrinsics": K[None]}
    total, terms, _ = training_step(disp_net, pose_net, DepthNormalLoss(), batch)
    assert not bool(torch.isfinite(total))
    pending = PendingSteps(["disp_net"])
    pending.record(7, 2, total, terms, None, seconds=0.0)
    steps, error = pending.drain()
    assert steps == []
    assert isinstance(error, TrainingDivergedError)
    assert re.match(r"step 7 \(stage 2\): loss term '\w+' is nan$", str(error)), str(error)
