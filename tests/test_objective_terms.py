"""benchmarks/objective_terms.py: the objective's terms, with and without the explainability masks."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks import objective_terms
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
    parts = sum(v for k, v in unmasked.items() if k not in ("total", "photometric_unmasked"))
    assert unmasked["total"] >= parts - 1e-9  # unweighted terms: the total weighs the regularisers down
    objective_terms.main([*map(str, checkpoints), "--batches", "2"])
    assert f"{masked['total']:.5f}" in capsys.readouterr().out
