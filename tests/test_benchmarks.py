"""The benchmark scripts: the GPU script's commands on the CPU at a tiny size, depth_relief, disparity_head.

``benchmarks/bench_gpu.sh`` runs only where a CUDA GPU is, which is rarely where the
code changes; these tests keep its commands in step with the scripts they call
(variant names, flags) and check the arithmetic of the tables they print: each
baseline's ratio to itself is 1, and every ratio is the quotient of the times in
its row. ``benchmarks/depth_relief.py`` is checked on maps of known shape and relief,
``benchmarks/disparity_head.py``'s statistics on maps of known saturation and spread.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
import shlex
from pathlib import Path

import pytest
import torch

from benchmarks import bench_step

GPU_SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_gpu.sh"
# Arguments appended to each command (argparse keeps the last value): the CPU, a tiny size.
TINY = {
    "bench_step": shlex.split(
        "--device cpu --height 32 --width 64 --net-width 0.125 --repeats 1 --steps-per-turn 1"
    ),
    "bench_normals": shlex.split("--device cpu --batch 1 --height 16 --width 32 --repeats 1 --no-memory"),
}


def _script_variants() -> list[str]:
    found = re.search(r'^variants="([^"]*)"', GPU_SCRIPT.read_text(), re.MULTILINE)
    assert found, "bench_gpu.sh defines no variants"
    return [name.strip() for name in found.group(1).split(",")]


def _script_commands() -> list[tuple[str, list[str]]]:
    """``(module, arguments)`` of each benchmark the script runs, its shell variables filled in."""
    variants = ",".join(_script_variants())
    commands = []
    for line in GPU_SCRIPT.read_text().splitlines():
        found = re.search(r"python -m benchmarks\.(\w+)(.*)$", line)
        if found:
            rest = found.group(2).replace('"$variants"', shlex.quote(variants)).replace('"$batch"', "4")
            commands.append((found.group(1), shlex.split(rest)))
    return commands


def _table(output: str) -> tuple[list[str], list[list[str]]]:
    lines = [line for line in output.splitlines() if line.startswith("|")]
    cells = [[cell.strip() for cell in line.strip("|").split("|")] for line in lines]
    return cells[0], cells[2:]


def test_the_gpu_script_names_known_variants_and_benchmarks() -> None:
    assert set(_script_variants()) <= set(bench_step.VARIANTS)
    modules = [module for module, _ in _script_commands()]
    assert modules == ["bench_step", "bench_normals"]
    for module in modules:
        assert callable(importlib.import_module(f"benchmarks.{module}").main)


def _run(
    module: str, arguments: list[str], capsys: pytest.CaptureFixture[str]
) -> tuple[list[str], list[list[str]]]:
    importlib.import_module(f"benchmarks.{module}").main(arguments)
    return _table(capsys.readouterr().out)


def _uncompiled(arguments: list[str]) -> list[str]:
    """The arguments with the compiled step variants left out (they compile for minutes)."""
    out = list(arguments)
    if "--variants" in out:
        i = out.index("--variants") + 1
        out[i] = ",".join(n for n in out[i].split(",") if not bench_step.compiles(n))
    return out


@pytest.mark.parametrize("slow_parts", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_the_gpu_script_commands_run_and_their_ratios_add_up(
    slow_parts: bool, capsys: pytest.CaptureFixture[str]
) -> None:
    for module, arguments in _script_commands():
        if not slow_parts:
            arguments = _uncompiled(arguments) + (["--no-compile"] if module == "bench_normals" else [])
        header, rows = _run(module, arguments + TINY[module], capsys)
        if module == "bench_step":
            names = [n for n in _script_variants() if slow_parts or not bench_step.compiles(n)]
            assert [row[0] for row in rows] == names
            for name, base, full, base_ratio, full_ratio, overhead, paired, _ in rows:
                b, f = float(base), float(full)
                assert b > 0, name
                assert f > 0, name
                # Times are printed to the millisecond and ratios to 1e-3, from unrounded medians.
                assert float(overhead) == pytest.approx(f / b, abs=0.5 / b + 0.5 * f / b**2 + 1e-3), name
                q, r = float(full_ratio), float(base_ratio)
                assert q / r == pytest.approx(float(overhead), abs=5e-4 * (1 + q / r) / r + 1e-3), name
                # One repeat of one timed step: the paired overhead is that repeat's, its interval a point.
                point, low, high = (float(v) for v in re.findall(r"[\d.]+", paired))
                assert low == point == high, name
                assert point == pytest.approx(float(overhead), abs=1.5e-3), name
            assert rows[0][3] == "1.000"
        else:
            eager = {row[1]: row for row in rows if row[0] == "eager"}
            assert "kornia depth_to_normals" in eager
            assert "depth_to_normal (8 nb, edge-aware)" in eager
            kornia = float(eager["kornia depth_to_normals"][3])
            assert eager["kornia depth_to_normals"][5] == "1.00"
            for row in rows:
                assert float(row[3]) > 0, row
                # Times and ratios are printed to 1e-2, from unrounded medians.
                q = float(row[3]) / kornia
                assert float(row[5]) == pytest.approx(q, abs=0.005 * (1 + q) / kornia + 0.006), row
                # One round: the paired ratio is that round's, its interval a point.
                point, low, high = (float(v) for v in re.findall(r"[\d.]+", row[6]))
                assert low == point == high, row
                assert point == pytest.approx(float(row[5]), abs=0.006), row
            if slow_parts:
                assert {row[0] for row in rows} == {"eager", "compiled"}
                assert header[-1] == "fwd+bwd / kornia compiled"


def test_depth_relief_separates_shape_from_relief() -> None:
    from benchmarks.depth_relief import relief_statistics

    truth = torch.linspace(1.0, 9.0, 24 * 32).reshape(1, 1, 24, 32)
    # The right shape with half the relief, at another scale: a gain of 2 restores the truth.
    halved = relief_statistics(3.0 * truth.sqrt(), truth, max_depth=80.0)
    assert halved["log_corr"] == pytest.approx(1.0, abs=1e-6)
    assert halved["relief"] == pytest.approx(0.5, abs=1e-6)
    assert halved["best_gain"] == pytest.approx(0.0, abs=1e-6)
    assert halved["abs_rel"] > 0.1
    # Near and far swapped: no gain helps more than flattening it (gain 0, the constant).
    swapped = relief_statistics(1.0 / truth, truth, max_depth=80.0)
    flat = relief_statistics(torch.ones_like(truth), truth, max_depth=80.0)
    assert swapped["log_corr"] == pytest.approx(-1.0, abs=1e-6)
    assert flat["relief"] == 0.0
    assert swapped["best_gain"] == pytest.approx(flat["abs_rel"], abs=1e-6)
    assert flat["best_gain"] == pytest.approx(flat["abs_rel"], abs=1e-6)


def test_bench_step_keeps_freed_memory_when_asked(monkeypatch, capsys) -> None:
    calls: list[bool] = []
    monkeypatch.setattr(bench_step, "keep_freed_memory", lambda: calls.append(True) or True)
    bench_step.main([*TINY["bench_step"], "--variants", "eager fp32", "--keep-freed-memory"])
    assert calls == [True]
    header, rows = _table(capsys.readouterr().out)
    assert header[0] == "variant"
    assert [row[0] for row in rows] == ["eager fp32"]
    monkeypatch.setattr(bench_step, "keep_freed_memory", lambda: False)  # not glibc: refused, not ignored
    with pytest.raises(SystemExit):
        bench_step.main([*TINY["bench_step"], "--keep-freed-memory"])


def test_compare_revision_times_an_exported_copy_beside_the_working_tree(capsys) -> None:
    import subprocess
    import sys

    from benchmarks import compare_revision

    repo = Path(__file__).resolve().parents[1]
    compare_revision.main(shlex.split("--against HEAD --batch 1 --height 32 --width 64 --rounds 1 --runs 1"))
    header, rows = _table(capsys.readouterr().out)
    assert header[1].startswith("HEAD (")
    assert header[3] == "ratio"
    labels = [row[0] for row in rows]
    assert labels == [
        "depth_to_normal",
        "depth_to_normal (no image)",
        "d2n -> n2d (training path)",
        "d2n -> n2d (no image)",
        "objective, Eq. 7 baseline",
        "objective, Eq. 9 full model",
        "d-n terms added (paired)",
    ]
    assert header[4].startswith("paired ratio")
    for row in rows:  # the ratio of the unrounded times, the times rounded to 0.1 ms
        before, after, ratio = float(row[1]), float(row[2]), float(row[3])
        if row[4]:  # one round: the paired ratio is that round's, its interval a point
            paired, low, high = (
                float(v) for v in row[4].replace("[", " ").replace("]", " ").replace(",", " ").split()
            )
            assert low == paired == high
        if before < 0.2:  # a paired difference near 0 at this size: no ratio to check
            continue
        assert (
            (after - 0.05) / (before + 0.05) - 1e-3
            <= ratio
            <= (after + 0.05) / max(before - 0.05, 1e-9) + 1e-3
        )
    # The copy was imported under its own name and removed again.
    assert not [m for m in sys.modules if m.startswith("depthnormal_at_")]
    clean = subprocess.run(["git", "-C", str(repo), "diff", "--quiet", "HEAD", "--", "src"]).returncode == 0
    if clean:  # the same code on both sides gives the same numbers
        assert all(float(row[5]) == 0.0 for row in rows if row[5])


def test_compare_revision_names_a_revision_it_cannot_use() -> None:
    from benchmarks import compare_revision

    with pytest.raises(SystemExit, match="is not a commit"):
        compare_revision.main(["--against", "no-such-revision"])


def test_count_traffic_counts_operations_and_the_bytes_they_move(capsys) -> None:
    import subprocess
    import sys

    from benchmarks import count_traffic

    x, y = torch.ones(1000), torch.ones(1000)
    traffic = count_traffic.count(lambda: (x + y).view(10, 100).sum())
    # add: two inputs and one output of 4000 bytes; the view moves nothing; sum: 4000 + 4.
    assert traffic.operations == 2
    assert traffic.bytes == 3 * 4000 + 4000 + 4
    assert traffic.by_name["add"] == 12000

    repo = Path(__file__).resolve().parents[1]
    count_traffic.main(shlex.split("--against HEAD --batch 1 --height 32 --width 64 --checks-off --top 3"))
    out = capsys.readouterr().out
    header, rows = _table(out.split("\n\n")[0])  # the first table; the top operations follow
    assert header[1].startswith("ops HEAD (")
    assert [row[0] for row in rows][-3:] == [
        "objective, Eq. 7 baseline",
        "objective, Eq. 9 full model",
        "d-n terms added",
    ]
    assert "the 3 operations moving the most bytes" in out
    assert not [m for m in sys.modules if m.startswith("depthnormal_at_")]
    clean = subprocess.run(["git", "-C", str(repo), "diff", "--quiet", "HEAD", "--", "src"]).returncode == 0
    for row in rows:
        assert float(row[3]) > 0
        if clean:  # the same code on both sides: the same counts
            assert row[1] == row[2]
            assert row[5] == "1.000"


def test_disparity_head_statistics_on_known_maps() -> None:
    from benchmarks.disparity_head import relative_spread, saturated_share

    sigmoid = torch.tensor([9.95, 5.0, 9.92, 0.5, 9.90, 10.0])  # sigmoid > 0.99: 9.95, 9.92, 10.0
    assert saturated_share(sigmoid, "sigmoid") == pytest.approx(0.5)
    exp = torch.tensor([5.01e-3, 5010.0, 5.01, 100.0])  # at either bound: the first two
    assert saturated_share(exp, "exp") == pytest.approx(0.5)
    assert relative_spread(torch.full((1, 1, 4, 4), 3.0)) == 0.0
    assert relative_spread(torch.tensor([1.0, 3.0])) == pytest.approx(2**0.5 / 2)


def test_disparity_head_cases_are_the_recipes_they_name(tmp_path) -> None:
    from benchmarks.disparity_head import CASES, case_config
    from depthnormal.losses import ObjectiveConfig
    from depthnormal.sfm import QUICK

    for name in CASES:
        config = case_config(name, 3, tmp_path)
        assert config.seed == 3
        assert config.disparity_head == ("exp" if ", exp" in name else "sigmoid")
        if name.startswith("paper weights"):
            assert config.objective.smoothness_weight == 0.5
            assert config.objective.normal_weight == (0.02 if "λn" in name else 1.0)
            assert config.objective.lambda_g == (0.01 if "λg" in name else 0.5)
            assert config.learning_rate == (2e-4 if "and lr" in name else 1e-3)
        if name.startswith("stage 1"):
            assert (config.stage1_steps, config.stage2_steps, config.lr_decay_fraction) == (500, 0, 0.0)
    paper = case_config("paper weights and lr, sigmoid", 0, tmp_path)
    assert paper.objective == ObjectiveConfig()
    quick = case_config("quick, sigmoid", 0, tmp_path)
    assert dataclasses.replace(quick, out_dir=QUICK.out_dir) == QUICK
    short = case_config("quick, exp", 0, tmp_path, steps=12)
    assert (short.stage1_steps, short.stage2_steps) == (10, 2)  # 1500 : 300


def test_disparity_head_trains_keeps_and_reuses_its_cases(tmp_path, capsys, monkeypatch) -> None:
    from benchmarks import disparity_head

    argv = ["--out", str(tmp_path), "--steps", "2", "--test-scenes", "1", "--cases", "stage 1, quick, exp"]
    disparity_head.main(argv)
    header, rows = _table(capsys.readouterr().out)
    assert header[:3] == ["case", "seed", "Abs Rel"]
    assert [row[0] for row in rows] == ["constant depth", "stage 1, quick, exp"]
    assert len((tmp_path / "results.jsonl").read_text().splitlines()) == 1
    monkeypatch.setattr(disparity_head, "train", lambda *a, **k: pytest.fail("a kept case was trained again"))
    disparity_head.main([*argv, "--rst", str(tmp_path / "table.inc")])
    assert _table(capsys.readouterr().out)[1] == rows
    table = (tmp_path / "table.inc").read_text()
    assert table.startswith(".. list-table:: 1 held-out street scenes")
    assert f"   * - stage 1, quick, exp\n     - 0\n     - {rows[1][2]}\n" in table


def test_disparity_head_pairs_each_exp_case_with_its_sigmoid_twin() -> None:
    from benchmarks.disparity_head import paired_rows

    exp, sigmoid = [0.20, 0.18, 0.19], [0.22, 0.21, 0.20]
    abs_rel = {
        **{("quick, exp", s): v for s, v in enumerate(exp)},
        **{("quick, sigmoid", s): v for s, v in enumerate(sigmoid)},
    }
    kept = {f"{n}/{s}": {"abs_rel": v, "a1": 0.5, "normal_median": 40.0} for (n, s), v in abs_rel.items()}
    key = lambda n, s: f"{n}/{s}"  # noqa: E731
    rows = paired_rows(["quick, sigmoid", "quick, exp"], [0, 1, 2], kept, key)
    assert [row[:3] for row in rows] == [
        ["quick, exp", "Abs Rel", "-0.0200"],
        ["quick, exp", "δ<1.25", "+0.0000"],
        ["quick, exp", "normal median°", "+0.0000"],
    ]
    assert rows[0][4] == "-0.020 / -0.030 / -0.010"
    assert rows[0][3].endswith("*")  # every seed lower: the bootstrap interval excludes 0
    assert not rows[1][3].endswith("*")
    assert paired_rows(["quick, exp"], [0, 1, 2], kept, key) == []  # no twin
    assert paired_rows(["quick, sigmoid", "quick, exp"], [0, 1], kept, key) == []  # two seeds


def test_bench_augment_times_each_transform_against_the_copy_and_the_step(capsys) -> None:
    from benchmarks import bench_augment

    bench_augment.main(["--height", "32", "--width", "64", "--net-width", "0.125", "--rounds", "1"])
    header, rows = _table(capsys.readouterr().out)
    assert header == ["case", "ms", "/ copy", "/ training step"]
    names = [row[0] for row in rows]
    transforms = ["mirroring", "zoom 0.15", "colour jitter 0.2", "all three"]
    assert names == ["copy of the batch", *transforms, "training step (stage 1)"]
    ms = {row[0]: float(row[1]) for row in rows}
    copy, step = ms["copy of the batch"], ms["training step (stage 1)"]
    assert rows[0][2] == "1.00x"
    assert rows[-1][3] == "1.0000"
    for name, _, per_copy, per_step in rows:
        assert ms[name] > 0, name
        # Printed to 1e-3 ms and the ratios to 1e-2 and 1e-4, from unrounded medians.
        q = ms[name] / copy
        assert float(per_copy.rstrip("x")) == pytest.approx(q, abs=5e-4 * (1 + q) / copy + 0.006), name
        r = ms[name] / step
        assert float(per_step) == pytest.approx(r, abs=5e-4 * (1 + r) / step + 6e-5), name


def test_bench_lens_reports_reading_through_the_lens_against_reading_as_it_is(tmp_path) -> None:
    from benchmarks import bench_lens

    rows = bench_lens.measure(tmp_path / "frames", (48, 64), frames=3, rounds=1)
    assert [row[1] for row in rows] == ["read", "read --distortion", "build the undistortion"]
    assert {row[0] for row in rows} == {"48x64"}
    assert rows[0][3] == "1.00"
    read = float(rows[0][2].split()[0])
    for _, name, time, ratio in rows:
        ms, unit = float(time.split()[0]), time.split(maxsplit=1)[1]
        assert unit == ("ms once" if name.startswith("build") else "ms a frame"), name
        assert ms > 0, name
        # times printed to 1e-2 ms and the ratio to 1e-2, from unrounded medians
        assert float(ratio) == pytest.approx(ms / read, abs=0.006 + 0.005 * (1 + ms / read) / read), name
    assert len(list((tmp_path / "frames").glob("*.jpg"))) == 3
