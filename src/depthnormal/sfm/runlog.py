"""What a run logs: ``train.csv``, ``val.csv``, TensorBoard events and the progress bar.

``train.csv`` has one row per step: ``step, stage, total``, each weighted term
of :data:`~depthnormal.losses.TERMS`, and the seconds since the loop started;
``val.csv`` one row per validation with the metrics of
:func:`~depthnormal.sfm.evaluate_dataset`. A resumed run appends to both. With
``tensorboard`` installed, the same scalars go to ``tensorboard/`` as
``loss/<term>`` and ``val/<metric>``. Only rank 0 logs.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from torch import Tensor

from depthnormal.losses.objective import TERMS


class RunLogger:
    """CSV logs (and TensorBoard events when available) of a run directory.

    Args:
        out: the run directory.
        enabled: False on ranks other than 0: every method does nothing.
        resume: append to the logs of a resumed run instead of starting them afresh.
        flush_every: flush ``train.csv`` every this many steps, so a running log can be watched.

    Example:
        >>> import tempfile, pathlib, torch
        >>> with tempfile.TemporaryDirectory() as d:
        ...     logger = RunLogger(pathlib.Path(d), enabled=True, resume=False)
        ...     terms = {name: torch.tensor(0.5) for name in TERMS}
        ...     logger.log_step(1, 1, torch.tensor(2.5), terms, seconds=0.1)
        ...     logger.close()
        ...     print((pathlib.Path(d) / "train.csv").read_text().splitlines()[1])
        1,1,2.5,0.5,0.5,0.5,0.5,0.5,0.100
    """

    def __init__(self, out: Path, enabled: bool, resume: bool, flush_every: int = 25) -> None:
        self.enabled = enabled
        self.flush_every = max(1, flush_every)
        self._tb = None
        if not enabled:
            return
        mode = "a" if resume else "w"
        self._train_file = open(out / "train.csv", mode, newline="")  # noqa: SIM115
        self._train = csv.writer(self._train_file)
        if not resume or self._train_file.tell() == 0:
            self._train.writerow(["step", "stage", "total", *TERMS, "seconds"])
        self._val_path = out / "val.csv"
        self._val_mode = mode
        try:
            from torch.utils.tensorboard import SummaryWriter

            self._tb = SummaryWriter(str(out / "tensorboard"))
        except ImportError:
            self._tb = None

    def log_step(
        self, step: int, stage: int, total: Tensor, terms: dict[str, Tensor], seconds: float
    ) -> None:
        """One row of ``train.csv``: the step's total loss and its terms."""
        if not self.enabled:
            return
        values = [total.item(), *(terms[name].item() for name in TERMS)]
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
        with open(self._val_path, "w" if new else "a", newline="") as f:
            writer = csv.writer(f)
            if new:
                writer.writerow(["step", *metrics])
            writer.writerow([step, *(f"{v:.6g}" for v in metrics.values())])
        self._val_mode = "a"
        if self._tb is not None:
            for name, value in metrics.items():
                self._tb.add_scalar(f"val/{name}", value, step)

    def close(self) -> None:
        """Close the files."""
        if self.enabled:
            self._train_file.close()
            if self._tb is not None:
                self._tb.close()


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
