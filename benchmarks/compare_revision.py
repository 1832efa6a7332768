"""The library at another git revision against the working tree, timed in one process.

Usage::

    python -m benchmarks.compare_revision --against HEAD~3            # B=4, 128x416
    python -m benchmarks.compare_revision --against v0.1.0 --rounds 15 --cases objective

Timings of two code versions taken in two processes differ by the machine's drift
between them, which on a shared machine is larger than many changes worth measuring.
This script exports ``src/depthnormal`` at ``--against`` (``git archive``) into a
temporary folder as a package of another name, imports it beside the working tree's
``depthnormal`` and times the same cases of both in interleaved rounds: in each round
every case of both versions runs a few times in turn and keeps its fastest run; the
table gives the median over rounds and the ratio working tree / revision of those
medians, and the median over rounds of each round's own ratio with a 95 % bootstrap
interval (a round runs both versions within a second or two, so its ratio cancels
most of the drift; an interval that contains 1 is no measured change). It also
prints the largest difference between the two versions' outputs and
gradients, so that a speed-up that changes the numbers is seen.

Cases (forward + backward, gradients to the depths as in training):

* ``layers``: ``depth_to_normal`` (edge-aware, 8 neighbours; and without a guide
  image) and the training path ``depth_to_normal -> normal_to_depth`` at full scale,
  and that path without a guide image (uniform weights);
* ``objective``: the 4-scale objective, Eq. 7 baseline and Eq. 9 full model, 2 source
  views, and the time the d-n terms add (the median over rounds of the paired
  difference).

``--compile`` compiles the layers' cases of both versions (``torch.compile``, one
graph each; the compilation is not timed) and leaves the objective eager. The
training step runs the objective with the value checks off and the freed memory kept
(:func:`depthnormal.sfm.allocator.keep_freed_memory`, as the ``depthnormal`` command
does): ``--checks-off`` and ``--keep-freed-memory`` time it so.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import re
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType
from typing import NamedTuple

import torch

import depthnormal
from benchmarks.bench_objective import make_inputs
from benchmarks.harness import machine, markdown_table, paired_ratio, size_parser
from depthnormal.sfm.allocator import keep_freed_memory

CASES = ("layers", "objective")
_REPO = Path(__file__).resolve().parents[1]


def export_revision(revision: str, into: Path) -> str:
    """Write ``src/depthnormal`` at ``revision`` under ``into`` as a package; return its name."""
    git = ["git", "-C", str(_REPO)]
    sha = subprocess.run(
        [*git, "rev-parse", "--short", "--verify", f"{revision}^{{commit}}"], capture_output=True, text=True
    )
    if sha.returncode != 0:
        raise SystemExit(f"--against: {revision!r} is not a commit of {_REPO}")
    name = f"depthnormal_at_{sha.stdout.strip()}"
    archive = subprocess.run(
        [*git, "archive", "--format=tar", revision, "src/depthnormal"], capture_output=True
    )
    if archive.returncode != 0:
        raise SystemExit(f"--against: {revision!r} has no src/depthnormal to compare with")
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        tar.extractall(into, filter="data")
    package = into / name
    (into / "src" / "depthnormal").rename(package)
    word = re.compile(r"\bdepthnormal\b")
    for path in package.rglob("*.py"):
        path.write_text(word.sub(name, path.read_text()))
    return name


@contextlib.contextmanager
def library_at(revision: str) -> Iterator[ModuleType]:
    """The library at ``revision``, imported under its own name (``export_revision``) for the block."""
    with tempfile.TemporaryDirectory() as folder:
        name = export_revision(revision, Path(folder))
        sys.path.insert(0, folder)
        try:
            yield importlib.import_module(name)
        finally:
            sys.path.remove(folder)
            for module in [m for m in sys.modules if m == name or m.startswith(name + ".")]:
                del sys.modules[module]


class _Inputs(NamedTuple):
    target: torch.Tensor
    sources: torch.Tensor
    depths: list[torch.Tensor]
    vec: torch.Tensor
    logits: list[torch.Tensor]
    K: torch.Tensor


def _inputs(batch: int, height: int, width: int) -> _Inputs:
    """The objective benchmark's inputs (4 scales, 2 sources), the predictions as leaves."""
    target, sources, depths, vec, logits, K = make_inputs(batch, height, width, scales=4, sources=2)
    return _Inputs(
        target,
        sources,
        [d.requires_grad_() for d in depths],
        vec.requires_grad_(),
        [m.requires_grad_() for m in logits],
        K,
    )


def _cases(
    lib: ModuleType, case: str, x: _Inputs, compiled: bool, checks_off: bool = False
) -> dict[str, Callable[[], list[torch.Tensor]]]:
    """Named runs of one version; each returns its outputs and gradients (detached)."""
    depth, target, K = x.depths[0], x.target, x.K

    def grads(loss: torch.Tensor, leaves: list[torch.Tensor]) -> list[torch.Tensor]:
        return [loss.detach(), *torch.autograd.grad(loss, leaves)]

    if case == "layers":

        def normals_of(d: torch.Tensor) -> torch.Tensor:
            return lib.depth_to_normal(d, K, target).square().sum()

        def plain_normals_of(d: torch.Tensor) -> torch.Tensor:
            return lib.depth_to_normal(d, K).square().sum()

        def chain_of(d: torch.Tensor) -> torch.Tensor:
            return lib.normal_to_depth(d, lib.depth_to_normal(d, K, target), K, target).sum()

        def plain_chain_of(d: torch.Tensor) -> torch.Tensor:
            return lib.normal_to_depth(d, lib.depth_to_normal(d, K), K).sum()

        layers = {
            "depth_to_normal": normals_of,
            "depth_to_normal (no image)": plain_normals_of,
            "d2n -> n2d (training path)": chain_of,
            "d2n -> n2d (no image)": plain_chain_of,
        }
        if compiled:
            layers = {f"compiled {k}": torch.compile(f, fullgraph=True) for k, f in layers.items()}

        def timed(of: Callable[[torch.Tensor], torch.Tensor]) -> Callable[[], list[torch.Tensor]]:
            return lambda: grads(of(depth), [depth])

        return {k: timed(f) for k, f in layers.items()}

    losses = importlib.import_module(f"{lib.__name__}.losses")
    leaves = [*x.depths, x.vec, *x.logits]

    def objective(depth_normal: bool) -> Callable[[], list[torch.Tensor]]:
        loss = losses.DepthNormalLoss(losses.ObjectiveConfig(depth_normal=depth_normal))

        def run() -> list[torch.Tensor]:
            with lib.disable_checks() if checks_off else contextlib.nullcontext():
                poses = lib.pose_vec_to_matrix(x.vec, "euler")
                total, _ = loss(target, x.sources, x.depths, poses, K, x.logits)
                return grads(total, leaves)

        return run

    return {"objective, Eq. 7 baseline": objective(False), "objective, Eq. 9 full model": objective(True)}


def cases_at(
    library: ModuleType, revision: str, case: str, x: _Inputs, compiled: bool, checks_off: bool
) -> dict[str, Callable[[], list[torch.Tensor]]]:
    """``_cases`` of the library at ``revision``, or a clear error where it lacks what ``case`` needs."""
    try:
        return _cases(library, case, x, compiled, checks_off)
    except (ImportError, AttributeError) as error:  # an older layout or API
        raise SystemExit(f"--against: {revision!r} lacks what {case!r} needs ({error})") from error


def _interleaved(
    versions: dict[str, dict[str, Callable[[], list[torch.Tensor]]]], rounds: int, runs: int
) -> dict[tuple[str, str], list[float]]:
    """Per ``(version, case)``, the fastest of ``runs`` runs (ms) in each round."""
    # Case by case, one version's runs and then the other's, so drift hits both alike;
    # which goes first alternates between rounds.
    labels = list(next(iter(versions.values())))
    times: dict[tuple[str, str], list[float]] = {(v, c): [] for c in labels for v in versions}
    for index in range(rounds):
        order = list(versions) if index % 2 == 0 else list(reversed(versions))
        for version, case in ((v, c) for c in labels for v in order):
            best = float("inf")
            for _ in range(runs):
                start = time.perf_counter()
                versions[version][case]()
                best = min(best, time.perf_counter() - start)
            times[(version, case)].append(1e3 * best)
    return times


def compare(
    revision: str,
    cases: tuple[str, ...],
    batch: int,
    height: int,
    width: int,
    rounds: int,
    runs: int,
    compiled: bool = False,
    checks_off: bool = False,
) -> tuple[list[list[str]], str]:
    """The rows (case, revision ms, working tree ms, ratio, paired ratio, max difference), the copy's name."""
    x = _inputs(batch, height, width)
    rows: list[list[str]] = []
    with library_at(revision) as old:
        for case in cases:
            versions = {
                "old": cases_at(old, revision, case, x, compiled, checks_off),
                "new": _cases(depthnormal, case, x, compiled, checks_off),
            }
            for label, run in versions["new"].items():
                a, b = versions["old"][label](), run()
                largest = max(float((p - q).abs().max()) for p, q in zip(a, b, strict=True))
                rows.append([label, "", "", "", "", f"{largest:.1e}"])
            _interleaved(versions, 1, 1)  # warm-up
            times = _interleaved(versions, rounds, runs)
            for row in rows[-len(versions["new"]) :]:
                old_times, new_times = (times[(v, row[0])] for v in ("old", "new"))
                before, after = statistics.median(old_times), statistics.median(new_times)
                paired = paired_ratio(old_times, new_times)
                row[1:5] = [f"{before:.1f}", f"{after:.1f}", f"{after / before:.3f}", paired]
            if case == "objective":
                base, full = list(versions["new"])
                per_round = [
                    [f - b for b, f in zip(times[(v, base)], times[(v, full)], strict=True)]
                    for v in ("old", "new")
                ]
                added = [statistics.median(values) for values in per_round]
                ratio = f"{added[1] / added[0]:.3f}"
                paired = paired_ratio(*per_round)
                label = "d-n terms added (paired)"
                rows.append([label, f"{added[0]:.1f}", f"{added[1]:.1f}", ratio, paired, ""])
    return rows, old.__name__


def main(argv: list[str] | None = None) -> None:
    parser = size_parser(__doc__.split("\n\n")[0] if __doc__ else None)
    parser.add_argument("--against", required=True, help="a git revision, e.g. HEAD~1 or a tag")
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument(
        "--compile", action="store_true", help="compile the layers' cases (torch.compile, fullgraph)"
    )
    parser.add_argument(
        "--runs", type=int, default=3, help="runs of each case per round (the fastest counts)"
    )
    parser.add_argument(
        "--checks-off", action="store_true", help="the objective with the value checks off, as in training"
    )
    parser.add_argument(
        "--keep-freed-memory",
        action="store_true",
        help="call depthnormal.sfm.allocator.keep_freed_memory() first, as the depthnormal command does",
    )
    args = parser.parse_args(argv)
    if args.keep_freed_memory and not keep_freed_memory():
        parser.error("--keep-freed-memory needs Linux with glibc")
    rows, name = compare(
        args.against,
        tuple(args.cases),
        args.batch,
        args.height,
        args.width,
        args.rounds,
        args.runs,
        args.compile,
        args.checks_off,
    )
    print(
        f"B={args.batch}, {args.height}x{args.width}, float32, {'compiled' if args.compile else 'eager'}, "
        f"{args.rounds} interleaved rounds of {args.runs} runs"
        f"{', checks off' if args.checks_off else ''}"
        f"{', freed memory kept' if args.keep_freed_memory else ''}, "
        f"CPU ({machine()})"
    )
    header = [
        "case",
        f"{args.against} ({name[len('depthnormal_at_') :]}) ms",
        "working tree ms",
        "ratio",
        "paired ratio [95 % CI]",
        "max abs difference",
    ]
    print(markdown_table(header, rows))


if __name__ == "__main__":
    main()
