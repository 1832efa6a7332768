r"""A lens's distortion, and the pinhole frames that training, evaluation and prediction read.

The warp, the depth-to-normal layer and the intrinsics' rescaling all assume a pinhole
camera. A real lens bends its straight lines: the ray through the normalized point
:math:`(x, y)` (on the plane :math:`z = 1`, :math:`r^2 = x^2 + y^2`) is imaged at

.. math::

    x_d = x\,\rho(r) + 2 p_1 x y + p_2 (r^2 + 2 x^2), \qquad
    y_d = y\,\rho(r) + p_1 (r^2 + 2 y^2) + 2 p_2 x y, \qquad
    \rho(r) = \frac{1 + k_1 r^2 + k_2 r^4 + k_3 r^6}{1 + k_4 r^2 + k_5 r^4 + k_6 r^6}

and then at the pixel :math:`(f_x x_d + c_x, f_y y_d + c_y)`: the Brown-Conrady model
of OpenCV (Brown, *Decentering distortion of lenses*, 1966), with its coefficients in
OpenCV's order ``k1, k2, p1, p2[, k3[, k4, k5, k6]]``, as ``cv2.calibrateCamera``
returns them (4, 5 or 8 numbers). :math:`k_1 < 0` is barrel distortion (wide lenses:
straight lines bow outwards), :math:`k_1 > 0` pincushion.

**Undistortion.** A frame of such a lens is resampled once, on reading, into the frame a
pinhole camera :math:`K'` at the same size and camera center would take: each of its
pixels samples the recorded frame at the distorted position of its ray
(:func:`kornia.geometry.calibration.distort_points`, whose model this is): bilinearly for
images, at the nearest pixel for depth maps, so that no depth is made up between two
surfaces and zeros (no depth) stay zeros. :math:`K'` keeps the principal point and
scales both focal lengths by :math:`s`, the smallest factor for which every pixel of
the undistorted frame samples inside the recorded one (:func:`undistorted_intrinsics`):
the widest pinhole view the frame fills. With :math:`s < 1` for barrel distortion the
corners of the frame are kept and the view is wider than :math:`K`'s; pincushion
distortion needs :math:`s > 1`. Without distortion :math:`s = 1` and the frame is read
unchanged. Kornia's own :func:`~kornia.geometry.calibration.undistort_image` keeps
:math:`K' = K` and fills the pixels it cannot sample with zeros, which the photometric
loss would read as black image content; hence the wider or narrower :math:`K'` here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from kornia.geometry.calibration import distort_points
from torch import Tensor

from depthnormal.sfm.calibration import parse_numbers

#: The coefficient counts accepted: ``k1, k2, p1, p2``, ``+ k3``, ``+ k3, k4, k5, k6``.
COUNTS = (4, 5, 8)
_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
# The focal scale is searched in [1 / _RANGE, _RANGE]: a lens that needs more is not one
# these coefficients describe (a sign or an order mistake).
_RANGE = 8.0


def parse_distortion(text: str) -> Tensor:
    """The coefficients of a ``"k1,k2,p1,p2[,k3[,k4,k5,k6]]"`` option string.

    Args:
        text: 4, 5 or 8 comma-separated numbers in OpenCV's order (resolution-free: they
            act on normalized coordinates).

    Returns:
        ``(n,)`` float64.

    Raises:
        ValueError: naming ``distortion``: another count, an empty field, not a number,
            not finite.

    Example:
        >>> parse_distortion("-0.25, 0.08, 0, 0").tolist()
        [-0.25, 0.08, 0.0, 0.0]
        >>> parse_distortion("-0.25,,0,0")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: distortion must be k1,k2,p1,p2...: k2 is missing in '-0.25,,0,0'
    """
    if not isinstance(text, str):
        raise TypeError(f"distortion must be a string 'k1,k2,p1,p2[,k3]', got {type(text).__name__}")
    what = (
        "distortion must be k1,k2,p1,p2[,k3[,k4,k5,k6]] (4, 5 or 8 comma-separated numbers, OpenCV's order)"
    )
    values = parse_numbers(text, _NAMES, what, COUNTS)
    for name, value in zip(_NAMES, values, strict=False):
        if not math.isfinite(value):
            raise ValueError(f"distortion {text!r}: {name} must be finite, got {value}")
    return torch.tensor(values, dtype=torch.float64)


def as_distortion(distortion: str | Tensor | Sequence[float]) -> Tensor:
    """``(n,)`` float64 coefficients of an option string (:func:`parse_distortion`), a tensor or numbers.

    Raises:
        ValueError: on another count than 4, 5 or 8, or a value that is not finite.

    Example:
        >>> as_distortion([-0.1, 0.01, 0, 0, 0.001]).shape
        torch.Size([5])
    """
    if isinstance(distortion, str):
        return parse_distortion(distortion)
    if not isinstance(distortion, Tensor):
        distortion = torch.tensor([float(v) for v in distortion], dtype=torch.float64)
    return _check_coefficients(distortion)


def _check_coefficients(distortion: Tensor) -> Tensor:
    if not isinstance(distortion, Tensor):
        raise TypeError(f"distortion must be a tensor, got {type(distortion).__name__}")
    if distortion.ndim != 1 or distortion.numel() not in COUNTS:
        raise ValueError(f"distortion must hold 4, 5 or 8 coefficients, got shape {tuple(distortion.shape)}")
    if not bool(torch.isfinite(distortion).all()):
        raise ValueError(f"distortion must be finite, got {distortion.tolist()}")
    return distortion.detach().to("cpu", torch.float64)


def _samples(K: Tensor, distortion: Tensor, new_K: Tensor, u: Tensor, v: Tensor) -> Tensor:
    """Where the pixels ``(u, v)`` of the pinhole camera ``new_K`` sample the recorded frame, ``(N, 2)``."""
    return distort_points(torch.stack([u, v], dim=-1), K, distortion, new_K)


def _inside(points: Tensor, size: tuple[int, int]) -> bool:
    h, w = size
    u, v = points[:, 0], points[:, 1]
    finite = bool(torch.isfinite(points).all())
    return finite and bool(((u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)).all())


def _scaled(K: Tensor, scale: float) -> Tensor:
    out = K.clone()
    out[0, 0] *= scale
    out[1, 1] *= scale
    return out


def undistorted_intrinsics(K: Tensor, distortion: Tensor, size: tuple[int, int]) -> Tensor:
    """The pinhole camera :math:`K'` that the undistorted frames are taken with (module notes).

    :math:`K'` is :math:`K` with both focal lengths times the smallest ``s`` (to a relative
    ``1e-7``) for which every border pixel of the undistorted frame samples inside the
    recorded ``size`` frame, each side and the two lines through the principal point in
    their order; with a radial map that grows with the radius the inside follows. Exactly
    :math:`K` when every coefficient is zero.

    Args:
        K: ``(3, 3)`` intrinsics of the recorded frames (zero skew), at ``size``.
        distortion: ``(n,)`` coefficients, ``n`` in :data:`COUNTS`.
        size: ``(H, W)`` of the recorded frames.

    Returns:
        ``(3, 3)`` float64.

    Raises:
        ValueError: if the coefficients are malformed, fold the view over itself before
            it fills the frame, or no focal scale in ``[1/8, 8]`` keeps the undistorted frame
            inside the recorded one (a sign or order mistake).

    Example:
        >>> K = torch.tensor([[100.0, 0, 63.5], [0, 100.0, 47.5], [0, 0, 1]])
        >>> barrel = torch.tensor([-0.25, 0.08, 0.0, 0.0])
        >>> round(float(undistorted_intrinsics(K, barrel, (96, 128))[0, 0]), 2)  # a wider view
        94.15
        >>> float(undistorted_intrinsics(K, torch.zeros(4), (96, 128))[0, 0])
        100.0
    """
    distortion = _check_coefficients(distortion)
    K = K.detach().to("cpu", torch.float64)
    if not bool((distortion != 0).any()):
        return K.clone()
    h, w = size
    rows, cols = torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64)
    # The four sides and the two lines through the principal point: each must be inside the
    # recorded frame and keep its order (a lens model that folds the frame reverses it).
    across = [float(v) for v in (0, h - 1, round(float(K[1, 2])))]
    down = [float(u) for u in (0, w - 1, round(float(K[0, 2])))]
    u = torch.cat([cols.repeat(len(across)), *(torch.full((h,), c) for c in down)])
    v = torch.cat([*(torch.full((w,), r) for r in across), rows.repeat(len(down))])
    count = len(across) * w

    def check(scale: float) -> tuple[bool, bool]:
        points = _samples(K, distortion, _scaled(K, scale), u, v)
        along_rows = points[:count, 0].view(len(across), w).diff(dim=1)
        along_columns = points[count:, 1].view(len(down), h).diff(dim=1)
        ordered = bool((along_rows > 0).all()) and bool((along_columns > 0).all())
        return _inside(points, size), ordered

    def fits(scale: float) -> bool:
        return all(check(scale))

    low, high = 1.0 / _RANGE, _RANGE
    if not fits(high):
        raise ValueError(
            f"distortion {distortion.tolist()}: no pinhole view with focal lengths within "
            f"[1/{_RANGE:g}, {_RANGE:g}] times K's stays inside the {h}x{w} frames: check the "
            "coefficients (OpenCV's order k1,k2,p1,p2[,k3], for normalized coordinates)"
        )
    if fits(low):
        raise ValueError(
            f"distortion {distortion.tolist()}: the undistorted view would be wider than "
            f"{_RANGE:g} times K's: check the coefficients"
        )
    while high - low > 1e-7 * high:  # fits(high), not fits(low)
        middle = 0.5 * (low + high)
        low, high = (low, middle) if fits(middle) else (middle, high)
    if not check(low)[1]:
        raise ValueError(
            f"distortion {distortion.tolist()}: the model folds the view over itself before it reaches "
            f"the border of the {h}x{w} frames (its radial map stops growing): check the coefficients "
            "(OpenCV's order k1,k2,p1,p2[,k3], for normalized coordinates)"
        )
    return _scaled(K, high)


@dataclass(frozen=True)
class Undistortion:
    """The resampling of recorded frames of one camera into pinhole frames (module notes).

    Build it with :func:`undistortion`; one per camera and frame size, reused for every
    frame.

    Attributes:
        intrinsics: ``(3, 3)`` float32 :math:`K'` of the undistorted frames.
        grid: ``(1, H, W, 2)`` float32 sampling positions in the recorded frame, as
            :func:`torch.nn.functional.grid_sample` takes them (``align_corners=True``);
            None for a lens without distortion, whose frames are returned unchanged.
        size: ``(H, W)`` of the frames.
    """

    intrinsics: Tensor
    grid: Tensor | None
    size: tuple[int, int]

    def image(self, frames: Tensor) -> Tensor:
        """Undistorted ``(N, C, H, W)`` or ``(C, H, W)`` float frames (bilinear)."""
        return self._sample(frames, "bilinear")

    def depth(self, depth: Tensor) -> Tensor:
        """An undistorted ``(N, 1, H, W)`` or ``(1, H, W)`` depth map (nearest; zeros stay invalid)."""
        return self._sample(depth, "nearest")

    def _sample(self, x: Tensor, mode: str) -> Tensor:
        if tuple(x.shape[-2:]) != tuple(self.size):
            raise ValueError(
                f"frames of {tuple(x.shape[-2:])} given to the undistortion of {tuple(self.size)} frames"
            )
        if self.grid is None:
            return x.clone()
        batch = x if x.ndim == 4 else x[None]
        grid = self.grid.to(batch.device).expand(batch.shape[0], -1, -1, -1)
        out = F.grid_sample(batch.float(), grid, mode=mode, padding_mode="border", align_corners=True)
        return out.to(x.dtype) if x.ndim == 4 else out[0].to(x.dtype)


def undistortion(K: Tensor, distortion: Tensor, size: tuple[int, int]) -> Undistortion:
    """The :class:`Undistortion` of frames of ``size`` taken through ``K`` and ``distortion``.

    Args:
        K: ``(3, 3)`` intrinsics of the recorded frames, at ``size``.
        distortion: ``(n,)`` coefficients (:func:`parse_distortion`).
        size: ``(H, W)`` of the recorded (and of the undistorted) frames.

    Returns:
        The resampling and :math:`K'` (:func:`undistorted_intrinsics`).

    Raises:
        ValueError: as :func:`undistorted_intrinsics`.

    Example:
        >>> K = torch.tensor([[100.0, 0, 63.5], [0, 100.0, 47.5], [0, 0, 1]])
        >>> lens = undistortion(K, torch.tensor([-0.25, 0.08, 0.0, 0.0]), (96, 128))
        >>> lens.image(torch.rand(3, 96, 128)).shape, lens.intrinsics[0, 0].item() < 100
        (torch.Size([3, 96, 128]), True)
    """
    distortion = _check_coefficients(distortion)
    K = K.detach().to("cpu", torch.float64)
    new_K = undistorted_intrinsics(K, distortion, size)
    h, w = size
    if not bool((distortion != 0).any()):
        return Undistortion(intrinsics=new_K.float(), grid=None, size=(h, w))
    v, u = torch.meshgrid(
        torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij"
    )
    points = _samples(K, distortion, new_K, u.reshape(-1), v.reshape(-1))
    scale = torch.tensor([2.0 / max(w - 1, 1), 2.0 / max(h - 1, 1)], dtype=torch.float64)
    grid = (points * scale - 1.0).reshape(1, h, w, 2)
    return Undistortion(intrinsics=new_K.float(), grid=grid.float(), size=(h, w))


def undistortions(
    cameras: Sequence[Tensor],
    sizes: Sequence[tuple[int, int]],
    distortion: str | Tensor | Sequence[float] | None,
) -> list[Undistortion | None]:
    """One :class:`Undistortion` per camera and frame size (the sequences of a folder).

    Args:
        cameras: ``(3, 3)`` intrinsics of each sequence's recorded frames.
        sizes: ``(H, W)`` of each sequence's frames.
        distortion: the lens's coefficients (:func:`as_distortion`), shared by every
            sequence; None: pinhole frames.

    Returns:
        The undistortions, or a None per sequence without ``distortion``.

    Raises:
        ValueError: as :func:`as_distortion` and :func:`undistorted_intrinsics`.

    Example:
        >>> K = torch.tensor([[100.0, 0, 63.5], [0, 100.0, 47.5], [0, 0, 1]])
        >>> [lens is None for lens in undistortions([K, K], [(96, 128)] * 2, None)]
        [True, True]
        >>> len(undistortions([K], [(96, 128)], "-0.25,0.08,0,0"))
        1
    """
    if distortion is None:
        return [None] * len(cameras)
    coefficients = as_distortion(distortion)
    return [undistortion(K, coefficients, size) for K, size in zip(cameras, sizes, strict=True)]
