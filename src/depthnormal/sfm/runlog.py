"""What a run logs: ``train.csv``, ``val.csv``, TensorBoard events and the progress bar.

``train.csv`` has one row per step: ``step, stage, total``, each weighted term
of :data:`~depthnormal.losses.TERMS`, and the seconds since the loop started;
``val.csv`` one row per validation with the metrics of
:func:`~depthnormal.sfm.evaluate_dataset`. A resumed run appends to both, after
dropping the rows past the checkpoint's step (logged by the interrupted run after
its last checkpoint, and logged again now) and any row a kill cut short, so each
step appears once; TensorBoard events past that step are purged the same way.
With ``tensorboard`` installed, the same scalars go to ``tensorboard/`` as
``loss/<term>`` and ``val/<metric>``. Only rank 0 logs.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from depthnormal.losses.objective import TERMS


class RunLogger:
    """CSV logs (and TensorBoard events when available) of a run directory.

    Args:
        out: the run directory.
        enabled: False on ranks other than 0: every method does nothing.
        resume: append to the logs of a resumed run instead of starting them afresh.
        flush_every: flush ``train.csv`` every this many steps, so a running log can be watched.
        start_step: the step a resumed run starts from: rows of later steps are dropped first
            (None: none are).

    Example:
        >>> import tempfile, pathlib
        >>> with tempfile.TemporaryDirectory() as d:
        ...     logger = RunLogger(pathlib.Path(d), enabled=True, resume=False)
        ...     logger.log_step(1, 1, 2.5, [0.5] * len(TERMS), seconds=0.1)
        ...     logger.close()
        ...     print((pathlib.Path(d) / "train.csv").read_text().splitlines()[1])
        1,1,2.5,0.5,0.5,0.5,0.5,0.5,0.100
    """

    def __init__(
        self, out: Path, enabled: bool, resume: bool, flush_every: int = 25, start_step: int | None = None
    ) -> None:
        self.enabled = enabled
        self.flush_every = max(1, flush_every)
        self._tb = None
        if not enabled:
            return
        mode = "a" if resume else "w"
        if resume and start_step is not None:
            for name in ("train.csv", "val.csv"):
                _drop_rows_after(out / name, start_step)
        self._train_file = open(out / "train.csv", mode, newline="")  # noqa: SIM115
        self._train = csv.writer(self._train_file)
        if not resume or self._train_file.tell() == 0:
            self._train.writerow(["step", "stage", "total", *TERMS, "seconds"])
        self._val_path = out / "val.csv"
        self._val_mode = mode
        try:
            from torch.utils.tensorboard import SummaryWriter

            purge = {"purge_step": start_step + 1} if resume and start_step is not None else {}
            self._tb = SummaryWriter(str(out / "tensorboard"), **purge)
        except ImportError:
            self._tb = None

    def log_step(self, step: int, stage: int, total: float, terms: Sequence[float], seconds: float) -> None:
        """One row of ``train.csv``: the step's total loss and its terms (in the order of ``TERMS``)."""
        if not self.enabled:
            return
        values = [total, *terms]
        self._train.writerow([step, stage, *(f"{v:.9g}" for v in values), f"{seconds:.3f}"])
        if step % self.flush_every == 0:
            self._train_file.flush()
        if self._tb is not None:
            self._tb.add_scalar("loss/total", values[0], step)
            for name, value in zip(TERMS, values[1:], strict=True):
                self._tb.add_scalar(f"loss/{name}", value, step)

    def log_validation(self, step: int, metrics: dict[str, float]) -> None:
        """One row of ``val.csv``."""
        if not self.enabled or not metrics:
            return
        new = not self._val_path.exists() or self._val_mode == "w"
        columns = ["step", *metrics]
        if not new:
            with open(self._val_path, newline="") as f:
                columns = next(csv.reader(f), columns)
        # Appending to a log of another version: its header decides the columns (a metric
        # it lacks is left out, one it has and we lack is blank), so every row keeps its width.
        values = {"step": str(step), **{name: f"{v:.6g}" for name, v in metrics.items()}}
        with open(self._val_path, "w" if new else "a", newline="") as f:
            writer = csv.writer(f)
            if new:
                writer.writerow(columns)
            writer.writerow([values.get(name, "") for name in columns])
        self._val_mode = "a"
        if self._tb is not None:
            for name, value in metrics.items():
                self._tb.add_scalar(f"val/{name}", value, step)

    def sync(self) -> None:
        """Write ``train.csv`` through to the disk (before a checkpoint, so a kill loses no logged step)."""
        if self.enabled:
            self._train_file.flush()
            os.fsync(self._train_file.fileno())

    def close(self) -> None:
        """Close the files."""
        if self.enabled:
            self._train_file.close()
            if self._tb is not None:
                self._tb.close()


def _drop_rows_after(path: Path, step: int) -> None:
    """Keep the header and the complete rows of steps up to ``step`` in a log (rewritten atomically)."""
    if not path.is_file():
        return
    lines = path.read_text().splitlines(keepends=True)
    if not lines:
        return
    width = len(next(csv.reader([lines[0]])))
    kept = [lines[0]]
    for line in lines[1:]:
        row = next(csv.reader([line]), [])
        # A row cut short by a kill has no newline (or too few fields); later steps come again.
        if line.endswith("\n") and len(row) == width and row[0].isdigit() and int(row[0]) <= step:
            kept.append(line)
    if len(kept) == len(lines):
        return
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text("".join(kept))
    os.replace(tmp, path)


def progress_bar(total: int, start: int, enabled: bool) -> Any:
    """A tqdm progress bar over the steps, or None (disabled, or tqdm not installed).

    Example:
        >>> progress_bar(10, 0, enabled=False) is None
        True
    """
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm missing
        return None
    return tqdm(total=total, initial=start, unit="step", dynamic_ncols=True)
