r"""The normal-to-depth layer (Yang et al., AAAI 2018, Eq. 6).

Each neighbor :math:`i` of pixel :math:`j` carries a local plane: through its
point :math:`\phi(i) = D_o(i)\, r(i)` with normal :math:`N(i)`. The ray
:math:`r(j) = K^{-1}[u_j, v_j, 1]^T` meets that plane at depth

.. math::

    D_e(j \mid i) = D_o(i)\, \frac{N(i) \cdot r(i)}{N(i) \cdot r(j)},

which is exact when the surface is that plane. The layer averages the candidates
with edge weights :math:`w_{ij} = \exp(-\alpha\,\mathrm{mean}_c |I(i) - I(j)|)`,

.. math::

    D_n(j) = \frac{\sum_{i \in \mathcal{N}(j)} v_{ij}\, w_{ij}\, D_e(j \mid i)}
                  {\sum_{i \in \mathcal{N}(j)} v_{ij}\, w_{ij}},

over the 8 (or 4) neighbors :math:`\mathcal{N}(j)` at distance ``dilation``.

**Validity** :math:`v_{ij}` (no sentinel fills, no NaN). A candidate counts only if
the neighbor lies inside the image, the ray meets the plane well away from
parallel (:math:`|N(i) \cdot r(j)| > \epsilon`), and the depth ratio
:math:`D_e(j \mid i) / D_o(i)` lies in ``[1 / max_ratio, max_ratio]`` -- which also
requires the plane to be met in front of the camera. The weights renormalize over
the valid candidates; a pixel with none keeps its input depth :math:`D_o(j)`.
The ratio is invariant to the sign of :math:`N`, so normals of either orientation
describe the same plane; camera-facing normals (the library convention) are the
case of the paper's rule :math:`N(i) \cdot r(j) < -\epsilon`.

**Holes.** With a ``valid`` mask, a neighbor's plane is a candidate only where the
neighbor is valid (its depth and normal measured), and only valid pixels receive
candidates: a hole drops out like the outside of the image. The output is valid
exactly where the input is; holes are 0 in the output depth.

Gradients reach :math:`D_o` both directly and, when ``normals`` was computed from
it (e.g. by :func:`~depthnormal.geometry.depth_to_normal`), through :math:`N`;
``detach_normals=True`` cuts the second path. The backward of the weighted average is
written out by hand (private module ``_candidates``): it keeps the inputs, the
weights and the inverse denominators behind the ratios, where autograd would keep
every candidate.
"""

from __future__ import annotations

from typing import Any, Literal, overload

import torch
from torch import Tensor, nn

from depthnormal._checks import (
    check_alpha,
    check_choice,
    check_depth_valid,
    check_finite_where,
    check_intrinsics,
    check_like,
    check_number,
    check_positive_int,
)
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal.geometry._candidates import candidate_average, candidate_ratios, weight_total
from depthnormal.geometry._stencil import (
    OFFSETS_4,
    OFFSETS_8,
    check_size_for_dilation,
    image_differences,
    indicator,
    shift,
    shifted_exp_weights,
)
from depthnormal.geometry.camera import _centered_coordinates, intrinsics_parameters
from depthnormal.geometry.depth_to_normal import DEFAULT_ALPHA
from depthnormal.geometry.masked import MaskedDepth

__all__ = ["NEIGHBOR_OFFSETS", "NormalToDepth", "normal_to_depth"]

#: ``(du, dv)`` offsets of the candidates, in the channel order of the returned weights.
NEIGHBOR_OFFSETS: dict[int, tuple[tuple[int, int], ...]] = {4: OFFSETS_4, 8: OFFSETS_8}


def _check_options(
    alpha: float, neighbors: int, dilation: int, max_ratio: float, eps: float
) -> tuple[float, float, float]:
    """The option checks shared by :func:`normal_to_depth` and :class:`NormalToDepth`."""
    check_choice(neighbors, "neighbors", (4, 8))
    check_positive_int(dilation, "dilation")
    return (
        check_alpha(alpha),
        check_number(max_ratio, "max_ratio", low=1.0, strict=True),
        check_number(eps, "eps", low=0.0),
    )


@overload
def normal_to_depth(
    depth: Tensor,
    normals: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: None = None,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
    max_ratio: float = 2.0,
    eps: float = 1e-3,
    detach_normals: bool = False,
    return_weights: Literal[False] = False,
) -> Tensor: ...


@overload
def normal_to_depth(
    depth: Tensor,
    normals: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: None = None,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
    max_ratio: float = 2.0,
    eps: float = 1e-3,
    detach_normals: bool = False,
    return_weights: Literal[True],
) -> tuple[Tensor, Tensor]: ...


@overload
def normal_to_depth(
    depth: Tensor,
    normals: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
    max_ratio: float = 2.0,
    eps: float = 1e-3,
    detach_normals: bool = False,
    return_weights: Literal[False] = False,
) -> MaskedDepth: ...


@overload
def normal_to_depth(
    depth: Tensor,
    normals: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
    max_ratio: float = 2.0,
    eps: float = 1e-3,
    detach_normals: bool = False,
    return_weights: Literal[True],
) -> tuple[MaskedDepth, Tensor]: ...


@exact_under_autocast
def normal_to_depth(
    depth: Tensor,
    normals: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor | None = None,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
    max_ratio: float = 2.0,
    eps: float = 1e-3,
    detach_normals: bool = False,
    return_weights: bool = False,
) -> Tensor | tuple[Tensor, Tensor] | MaskedDepth | tuple[MaskedDepth, Tensor]:
    r"""Depth regularized by the neighbors' local planes (paper Eq. 6).

    See the module documentation for the formula and the validity rules.

    Conventions:
        OpenCV camera frame, z-depth, unit normals facing the camera (either
        orientation gives the same result). ``image`` is a constant guide: no
        gradient flows to it. float16/bfloat16 are computed in float32 and returned in
        the input dtype. Holes: without ``valid`` every depth must be finite and
        positive; with it, pixels outside ``valid`` (depth and normals) may hold
        anything and are never read.

    Args:
        depth: initial depth :math:`D_o` ``(B, 1, H, W)``, finite and positive (where
            ``valid``).
        normals: ``(B, 3, H, W)``, finite (where ``valid``); need not be exactly unit
            length.
        intrinsics: pinhole ``(3, 3)`` or ``(B, 3, 3)``.
        image: optional guide ``(B, C, H, W)`` in ``[0, 1]`` for the edge weights.
        valid: optional bool ``(B, 1, H, W)``: where depth and normals are defined,
            e.g. the mask :func:`~depthnormal.geometry.depth_to_normal` returns.
        alpha: edge-weight sharpness; ``0`` (or no image) gives uniform weights.
        neighbors: ``8`` or ``4`` candidates per pixel.
        dilation: neighbor distance in pixels.
        max_ratio: candidates whose depth ratio to their source lies outside
            ``[1 / max_ratio, max_ratio]`` are dropped (must be > 1).
        eps: candidates with :math:`|N(i) \cdot r(j)| \le \epsilon` are dropped.
        detach_normals: stop the gradient through ``normals``.
        return_weights: also return the renormalized candidate weights.

    Returns:
        Depth :math:`D_n` ``(B, 1, H, W)`` in the dtype of ``depth`` (with ``valid``, a
        :class:`MaskedDepth` ``(depth, valid)``); with ``return_weights`` a pair of
        that and the weights ``(B, K, H, W)`` (``K`` = ``neighbors``, channels in the
        order of ``NEIGHBOR_OFFSETS[K]``), which sum to 1 where a candidate was valid
        and are all zero where the pixel kept its input depth.

    Raises:
        ValueError: on mis-shaped inputs, non-positive or non-finite depth, non-finite
            normals, singular intrinsics, mismatched sizes, or bad options.
        TypeError: on non-tensor or non-floating inputs.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> depth = torch.full((1, 1, 12, 16), 3.0)
        >>> normals = torch.tensor([0.0, 0.0, -1.0]).view(1, 3, 1, 1).expand(1, 3, 12, 16)
        >>> torch.allclose(normal_to_depth(depth, normals, K), depth)
        True
        >>> holey = depth.clone()
        >>> holey[..., 4:6, 4:6] = 0.0
        >>> refined, valid = normal_to_depth(holey, normals, K, valid=holey > 0)
        >>> torch.equal(refined, holey), torch.equal(valid, holey > 0)
        (True, True)
    """
    depth, valid = check_depth_valid(depth, valid)
    check_like(normals, "normals", depth, "depth", channels=3, finite=valid is None)
    alpha, max_ratio, eps = _check_options(alpha, neighbors, dilation, max_ratio, eps)
    batch, _, height, width = depth.shape
    # Every candidate needs its source pixel inside the image.
    check_size_for_dilation(depth, dilation, dilation + 1)
    k = check_intrinsics(intrinsics, batch, depth)
    if image is not None:
        check_like(image, "image", depth, "depth")

    dtype = working_dtype(depth.dtype)
    k = k.to(dtype)
    d = depth.to(dtype)
    n = (normals.detach() if detach_normals else normals).to(dtype)
    if valid is not None:
        check_finite_where(n, "normals", valid)
        # Holes are never read; finite stand-ins keep the masked-out arithmetic finite.
        d = torch.where(valid, d, torch.ones_like(d))
        n = torch.where(valid, n, torch.zeros_like(n))

    fx, fy, _, _ = intrinsics_parameters(k)
    u_c, v_c = _centered_coordinates(k, height, width)
    # split, not three slices: its backward is one concatenation, where each slice's
    # backward fills a zero map of the normals' size.
    n_x, n_y, n_z = n.split(1, dim=1)
    # With r(j) = r(i) - (du / fx, dv / fy, 0) for j = i - (du, dv), the candidate's
    # denominator is N(i).r(i) - du * N_x(i) / fx - dv * N_y(i) / fy: three maps read
    # at the neighbor, no per-candidate ray.
    slope_x = n_x / fx
    slope_y = n_y / fy
    facing = slope_x * u_c + slope_y * v_c + n_z  # N(i) . r(i)
    offsets = NEIGHBOR_OFFSETS[neighbors]
    lo, hi = 1.0 / float(max_ratio), float(max_ratio)
    candidate_valid: list[Tensor] = []
    with torch.no_grad():  # the ratios and which candidates count; the backward has its own
        # Everything is computed at the source pixel i and shifted once to the target
        # j = i - (du, dv). Shifts read zeros outside the image, which marks those
        # candidates invalid. The masks are 0/1 in the working dtype and combine by
        # products (see _stencil.indicator).
        # N(i).r(i) / N(i).r(j), and whether the ray meets the plane well away from parallel.
        ratios = candidate_ratios(slope_x, slope_y, facing, offsets, dilation, eps)
        valid_map = None if valid is None else valid.to(dtype)
        for (du, dv), ratio, meets in zip(offsets, ratios.ratios, ratios.usable, strict=True):
            ok = meets * indicator(torch.ge, ratio, lo) * indicator(torch.le, ratio, hi)
            if valid_map is not None:
                ok = ok * valid_map
            received = shift(ok, (du, dv), dilation)
            candidate_valid.append(received if valid_map is None else received * valid_map)
        ratios.usable.clear()  # the masks at the source pixels: no longer needed

    if image is not None and alpha > 0:
        differences = image_differences(image.to(dtype), offsets, dilation)
        # A channel sum: the channel mean folds into alpha.
        weights = shifted_exp_weights(
            [differences[o] for o in offsets], candidate_valid, alpha / image.shape[1]
        )
    else:
        weights = candidate_valid  # without an image the weights are the 0/1 masks themselves
    # The candidates D(i) N(i).r(i) / N(i).r(j) and their weighted mean, with a
    # backward that keeps the weights only (see _candidates).
    refined = candidate_average(d, slope_x, slope_y, facing, weights, offsets, dilation, ratios, eps)
    normalized = None
    if return_weights:
        normalized = (torch.cat(weights, dim=1) / weight_total(weights)[1]).to(depth.dtype)
    if valid is None:
        plain = refined.to(depth.dtype)
        return plain if normalized is None else (plain, normalized)
    masked = MaskedDepth((refined * valid.to(dtype)).to(depth.dtype), valid)
    return masked if normalized is None else (masked, normalized)


class NormalToDepth(nn.Module):
    r"""Module form of :func:`normal_to_depth`; options fixed at construction.

    Args:
        alpha: edge-weight sharpness.
        neighbors: ``8`` or ``4``.
        dilation: neighbor distance in pixels.
        max_ratio: bound on a candidate's depth ratio to its source.
        eps: bound on :math:`|N(i) \cdot r(j)|`.
        detach_normals: stop the gradient through the normals.

    Shape:
        - depth ``(B, 1, H, W)``, normals ``(B, 3, H, W)``, intrinsics ``(3, 3)`` or
          ``(B, 3, 3)``, image ``(B, C, H, W)`` or ``None``, valid bool
          ``(B, 1, H, W)`` or ``None``.
        - output ``(B, 1, H, W)``, or :class:`MaskedDepth` with ``valid``.

    Example:
        >>> layer = NormalToDepth(alpha=10.0)
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> normals = torch.tensor([0.0, 0.0, -1.0]).view(1, 3, 1, 1).expand(2, 3, 6, 8)
        >>> layer(torch.ones(2, 1, 6, 8), normals, K).shape
        torch.Size([2, 1, 6, 8])
    """

    def __init__(
        self,
        alpha: float = DEFAULT_ALPHA,
        neighbors: int = 8,
        dilation: int = 1,
        max_ratio: float = 2.0,
        eps: float = 1e-3,
        detach_normals: bool = False,
    ) -> None:
        super().__init__()
        self.alpha, self.max_ratio, self.eps = _check_options(alpha, neighbors, dilation, max_ratio, eps)
        self.neighbors = neighbors
        self.dilation = dilation
        self.detach_normals = detach_normals

    @overload
    def forward(
        self,
        depth: Tensor,
        normals: Tensor,
        intrinsics: Tensor,
        image: Tensor | None = None,
        valid: None = None,
    ) -> Tensor: ...

    @overload
    def forward(
        self,
        depth: Tensor,
        normals: Tensor,
        intrinsics: Tensor,
        image: Tensor | None = None,
        *,
        valid: Tensor,
    ) -> MaskedDepth: ...

    def forward(
        self,
        depth: Tensor,
        normals: Tensor,
        intrinsics: Tensor,
        image: Tensor | None = None,
        valid: Tensor | None = None,
    ) -> Tensor | MaskedDepth:
        """Refined depth ``(B, 1, H, W)`` (with ``valid``, :class:`MaskedDepth`).

        See :func:`normal_to_depth`.
        """
        options: dict[str, Any] = {
            "alpha": self.alpha,
            "neighbors": self.neighbors,
            "dilation": self.dilation,
            "max_ratio": self.max_ratio,
            "eps": self.eps,
            "detach_normals": self.detach_normals,
        }
        if valid is None:
            return normal_to_depth(depth, normals, intrinsics, image, **options)
        return normal_to_depth(depth, normals, intrinsics, image, valid=valid, **options)

    def extra_repr(self) -> str:
        """The options, for ``repr``."""
        return (
            f"alpha={self.alpha}, neighbors={self.neighbors}, dilation={self.dilation}, "
            f"max_ratio={self.max_ratio}, eps={self.eps}, detach_normals={self.detach_normals}"
        )
