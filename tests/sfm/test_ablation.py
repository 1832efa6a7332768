import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from depthnormal.sfm import (
    ABLATIONS,
    BASELINE_ROW,
    FULL_ROW,
    QUICK,
    mean_curve,
    results_from_summary,
    steps_to_reach,
    summarize_ablations,
)

ROOT = Path(__file__).resolve().parents[2]


def fake_metrics(abs_rel: float, normal_median: float) -> dict[str, float]:
    keys = (
        "abs_rel",
        "sq_rel",
        "rmse",
        "rmse_log",
        "a1",
        "a2",
        "a3",
        "normal_mean",
        "normal_median",
        "normal_within_11.25",
        "normal_within_22.5",
        "normal_within_30",
    )
    values = dict.fromkeys(keys, 0.5)
    values.update(abs_rel=abs_rel, normal_median=normal_median)
    return values


def test_the_ablations_are_the_table_1_rows_as_objective_options():
    names = list(ABLATIONS)
    assert (names[0], names[-1]) == (BASELINE_ROW, FULL_ROW)
    assert len(names) == 5
    objectives = {
        name: dataclasses.replace(QUICK.objective, **options) for name, options in ABLATIONS.items()
    }
    assert objectives[FULL_ROW] == QUICK.objective
    assert objectives[BASELINE_ROW].depth_normal is False
    assert objectives["Ours (smooth no gradient)"].smoothness_alpha == 0.0
    assert objectives["Ours (no img grad for d-n)"].layer_alpha == 0.0
    assert objectives["Ours (no normal smooth)"].normal_smoothness is False


def test_steps_to_reach_and_the_seed_mean_curve():
    assert steps_to_reach([(10, 0.5), (20, 0.3), (30, 0.2)], 0.3) == 20
    assert steps_to_reach([(10, 0.5)], 0.3) is None
    # Only steps every seed validated at are averaged.
    assert mean_curve([[(10, 0.4), (20, 0.2)], [(10, 0.2), (30, 0.1)]]) == [(10, pytest.approx(0.3))]
    assert mean_curve([]) == []


def test_summary_tables_average_over_seeds_and_time_the_full_model():
    curves = {BASELINE_ROW: [(10, 0.5), (20, 0.4)], FULL_ROW: [(10, 0.45), (20, 0.3)]}
    by_seed = {
        seed: {
            name: {"test": fake_metrics(value + 0.01 * seed, 30.0 + seed), "curve": curves.get(name, [])}
            for name, value in ((BASELINE_ROW, 0.2), (FULL_ROW, 0.1), ("Ours (d-n alpha = 10)", 0.15))
        }
        for seed in (0, 1)
    }
    sweep = {"10.0": "Ours (d-n alpha = 10)", "25.5": FULL_ROW}
    tables, summary = summarize_ablations({"street": by_seed}, sweep)
    assert "| Ours (full) | 0.105 ± 0.007 |" in tables  # mean and sample std of 0.10, 0.11
    assert "alpha = 10.0" in tables
    assert "alpha = 25.5" in tables
    # The full model first reaches the baseline's final validation Abs Rel (0.4) at step 20.
    assert summary["street"]["steps_to_reach_baseline_final"] == {"full": 20, "baseline": 20}
    rst, _ = summarize_ablations({"street": by_seed}, {"10.0": "Ours (d-n alpha = 10)"}, fmt="rst")
    assert ".. list-table::" in rst
    assert "     - 0.105 ± 0.007" in rst
    # Tables rebuilt from the JSON summary alone are the same tables.
    again, _ = summarize_ablations(results_from_summary(summary), sweep)
    assert again == tables


def test_a_metric_some_run_lacks_leaves_its_cell_empty():
    without_normals = {k: v for k, v in fake_metrics(0.2, 30.0).items() if not k.startswith("normal")}
    tables, _ = summarize_ablations({"kitti": {0: {FULL_ROW: {"test": without_normals, "curve": []}}}}, {})
    assert "| Ours (full) | 0.200 | 0.500 |" in tables
    assert "| Ours (full) |  |  |  |  |  |" in tables


@pytest.mark.slow
def test_quick_reproduction_runs_end_to_end(tmp_path):
    subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "reproduce.py"), "--quick", "--out", str(tmp_path)],
        check=True,
        cwd=ROOT,
    )
    text = (tmp_path / "results.md").read_text()
    for name in (
        "Ours (full)",
        "Ours (no d-n) = Eq. 7 baseline",
        "constant (train-set mean)",
        "alpha = 10.0",
    ):
        assert name in text
    assert (tmp_path / "abs_rel_vs_steps.png").stat().st_size > 1000
