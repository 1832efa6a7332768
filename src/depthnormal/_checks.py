"""Input checks shared by every public op, and the switch for the value checks.

Each check names the argument, what was expected and what was given, in the
style of ``kornia.core.check``. Shape, dtype and device checks always run: they
read metadata only. Checks that read tensor *values* (positivity, finiteness,
singular intrinsics, rigid poses) copy a result to the host, which on a GPU waits
for the stream to finish. They run unless they are switched off -- for the whole
process with :func:`set_checks`, or for a block with :func:`disable_checks` -- and
never while ``torch.compile`` traces (a host read would break the graph). With
them off, no op of the core library reads a tensor value on the host, and the
caller answers for valid inputs.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import torch
from torch import Tensor

__all__ = ["checks_enabled", "disable_checks", "set_checks"]

_value_checks = True


def set_checks(enabled: bool) -> None:
    """Switch the value checks of every op on or off for the whole process.

    Args:
        enabled: ``True`` (the default state) checks input values; ``False`` skips
            those checks, so that no op forces a host synchronization.

    Example:
        >>> import depthnormal
        >>> depthnormal.set_checks(False)
        >>> depthnormal.checks_enabled()
        False
        >>> depthnormal.set_checks(True)
    """
    if not isinstance(enabled, bool):
        raise TypeError(f"enabled must be a bool, got {type(enabled).__name__}")
    global _value_checks
    _value_checks = enabled


def checks_enabled() -> bool:
    """Whether value checks run now (switched on, and not inside ``torch.compile`` tracing).

    Example:
        >>> import depthnormal
        >>> depthnormal.checks_enabled()
        True
        >>> with depthnormal.disable_checks():
        ...     depthnormal.checks_enabled()
        False
    """
    return _value_checks and not torch.compiler.is_compiling()


@contextmanager
def disable_checks() -> Iterator[None]:
    """Skip the value checks inside a ``with`` block; the previous setting returns after it.

    Shape, dtype and device checks still run. Inside the block non-finite or
    non-positive depth, singular intrinsics and non-rigid poses are not detected,
    and no op forces a host synchronization.

    Example:
        >>> import torch, depthnormal
        >>> K = torch.tensor([[50.0, 0.0, 7.5], [0.0, 50.0, 5.5], [0.0, 0.0, 1.0]])
        >>> with depthnormal.disable_checks():
        ...     normals = depthnormal.depth_to_normal(torch.ones(1, 1, 12, 16), K)
        >>> tuple(normals.shape)
        (1, 3, 12, 16)
    """
    global _value_checks
    previous = _value_checks
    _value_checks = False
    try:
        yield
    finally:
        _value_checks = previous


def _fmt_shape(shape: Sequence[int]) -> str:
    return "(" + ", ".join(str(s) for s in shape) + ")"


def check_tensor(x: object, name: str) -> Tensor:
    """Raise ``TypeError`` unless ``x`` is a tensor."""
    if not isinstance(x, Tensor):
        raise TypeError(f"{name} must be a torch.Tensor, got {type(x).__name__}")
    return x


def check_floating(x: Tensor, name: str) -> None:
    """Raise ``TypeError`` unless ``x`` has a floating dtype."""
    if not x.dtype.is_floating_point:
        raise TypeError(f"{name} must have a floating dtype, got {x.dtype}")


def _all_finite(x: Tensor) -> bool:
    # A sum is finite unless an element is NaN or inf (or the sum overflows, which the exact
    # test then settles): one reduction instead of a mask of the whole tensor. Half types
    # accumulate in float32 so that their sums do not overflow.
    with torch.no_grad():
        total = x.sum(dtype=torch.float64 if x.dtype == torch.float64 else torch.float32)
        return bool(torch.isfinite(total)) or bool(torch.isfinite(x).all())


def check_finite(x: Tensor, name: str) -> None:
    """Raise ``ValueError`` if ``x`` holds NaN or inf (a value check: skipped when checks are off)."""
    if checks_enabled() and not _all_finite(x):
        raise ValueError(f"{name} must be finite everywhere, got NaN or inf values")


def check_map(x: object, name: str, channels: int | None = None, *, finite: bool = True) -> Tensor:
    """Check a floating ``(B, C, H, W)`` map, with ``C == channels`` when given, finite unless told."""
    x = check_tensor(x, name)
    if x.dim() != 4:
        expected = "(B, C, H, W)" if channels is None else f"(B, {channels}, H, W)"
        raise ValueError(f"{name} must have shape {expected}, got {_fmt_shape(x.shape)}")
    if channels is not None and x.shape[1] != channels:
        raise ValueError(f"{name} must have shape (B, {channels}, H, W), got {_fmt_shape(x.shape)}")
    check_floating(x, name)
    if finite:
        check_finite(x, name)
    return x


def check_same_device(x: Tensor, name: str, reference: Tensor, reference_name: str) -> None:
    """Raise ``ValueError`` if two tensors live on different devices."""
    if x.device != reference.device:
        raise ValueError(
            f"{name} must be on the same device as {reference_name} ({reference.device}), got {x.device}"
        )


def check_like(
    x: Tensor,
    name: str,
    reference: Tensor,
    reference_name: str,
    *,
    channels: int | None = None,
    finite: bool = True,
) -> None:
    """Check that a map matches ``reference`` in batch size, height, width and device."""
    check_map(x, name, channels, finite=False)
    check_same_device(x, name, reference, reference_name)
    if x.shape[0] != reference.shape[0] or x.shape[-2:] != reference.shape[-2:]:
        c = "C" if channels is None else str(channels)
        b, _, h, w = reference.shape
        raise ValueError(
            f"{name} must have shape ({b}, {c}, {h}, {w}) to match {reference_name}, "
            f"got {_fmt_shape(x.shape)}"
        )
    if finite:
        check_finite(x, name)


def check_depth(depth: object, name: str = "depth", *, min_size: int = 1) -> Tensor:
    """Check a ``(B, 1, H, W)`` depth map that must be finite and positive everywhere."""
    depth, _ = _checked_depth(depth, None, name, min_size, hint="")
    return depth


_HOLES_HINT = (
    "; for depth with holes pass valid= (e.g. valid=depth > 0), or fill them with "
    "depthnormal.fill_invalid_depth"
)


def check_finite_where(x: Tensor, name: str, valid: Tensor) -> None:
    """Raise ``ValueError`` if ``x`` holds NaN or inf where the bool ``valid`` is true (a value check)."""
    if checks_enabled() and not bool((torch.isfinite(x.detach()) | ~valid).all()):
        raise ValueError(f"{name} must be finite where valid is true, got NaN or inf values")


def check_depth_valid(
    depth: object, valid: object, name: str = "depth", *, min_size: int = 1
) -> tuple[Tensor, Tensor | None]:
    """Check depth under the invalid-depth rule of the geometry ops; return ``(depth, valid)``.

    Without ``valid`` every pixel must be finite and positive. With a bool
    ``(B, 1, H, W)`` ``valid``, only the pixels where it is true must be; the others
    may hold anything (0, negative, NaN, inf) and are never read.
    """
    return _checked_depth(depth, valid, name, min_size, hint=_HOLES_HINT)


def _checked_depth(
    depth: object, valid: object, name: str, min_size: int, hint: str
) -> tuple[Tensor, Tensor | None]:
    depth = check_map(depth, name, channels=1, finite=False)
    h, w = depth.shape[-2:]
    if h < min_size or w < min_size:
        raise ValueError(f"{name} must be at least {min_size}x{min_size} pixels, got {h}x{w}")
    if depth.shape[0] == 0:
        raise ValueError(f"{name} must have a non-empty batch, got {_fmt_shape(depth.shape)}")
    mask: Tensor | None = None
    if valid is not None:
        mask = check_tensor(valid, "valid")
        if mask.dtype != torch.bool:
            raise TypeError(f"valid must be a bool tensor (e.g. depth > 0), got {mask.dtype}")
        check_like(mask.to(depth.dtype), "valid", depth, name, channels=1, finite=False)
    if not checks_enabled():
        return depth, mask
    with torch.no_grad():
        d = depth.detach()
        if mask is None:
            if not _all_finite(d):
                raise ValueError(f"{name} must be finite everywhere, got NaN or inf values{hint}")
            if not bool(d.amin() > 0):
                raise ValueError(
                    f"{name} must be strictly positive everywhere, got minimum {float(d.min())}{hint}"
                )
        else:
            bad = mask & ~(torch.isfinite(d) & (d > 0))
            if bool(bad.any()):
                raise ValueError(
                    f"{name} must be finite and positive where valid is true, got {int(bad.sum())} "
                    "pixels that are not"
                )
    return depth, mask


def check_intrinsics(
    intrinsics: object,
    batch_size: int,
    reference: Tensor,
    name: str = "intrinsics",
    reference_name: str = "depth",
) -> Tensor:
    """Check pinhole intrinsics and return them as ``(B or 1, 3, 3)``.

    Accepts ``(3, 3)`` or ``(B', 3, 3)`` with ``B'`` equal to ``batch_size`` or 1, and
    the ``(4, 4)`` / ``(B', 4, 4)`` matrices of Kornia's ``PinholeCamera``, whose top-left
    ``3 x 3`` block is used. Focal lengths must be positive and finite; the skew
    ``K[0, 1]``, ``K[1, 0]``, ``K[2, 0]`` and ``K[2, 1]`` zero and ``K[2, 2]`` one, each
    to ``1e-6`` relative to the focal length (so rounding is not an error).
    """
    intrinsics = check_tensor(intrinsics, name)
    check_floating(intrinsics, name)
    check_same_device(intrinsics, name, reference, reference_name)
    given = _fmt_shape(intrinsics.shape)
    if intrinsics.dim() not in (2, 3) or intrinsics.shape[-2:] not in ((3, 3), (4, 4)):
        raise ValueError(f"{name} must have shape (3, 3), (B, 3, 3), (4, 4) or (B, 4, 4), got {given}")
    if intrinsics.dim() == 2:
        intrinsics = intrinsics.unsqueeze(0)
    if intrinsics.shape[0] not in (1, batch_size):
        raise ValueError(
            f"{name} must have batch size 1 or {batch_size} to match {reference_name}, got {given}"
        )
    intrinsics = intrinsics[:, :3, :3]
    if checks_enabled():
        if not _all_finite(intrinsics):
            raise ValueError(f"{name} must be finite, got NaN or inf entries")
        fx, fy = intrinsics[:, 0, 0], intrinsics[:, 1, 1]
        if not bool(((fx > 0) & (fy > 0)).all()):
            raise ValueError(
                f"{name} is singular or mis-oriented: focal lengths fx, fy must be positive, "
                f"got fx={fx.tolist()}, fy={fy.tolist()}"
            )
        k = intrinsics.double()
        tol = 1e-6 * torch.maximum(k[:, 0, 0], k[:, 1, 1])
        off = torch.stack([k[:, 0, 1], k[:, 1, 0], k[:, 2, 0], k[:, 2, 1], k[:, 2, 2] - 1], dim=-1)
        if not bool((off.abs() <= tol[:, None]).all()):
            worst = int(off.abs().amax(dim=-1).argmax())
            raise ValueError(
                f"{name} must be a pinhole matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (zero skew), "
                f"got {intrinsics[worst].tolist()}"
            )
    return intrinsics


def check_alpha(alpha: float, name: str = "alpha") -> float:
    """Check an edge-weight sharpness: a finite number >= 0."""
    return check_number(alpha, name, low=0.0)


def check_positive_int(value: int, name: str) -> int:
    """Check a positive integer option."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return value


def check_choice(value: object, name: str, choices: Sequence[object]) -> None:
    """Check that an option is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {list(choices)}, got {value!r}")


def check_mask(mask: Tensor | None, name: str, reference: Tensor, reference_name: str) -> Tensor | None:
    """Check an optional ``(B, 1, H, W)`` mask (bool or float) against ``reference``."""
    if mask is None:
        return None
    mask = check_tensor(mask, name)
    if mask.dtype == torch.bool:
        check_like(mask.to(reference.dtype), name, reference, reference_name, channels=1, finite=False)
    else:
        check_like(mask, name, reference, reference_name, channels=1)
    return mask


def check_sequence_length(sequence_length: int) -> None:
    """Raise ``ValueError`` unless ``sequence_length`` is odd and at least 3 (the target in the middle).

    The one check of a snippet length: synthetic snippets and exports, the training
    configuration, KITTI preparation and loading.

    Example:
        >>> check_sequence_length(5)
        >>> check_sequence_length(4)
        Traceback (most recent call last):
        ...
        ValueError: sequence_length must be odd and >= 3, got 4
    """
    if not isinstance(sequence_length, int) or sequence_length < 3 or sequence_length % 2 == 0:
        raise ValueError(f"sequence_length must be odd and >= 3, got {sequence_length!r}")


def check_strides(strides: int | Sequence[int]) -> tuple[int, ...]:
    """The frame strides of snippets as a tuple: one or several distinct positive integers.

    Example:
        >>> check_strides(2), check_strides([4, 8, 16])
        ((2,), (4, 8, 16))
        >>> check_strides([4, 4])
        Traceback (most recent call last):
        ...
        ValueError: strides must be distinct, got (4, 4)
    """
    values = (strides,) if isinstance(strides, int) else tuple(strides)
    if not values:
        raise ValueError("strides must not be empty")
    for s in values:
        check_positive_int(s, "strides")
    if len(set(values)) != len(values):
        raise ValueError(f"strides must be distinct, got {values}")
    return values


def check_number(
    value: object, name: str, *, low: float, high: float = math.inf, strict: bool = False
) -> float:
    """Check a finite real option ``>= low`` (``> low`` when ``strict``) and ``<= high``; return it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a number, got {type(value).__name__}")
    value = float(value)
    above = value > low if strict else value >= low
    if not (above and value <= high and math.isfinite(value)):
        bound = f"{'>' if strict else '>='} {low}" + (f" and <= {high}" if high < math.inf else "")
        raise ValueError(f"{name} must be a finite number {bound}, got {value}")
    return value
