"""benchmarks/relief_gain.py: the relief scaling; its gains -1 and 1 are the reversal check's two depths."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import torch

from benchmarks import relief_gain
from depthnormal.metrics import depth_order
from depthnormal.sfm.cli import main
from depthnormal.sfm.reversal import reverse_depth
from depthnormal.sfm.reversal_command import check_run_frames
from depthnormal.synthetic import render_sequence
from depthnormal.synthetic.export import write_frames

TINY = ["--net-width", "0.125", "--stage1-steps", "2", "--stage2-steps", "1", "--val-every", "0",
        "--preview-every", "0", "--checkpoint-every", "0", "--no-progress"]  # fmt: skip
CHECK = {"stride": 2, "snippets": 2, "steps": 2}


def test_a_gain_scales_the_inverse_depth_about_its_median() -> None:
    depth = torch.rand(2, 1, 5, 7, generator=torch.Generator().manual_seed(0)) + 0.5
    assert torch.allclose(relief_gain.scale_relief(depth, 1.0), depth)
    assert torch.allclose(relief_gain.scale_relief(depth, -1.0), reverse_depth(depth))  # the same clamp too
    inverse, halved = 1.0 / depth, 1.0 / relief_gain.scale_relief(depth, 0.5)
    median = inverse.flatten(1).quantile(0.5, dim=1).view(-1, 1, 1, 1)
    assert torch.allclose(halved - median, 0.5 * (inverse - median), atol=1e-6)
    assert float(depth_order(relief_gain.scale_relief(depth, -0.5), depth)) == pytest.approx(-1.0)


def test_gains_minus_one_and_one_score_as_the_check_does(tmp_path: Path, capsys) -> None:
    video = write_frames(tmp_path / "video", render_sequence("room", 2, 6, height=24, width=72))
    argv = ["train", "--data", "frames", "--data-dir", str(video.frames), "--height", "24", "--width", "72"]
    assert main([*argv, *TINY, "--out-dir", str(tmp_path / "run")]) == 0
    checkpoint = tmp_path / "run" / "checkpoint.pt"
    rows = relief_gain.relief_rows(checkpoint, tmp_path / "video", (-1.0, 1.0), **CHECK)
    check = check_run_frames(checkpoint, **CHECK)
    assert rows[0]["photometric"] == pytest.approx(check.reversed, rel=1e-9)
    assert rows[1]["photometric"] == pytest.approx(check.own, rel=1e-9)
    assert rows[0]["depth_order"] == pytest.approx(-rows[1]["depth_order"], abs=1e-6)
    options = ["--gains", "-1", "1", "--stride", "2", "--snippets", "2", "--steps", "2"]
    relief_gain.main([str(checkpoint), "--video", str(tmp_path / "video"), *options])
    printed = capsys.readouterr().out
    assert re.search(rf"\| \+1\.0 +\| {check.own:.4f} ", printed)
    assert re.search(rf"\| -1\.0 +\| {check.reversed:.4f} ", printed)
    with pytest.raises(SystemExit):
        relief_gain.main([str(checkpoint), "--video", str(tmp_path / "video"), "--gains", "0"])
