"""The training and validation sets of a run, from its configuration."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Literal

from torch.utils.data import Dataset

from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.data.frames import FrameFolder
from depthnormal.sfm.data.prepared import KittiPrepared, KittiPreparedEvaluation, _NoItemsError
from depthnormal.sfm.data.prior import with_synthetic_prior


def run_frame_folder(
    config: TrainConfig,
    *,
    strides: int | Sequence[int] | None = None,
    static_threshold: float | Literal["run"] | None = "run",
) -> FrameFolder:
    """The :class:`~depthnormal.sfm.data.frames.FrameFolder` a ``data="frames"`` run trains on.

    Its ``data_dir`` at the run's size, with its intrinsics (or calibration), lens and
    snippet length; ``strides`` and ``static_threshold`` are the run's unless given
    (``static_threshold=None``: keep every frame).

    Raises:
        ValueError: if the run did not train on a frames folder.

    Example:
        >>> run_frame_folder(TrainConfig())
        Traceback (most recent call last):
        ...
        ValueError: the run trained on --data synthetic, not on a frames folder
    """
    if config.data != "frames" or config.data_dir is None:
        raise ValueError(f"the run trained on --data {config.data}, not on a frames folder")
    return FrameFolder(
        config.data_dir,
        config.intrinsics,
        calibration=config.calibration,
        distortion=config.distortion,
        size=(config.height, config.width),
        sequence_length=config.sequence_length,
        strides=config.snippet_strides if strides is None else strides,
        static_threshold=config.static_threshold if static_threshold == "run" else static_threshold,
    )


def build_datasets(config: TrainConfig) -> tuple[Dataset, Dataset | None]:
    """Training snippets and validation set (with ground truth) of a run.

    ``data="synthetic"``: :class:`~depthnormal.synthetic.SyntheticSnippets` of
    ``train_sequences`` sequences (seeds from ``seed``) and
    :class:`~depthnormal.synthetic.SyntheticEvaluation` of ``val_sequences``
    held-out scenes (None when 0). ``data="kitti"``:
    :class:`~depthnormal.sfm.data.KittiPrepared` of ``train.txt`` resized to the
    run's size, and :class:`~depthnormal.sfm.data.KittiPreparedEvaluation` of
    ``val.txt`` (None where it has no ground truth). ``data="frames"``:
    :class:`~depthnormal.sfm.data.frames.FrameFolder` of ``data_dir`` at the run's
    size, with its intrinsics, strides (:attr:`~depthnormal.sfm.TrainConfig.snippet_strides`)
    and static-frame threshold, and no validation set (a video's ground truth, where
    there is any, is for ``depthnormal evaluate --data frames``); with
    ``prior_sequences``, :func:`~depthnormal.sfm.data.prior.with_synthetic_prior` of it
    (the scenes of ``prior_scenes``).

    Example:
        >>> from depthnormal.sfm import TrainConfig
        >>> config = TrainConfig(train_sequences=1, frames_per_sequence=4, val_sequences=0, width=48)
        >>> train_set, val_set = build_datasets(config)
        >>> len(train_set), val_set is None
        (2, True)
    """
    if config.data == "synthetic":
        from depthnormal.synthetic import SyntheticEvaluation, SyntheticSnippets

        train_set: Dataset = SyntheticSnippets(
            config.train_sequences,
            config.frames_per_sequence,
            config.sequence_length,
            config.height,
            config.width,
            families=config.families,
            base_seed=config.seed,
            frame_stride=config.frame_stride,
        )
        val_set = None
        if config.val_sequences > 0:
            val_set = SyntheticEvaluation(
                config.val_sequences,
                1,
                config.height,
                config.width,
                families=config.families,
                base_seed=config.seed,
            )
        return train_set, val_set
    assert config.data_dir is not None
    if config.data == "frames":
        frames = run_frame_folder(config)
        if config.prior_sequences == 0:
            return frames, None
        prior = with_synthetic_prior(
            frames,
            config.prior_sequences,
            (config.height, config.width),
            sequence_length=config.sequence_length,
            seed=config.seed,
            scenes=config.prior_scenes,
        )
        return prior, None
    train_set = KittiPrepared(config.data_dir, "train", config.sequence_length, (config.height, config.width))
    kitti_val: Dataset | None = None
    if (Path(config.data_dir) / "val.txt").is_file():
        try:
            kitti_val = KittiPreparedEvaluation(config.data_dir, "val", config.sequence_length)
        except _NoItemsError:
            kitti_val = None
    return train_set, kitti_val
