r"""Explainability-mask regularizer (paper Eq. 3, :math:`\mathcal{L}_m`).

.. math:: \mathcal{L}_m = -\sum_s \sum_x \log P(M_s(x) = 1)

the cross-entropy of the masks towards 1 (Zhou et al., 2017), which keeps them
from the trivial all-zero solution of the masked photometric loss. With a mask
:math:`M = \sigma(z)` predicted as a logit :math:`z`, :math:`-\log \sigma(z) =
\mathrm{softplus}(-z)` is computed directly (``from_logits=True``), which is exact
and finite for any logit.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import check_choice, check_map, checks_enabled
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal.losses._reduce import REDUCTIONS, Reduction, masked_reduce

__all__ = ["ExplainabilityLoss", "explainability_loss"]


@exact_under_autocast
def explainability_loss(
    mask: Tensor, *, from_logits: bool = False, eps: float = 1e-6, reduction: Reduction = "mean"
) -> Tensor:
    r"""Cross-entropy of explainability masks towards 1.

    Args:
        mask: ``(B, S, H, W)`` probabilities in ``[0, 1]`` (one channel per source
            view), or logits with ``from_logits=True``.
        from_logits: read ``mask`` as logits :math:`z` with :math:`M = \sigma(z)`.
        eps: probabilities are clamped to ``[eps, 1]`` before the log.
        reduction: ``"mean"`` over all entries, ``"sum"``, or ``"none"``
            (``(B, S, H, W)``).

    Returns:
        The loss: 0 exactly when every mask is 1, positive otherwise.

    Example:
        >>> import torch
        >>> float(explainability_loss(torch.ones(1, 2, 3, 3)))
        0.0
        >>> round(float(explainability_loss(torch.full((1, 2, 3, 3), 0.5))), 4)
        0.6931
    """
    check_map(mask, "mask")
    given = mask.dtype
    mask = mask.to(working_dtype(given))
    if from_logits:
        nll = F.softplus(-mask)
    else:
        if checks_enabled() and not bool(((mask >= 0) & (mask <= 1)).all()):
            raise ValueError("mask must hold probabilities in [0, 1]; pass logits with from_logits=True")
        nll = -torch.log(mask.clamp(eps, 1.0))
    b, s, h, w = nll.shape
    # Fold the source views into the batch so the shared reduction sees (B*S, 1, H, W).
    loss = masked_reduce(nll.reshape(b * s, 1, h, w), None, None, reduction)
    return loss.reshape((b, s, h, w) if reduction == "none" else ()).to(given)


class ExplainabilityLoss(nn.Module):
    """Module form of :func:`explainability_loss`.

    Args:
        from_logits: read the input as logits.
        reduction: ``"mean"``, ``"sum"`` or ``"none"``.

    Example:
        >>> import torch
        >>> float(ExplainabilityLoss(from_logits=True)(torch.full((1, 1, 2, 2), 50.0))) < 1e-20
        True
    """

    def __init__(self, from_logits: bool = False, reduction: Reduction = "mean") -> None:
        super().__init__()
        check_choice(reduction, "reduction", REDUCTIONS)
        self.from_logits = from_logits
        self.reduction = reduction

    def forward(self, mask: Tensor) -> Tensor:
        """See :func:`explainability_loss`."""
        return explainability_loss(mask, from_logits=self.from_logits, reduction=self.reduction)
