"""benchmarks/objective_terms.py: the objective's terms, with and without the explainability masks."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from benchmarks import objective_terms
from depthnormal.losses import ObjectiveConfig
from depthnormal.sfm.cli import main
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

TINY = ["--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress", "--batch-size", "2"]  # fmt: skip


def test_the_masks_alone_part_the_two_photometric_terms(tmp_path: Path, capsys) -> None:
    video = write_frames(tmp_path / "video", render_sequence("room", 2, 6, height=24, width=72))
    argv = [
        "train",
        "--data",
        "frames",
        "--data-dir",
        str(video.frames),
        "--height",
        "24",
        "--width",
        "72",
        *TINY,
    ]
    assert main([*argv, "--out-dir", str(tmp_path / "masks")]) == 0
    assert main([*argv, "--no-explainability", "--out-dir", str(tmp_path / "none")]) == 0
    checkpoints = [tmp_path / "masks" / "checkpoint.pt", tmp_path / "none" / "checkpoint.pt"]
    masked, unmasked = objective_terms.objective_terms(checkpoints, batches=2, stage=2)
    assert masked["photometric"] != pytest.approx(masked["photometric_unmasked"], rel=1e-3)
    assert masked["explainability"] > 0
    assert unmasked["photometric"] == pytest.approx(unmasked["photometric_unmasked"], rel=1e-12)
    assert "explainability" not in unmasked or unmasked["explainability"] == 0
    assert 0 < unmasked["photometric_minimum"] != pytest.approx(unmasked["photometric_unmasked"], rel=1e-3)
    assert 0 <= unmasked["automask_kept"] <= 1
    extra = ("total", "automask_kept", "photometric_unmasked", "photometric_minimum")
    parts = sum(v for k, v in unmasked.items() if k not in extra)
    assert unmasked["total"] >= parts - 1e-9  # unweighted terms: the total weighs the regularisers down
    objective_terms.main([*map(str, checkpoints), "--batches", "2"])
    assert f"{masked['total']:.5f}" in capsys.readouterr().out


def test_the_automask_keeps_what_the_true_geometry_explains_and_drops_a_camera_at_rest() -> None:
    seq = render_sequence("street", 0, 3, height=48, width=64)
    batch = {
        "target": seq.images[1:2],
        "sources": seq.images[0::2].unsqueeze(0),
        "intrinsics": seq.intrinsics[None],
    }
    true_poses = torch.stack([seq.relative_pose(1, 0), seq.relative_pose(1, 2)]).unsqueeze(0)
    depth = seq.depth[1:2]
    config = ObjectiveConfig(depth_normal=False, ssim_weight=0.85)
    kept = objective_terms.automask_kept(config, batch, depth, true_poses)
    assert kept > 0.5
    assert objective_terms.automask_kept(config, batch, depth, true_poses.flip(1)) < kept / 2  # poses swapped
    at_rest = {**batch, "sources": seq.images[1:2].expand(2, -1, -1, -1).unsqueeze(0)}  # frames unchanged
    assert objective_terms.automask_kept(config, at_rest, depth, true_poses) == 0.0
    layers = objective_terms.automask_kept(ObjectiveConfig(ssim_weight=0.85), batch, depth, true_poses)
    assert layers > 0.5  # through the d-n layers, which keep a street's planes
