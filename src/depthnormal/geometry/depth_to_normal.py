r"""The depth-to-normal layer (Yang et al., AAAI 2018, Eq. 4-5).

For pixel :math:`i` with back-projected point :math:`\phi(i) = D(i)\,K^{-1}[u, v, 1]^T`
and a set :math:`\mathcal{P}` of neighbor pairs :math:`(p_0, p_1)`, the paper's
normal is

.. math::

    n = \sum_{(p_0, p_1) \in \mathcal{P}}
        \big(w_{p_0}(\phi(p_0) - \phi(i))\big) \times \big(w_{p_1}(\phi(p_1) - \phi(i))\big),
    \qquad N(i) = n / \lVert n \rVert,

with edge weights :math:`w_j = \exp(-\alpha\,\mathrm{mean}_c |I(j) - I(i)|)`.

**How it is computed.** Writing :math:`\phi(j) - \phi(i) = \Delta_j\, r_i + D_j\, e_j`
with :math:`\Delta_j = D_j - D_i`, :math:`r_i` the ray of :math:`i` and
:math:`e_j = (\delta u_j / f_x, \delta v_j / f_y, 0)` the step between the rays,
each cross product expands (using :math:`r \times r = 0`) into three scalar sums
per pixel,

.. math::

    \tilde P = \sum_p w_p (\Delta_0 D_1\,\delta v_1 - D_0 \Delta_1\,\delta v_0), \quad
    \tilde Q = \sum_p w_p (\Delta_0 D_1\,\delta u_1 - D_0 \Delta_1\,\delta u_0), \quad
    \tilde S = \sum_p w_p D_0 D_1 (\delta u_0\,\delta v_1 - \delta v_0\,\delta u_1),

and :math:`f_x f_y\, n = (-f_x \tilde P,\; f_y \tilde Q,\;
(u - c_x)\tilde P - (v - c_y)\tilde Q + \tilde S)`. The layer therefore never forms
3-vectors per neighbor: it is a few dozen fused-friendly scalar map operations,
and its differences :math:`\Delta` are taken before any product, so planes stay
exact in float32. The sums are bilinear in the depths, and their backward is written
out by hand (private module ``_pair_sums``): it keeps only the depth and the pair
weights and recomputes the neighbor maps, where autograd would keep every product.

Two facts follow from the expansion:

* :math:`n \cdot r_i = \tilde S / (f_x f_y)`, and every pair is ordered so that
  :math:`\delta u_0 \delta v_1 - \delta v_0 \delta u_1 < 0`. With positive depths
  :math:`\tilde S < 0`: **the normal always faces the camera** and never vanishes,
  so no orientation flip or degenerate-case fallback is needed.
* On a plane every difference vector lies in the plane, so every pair's cross
  product is a positive multiple of the plane normal and the result is exact for
  any weights, at every pixel, borders included.

**Pairs.** ``neighbors=8`` uses the paper's four perpendicular pairs, each of the
8 neighbors once: (down, right), (up, left), (up-left, down-left),
(down-right, up-right). ``neighbors=4`` uses the four quadrant pairs (down, right),
(right, up), (up, left), (left, down); with uniform weights in the interior their
sum equals the central-difference normal :math:`(\phi_r - \phi_l) \times
(\phi_d - \phi_u)` up to sign. At the border, pairs with a member outside the image
are dropped, and in that border band (the outer ``dilation`` pixels) the two quadrant
pairs the paper's set lacks, (right, up) and (left, down), are added where complete.
This matters twice: the top-right and bottom-left corners have no complete paper
pair at all, and a border pixel beside a color edge would otherwise keep a single
pair, which may cross the edge, so no edge weight could discount it. The interior
uses exactly the paper's four pairs.

**Holes.** With a ``valid`` mask, a pair counts only where both members and the
pixel itself are valid: a hole is treated like the outside of the image, so the
pixels around it keep their complete pairs (and, where a paper pair is lost, the
two extra quadrant pairs step in, as at the border). A pixel is valid in the output
where it is valid and keeps at least one pair; elsewhere its normal is the zero
vector (what :func:`~depthnormal.metrics.angular_errors` reads as "no normal").

**Edge weights.** A pair's weight is :math:`w_{p_0} w_{p_1}`; the per-pixel weights
are rescaled so that the largest is 1 (the normal is scale-invariant), so a large
``alpha`` never underflows every weight to zero.
"""

from __future__ import annotations

from typing import overload

import torch
from torch import Tensor, nn

from depthnormal._checks import (
    check_alpha,
    check_choice,
    check_depth_valid,
    check_intrinsics,
    check_like,
    check_positive_int,
)
from depthnormal._dtype import exact_under_autocast, working_dtype
from depthnormal.geometry._pair_sums import pair_sums
from depthnormal.geometry._stencil import (
    DOWN,
    DOWN_LEFT,
    DOWN_RIGHT,
    LEFT,
    RIGHT,
    UP,
    UP_LEFT,
    UP_RIGHT,
    Offset,
    check_size_for_dilation,
    image_differences,
    shift,
    shifted_exp_weights,
)
from depthnormal.geometry.camera import _centered_coordinates, intrinsics_parameters
from depthnormal.geometry.masked import MaskedNormals

__all__ = ["DEFAULT_ALPHA", "DepthToNormal", "depth_to_normal"]

#: Default edge-weight sharpness for images in ``[0, 1]``. See the docs page
#: *Choosing alpha* for the measurement behind it.
DEFAULT_ALPHA: float = 25.5

Pair = tuple[Offset, Offset]

_PAPER_PAIRS: tuple[Pair, ...] = (
    (DOWN, RIGHT),
    (UP, LEFT),
    (UP_LEFT, DOWN_LEFT),
    (DOWN_RIGHT, UP_RIGHT),
)
_QUADRANT_PAIRS: tuple[Pair, ...] = ((DOWN, RIGHT), (RIGHT, UP), (UP, LEFT), (LEFT, DOWN))
# The quadrant pairs that the paper's set lacks. Used only in the border band, where some
# paper pair is incomplete: they are the only complete pairs at the top-right and
# bottom-left corners, and elsewhere on the border they give a second, same-side pair, so
# a pixel next to an edge is not left with a single pair that crosses it.
_CORNER_PAIRS: tuple[Pair, ...] = ((RIGHT, UP), (LEFT, DOWN))


def _pair_weights(
    pairs: tuple[Pair, ...],
    masks: list[Tensor],
    differences: dict[Offset, Tensor] | None,
    alpha: float,
) -> list[Tensor]:
    """Per-pair weights ``(B or 1, 1, H, W)``: the 0/1 pair masks times edge weights."""
    if differences is None:
        # Without an image the weights are the 0/1 masks themselves. Compiled, a stack
        # makes the compiler write them once; fused into the sums, each use of a mask
        # recomputes it from index tests against the border (measured 1.5x the time).
        return list(torch.stack(masks).unbind(0)) if torch.compiler.is_compiling() else masks
    dissimilarity = [differences[p0] + differences[p1] for p0, p1 in pairs]
    return shifted_exp_weights(dissimilarity, masks, alpha)


def _check_options(alpha: float, neighbors: int, dilation: int) -> float:
    """The option checks shared by :func:`depth_to_normal` and :class:`DepthToNormal`."""
    check_choice(neighbors, "neighbors", (4, 8))
    check_positive_int(dilation, "dilation")
    return check_alpha(alpha)


@overload
def depth_to_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: None = None,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
) -> Tensor: ...


@overload
def depth_to_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
) -> MaskedNormals: ...


@exact_under_autocast
def depth_to_normal(
    depth: Tensor,
    intrinsics: Tensor,
    image: Tensor | None = None,
    *,
    valid: Tensor | None = None,
    alpha: float = DEFAULT_ALPHA,
    neighbors: int = 8,
    dilation: int = 1,
) -> Tensor | MaskedNormals:
    r"""Surface normals from a depth map by weighted neighbor cross products.

    The paper's depth-to-normal layer (Eq. 4-5); see the module documentation for
    the pairs, the border rule and how it is computed.

    Conventions:
        OpenCV camera frame; normals are unit length and face the camera
        (:math:`N \cdot \phi < 0`): a fronto-parallel plane gives ``(0, 0, -1)``.
        (Kornia's ``depth_to_normals`` returns the opposite orientation.)
        Gradients flow to ``depth`` only; ``image`` is a constant guide.
        float16/bfloat16 inputs are computed in float32 and returned in their dtype.
        Holes: without ``valid`` every depth must be finite and positive; with it,
        pixels outside ``valid`` may hold anything and are never read (the rule of
        every geometry op).

    Args:
        depth: z-depth ``(B, 1, H, W)``, finite and positive (where ``valid``),
            ``H, W >= 2 * dilation``.
        intrinsics: pinhole ``(3, 3)`` or ``(B, 3, 3)``.
        image: optional guide ``(B, C, H, W)`` in ``[0, 1]``, any ``C``; edge weights
            :math:`\exp(-\alpha\,\mathrm{mean}_c|I(j) - I(i)|)` come from it. Without an
            image the weights are uniform.
        valid: optional bool ``(B, 1, H, W)``: the measured pixels of depth with holes
            (e.g. ``depth > 0`` for Kinect or LiDAR depth).
        alpha: edge-weight sharpness; ``0`` turns edge-awareness off.
        neighbors: ``8`` (the paper's four pairs) or ``4`` (the quadrant pairs).
        dilation: neighbor distance in pixels.

    Returns:
        Unit normals ``(B, 3, H, W)``, channel order ``(x, y, z)``, dtype of ``depth``;
        with ``valid``, a :class:`MaskedNormals` ``(normals, valid)``.

    Raises:
        ValueError: on mis-shaped inputs, non-positive or non-finite depth, singular
            intrinsics, mismatched batch or spatial sizes, or bad options.
        TypeError: on non-tensor or non-floating inputs.

    Example:
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> depth = torch.full((1, 1, 12, 16), 3.0)   # a fronto-parallel plane
        >>> normals = depth_to_normal(depth, K)
        >>> normals.shape
        torch.Size([1, 3, 12, 16])
        >>> bool((normals[:, 2] == -1).all())
        True
        >>> holey = depth.clone()
        >>> holey[..., 4:6, 4:6] = 0.0                  # no measurement there
        >>> normals, valid = depth_to_normal(holey, K, valid=holey > 0)
        >>> int((~valid).sum()), bool((normals[:, 2][valid[:, 0]] == -1).all())
        (4, True)
    """
    depth, valid = check_depth_valid(depth, valid)
    alpha = _check_options(alpha, neighbors, dilation)
    batch, _, height, width = depth.shape
    # Every pixel needs a horizontal and a vertical neighbor inside the image.
    check_size_for_dilation(depth, dilation, 2 * dilation)
    k = check_intrinsics(intrinsics, batch, depth)
    if image is not None:
        check_like(image, "image", depth, "depth")

    dtype = working_dtype(depth.dtype)
    k = k.to(dtype)
    d = depth.to(dtype)
    device = depth.device
    pairs = _PAPER_PAIRS + _CORNER_PAIRS if neighbors == 8 else _QUADRANT_PAIRS
    # A neighbor counts where it lies inside the image and, with holes, is valid. The
    # masks are 0/1 in the working dtype and combine by products (see _stencil.indicator).
    # A zero-filling shift of a map of ones is 1 exactly where the neighbor is inside.
    ones = torch.ones(1, 1, height, width, dtype=dtype, device=device)
    present = {o: shift(ones, o, dilation) for o in sorted({o for pair in pairs for o in pair})}
    if valid is not None:
        valid_map = valid.to(dtype)
        for o in present:
            present[o] = present[o] * valid_map * shift(valid_map, o, dilation)
        # Holes are never read: any finite stand-in keeps the zero-weight terms at 0.
        d = torch.where(valid, d, torch.ones_like(d))

    masks = [present[o0] * present[o1] for o0, o1 in pairs]
    if neighbors == 8:
        # The corner pairs count only where some paper pair is incomplete.
        outside_interior = 1.0 - masks[0] * masks[1] * masks[2] * masks[3]
        masks[4] = masks[4] * outside_interior
        masks[5] = masks[5] * outside_interior

    differences = None
    if image is not None and alpha > 0:
        differences = image_differences(image.to(dtype), tuple(present), dilation)
    # image_differences sums over channels; the channel mean folds into alpha.
    channels = 1 if image is None else image.shape[1]
    weights = _pair_weights(pairs, masks, differences, alpha / channels)

    p_sum, q_sum, s_sum = pair_sums(d, weights, pairs, dilation)
    fx, fy, _, _ = intrinsics_parameters(k)
    u_c, v_c = _centered_coordinates(k, height, width)
    n_x = -fx * p_sum
    n_y = fy * q_sum
    n_z = u_c * p_sum - v_c * q_sum + s_sum
    # |n| >= |S| / |r| > 0 for positive depth; the clamp only guards underflow of
    # absurdly small depths.
    squared = n_x * n_x + n_y * n_y + n_z * n_z
    if valid is None:
        inv_norm = torch.rsqrt(squared.clamp_min(torch.finfo(dtype).tiny))
        return (torch.cat([n_x, n_y, n_z], dim=1) * inv_norm).to(depth.dtype)
    pair_count = masks[0]
    for mask in masks[1:]:
        pair_count = pair_count + mask
    # The masks hold the validity of the pixel itself: a pair implies a valid pixel.
    defined = pair_count > 0
    defined_map = defined.to(dtype)
    # n = 0 without pairs: normalize a stand-in (squared + 1 = 1) there, so that neither
    # value nor gradient blows up.
    inv_norm = torch.rsqrt((squared + (1.0 - defined_map)).clamp_min(torch.finfo(dtype).tiny))
    normals = torch.cat([n_x, n_y, n_z], dim=1) * (inv_norm * defined_map)
    return MaskedNormals(normals.to(depth.dtype), defined)


class DepthToNormal(nn.Module):
    r"""Module form of :func:`depth_to_normal`; options fixed at construction.

    Args:
        alpha: edge-weight sharpness; ``0`` turns edge-awareness off.
        neighbors: ``8`` or ``4``.
        dilation: neighbor distance in pixels.

    Shape:
        - depth: ``(B, 1, H, W)``; intrinsics: ``(3, 3)`` or ``(B, 3, 3)``;
          image: ``(B, C, H, W)`` or ``None``; valid: bool ``(B, 1, H, W)`` or ``None``.
        - output: ``(B, 3, H, W)``, or :class:`MaskedNormals` with ``valid``.

    Example:
        >>> layer = DepthToNormal(alpha=10.0)
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 40.0, 5.5], [0.0, 0.0, 1.0]])
        >>> layer(torch.ones(2, 1, 6, 8), K, torch.rand(2, 3, 6, 8)).shape
        torch.Size([2, 3, 6, 8])
    """

    def __init__(self, alpha: float = DEFAULT_ALPHA, neighbors: int = 8, dilation: int = 1) -> None:
        super().__init__()
        self.alpha = _check_options(alpha, neighbors, dilation)
        self.neighbors = neighbors
        self.dilation = dilation

    @overload
    def forward(
        self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None, valid: None = None
    ) -> Tensor: ...

    @overload
    def forward(
        self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None, *, valid: Tensor
    ) -> MaskedNormals: ...

    def forward(
        self, depth: Tensor, intrinsics: Tensor, image: Tensor | None = None, valid: Tensor | None = None
    ) -> Tensor | MaskedNormals:
        """Normals ``(B, 3, H, W)`` of ``depth`` (with ``valid``, :class:`MaskedNormals`).

        See :func:`depth_to_normal`.
        """
        a, n, d = self.alpha, self.neighbors, self.dilation
        if valid is None:
            return depth_to_normal(depth, intrinsics, image, alpha=a, neighbors=n, dilation=d)
        return depth_to_normal(depth, intrinsics, image, valid=valid, alpha=a, neighbors=n, dilation=d)

    def extra_repr(self) -> str:
        """The options, for ``repr``."""
        return f"alpha={self.alpha}, neighbors={self.neighbors}, dilation={self.dilation}"
