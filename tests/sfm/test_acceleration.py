"""The trainer's speed options compute the same step (up to rounding) as the eager float32 step."""

import dataclasses

import pytest
import torch

from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import (
    PAPER,
    QUICK,
    RECIPES,
    TrainConfig,
    acceleration,
    build_models,
    train,
    training_step,
)
from depthnormal.sfm.acceleration import grad_scaler, make_adam, precision_context, resolve_precision
from depthnormal.sfm.checkpoint import check_resumable


def tiny_batch():
    g = torch.Generator().manual_seed(0)
    K = torch.tensor([[30.0, 0.0, 51.5], [0.0, 30.0, 15.5], [0.0, 0.0, 1.0]])
    return {
        "target": torch.rand(2, 3, 32, 104, generator=g),
        "sources": torch.rand(2, 2, 3, 32, 104, generator=g),
        "intrinsics": K.expand(2, 3, 3),
    }


@pytest.mark.parametrize("precision", ["bf16", "fp16"])
def test_mixed_precision_runs_the_networks_in_half_and_the_objective_in_float32(precision):
    disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
    objective = DepthNormalLoss()
    batch = tiny_batch()
    reference, ref_terms, _ = training_step(disp_net, pose_net, objective, batch)
    total, terms, predictions = training_step(disp_net, pose_net, objective, batch, precision=precision)
    assert total.dtype == torch.float32
    assert all(d.dtype == torch.float32 for d in predictions["depths"])
    assert predictions["pose_vec"].dtype == torch.float32
    # The networks' half arithmetic changes the answer by its rounding only.
    assert float(total.detach()) == pytest.approx(float(reference.detach()), rel=5e-2)
    assert float(total.detach()) != float(reference.detach())  # the networks ran in half precision
    for name, value in terms.items():
        assert float(value.detach()) == pytest.approx(float(ref_terms[name].detach()), rel=1e-1, abs=1e-4), (
            name
        )


def test_the_precision_context_is_autocast_only_for_half_types():
    layer = torch.nn.Conv2d(3, 4, 3)
    x = torch.rand(1, 3, 8, 8)
    with precision_context("fp32", torch.device("cpu")):
        assert layer(x).dtype == torch.float32
    with precision_context("bf16", torch.device("cpu")):
        assert layer(x).dtype == torch.bfloat16
    assert grad_scaler("fp32", torch.device("cpu")) is None
    assert grad_scaler("bf16", torch.device("cpu")) is None
    assert isinstance(grad_scaler("fp16", torch.device("cpu")), torch.amp.GradScaler)


@pytest.mark.parametrize("implementation", ["foreach", "fused"])
def test_every_adam_implementation_makes_the_same_update(implementation):
    torch.manual_seed(0)
    weights = [torch.nn.Parameter(torch.randn(5, 3)), torch.nn.Parameter(torch.randn(7))]
    copies = [torch.nn.Parameter(w.detach().clone()) for w in weights]
    reference = make_adam(weights, "for-loop", lr=1e-2, betas=(0.9, 0.999), eps=1e-8)
    other = make_adam(copies, implementation, lr=1e-2, betas=(0.9, 0.999), eps=1e-8)
    for step in range(3):
        for params, opt in ((weights, reference), (copies, other)):
            opt.zero_grad()
            sum((p * (step + 1.0)).square().sum() for p in params).backward()
            opt.step()
    for a, b in zip(weights, copies, strict=True):
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def run(tiny, folder, **changes):
    return train(tiny(folder, **changes), progress=False)


def test_channels_last_and_every_adam_train_as_the_default_does(tiny, tmp_path):
    assert QUICK.adam == PAPER.adam == "fused"  # the default: the fastest, the same update
    reference = run(tiny, tmp_path / "reference")
    for name, options in {
        "fast": {"channels_last": True, "adam": "foreach"},
        "loop": {"adam": "for-loop"},
    }.items():
        other = run(tiny, tmp_path / name, **options)
        assert other.steps == reference.steps
        assert other.losses == pytest.approx(reference.losses, rel=1e-4)


@pytest.mark.parametrize("precision", ["bf16", "fp16"])
def test_a_mixed_precision_run_trains_with_float32_weights(tiny, tmp_path, precision):
    reference = run(tiny, tmp_path / "reference")
    mixed = run(tiny, tmp_path / precision, precision=precision)
    assert mixed.steps == reference.steps
    assert all(torch.isfinite(torch.tensor(mixed.losses)))
    assert mixed.losses[0] == pytest.approx(reference.losses[0], rel=5e-2)
    assert all(p.dtype == torch.float32 for p in mixed.disp_net.parameters())


@pytest.mark.parametrize(
    ("options", "networks_compiled"),
    [
        ({"compile_objective": True}, 0),
        ({"compile": True}, 2),
        ({"compile": True, "compile_objective": True}, 2),
    ],
)
def test_compile_objective_compiles_both_stages_objectives_and_no_network(
    tiny, tmp_path, monkeypatch, options, networks_compiled
):
    compiled_objectives, compiled_networks = [], []

    def record_compile(model, *args, **kwargs):  # the model itself: the eager step, recorded
        compiled_objectives.append(model)
        return model

    monkeypatch.setattr(torch, "compile", record_compile)
    monkeypatch.setattr(torch.nn.Module, "compile", lambda net, *a, **k: compiled_networks.append(net))
    run(tiny, tmp_path / "run", **options)
    assert len(compiled_networks) == networks_compiled
    # First the preflight's probe (a plain function), then the two stages' objectives.
    probe, *objectives = compiled_objectives
    assert not isinstance(probe, torch.nn.Module)
    assert [type(o) for o in objectives] == [DepthNormalLoss, DepthNormalLoss]
    # Stage 1's objective is Eq. 7, stage 2's Eq. 9.
    assert [o.config.depth_normal for o in objectives] == [False, True]


def test_nothing_is_compiled_by_default(tiny, tmp_path, monkeypatch):
    calls = []
    monkeypatch.setattr(torch, "compile", lambda model, *a, **k: calls.append(model) or model)
    monkeypatch.setattr(torch.nn.Module, "compile", lambda net, *a, **k: calls.append(net))
    assert not QUICK.compile_objective
    assert not PAPER.compile_objective
    run(tiny, tmp_path / "run")
    assert calls == []


@pytest.mark.slow
def test_a_run_with_the_compiled_objective_trains_as_the_eager_one(tiny, tmp_path):
    # Both stages: the compiled Eq. 9 objective (the d-n layers and losses through inductor).
    short = {"stage1_steps": 2, "stage2_steps": 3}
    reference = run(tiny, tmp_path / "reference", **short)
    compiled = run(tiny, tmp_path / "compiled", compile_objective=True, **short)
    assert compiled.steps == reference.steps
    assert compiled.losses == pytest.approx(reference.losses, rel=1e-3)


@pytest.mark.slow
def test_a_compiled_run_trains_as_the_eager_one(tiny, tmp_path):
    # Stage 1 only: compiling the full objective takes many minutes on a small CPU.
    reference = run(tiny, tmp_path / "reference", stage2_steps=0)
    compiled = run(tiny, tmp_path / "compiled", stage2_steps=0, compile=True)
    assert compiled.losses == pytest.approx(reference.losses, rel=1e-3)


def test_speed_options_other_than_precision_may_change_on_resume():
    saved = TrainConfig(stage2_steps=0)
    changes = ({"compile": True}, {"compile_objective": True}, {"channels_last": True}, {"adam": "fused"})
    for change in changes:
        check_resumable(saved, dataclasses.replace(saved, **change), step=1500)
    with pytest.raises(ValueError, match="precision"):
        check_resumable(saved, dataclasses.replace(saved, precision="bf16"), step=1500)


def test_unknown_speed_options_are_refused():
    with pytest.raises(ValueError, match="precision must be one of"):
        TrainConfig(precision="fp8")
    with pytest.raises(ValueError, match="adam must be one of"):
        TrainConfig(adam="lion")


@pytest.mark.parametrize("native", [True, False])
def test_auto_precision_is_bfloat16_only_where_it_is_native(native, monkeypatch):
    monkeypatch.setattr(acceleration, "native_bfloat16", lambda device: native)
    cpu = torch.device("cpu")
    assert resolve_precision("auto", cpu) == ("bf16" if native else "fp32")
    for concrete in ("fp32", "bf16", "fp16"):  # asked for explicitly, kept whatever the device
        assert resolve_precision(concrete, cpu) == concrete
    with precision_context("auto", cpu):
        dtype = torch.nn.Linear(4, 4)(torch.rand(2, 4)).dtype
    assert dtype == (torch.bfloat16 if native else torch.float32)
    assert grad_scaler("auto", cpu) is None  # auto never means float16
    # The step runs the networks as the resolved precision does, to the bit.
    disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
    batch = tiny_batch()
    auto, _, _ = training_step(disp_net, pose_net, DepthNormalLoss(), batch, precision="auto")
    resolved, _, _ = training_step(
        disp_net, pose_net, DepthNormalLoss(), batch, precision="bf16" if native else "fp32"
    )
    assert torch.equal(auto, resolved)


def test_the_paper_recipe_asks_for_bfloat16_where_native_and_resumes_across_devices():
    assert RECIPES["paper"].precision == "auto"
    assert RECIPES["quick"].precision == "fp32"
    # What is checked on resume is the option asked for, not what a device made of it.
    saved = TrainConfig(stage2_steps=0, precision="auto")
    check_resumable(saved, dataclasses.replace(saved), step=10)
    with pytest.raises(ValueError, match="precision"):
        check_resumable(saved, dataclasses.replace(saved, precision="bf16"), step=10)
    assert acceleration.native_bfloat16(torch.device("cpu")) in (True, False)
