"""The training and validation sets of a run, from its configuration."""

from __future__ import annotations

from pathlib import Path

from torch.utils.data import Dataset

from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.data.prepared import KittiPrepared, KittiPreparedEvaluation, _NoItemsError
from depthnormal.sfm.data.prior import with_synthetic_prior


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

        train_set = SyntheticSnippets(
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
        from depthnormal.sfm.data.frames import FrameFolder

        frames = FrameFolder(
            config.data_dir,
            config.intrinsics,
            calibration=config.calibration,
            distortion=config.distortion,
            size=(config.height, config.width),
            sequence_length=config.sequence_length,
            strides=config.snippet_strides,
            static_threshold=config.static_threshold,
        )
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
