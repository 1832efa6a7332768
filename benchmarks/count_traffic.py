"""ATen operations and bytes moved by the library at a git revision and by the working tree.

Usage::

    python -m benchmarks.count_traffic --against HEAD~1              # B=4, 128x416
    python -m benchmarks.count_traffic --against HEAD~1 --cases objective --top 15

Timings of small changes drown in a shared machine's noise (see
:mod:`benchmarks.compare_revision`, whose cases this script runs). What an eager
PyTorch program costs is, to first order, the number of operations it dispatches
(each has a fixed overhead) and the bytes those operations read and write (the maps
of a training step do not stay in cache). Both are deterministic, so this script
counts them: it runs each case once under a dispatch mode that sees every ATen
operation (forward and backward) and adds up, per operation, the sizes of its tensor
arguments and results. Views and allocations move no data and are left out; an
in-place operation counts its operand as read and written. The counts are a proxy
with no cache model, so a change worth keeping should also show in the timings.

The table gives, per case and version, the operations and the megabytes moved and
their ratio working tree / revision; ``--top N`` adds the N operations moving the
most bytes in the working tree.
"""

from __future__ import annotations

import collections
from collections.abc import Callable
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_flatten

import depthnormal
from benchmarks.compare_revision import CASES, _cases, _inputs, cases_at, library_at
from benchmarks.harness import markdown_table, size_parser

#: Operations that alias or allocate without moving data.
_NO_DATA = frozenset(
    [
        "alias",
        "as_strided",
        "detach",
        "empty",
        "empty_like",
        "empty_strided",
        "expand",
        "lift_fresh",
        "narrow",
        "new_empty",
        "permute",
        "select",
        "slice",
        "split",
        "split_with_sizes",
        "squeeze",
        "t",
        "transpose",
        "unbind",
        "unflatten",
        "unsqueeze",
        "view",
        "_unsafe_view",
        "_reshape_alias",
    ]
)


class _Traffic(TorchDispatchMode):
    """Counts operations and the bytes of their tensor arguments and results."""

    def __init__(self) -> None:
        super().__init__()
        self.operations = 0
        self.bytes = 0
        self.by_name: collections.Counter[str] = collections.Counter()

    def __torch_dispatch__(self, func: Any, types: Any, args: Any = (), kwargs: Any = None) -> Any:
        out = func(*args, **(kwargs or {}))
        name = func.__name__.split(".")[0]
        if name not in _NO_DATA:
            tensors = [t for t in tree_flatten((args, kwargs or {}, out))[0] if isinstance(t, torch.Tensor)]
            moved = sum(t.numel() * t.element_size() for t in tensors)
            self.operations += 1
            self.bytes += moved
            self.by_name[name] += moved
        return out


def count(run: Callable[[], object]) -> _Traffic:
    """The operations and bytes of one call of ``run`` (after one call that warms up)."""
    run()
    with _Traffic() as traffic:
        run()
    return traffic


def compare(
    revision: str, cases: tuple[str, ...], batch: int, height: int, width: int, checks_off: bool
) -> tuple[list[list[str]], dict[str, _Traffic], str]:
    """Rows (case, ops and MB before and after, MB ratio), the working tree's counts, the copy's name."""
    x = _inputs(batch, height, width)
    rows: list[list[str]] = []
    counted: dict[str, _Traffic] = {}
    olds: dict[str, _Traffic] = {}
    with library_at(revision) as old:
        for case in cases:
            before = cases_at(old, revision, case, x, False, checks_off)
            after = _cases(depthnormal, case, x, False, checks_off)
            for label, run in after.items():
                a, b = count(before[label]), count(run)
                olds[label], counted[label] = a, b
                rows.append(
                    [
                        label,
                        str(a.operations),
                        str(b.operations),
                        f"{a.bytes / 1e6:.1f}",
                        f"{b.bytes / 1e6:.1f}",
                        f"{b.bytes / a.bytes:.3f}",
                    ]
                )
            if case == "objective":
                base, full = list(after)
                totals = [
                    [t[full].bytes - t[base].bytes, t[full].operations - t[base].operations]
                    for t in (olds, counted)
                ]
                rows.append(
                    [
                        "d-n terms added",
                        str(totals[0][1]),
                        str(totals[1][1]),
                        f"{totals[0][0] / 1e6:.1f}",
                        f"{totals[1][0] / 1e6:.1f}",
                        f"{totals[1][0] / totals[0][0]:.3f}",
                    ]
                )
    return rows, counted, old.__name__


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--against", required=True, help="a git revision, e.g. HEAD~1 or a tag")
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    parser.add_argument(
        "--checks-off", action="store_true", help="the objective with the value checks off, as in training"
    )
    parser.add_argument("--top", type=int, default=0, help="list the N operations moving the most bytes")
    args = parser.parse_args(argv)
    rows, counted, name = compare(
        args.against, tuple(args.cases), args.batch, args.height, args.width, args.checks_off
    )
    short = name[len("depthnormal_at_") :]
    print(
        f"B={args.batch}, {args.height}x{args.width}, float32, eager, forward + backward"
        f"{', checks off' if args.checks_off else ''}"
    )
    header = [
        "case",
        f"ops {args.against} ({short})",
        "ops working tree",
        "MB before",
        "MB after",
        "MB ratio",
    ]
    print(markdown_table(header, rows))
    for label, traffic in counted.items() if args.top > 0 else ():
        top = traffic.by_name.most_common(args.top)
        print(f"\n{label}: the {len(top)} operations moving the most bytes (working tree)")
        print(markdown_table(["operation", "MB"], [[op, f"{moved / 1e6:.1f}"] for op, moved in top]))


if __name__ == "__main__":
    main()
