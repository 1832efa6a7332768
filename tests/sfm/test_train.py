import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from depthnormal.losses import ObjectiveConfig
from depthnormal.sfm import train as train_module
from depthnormal.sfm.checkpoint import load_checkpoint, save_checkpoint
from depthnormal.sfm.cli import build_parser, main
from depthnormal.sfm.commands import config_from_args
from depthnormal.sfm.train import StepBatchSampler, TrainConfig, TrainingDivergedError, train


def tiny(tmp_path: Path, **changes) -> TrainConfig:
    base = TrainConfig(
        height=32,
        width=104,
        train_sequences=2,
        frames_per_sequence=6,
        val_sequences=1,
        net_width=0.125,
        stage1_steps=6,
        stage2_steps=4,
        out_dir=str(tmp_path / "run"),
        val_every=0,
        preview_every=0,
        checkpoint_every=5,
    )
    return dataclasses.replace(base, **changes)


def test_smoke_run_lowers_the_loss_and_writes_its_outputs(tmp_path):
    # The loss first rises for a few steps (near-identity warps sample every source at
    # pixel centers, kinks of the bilinear interpolant, so first steps overshoot), then falls.
    # Un-normalized depth: at this tiny size its loss falls faster in 60 steps (1.12 -> 0.92 against
    # 1.10 -> 1.04 normalized, mostly the explainability term); the loop is what is tested here.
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


def test_resume_reproduces_the_uninterrupted_losses(tmp_path):
    straight = train(tiny(tmp_path / "a"), progress=False)
    first = train(tiny(tmp_path / "b", stage1_steps=5, stage2_steps=0), progress=False)
    resumed = train(tiny(tmp_path / "b"), resume=first.checkpoint, progress=False)
    assert len(straight.losses) == 10
    assert first.losses + resumed.losses == straight.losses
    a = load_checkpoint(straight.checkpoint)
    b = load_checkpoint(resumed.checkpoint)
    assert a["step"] == b["step"] == 10
    for key in a["disp_net"]:
        assert torch.equal(a["disp_net"][key], b["disp_net"][key])


def test_resume_refuses_a_different_configuration(tmp_path):
    first = train(tiny(tmp_path, stage1_steps=2, stage2_steps=0), progress=False)
    with pytest.raises(ValueError, match="net_width"):
        train(tiny(tmp_path, net_width=0.25), resume=first.checkpoint, progress=False)


def test_checkpoints_from_before_the_newer_fields_resume_with_their_behavior(tmp_path):
    first = train(tiny(tmp_path, stage1_steps=2, stage2_steps=0, normalize_depth=False), progress=False)
    state = load_checkpoint(first.checkpoint)
    for key in ("frame_stride", "normalize_depth", "warmup_steps", "max_grad_norm"):
        del state["config"][key]  # as written before these options existed
    save_checkpoint(first.checkpoint, state)
    resumed = train(tiny(tmp_path, normalize_depth=False), resume=first.checkpoint, progress=False)
    assert resumed.steps == 10
    with pytest.raises(ValueError, match="normalize_depth"):
        train(tiny(tmp_path), resume=first.checkpoint, progress=False)


def test_ablations_can_share_stage_one_exactly(tmp_path):
    ablation = {**TrainConfig().objective, "layer_alpha": 0.0, "normal_smoothness": False}
    straight = train(tiny(tmp_path / "a", objective=ablation), progress=False)
    shared = train(tiny(tmp_path / "b", stage2_steps=0), progress=False)  # the default objective
    forked = train(tiny(tmp_path / "c", objective=ablation), resume=shared.checkpoint, progress=False)
    assert shared.losses + forked.losses == straight.losses
    # Options that act in stage 1, or a checkpoint already in stage 2, may not change.
    with pytest.raises(ValueError, match="objective"):
        train(
            tiny(tmp_path / "d", objective={**ablation, "smoothness_alpha": 0.0}),
            resume=shared.checkpoint,
            progress=False,
        )
    with pytest.raises(ValueError, match="objective"):
        train(tiny(tmp_path / "e", stage1_steps=3), resume=forked.checkpoint, progress=False)


def test_warmup_ramps_the_learning_rate_and_clipping_bounds_the_step(tmp_path, monkeypatch):
    rates, norms = [], []
    real_step = torch.optim.Adam.step

    def spy(self, *args, **kwargs):
        rates.append(self.param_groups[0]["lr"])
        grads = [p.grad for group in self.param_groups for p in group["params"] if p.grad is not None]
        norms.append(torch.linalg.vector_norm(torch.stack([g.norm() for g in grads])).item())
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(torch.optim.Adam, "step", spy)
    train(tiny(tmp_path, stage1_steps=5, stage2_steps=1, warmup_steps=4, max_grad_norm=1e-3), progress=False)
    assert rates == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3])
    assert max(norms) <= 1e-3 * (1 + 1e-4)
    # Resuming mid-warm-up continues the same ramp: the rate is a function of the step.
    rates.clear()
    first = train(tiny(tmp_path / "b", stage1_steps=2, stage2_steps=0, warmup_steps=4), progress=False)
    train(
        tiny(tmp_path / "b", stage1_steps=5, stage2_steps=1, warmup_steps=4),
        resume=first.checkpoint,
        progress=False,
    )
    assert rates == pytest.approx([2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3])


def test_normalized_depth_makes_the_loss_blind_to_the_depth_scale():
    torch.manual_seed(0)
    config = TrainConfig(height=32, width=104, net_width=0.125)
    disp_net, pose_net = train_module.build_models(config)
    batch = {
        "target": torch.rand(2, 3, 32, 104),
        "sources": torch.rand(2, 2, 3, 32, 104),
        "intrinsics": torch.tensor([[60.0, 0, 52], [0, 60.0, 16], [0, 0, 1]]).expand(2, 3, 3),
    }

    class Scaled(torch.nn.Module):  # the same network with every disparity times 3
        def forward(self, image):
            return [3.0 * d for d in disp_net(image)]

    objective = train_module.DepthNormalLoss(config.objective_config(2))
    for normalize, same in ((True, True), (False, False)):
        a, _, _ = train_module.training_step(disp_net, pose_net, objective, batch, normalize_depth=normalize)
        b, _, _ = train_module.training_step(Scaled(), pose_net, objective, batch, normalize_depth=normalize)
        assert torch.allclose(a, b, rtol=1e-5) is same
    _, _, predictions = train_module.training_step(disp_net, pose_net, objective, batch, normalize_depth=True)
    for depth in predictions["depths"]:
        assert torch.allclose(depth.mean(dim=(-2, -1)), torch.ones(2, 1))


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


def test_nan_guard_names_the_step_and_the_term(tmp_path, monkeypatch):
    real = train_module.training_step

    def poisoned(*args, **kwargs):
        total, terms, predictions = real(*args, **kwargs)
        terms = dict(terms, smoothness=terms["smoothness"] * float("nan"))
        return total, terms, predictions

    monkeypatch.setattr(train_module, "training_step", poisoned)
    with pytest.raises(TrainingDivergedError, match=r"step 0: loss term 'smoothness' is nan"):
        train(tiny(tmp_path), progress=False)


def test_step_sampler_is_a_function_of_the_step_and_partitions_ranks():
    full = StepBatchSampler(20, 2, seed=3, start_step=0, end_step=25, world_size=2)
    r0 = list(StepBatchSampler(20, 2, seed=3, start_step=0, end_step=25, rank=0, world_size=2))
    r1 = list(StepBatchSampler(20, 2, seed=3, start_step=0, end_step=25, rank=1, world_size=2))
    for step in range(25):
        assert r0[step] == full.indices(step)
        assert not set(r0[step]) & set(r1[step])
    epoch0 = sorted(i for step in range(5) for i in r0[step] + r1[step])
    assert epoch0 == list(range(20))  # one epoch visits every snippet once
    assert r0[:5] != r0[5:10]  # a new order each epoch
    with pytest.raises(ValueError, match="fewer than one step"):
        StepBatchSampler(3, 2, seed=0, start_step=0, end_step=1, world_size=2)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["train", "--data", "kitti"], "data_dir"),
        (["train", "--data", "kitti", "--data-dir", "/nonexistent/prepared"], "train.txt not found"),
        (["train", "--height", "100"], "multiple of 8"),
        (["train", "--family", "desert"], "family"),
        (["train", "--stage1-steps", "0", "--stage2-steps", "0"], "stage1_steps"),
        (["train", "--smoothness-order", "3"], "smoothness_order"),
        (["evaluate", "/nonexistent/checkpoint.pt"], "checkpoint not found"),
    ],
)
def test_bad_configurations_stop_with_a_clear_message(argv, message, capsys, tmp_path):
    assert main([*argv, "--out-dir", str(tmp_path)] if argv[0] == "train" else argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "checkpoint.pt").exists()


def test_unknown_option_is_an_argparse_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--learning-rate-typo", "1e-3", "--stage1-steps", "1", "--stage2-steps", "0"])
    assert exc.value.code == 2
    assert "unrecognized arguments" in capsys.readouterr().err


def test_empty_kitti_dataset_stops_before_training(tmp_path, capsys):
    (tmp_path / "train.txt").write_text("")
    assert (
        main(["train", "--data", "kitti", "--data-dir", str(tmp_path), "--out-dir", str(tmp_path / "r")]) == 2
    )
    assert "lists no snippets" in capsys.readouterr().err


def test_cli_train_then_evaluate_synthetic(tmp_path, capsys):
    run = tmp_path / "run"
    args = [
        "train",
        "--height",
        "32",
        "--width",
        "104",
        "--train-sequences",
        "2",
        "--frames-per-sequence",
        "6",
        "--val-sequences",
        "1",
        "--net-width",
        "0.125",
        "--stage1-steps",
        "3",
        "--stage2-steps",
        "2",
        "--out-dir",
        str(run),
        "--no-progress",
        "--no-normal-smoothness",
        "--layer-alpha",
        "0",
    ]
    assert main(args) == 0
    saved = json.loads((run / "config.json").read_text())
    assert saved["objective"] == {
        "ssim_weight": 0.85,  # the quick recipe's ...
        "smoothness_weight": 0.01,
        "normal_weight": 0.02,
        "normal_smoothness": False,  # ... and the command line's
        "layer_alpha": 0.0,
    }
    assert main(["evaluate", str(run / "checkpoint.pt"), "--scenes", "2"]) == 0
    out = capsys.readouterr().out
    assert "| model |" in out
    assert "| constant (train-set mean) |" in out
    results = json.loads((run / "eval_synthetic" / "metrics.json").read_text())["results"]
    assert set(results) == {"model", "constant (train-set mean)"}
    assert results["model"]["images"] == 2.0


WORKER = """
import hashlib, os, sys
from depthnormal.sfm.train import TrainConfig, train

config = TrainConfig(height=32, width=104, train_sequences=2, frames_per_sequence=6, val_sequences=1,
                     net_width=0.125, stage1_steps=3, stage2_steps=2, out_dir=sys.argv[1], val_every=0,
                     preview_every=0, checkpoint_every=0, batch_size=2)
result = train(config, progress=False)
rank = int(os.environ["RANK"])
models = (result.disp_net, result.pose_net)
weights = b"".join(p.detach().numpy().tobytes() for m in models for p in m.parameters())
with open(os.path.join(sys.argv[1], f"rank{rank}.txt"), "w") as f:
    f.write(hashlib.sha256(weights).hexdigest() + " " + repr(result.losses))
"""


def test_torchrun_two_processes_train_and_agree_on_the_weights(tmp_path):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    run = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node",
        "2",
        "--master_port",
        "29561",
        str(script),
        str(run),
    ]
    done = subprocess.run(
        cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"), timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (h0, losses0), (h1, losses1) = ((run / f"rank{r}.txt").read_text().split(" ", 1) for r in (0, 1))
    assert h0 == h1  # DistributedDataParallel keeps the replicas identical
    assert losses0 != losses1  # each process trained on its own share of the batches
    assert (run / "checkpoint.pt").is_file()


def test_recipes_give_the_paper_and_the_quick_settings():
    quick, paper = TrainConfig(), TrainConfig.from_recipe("paper")
    assert TrainConfig.from_recipe("quick") == quick
    assert (paper.height, paper.width, paper.net_width, paper.batch_size) == (128, 416, 1.0, 4)
    assert (paper.learning_rate, paper.beta1, paper.beta2) == (2e-4, 0.9, 0.999)
    # The paper's objective is ObjectiveConfig's defaults; the quick one adds SSIM.
    assert paper.objective_config(2) == ObjectiveConfig()
    assert quick.objective_config(2).ssim_weight == 0.85
    assert paper.objective_config(1).depth_normal is False
    merged = TrainConfig.from_recipe("quick", objective={"layer_alpha": 0.0}, stage1_steps=7)
    assert merged.objective == {
        "ssim_weight": 0.85,
        "smoothness_weight": 0.01,
        "normal_weight": 0.02,
        "layer_alpha": 0.0,
    }
    assert merged.stage1_steps == 7
    with pytest.raises(ValueError, match="recipe"):
        TrainConfig.from_recipe("fast")


def test_cli_recipe_then_config_then_options(tmp_path):
    parser = build_parser()
    paper = config_from_args(parser.parse_args(["train", "--recipe", "paper", "--ssim-weight", "0.5"]))
    assert (paper.height, paper.net_width, paper.learning_rate) == (128, 1.0, 2e-4)
    assert paper.objective == {"ssim_weight": 0.5}
    saved = tmp_path / "config.json"
    saved.write_text(TrainConfig.from_recipe("paper", stage1_steps=11).to_json())
    # A saved config is complete: it replaces the (default) quick recipe, options override it.
    loaded = config_from_args(parser.parse_args(["train", "--config", str(saved), "--stage2-steps", "3"]))
    assert loaded == TrainConfig.from_recipe("paper", stage1_steps=11, stage2_steps=3)
