"""The variants of :mod:`benchmarks.frames_study`: what each row changes in how the video is read and trained.

Every variant is a dict of :class:`~depthnormal.sfm.data.frames.FrameFolder` options and
the study's own keys (see :data:`VARIANTS`); the variants named after the earlier
hand-held recipe (:data:`EARLIER_RECIPE`, on which the exposure, calibration, lens, field
of view and augmentation studies ran) change one thing in it.
"""

from __future__ import annotations

from typing import Any

from benchmarks.hand_held import HIGH_SIZE
from depthnormal.sfm.data.frames import STATIC_THRESHOLD

#: The hand-held recipe of docs/tutorials/own_video.rst (a variant's name and options).
HAND_HELD_RECIPE = "strides 8, 16, 32 + 12 street sequences + 12 walked rooms"
RECIPE: dict[str, Any] = {"strides": (8, 16, 32), "prior": 12, "prior_scenes": "street+rooms"}
#: The recipe before it, at strides 4, 8, 16; the variants named after it change one thing.
EARLIER_RECIPE = "strides 4, 8, 16 + 12 street sequences + 12 walked rooms"
EARLIER: dict[str, Any] = {**RECIPE, "strides": (4, 8, 16)}

#: The variants: FrameFolder options, the training size, how training starts ("pretrained":
#: from the street network of ``--pretrained``; "learning_rate"; "train": False scores that network
#: as it is), "prior": synthetic sequences trained beside the video (``prior_sequences``; of the
#: ``prior_scenes``, street by default),
#: "objective": ObjectiveConfig fields changed from the quick recipe's, "disparity_head" DispNet's head,
#: "augment" the augmentation's TrainConfig fields and "config" other TrainConfig fields.
VARIANTS: dict[str, dict[str, Any]] = {
    "every frame, stride 1": {"strides": 1},
    "static frames dropped": {"strides": 1, "static_threshold": STATIC_THRESHOLD},
    "strides 1, 2, 4": {"strides": (1, 2, 4)},
    "frame stride 5": {"strides": 5},
    "dropped + strides 1, 2, 4": {"strides": (1, 2, 4), "static_threshold": STATIC_THRESHOLD},
    f"stride 1 at {HIGH_SIZE[0]}x{HIGH_SIZE[1]}": {"strides": 1, "size": HIGH_SIZE},
    "strides 4, 8, 16": {"strides": (4, 8, 16)},
    "strides 8, 16, 32": {"strides": (8, 16, 32)},
    "street network, not trained on the video": {"strides": 1, "pretrained": True, "train": False},
    "from the street network, strides 1, 2, 4": {"strides": (1, 2, 4), "pretrained": True},
    "from the street network, strides 4, 8, 16": {"strides": (4, 8, 16), "pretrained": True},
    "from the street network, strides 1, 2, 4, lr 1e-4": {
        "strides": (1, 2, 4),
        "pretrained": True,
        "learning_rate": 1e-4,
    },
    "from the street network, strides 4, 8, 16, lr 1e-4": {
        "strides": (4, 8, 16),
        "pretrained": True,
        "learning_rate": 1e-4,
    },
    "strides 1, 2, 4 + 48 street sequences": {"strides": (1, 2, 4), "prior": 48},
    "strides 4, 8, 16 + 3 street sequences": {"strides": (4, 8, 16), "prior": 3},
    "strides 4, 8, 16 + 6 street sequences": {"strides": (4, 8, 16), "prior": 6},
    "strides 4, 8, 16 + 12 street sequences": {"strides": (4, 8, 16), "prior": 12},
    "dropped + strides 4, 8, 16 + 12 street sequences": {
        "strides": (4, 8, 16),
        "static_threshold": STATIC_THRESHOLD,
        "prior": 12,
    },
    "strides 8, 16, 32 + 12 street sequences": {"strides": (8, 16, 32), "prior": 12},
    "strides 4, 8, 16 + 24 street sequences": {"strides": (4, 8, 16), "prior": 24},
    "strides 4, 8, 16 + 48 street sequences": {"strides": (4, 8, 16), "prior": 48},
    "strides 4, 8, 16 + 96 street sequences": {"strides": (4, 8, 16), "prior": 96},
    "strides 4, 8, 16, automask": {"strides": (4, 8, 16), "objective": {"automask": True}},
    "strides 4, 8, 16 + 12 street sequences, automask": {
        "strides": (4, 8, 16),
        "prior": 12,
        "objective": {"automask": True},
    },
    "strides 4, 8, 16 + 12 street sequences, automask + minimum": {
        "strides": (4, 8, 16),
        "prior": 12,
        "objective": {"automask": True, "min_reprojection": True},
    },
    "strides 4, 8, 16 + 12 walked rooms": {"strides": (4, 8, 16), "prior": 12, "prior_scenes": "rooms"},
    EARLIER_RECIPE: dict(EARLIER),
    f"{EARLIER_RECIPE}, matched exposure": {**EARLIER, "objective": {"match_exposure": True}},
    f"{EARLIER_RECIPE}, L1": {**EARLIER, "objective": {"ssim_weight": 0.0}},
    f"{EARLIER_RECIPE}, L1, matched exposure": {
        **EARLIER,
        "objective": {"ssim_weight": 0.0, "match_exposure": True},
    },
    f"{EARLIER_RECIPE}, mirrored + colour jitter": {
        **EARLIER,
        "augment": {"flip_augment": True, "color_augment": 0.2},
    },
    f"{EARLIER_RECIPE}, mirrored + colour jitter + zoom": {
        **EARLIER,
        "augment": {"flip_augment": True, "color_augment": 0.2, "zoom_augment": 0.15},
    },
    f"{EARLIER_RECIPE}, undistorted": {**EARLIER, "undistort": True},
    f"{EARLIER_RECIPE}, exp head": {**EARLIER, "disparity_head": "exp"},
    HAND_HELD_RECIPE: dict(RECIPE),
    f"{HAND_HELD_RECIPE}, exp head": {**RECIPE, "disparity_head": "exp"},
    f"{HAND_HELD_RECIPE}, no explainability mask": {**RECIPE, "config": {"explainability": False}},
    "strides 4, 8, 16 + 12 street sequences, exp head": {
        "strides": (4, 8, 16),
        "prior": 12,
        "disparity_head": "exp",
    },
}
