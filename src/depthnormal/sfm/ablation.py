"""The paper's Table 1 ablations, and the summary of repeated runs over seeds.

:data:`ABLATIONS` gives each row of Table 1 (and the full model) as
:class:`~depthnormal.losses.ObjectiveConfig` options, applied to a recipe's
objective with :func:`dataclasses.replace`. Runs that differ only in these
options share their stage 1 exactly (see :mod:`~depthnormal.sfm.checkpoint`).

The summary takes the results of repeated runs as
``results[family][seed][variant] = {"test": metrics, "curve": [(step, abs_rel), ...]}``
-- held-out metrics of :func:`~depthnormal.sfm.evaluate_dataset` and the
validation Abs Rel during training -- and gives tables of the mean and the sample
standard deviation over seeds (:func:`summarize_ablations`), the seed-mean
validation curve (:func:`mean_curve`, over the steps every seed validated at) and
the first step at which a curve reaches a target (:func:`steps_to_reach`).
"""

from __future__ import annotations

import statistics
from typing import Any, Literal

#: Name of the Eq. 7 baseline row (Zhou et al.'s objective: no d-n layers).
BASELINE_ROW = "Ours (no d-n) = Eq. 7 baseline"
#: Name of the full model's row.
FULL_ROW = "Ours (full)"
#: Table 1's rows, the full model and the Eq. 7 baseline, as ObjectiveConfig options.
ABLATIONS: dict[str, dict[str, Any]] = {
    BASELINE_ROW: {"depth_normal": False},
    "Ours (smooth no gradient)": {"smoothness_alpha": 0.0},
    "Ours (no img grad for d-n)": {"layer_alpha": 0.0},
    "Ours (no normal smooth)": {"normal_smoothness": False},
    FULL_ROW: {},
}

_DEPTH_KEYS = ("abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3")
_DEPTH_LABELS = ("Abs Rel", "Sq Rel", "RMSE", "RMSE log", "δ<1.25", "δ<1.25²", "δ<1.25³")
_NORMAL_KEYS = (
    "normal_mean",
    "normal_median",
    "normal_within_11.25",
    "normal_within_22.5",
    "normal_within_30",
)
_NORMAL_LABELS = ("Mean°", "Median°", "<11.25°", "<22.5°", "<30°")
_SWEEP_KEYS = ("abs_rel", "rmse", "a1", "normal_mean", "normal_median", "normal_within_11.25")
_SWEEP_LABELS = ("Abs Rel", "RMSE", "δ<1.25", "Mean°", "Median°", "<11.25°")

Curve = list[tuple[int, float]]


def _mean_std(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.3f}"
    return f"{statistics.mean(values):.3f} ± {statistics.stdev(values):.3f}"


def _table(
    rows: dict[str, list[dict[str, float]]], keys: tuple[str, ...], labels: tuple[str, ...], fmt: str
) -> str:
    # A metric that some run lacks (normals without normal ground truth) leaves its cell empty.
    cells = {
        name: [_mean_std([m[k] for m in per_seed]) if all(k in m for m in per_seed) else "" for k in keys]
        for name, per_seed in rows.items()
    }
    if fmt == "rst":  # a list-table, for the docs
        lines = [".. list-table::", "   :header-rows: 1", ""]
        for row in (["Method", *labels], *([name, *c] for name, c in cells.items())):
            lines += [f"   * - {row[0]}", *(f"     - {c}" for c in row[1:])]
        return "\n".join(lines) + "\n"
    lines = ["| Method | " + " | ".join(labels) + " |", "| --- " * (len(labels) + 1) + "|"]
    lines += [f"| {name} | " + " | ".join(c) + " |" for name, c in cells.items()]
    return "\n".join(lines)


def _heading(text: str, fmt: str) -> str:
    return f"\n{text}\n{'~' * len(text)}\n" if fmt == "rst" else f"\n### {text}\n"


def mean_curve(curves: list[Curve]) -> Curve:
    """The mean over seeds of validation curves, at the steps every seed validated at.

    Example:
        >>> mean_curve([[(10, 0.4), (20, 0.2)], [(10, 0.2), (30, 0.1)]])
        [(10, 0.3)]
    """
    steps = sorted(set.intersection(*(set(s for s, _ in c) for c in curves))) if curves else []
    lookup = [dict(c) for c in curves]
    return [(s, statistics.mean(d[s] for d in lookup)) for s in steps]


def steps_to_reach(curve: Curve, target: float) -> int | None:
    """First validation step whose Abs Rel is at most ``target`` (None: never).

    Example:
        >>> steps_to_reach([(10, 0.5), (20, 0.3), (30, 0.2)], 0.3), steps_to_reach([(10, 0.5)], 0.3)
        (20, None)
    """
    return next((s for s, v in curve if v <= target), None)


def results_from_summary(summary: dict[str, Any]) -> dict[str, dict[int, dict[str, Any]]]:
    """Per-seed results rebuilt from the summary of :func:`summarize_ablations` (curves: the seed mean).

    Tables of the rebuilt results equal the tables of the original ones.

    Example:
        >>> results = {"street": {0: {FULL_ROW: {"test": {"abs_rel": 0.2}, "curve": [(10, 0.3)]}}}}
        >>> _, summary = summarize_ablations(results, {})
        >>> results_from_summary(summary) == results
        True
    """
    rebuilt: dict[str, dict[int, dict[str, Any]]] = {}
    for family, fam in summary.items():
        count = len(next(iter(fam["test"].values())))
        rebuilt[family] = {
            i: {
                name: {"test": per_seed[i], "curve": [tuple(x) for x in fam["curves"].get(name, [])]}
                for name, per_seed in fam["test"].items()
            }
            for i in range(count)
        }
    return rebuilt


def summarize_ablations(
    results: dict[str, dict[int, dict[str, Any]]], sweep: dict[str, str], fmt: Literal["md", "rst"] = "md"
) -> tuple[str, dict[str, Any]]:
    """Tables of repeated runs and their JSON summary (see the module notes).

    Per family: a Table 1-style depth table and a Table 3-style normal table of the
    :data:`ABLATIONS` rows and of rows named ``constant ...``, each cell the mean ±
    sample standard deviation over seeds; the step at which the full model's
    seed-mean validation curve first reaches the baseline's final value; and, when
    ``sweep`` names rows beyond :data:`ABLATIONS`, a table of the ``alpha`` sweep.

    Args:
        results: ``results[family][seed][variant]`` with ``"test"`` metrics and a ``"curve"``.
        sweep: the variant name of each swept ``alpha`` (as text), in table order.
        fmt: Markdown tables, or reStructuredText list-tables for the docs.

    Returns:
        ``(tables, summary)``; ``summary[family]`` holds ``"test"`` (per variant the
        list of per-seed metrics), ``"curves"`` (seed means) and, where both rows
        exist, ``"steps_to_reach_baseline_final"``.

    Example:
        >>> run = lambda a, curve: {"test": {"abs_rel": a}, "curve": curve}
        >>> results = {"street": {s: {BASELINE_ROW: run(0.2 + s / 100, [(10, 0.5), (20, 0.4)]),
        ...                           FULL_ROW: run(0.1 + s / 100, [(10, 0.45), (20, 0.3)])} for s in (0, 1)}}
        >>> tables, summary = summarize_ablations(results, {})
        >>> summary["street"]["steps_to_reach_baseline_final"]
        {'full': 20, 'baseline': 20}
    """
    parts: list[str] = []
    summary: dict[str, Any] = {}
    for family, by_seed in results.items():
        seeds = sorted(by_seed)
        names = list(by_seed[seeds[0]])
        rows = {n: [by_seed[s][n]["test"] for s in seeds] for n in names}
        table_rows = {n: r for n, r in rows.items() if n in ABLATIONS or n.startswith("constant")}
        parts.append(_heading(f"{family}: depth (Table 1 layout; {len(seeds)} seeds, mean ± std)", fmt))
        parts.append(_table(table_rows, _DEPTH_KEYS, _DEPTH_LABELS, fmt))
        parts.append(_heading(f"{family}: normals (Table 3 layout)", fmt))
        parts.append(_table(table_rows, _NORMAL_KEYS, _NORMAL_LABELS, fmt))
        curves = {n: mean_curve([by_seed[s][n]["curve"] for s in seeds]) for n in names if n in ABLATIONS}
        family_summary: dict[str, Any] = {"test": rows, "curves": curves}
        if BASELINE_ROW in curves and FULL_ROW in curves and curves[BASELINE_ROW]:
            target = curves[BASELINE_ROW][-1][1]
            reach = steps_to_reach(curves[FULL_ROW], target)
            baseline_reach = steps_to_reach(curves[BASELINE_ROW], target)
            family_summary["steps_to_reach_baseline_final"] = {"full": reach, "baseline": baseline_reach}
            reached = f"step {reach}" if reach is not None else "not within the budget"
            parts.append(
                f"\nFull model reaches the baseline's final validation Abs Rel ({target:.4f}, mean over "
                f"seeds) at {reached}; the baseline first reaches it at step {baseline_reach}.\n"
            )
        if any(n in rows for n in sweep.values() if n not in ABLATIONS):
            parts.append(_heading(f"{family}: alpha of the d-n layers (full model otherwise)", fmt))
            sweep_rows = {f"alpha = {a}": rows[n] for a, n in sweep.items() if n in rows}
            parts.append(_table(sweep_rows, _SWEEP_KEYS, _SWEEP_LABELS, fmt))
        summary[family] = family_summary
        parts.append("")
    return "\n".join(parts), summary
