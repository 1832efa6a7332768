"""The training and validation sets of a run, from its configuration."""

from __future__ import annotations

from pathlib import Path

from torch import Tensor
from torch.utils.data import ConcatDataset, Dataset

from depthnormal.sfm.config import TrainConfig
from depthnormal.sfm.data.prepared import KittiPrepared, KittiPreparedEvaluation, _NoItemsError

#: What a training item needs; the synthetic scenes also carry ground truth, which
#: frames have not, and a batch holds the keys its items share.
_SNIPPET_KEYS = ("target", "sources", "intrinsics")

#: Frames per sequence of the synthetic prior.
PRIOR_FRAMES = 10


class _Snippets(Dataset):
    """The training keys of another dataset's items."""

    def __init__(self, data: Dataset) -> None:
        self.data = data

    def __len__(self) -> int:
        return len(self.data)  # type: ignore[arg-type]

    def __getitem__(self, index: int) -> dict[str, Tensor]:
        item = self.data[index]
        return {key: item[key] for key in _SNIPPET_KEYS}


def with_synthetic_prior(
    frames: Dataset,
    sequences: int,
    size: tuple[int, int],
    *,
    sequence_length: int = 3,
    seed: int = 0,
) -> Dataset:
    """A video's snippets, then those of ``sequences`` synthetic street sequences.

    The sequences have :data:`PRIOR_FRAMES` frames each, rendered at ``size``
    ``(H, W)`` with snippets of ``sequence_length`` frames at frame stride 1 (the
    street camera moves about a metre a frame), seeds from ``seed``. Items keep
    ``target``, ``sources`` and ``intrinsics`` only. The training sampler shuffles
    over both, so batches mix them in proportion to their numbers of snippets.
    :func:`build_datasets` calls it for ``TrainConfig.prior_sequences``.

    Example:
        >>> video = [{"target": 0, "sources": 0, "intrinsics": 0, "name": "000001"}]
        >>> data = with_synthetic_prior(video, 2, (16, 48))
        >>> len(data), sorted(data[0]), tuple(data[1]["sources"].shape)
        (17, ['intrinsics', 'sources', 'target'], (2, 3, 16, 48))
    """
    from depthnormal.synthetic import SyntheticSnippets

    street = SyntheticSnippets(
        sequences,
        PRIOR_FRAMES,
        sequence_length,
        size[0],
        size[1],
        families=("street",),
        base_seed=seed,
    )
    return ConcatDataset([_Snippets(frames), _Snippets(street)])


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
    ``prior_sequences``, :func:`with_synthetic_prior` of it.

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
