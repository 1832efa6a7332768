r"""The paper's multi-scale training objective (Eq. 7 and Eq. 9) with its ablations.

Per scale :math:`l` (depth :math:`D_l`, images and intrinsics resized to its
resolution) and source view :math:`s`:

* Eq. 7, the photometric objective of Zhou et al. (2017):
  :math:`\mathcal{L}_o = \sum_l \{\mathcal{L}_{vs}(D_l) + \lambda_s \mathcal{L}_s(D_l, 2)
  + \lambda_m \mathcal{L}_m(M_l)\}`.
* Eq. 9, the full objective: the normals :math:`N_l = \mathrm{d2n}(D_l)` and the
  regularized depth :math:`D_{nl} = \mathrm{n2d}(D_l, N_l)` replace :math:`D_l` in
  :math:`\mathcal{L}_o` (warping and smoothness), and
  :math:`\sum_l \{\lambda_g \mathcal{L}_g(D_{nl}) + \lambda_n \mathcal{L}_s(N_l, 1)\}` is
  added.

One switch per row of the paper's Table 1:

=============================  ========================================================
Table 1 row                    switch
=============================  ========================================================
Ours (no d-n)                  ``depth_normal=False``: Eq. 7 alone, the Zhou et al.
                               baseline (no d-n layers, gradient or normal terms)
Ours (smooth no gradient)      ``smoothness_alpha=0``: no image edges in the depth and
                               normal smoothness terms
Ours (no img grad for d-n)     ``layer_alpha=0``: uniform weights inside the layers
Ours (no normal smooth)        ``normal_smoothness=False``: :math:`\lambda_n = 0`
=============================  ========================================================

Choices the paper leaves open, following SfMLearner and the authors' code:
smoothness acts on disparity :math:`1 / D` (``smooth_disparity``) and its weight
halves at each coarser scale (``scale_decay``); images are resized to each scale
with area averaging (``align_corners=False`` semantics, matched by
:func:`~depthnormal.geometry.scale_intrinsics`); photometric and gradient terms
average over the pixels that :func:`~depthnormal.geometry.inverse_warp` marks
valid (``mask_invalid``; see :class:`ObjectiveConfig`).

Two extensions, off in the paper's configuration, come from Godard et al. (2019) for
video where views occlude each other or the camera stands still:
``min_reprojection`` scores each pixel by the source view that explains it best
(:math:`S` times the mean over pixels of the per-pixel minimum, so that identical
views give the per-view sum), and ``automask`` leaves out the pixels that an
unwarped source explains at least as well as the warped one. A third,
``match_exposure``, scales each warped source to the target's exposure first
(:func:`~depthnormal.losses.exposure_gain`), for video whose brightness drifts.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from depthnormal._checks import check_alpha, check_map, check_number, check_tensor
from depthnormal._dtype import exact_under_autocast
from depthnormal.geometry.camera import scale_intrinsics
from depthnormal.geometry.depth_to_normal import DEFAULT_ALPHA, depth_to_normal
from depthnormal.geometry.normal_to_depth import normal_to_depth
from depthnormal.geometry.warp import inverse_warp
from depthnormal.losses._views import automask, sum_of_view_means, sum_of_view_minima
from depthnormal.losses.explainability import explainability_loss
from depthnormal.losses.exposure import DEFAULT_MAX_GAIN, _exposure_gain
from depthnormal.losses.gradient import _sum_of_view_means as _gradient_view_means
from depthnormal.losses.photometric import _photometric_error
from depthnormal.losses.smoothness import DEFAULT_SMOOTHNESS_ALPHA, smoothness_loss

__all__ = ["TERMS", "DepthNormalLoss", "ObjectiveConfig"]

#: Names of the weighted terms returned with the total.
TERMS = ("photometric", "smoothness", "explainability", "gradient", "normal_smoothness")


@dataclass(frozen=True)
class ObjectiveConfig:
    r"""Weights and switches of :class:`DepthNormalLoss`.

    Attributes:
        depth_normal: use the d-n layers and the Eq. 9 terms; False is Eq. 7 alone.
        smoothness_alpha: image-edge sharpness of the smoothness terms (0: no edges).
        layer_alpha: edge-weight sharpness inside the d-n layers (0: uniform).
        normal_smoothness: include :math:`\lambda_n \mathcal{L}_s(N, 1)`.
        smoothness_weight: :math:`\lambda_s` (SfMLearner: 0.5).
        explainability_weight: :math:`\lambda_m` (Zhou et al.: 0.2); used when masks
            are given.
        normal_weight: :math:`\lambda_n` (paper: 1).
        gradient_weight: :math:`\lambda_g`; None means :math:`\lambda_s` (paper).
        smoothness_order: order of the depth smoothness (paper: 2).
        smoothness_mixed: at order 2, include the mixed second differences, as the
            second-order smoothness of Zhou et al.'s code does (the Eq. 7 baseline; the
            paper's Eq. 3 leaves them out); ignored at order 1.
        smooth_disparity: smooth :math:`1 / D` rather than :math:`D`.
        normalize_smoothness: divide the smoothed map by its per-image mean first, so
            that the smoothness term cannot be lowered by shrinking the whole map (the
            mean-normalized disparity of Wang et al., 2018 / monodepth2; an extension,
            off in the paper's configuration).
        scale_decay: divide :math:`\lambda_s` by :math:`2^l` at scale :math:`l`.
        ssim_weight: SSIM share of the photometric term (0: the paper's L1).
        mask_invalid: average the photometric and gradient terms over the pixels that
            :func:`~depthnormal.geometry.inverse_warp` marks valid (the default). Off,
            every pixel counts and those the warp cannot fill compare against its zeros,
            as a literal reading of Eq. 2 and SfMLearner's code do, which biases depth
            towards keeping points in view (see the *Warping, losses and the objective*
            docs page).
        min_reprojection: score each pixel by the source view that explains it best
            (the per-pixel minimum of Godard et al., 2019) instead of summing every
            view's mean error; an extension, off in the paper's configuration (see
            the *Warping, losses and the objective* docs page).
        automask: drop the pixels that an unwarped source explains at least as well
            as the warped one (static camera, objects moving with it; Godard et al.,
            2019) from the photometric and gradient terms; an extension, off in the
            paper's configuration.
        match_exposure: scale each warped source, per channel, to the target's
            exposure (:func:`~depthnormal.losses.exposure_gain` over the pixels the
            warp fills) before the photometric and gradient terms, and the automask's
            unwarped sources by their gain over the whole image: for video whose
            exposure or white balance drifts, as a phone's does; an extension, off in
            the paper's configuration.
        neighbors: 8 or 4, for both layers.
        max_ratio: normal-to-depth candidate ratio bound.

    Example:
        >>> baseline = ObjectiveConfig(depth_normal=False)  # Eq. 7, Table 1's "no d-n" row
        >>> ObjectiveConfig().lambda_g == ObjectiveConfig().smoothness_weight  # the paper's lambda_g
        True
        >>> ObjectiveConfig(neighbors=6)
        Traceback (most recent call last):
        ...
        ValueError: neighbors must be 4 or 8, got 6
    """

    depth_normal: bool = True
    smoothness_alpha: float = DEFAULT_SMOOTHNESS_ALPHA
    layer_alpha: float = DEFAULT_ALPHA
    normal_smoothness: bool = True
    smoothness_weight: float = 0.5
    explainability_weight: float = 0.2
    normal_weight: float = 1.0
    gradient_weight: float | None = None
    smoothness_order: int = 2
    smoothness_mixed: bool = True
    smooth_disparity: bool = True
    normalize_smoothness: bool = False
    scale_decay: bool = True
    ssim_weight: float = 0.0
    mask_invalid: bool = True
    min_reprojection: bool = False
    automask: bool = False
    match_exposure: bool = False
    neighbors: int = 8
    max_ratio: float = 2.0

    def __post_init__(self) -> None:
        check_alpha(self.smoothness_alpha, "smoothness_alpha")
        check_alpha(self.layer_alpha, "layer_alpha")
        for name in ("smoothness_weight", "explainability_weight", "normal_weight"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.gradient_weight is not None and self.gradient_weight < 0:
            raise ValueError(f"gradient_weight must be >= 0 or None, got {self.gradient_weight}")
        if self.smoothness_order not in (1, 2):
            raise ValueError(f"smoothness_order must be 1 or 2, got {self.smoothness_order}")
        if self.neighbors not in (4, 8):
            raise ValueError(f"neighbors must be 4 or 8, got {self.neighbors}")
        check_number(self.max_ratio, "max_ratio", low=1.0, strict=True)
        check_number(self.ssim_weight, "ssim_weight", low=0.0, high=1.0)

    @property
    def lambda_g(self) -> float:
        """The gradient-matching weight in effect."""
        return self.smoothness_weight if self.gradient_weight is None else self.gradient_weight

    def to_dict(self) -> dict[str, object]:
        """The configuration as a plain dict (for logs and checkpoints)."""
        return asdict(self)

    def effective(self) -> ObjectiveConfig:
        """The same objective with the options it ignores reset to their defaults.

        Without the d-n layers (``depth_normal=False``, Eq. 7) the layer and normal
        options have no effect, so two configurations compute the same loss exactly
        when their ``effective()`` forms are equal; the trainer uses this to let runs
        that differ only in stage 2 share their stage 1.

        Example:
            >>> a = ObjectiveConfig(depth_normal=False, layer_alpha=0.0)
            >>> a.effective() == ObjectiveConfig(depth_normal=False).effective()
            True
            >>> ObjectiveConfig(layer_alpha=0.0).effective() == ObjectiveConfig().effective()
            False
        """
        if self.depth_normal:
            return self
        unused = (
            "layer_alpha",
            "neighbors",
            "max_ratio",
            "normal_smoothness",
            "normal_weight",
            "gradient_weight",
        )
        defaults = {f.name: f.default for f in fields(self) if f.name in unused}
        return replace(self, **defaults)


def _resize(x: Tensor, size: tuple[int, int]) -> Tensor:
    return x if tuple(x.shape[-2:]) == size else F.interpolate(x, size=size, mode="area")


class DepthNormalLoss(nn.Module):
    r"""The multi-scale objective of Eq. 9 (or Eq. 7), returning named terms.

    Args:
        config: weights and switches; the defaults are the paper's full model.

    Shape:
        - target: ``(B, 3, H, W)`` in ``[0, 1]``.
        - sources: ``(B, S, 3, H, W)``.
        - depths: a sequence of ``L`` depth maps ``(B, 1, H_l, W_l)``, finest first,
          positive (e.g. DispNet's ``1 / (10 sigmoid + 0.01)``).
        - poses: ``T_target_to_source`` ``(B, S, 4, 4)``.
        - intrinsics: ``(3, 3)`` or ``(B, 3, 3)`` at the full ``H x W``.
        - explainability_logits: None, or a sequence of ``L`` maps ``(B, S, H_l, W_l)``;
          the masks are their sigmoid.

    Returns:
        ``(total, terms)``: the scalar loss and a dict with the weighted contribution
        of each term in :data:`TERMS` (summed over scales and sources; zero when the
        term is switched off), whose sum is ``total``.

    Example:
        >>> loss = DepthNormalLoss()
        >>> K = torch.tensor([[40.0, 0.0, 15.5], [0.0, 40.0, 7.5], [0.0, 0.0, 1.0]])
        >>> target, sources = torch.rand(1, 3, 16, 32), torch.rand(1, 2, 3, 16, 32)
        >>> depths = [torch.full((1, 1, 16 // 2**l, 32 // 2**l), 5.0) for l in range(2)]
        >>> poses = torch.eye(4).expand(1, 2, 4, 4)
        >>> total, terms = loss(target, sources, depths, poses, K)
        >>> sorted(terms) == sorted(TERMS), bool(torch.isclose(total, sum(terms.values())))
        (True, True)
    """

    def __init__(self, config: ObjectiveConfig | None = None) -> None:
        super().__init__()
        self.config = config or ObjectiveConfig()

    @exact_under_autocast
    def forward(
        self,
        target: Tensor,
        sources: Tensor,
        depths: Sequence[Tensor],
        poses: Tensor,
        intrinsics: Tensor,
        explainability_logits: Sequence[Tensor] | None = None,
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """See the class documentation."""
        cfg = self.config
        check_map(target, "target", channels=3)
        sources = check_tensor(sources, "sources")
        b, _, h, w = target.shape
        if sources.dim() != 5 or sources.shape[0] != b or sources.shape[2:] != target.shape[1:]:
            raise ValueError(f"sources must have shape ({b}, S, 3, {h}, {w}), got {tuple(sources.shape)}")
        n_src = sources.shape[1]
        poses = check_tensor(poses, "poses")
        if poses.shape != (b, n_src, 4, 4):
            raise ValueError(f"poses must have shape ({b}, {n_src}, 4, 4), got {tuple(poses.shape)}")
        if len(depths) == 0:
            raise ValueError("depths must hold at least one scale")
        if explainability_logits is not None and len(explainability_logits) != len(depths):
            raise ValueError(
                f"explainability_logits must have one map per scale ({len(depths)}), "
                f"got {len(explainability_logits)}"
            )

        zero = target.new_zeros(())
        terms = {name: zero for name in TERMS}
        for level, depth in enumerate(depths):
            check_map(depth, f"depths[{level}]", channels=1)
            size = (depth.shape[-2], depth.shape[-1])
            if depth.shape[0] != b:
                raise ValueError(f"depths[{level}] must have batch size {b}, got {tuple(depth.shape)}")
            image = _resize(target, size)
            k = scale_intrinsics(intrinsics, (h / size[0], w / size[1]))
            if cfg.depth_normal:
                normals = depth_to_normal(depth, k, image, alpha=cfg.layer_alpha, neighbors=cfg.neighbors)
                warp_depth = normal_to_depth(
                    depth,
                    normals,
                    k,
                    image,
                    alpha=cfg.layer_alpha,
                    neighbors=cfg.neighbors,
                    max_ratio=cfg.max_ratio,
                )
            else:
                normals, warp_depth = None, depth
            masks = None
            if explainability_logits is not None:
                logits = explainability_logits[level]
                if logits.shape != (b, n_src, *size):
                    expected = (b, n_src, *size)
                    raise ValueError(
                        f"explainability_logits[{level}] must have shape {expected}, "
                        f"got {tuple(logits.shape)}"
                    )
                masks = torch.sigmoid(logits)
                terms["explainability"] = terms["explainability"] + cfg.explainability_weight * (
                    explainability_loss(logits, from_logits=True)
                )
            # All source views in one batch (row b * S + s), so each op runs once per scale;
            # the photometric term is still a mean per source view, summed over them.
            flat_sources = _resize(sources.flatten(0, 1), size)
            warped, valid = inverse_warp(
                flat_sources,
                warp_depth.repeat_interleave(n_src, dim=0),
                poses.flatten(0, 1),
                k if k.dim() == 2 else k.repeat_interleave(n_src, dim=0),
            )
            images = image.repeat_interleave(n_src, dim=0)
            if cfg.match_exposure:  # over the pixels the warp fills, whether or not they count
                warped = warped * _exposure_gain(warped, images, valid, DEFAULT_MAX_GAIN)
            if not cfg.mask_invalid:
                valid = None  # invalid pixels keep the warp's zeros and count in full
            weights = None if masks is None else masks.flatten(0, 1).unsqueeze(1)
            # In the working dtype (float32 for half inputs), as photometric_loss reduces.
            error_map = _photometric_error(warped, images, cfg.ssim_weight)
            identity = None
            if cfg.automask:
                with torch.no_grad():  # the unwarped sources' errors: a mask, no gradient
                    unwarped = flat_sources
                    if cfg.match_exposure:
                        unwarped = unwarped * _exposure_gain(unwarped, images, None, DEFAULT_MAX_GAIN)
                    identity = _photometric_error(unwarped, images, cfg.ssim_weight)
            # Per view; the gradient term uses it too. The minimum automasks by its minima.
            kept = valid if identity is None else automask(error_map, identity, valid)
            if cfg.min_reprojection:
                photometric = sum_of_view_minima(error_map, weights, valid, n_src, identity)
            else:
                photometric = sum_of_view_means(error_map, weights, kept, n_src)
            photometric = photometric.to(warped.dtype)
            terms["photometric"] = terms["photometric"] + photometric
            if cfg.depth_normal and cfg.lambda_g > 0:
                # Batched like the photometric term: per source view, the mean over its
                # valid differences along x plus that along y (gradient_matching_loss).
                gradient = _gradient_view_means(warped, images, weights, kept, n_src)
                terms["gradient"] = terms["gradient"] + cfg.lambda_g * gradient.to(warped.dtype)
            decay = 2.0**level if cfg.scale_decay else 1.0
            smoothed = 1.0 / warp_depth if cfg.smooth_disparity else warp_depth
            if cfg.normalize_smoothness:
                smoothed = smoothed / smoothed.mean(dim=(1, 2, 3), keepdim=True)
            terms["smoothness"] = terms["smoothness"] + (cfg.smoothness_weight / decay) * smoothness_loss(
                smoothed,
                image,
                order=cfg.smoothness_order,
                alpha=cfg.smoothness_alpha,
                mixed=cfg.smoothness_mixed and cfg.smoothness_order == 2,
            )
            if normals is not None and cfg.normal_smoothness and cfg.normal_weight > 0:
                normal_term = smoothness_loss(normals, image, order=1, alpha=cfg.smoothness_alpha)
                terms["normal_smoothness"] = terms["normal_smoothness"] + cfg.normal_weight * normal_term
        total = sum(terms.values(), zero)
        return total, terms

    def extra_repr(self) -> str:
        """The configuration, for ``repr``."""
        return ", ".join(f"{k}={v}" for k, v in self.config.to_dict().items())
