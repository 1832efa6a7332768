r"""How much the photometric loss can see depth: an oracle check of training data.

Self-supervised depth learns only what the view synthesis of Eq. 7 can tell
apart. With the *true* relative poses, :func:`photometric_contrast` evaluates the
photometric term (SSIM share 0.85 + L1, one scale, no explainability mask, pixels
the warp cannot fill left out) for

* the ground-truth depth :math:`D`,
* a constant depth (each image's true median): no structure at all,
* :math:`2D`: the right structure at the wrong scale,

and the *contrast* :math:`1 - L(D) / L(\text{constant})`, the fraction of the
constant depth's loss that the true depth removes. Near zero, the loss barely
prefers the truth, and a network has almost nothing to learn from. It depends on
the parallax -- the camera's motion between the snippet frames relative to the
depth -- and on the texture.
"""

from __future__ import annotations

import torch
from torch.utils.data import Dataset

from depthnormal.losses.objective import DepthNormalLoss, ObjectiveConfig


def photometric_contrast(data: Dataset, items: int = 16) -> dict[str, float]:
    """Photometric loss of the true, a constant and a doubled depth, and the contrast (module notes).

    Args:
        data: snippets with ground truth: items with ``target``, ``sources``,
            ``intrinsics``, ``poses`` (``T_target_to_source`` ``(S, 4, 4)``) and ``depth``
            ``(1, H, W)``, as :class:`~depthnormal.synthetic.SyntheticSnippets` yields them.
        items: snippets evaluated, evenly spaced over ``data``.

    Returns:
        ``{"truth", "constant", "doubled", "contrast"}``.

    Example:
        >>> from depthnormal.synthetic import SyntheticSnippets
        >>> data = SyntheticSnippets(1, 4, 3, 32, 104, families=("street",))
        >>> result = photometric_contrast(data, items=2)
        >>> result["truth"] < min(result["constant"], result["doubled"]), 0.2 < result["contrast"] < 1
        (True, True)
    """
    index = torch.linspace(0, len(data) - 1, min(items, len(data))).round().long().tolist()  # type: ignore[arg-type]
    batch = {
        k: torch.stack([data[i][k] for i in index])
        for k in ("target", "sources", "intrinsics", "poses", "depth")
    }
    objective = DepthNormalLoss(
        ObjectiveConfig(
            depth_normal=False, smoothness_weight=0.0, ssim_weight=0.85, explainability_weight=0.0
        )
    )

    def photometric(depth: torch.Tensor) -> float:
        _, terms = objective(batch["target"], batch["sources"], [depth], batch["poses"], batch["intrinsics"])
        return terms["photometric"].item()

    truth = batch["depth"]
    median = truth.flatten(1).median(dim=1).values.view(-1, 1, 1, 1)
    result = {
        "truth": photometric(truth),
        "constant": photometric(median.expand_as(truth)),
        "doubled": photometric(2.0 * truth),
    }
    result["contrast"] = 1.0 - result["truth"] / result["constant"]
    return result
