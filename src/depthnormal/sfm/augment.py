r"""Training-time augmentation of snippet batches: mirroring, zooming and colour jitter.

A video of a few hundred frames is a small training set; the codebases this method
comes from augment it. SfMLearner (Zhou et al., CVPR 2017) zooms each snippet in and
crops it back to the training size; monodepth2 (Godard et al., ICCV 2019) mirrors
snippets left-right and jitters the colours of the networks' inputs while the loss
compares the frames as recorded. Each transform here keeps the geometry exact:

* **mirroring** (:func:`flip_snippets`) reflects every frame of a snippet about its
  vertical centre line. That is a camera in a world mirrored in :math:`x`, so with
  :math:`M = \operatorname{diag}(-1, 1, 1)` the intrinsics become
  :math:`c_x' = (W - 1) - c_x` (pixel centres at integers) with the skew negated,
  the normals :math:`n' = M n`, the relative poses :math:`T' = M T M`, depth unchanged;
* **zooming** (:func:`zoom_snippets`) samples output pixel :math:`u'` at input position
  :math:`u = (u' + o) / s` for a zoom :math:`s \ge 1` and an offset
  :math:`o \in [0, (s - 1)(W - 1)]` (the window stays inside the frame), so a point
  at :math:`u = f x / z + c` lands at :math:`u' = s f x / z + (s c - o)`:
  :math:`f' = s f`, :math:`c' = s c - o` exactly, depth, normals and poses unchanged;
* **colour jitter** (:func:`jitter_colors`) changes brightness, contrast, saturation
  and hue of the networks' *inputs* only (``network_target``, ``network_sources``),
  so the photometric loss still compares the recorded intensities.

:func:`augment_batch` draws the parameters from a generator (one per step, seeded from
the run's seed, the step and the process, so a resumed run draws the same) and applies
the transforms a :class:`~depthnormal.sfm.TrainConfig` enables; the draws are made on
the CPU and copied to the batch's device, so no step waits for the device.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from depthnormal._checks import check_tensor, checks_enabled

__all__ = [
    "augment_batch",
    "augmentation_generator",
    "flip_snippets",
    "jitter_colors",
    "zoom_snippets",
]

# YIQ (NTSC) luma and chroma: a hue shift is a rotation of the (I, Q) plane about the grey axis.
_RGB_TO_YIQ = torch.tensor(
    [[0.299, 0.587, 0.114], [0.595716, -0.274453, -0.321263], [0.211456, -0.522591, 0.311135]],
    dtype=torch.float64,
)
_YIQ_TO_RGB = torch.linalg.inv(_RGB_TO_YIQ)
# Luma weights of the contrast and saturation blends (ITU-R BT.601, as torchvision's greyscale).
_LUMA = (0.299, 0.587, 0.114)


def _check_batch(batch: dict[str, Tensor]) -> tuple[int, int, int]:
    """``(B, H, W)`` of a snippet batch; ``ValueError`` naming the key whose shape is wrong."""
    for key in ("target", "sources", "intrinsics"):
        if key not in batch:
            raise ValueError(f"batch must hold 'target', 'sources' and 'intrinsics', got {sorted(batch)}")
        check_tensor(batch[key], f"batch['{key}']")
    target, sources, K = batch["target"], batch["sources"], batch["intrinsics"]
    if target.dim() != 4:
        raise ValueError(f"batch['target'] must have shape (B, C, H, W), got {tuple(target.shape)}")
    b, c, h, w = target.shape
    if sources.dim() != 5 or sources.shape[0] != b or sources.shape[2:] != (c, h, w):
        raise ValueError(
            f"batch['sources'] must have shape (B, S, C, H, W) = ({b}, S, {c}, {h}, {w}), "
            f"got {tuple(sources.shape)}"
        )
    if K.shape != (b, 3, 3):
        raise ValueError(f"batch['intrinsics'] must have shape ({b}, 3, 3), got {tuple(K.shape)}")
    return b, h, w


def _per_sample(values: Tensor, name: str, b: int, device: torch.device) -> Tensor:
    values = check_tensor(values, name)
    if values.shape[0] != b:
        raise ValueError(f"{name} must have one entry per snippet ({b}), got shape {tuple(values.shape)}")
    return values.to(device, non_blocking=True)


def _select(flip: Tensor, flipped: Tensor, original: Tensor) -> Tensor:
    return torch.where(flip.view(-1, *([1] * (original.dim() - 1))), flipped, original)


def flip_snippets(batch: dict[str, Tensor], flip: Tensor) -> dict[str, Tensor]:
    r"""Mirror the snippets where ``flip`` is true, left to right, with their geometry.

    Args:
        batch: ``target`` ``(B, C, H, W)``, ``sources`` ``(B, S, C, H, W)``,
            ``intrinsics`` ``(B, 3, 3)``; optionally ``network_target`` and
            ``network_sources`` (the same shapes), ``depth`` ``(B, 1, H, W)``,
            ``normals`` ``(B, 3, H, W)`` and ``poses`` ``(B, S, 4, 4)`` (target to
            source), which are mirrored too. Other keys pass unchanged.
        flip: ``(B,)`` bool, which snippets to mirror.

    Returns:
        A new batch. Mirrored: the images reversed along the width,
        :math:`c_x' = (W - 1) - c_x` and the skew negated, the normals' :math:`x`
        negated and the poses :math:`M T M` with :math:`M = \operatorname{diag}(-1, 1, 1, 1)`.

    Example:
        >>> K = torch.tensor([[[50.0, 0.0, 10.0], [0.0, 50.0, 7.5], [0.0, 0.0, 1.0]]])
        >>> batch = {"target": torch.arange(16.0).view(1, 1, 1, 16).expand(1, 3, 16, 16),
        ...          "sources": torch.zeros(1, 2, 3, 16, 16), "intrinsics": K}
        >>> out = flip_snippets(batch, torch.tensor([True]))
        >>> out["target"][0, 0, 0, :3].tolist(), out["intrinsics"][0, 0, 2].item()
        ([15.0, 14.0, 13.0], 5.0)
    """
    b, _, w = _check_batch(batch)
    flip = _per_sample(flip, "flip", b, batch["target"].device).bool()
    out = dict(batch)
    for key in ("target", "sources", "network_target", "network_sources", "depth"):
        if key in batch:
            out[key] = _select(flip, batch[key].flip(-1), batch[key])
    K = batch["intrinsics"]
    mirrored_K = K.clone()
    mirrored_K[:, 0, 2] = (w - 1) - K[:, 0, 2]
    mirrored_K[:, 0, 1] = -K[:, 0, 1]
    out["intrinsics"] = _select(flip, mirrored_K, K)
    if "normals" in batch:
        n = batch["normals"]
        mirrored_n = torch.cat([-n[:, :1], n[:, 1:]], dim=1).flip(-1)
        out["normals"] = _select(flip, mirrored_n, n)
    if "poses" in batch:
        T = batch["poses"]
        sign = T.new_tensor([-1.0, 1.0, 1.0, 1.0])
        mirrored_T = sign.view(4, 1) * T * sign.view(1, 4)  # M T M, M diagonal
        out["poses"] = _select(flip, mirrored_T, T)
    return out


def zoom_snippets(batch: dict[str, Tensor], zoom: Tensor, offset: Tensor) -> dict[str, Tensor]:
    r"""Zoom each snippet in by ``zoom`` and keep the window at ``offset``, the intrinsics following.

    Output pixel :math:`(u', v')` samples the input (bilinear, pixel centres at
    integers) at :math:`((u' + o_x) / s, (v' + o_y) / s)`, so
    :math:`f' = s f` and :math:`c' = s c - o` on each axis.

    Args:
        batch: as for :func:`flip_snippets`; ``depth`` and ``normals`` are resampled
            too (normals renormalised), ``poses`` unchanged.
        zoom: ``(B,)`` zoom factors :math:`s \ge 1`.
        offset: ``(B, 2)`` window offsets :math:`(o_x, o_y)` in output pixels, each in
            :math:`[0, (s - 1)(W - 1)]` resp. :math:`[0, (s - 1)(H - 1)]`.

    Returns:
        A new batch of the same shapes.

    Raises:
        ValueError: when a zoom is below 1 or an offset puts the window outside the frame.

    Example:
        >>> K = torch.tensor([[[50.0, 0.0, 7.5], [0.0, 50.0, 7.5], [0.0, 0.0, 1.0]]])
        >>> batch = {"target": torch.rand(1, 3, 16, 16), "sources": torch.rand(1, 2, 3, 16, 16),
        ...          "intrinsics": K}
        >>> out = zoom_snippets(batch, torch.tensor([1.2]), torch.tensor([[1.5, 0.0]]))
        >>> [round(x, 4) for x in out["intrinsics"][0, :2].flatten().tolist()]
        [60.0, 0.0, 7.5, 0.0, 60.0, 9.0]
    """
    b, h, w = _check_batch(batch)
    device = batch["target"].device
    zoom, offset = check_tensor(zoom, "zoom"), check_tensor(offset, "offset")
    if zoom.shape != (b,) or offset.shape != (b, 2):
        raise ValueError(f"zoom and offset must have shapes ({b},) and ({b}, 2), got "
                         f"{tuple(zoom.shape)} and {tuple(offset.shape)}")  # fmt: skip
    if zoom.device.type == "cpu" or checks_enabled():  # on a GPU, a check waits for it
        zoom64, offset64 = zoom.cpu().double(), offset.cpu().double()
        if bool((zoom64 < 1).any()) or not bool(torch.isfinite(zoom64).all()):
            raise ValueError(f"zoom must be finite and >= 1, got {zoom64.tolist()}")
        limit = (zoom64 - 1).unsqueeze(1) * zoom64.new_tensor([w - 1, h - 1]) + 1e-6
        if not bool(((offset64 >= 0) & (offset64 <= limit)).all()):
            raise ValueError(
                f"offset must lie in [0, (zoom - 1) * (size - 1)] per axis, got {offset64.tolist()}"
            )
    zoom, offset = zoom.to(device, non_blocking=True), offset.to(device, non_blocking=True)
    dtype = batch["target"].dtype
    s = zoom.to(dtype).view(b, 1, 1)
    u = torch.arange(w, device=device, dtype=dtype).view(1, 1, w)
    v = torch.arange(h, device=device, dtype=dtype).view(1, h, 1)
    x = 2 * ((u + offset[:, 0].to(dtype).view(b, 1, 1)) / s) / (w - 1) - 1
    y = 2 * ((v + offset[:, 1].to(dtype).view(b, 1, 1)) / s) / (h - 1) - 1
    grid = torch.stack([x.expand(b, h, w), y.expand(b, h, w)], dim=-1)

    def resample(images: Tensor) -> Tensor:
        lead = images.shape[1] if images.dim() == 5 else 1
        flat = images.reshape(b * lead, *images.shape[-3:])
        g = grid.repeat_interleave(lead, dim=0).to(images.dtype)
        return F.grid_sample(flat, g, mode="bilinear", padding_mode="border", align_corners=True).view(
            images.shape
        )

    out = dict(batch)
    for key in ("target", "sources", "network_target", "network_sources", "depth"):
        if key in batch:
            out[key] = resample(batch[key])
    if "normals" in batch:
        out["normals"] = F.normalize(resample(batch["normals"]), dim=1)
    # Not scale_intrinsics: that is the align_corners=False resize rule for one scalar factor,
    # this a per-snippet zoom about pixel centre 0 (align_corners=True) and a crop.
    K = batch["intrinsics"].clone()
    scale = zoom.to(K.dtype).view(b, 1)
    K[:, :2, :] = K[:, :2, :] * scale.unsqueeze(-1)
    K[:, :2, 2] = K[:, :2, 2] - offset.to(K.dtype)
    out["intrinsics"] = K
    return out


def _luma(images: Tensor) -> Tensor:
    r, g, b = images.unbind(-3)
    return (_LUMA[0] * r + _LUMA[1] * g + _LUMA[2] * b).unsqueeze(-3)


def jitter_colors(
    images: Tensor, brightness: Tensor, contrast: Tensor, saturation: Tensor, hue: Tensor
) -> Tensor:
    r"""Brightness, contrast, saturation and hue of RGB images in ``[0, 1]``, per snippet.

    In this order, each clamped to :math:`[0, 1]`: :math:`x \leftarrow b x`;
    :math:`x \leftarrow c x + (1 - c) \bar{y}` with :math:`\bar{y}` the image's mean
    luma; :math:`x \leftarrow s x + (1 - s) y` with :math:`y` the pixel's luma; and a
    rotation of the YIQ chroma plane by :math:`2 \pi h` (a hue shift of :math:`h`
    turns; luma kept). Factors of 1 and :math:`h = 0` leave an image as it is up to
    rounding. Greyscale frames (three equal channels) change in brightness and
    contrast only.

    Args:
        images: ``(B, 3, H, W)`` or ``(B, S, 3, H, W)``.
        brightness: ``(B,)`` factors (1: unchanged).
        contrast: ``(B,)`` factors (1: unchanged).
        saturation: ``(B,)`` factors (1: unchanged).
        hue: ``(B,)`` shifts in turns (0: unchanged).

    Returns:
        The jittered images, of the input's shape and dtype.

    Example:
        >>> grey = torch.full((1, 3, 4, 4), 0.5)
        >>> ones, zero = torch.ones(1), torch.zeros(1)
        >>> jitter_colors(grey, torch.tensor([1.2]), ones, ones, zero)[0, :, 0, 0].tolist()
        [0.6000000238418579, 0.6000000238418579, 0.6000000238418579]
    """
    images = check_tensor(images, "images")
    if images.dim() not in (4, 5) or images.shape[-3] != 3:
        raise ValueError(f"images must have shape (B, 3, H, W) or (B, S, 3, H, W), got {tuple(images.shape)}")
    b = images.shape[0]
    view = (b,) + (1,) * (images.dim() - 1)
    factors = [
        _per_sample(t, name, b, images.device).to(images.dtype).view(view)
        for t, name in ((brightness, "brightness"), (contrast, "contrast"), (saturation, "saturation"))
    ]
    x = (images * factors[0]).clamp(0, 1)
    mean_luma = _luma(x).mean(dim=(-2, -1), keepdim=True)
    x = (factors[1] * x + (1 - factors[1]) * mean_luma).clamp(0, 1)
    x = (factors[2] * x + (1 - factors[2]) * _luma(x)).clamp(0, 1)
    hue = check_tensor(hue, "hue")
    if hue.shape != (b,):
        raise ValueError(f"hue must have one entry per snippet ({b}), got shape {tuple(hue.shape)}")
    # The 3x3 colour matrices are made where the shifts are (the CPU, when drawn by augment_batch).
    angle = 2 * math.pi * hue.double()
    cos, sin, zero, one = angle.cos(), angle.sin(), torch.zeros_like(angle), torch.ones_like(angle)
    rows = ((one, zero, zero), (zero, cos, -sin), (zero, sin, cos))
    rotation = torch.stack([torch.stack(row, -1) for row in rows], dim=-2)  # (B, 3, 3)
    mixing = _YIQ_TO_RGB.to(angle.device) @ rotation @ _RGB_TO_YIQ.to(angle.device)
    mixing = mixing.to(images.device, images.dtype, non_blocking=True)
    mixing = mixing.view(b, *([1] * (images.dim() - 4)), 3, 3)
    x = torch.einsum("...ij,...jhw->...ihw", mixing, x)
    return x.clamp(0, 1)


def augmentation_generator(seed: int, step: int, rank: int = 0) -> torch.Generator:
    """The CPU generator of one step's augmentation draws: a function of the seed, the step and the process.

    Example:
        >>> a = torch.rand(3, generator=augmentation_generator(0, 7))
        >>> torch.equal(a, torch.rand(3, generator=augmentation_generator(0, 7)))
        True
        >>> torch.equal(a, torch.rand(3, generator=augmentation_generator(0, 8)))
        False
    """
    words = np.random.SeedSequence([int(seed), int(step), int(rank)]).generate_state(2)
    return torch.Generator().manual_seed(int(words[0]) << 32 | int(words[1]))


def augment_batch(
    batch: dict[str, Tensor],
    generator: torch.Generator,
    *,
    flip: bool = False,
    zoom: float = 0.0,
    color: float = 0.0,
) -> dict[str, Tensor]:
    r"""Augment a snippet batch with the transforms of :class:`~depthnormal.sfm.TrainConfig`'s ``*_augment``.

    Per snippet: mirrored with probability 1/2 (``flip``); zoomed by a factor drawn
    uniformly from :math:`[1, 1 + \text{zoom}]` with the window's offset uniform over
    the frame (``zoom > 0``; SfMLearner's scale-crop uses 0.15); with probability 1/2,
    the networks' inputs jittered by brightness, contrast and saturation factors from
    :math:`[1 - \text{color}, 1 + \text{color}]` and a hue shift from
    :math:`[-\text{color} / 2, \text{color} / 2]` turns, one draw for all frames of the
    snippet (``color > 0``; monodepth2 uses 0.2). Jittered, the batch gains
    ``network_target`` and ``network_sources``, which
    :func:`~depthnormal.sfm.training_step` feeds to the networks while the objective
    compares ``target`` and ``sources``.

    Args:
        batch: as for :func:`flip_snippets`.
        generator: a CPU generator (:func:`augmentation_generator`); the draws do not
            depend on the batch's device.
        flip: mirror snippets.
        zoom: the largest zoom minus 1, in ``[0, 1]``; 0: none.
        color: the jitter's strength, in ``[0, 1)``; 0: none.

    Returns:
        A new batch (the input when nothing is enabled).

    Example:
        >>> K = torch.tensor([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]]).expand(4, 3, 3)
        >>> batch = {"target": torch.rand(4, 3, 24, 32), "sources": torch.rand(4, 2, 3, 24, 32),
        ...          "intrinsics": K}
        >>> out = augment_batch(batch, augmentation_generator(0, 0), flip=True, zoom=0.15, color=0.2)
        >>> sorted(out), tuple(out["network_sources"].shape)
        (['intrinsics', 'network_sources', 'network_target', 'sources', 'target'], (4, 2, 3, 24, 32))
    """
    if not 0 <= zoom <= 1:
        raise ValueError(f"zoom must lie in [0, 1], got {zoom}")
    if not 0 <= color < 1:
        raise ValueError(f"color must lie in [0, 1), got {color}")
    b, h, w = _check_batch(batch)
    # Every draw is made whatever is enabled, so enabling one transform leaves the others' draws alone.
    flips = torch.rand(b, generator=generator) < 0.5
    zooms = 1 + zoom * torch.rand(b, generator=generator, dtype=torch.float64)
    offsets = torch.rand(b, 2, generator=generator, dtype=torch.float64)
    jittered = torch.rand(b, generator=generator) < 0.5
    factors = 1 + color * (2 * torch.rand(3, b, generator=generator, dtype=torch.float64) - 1)
    hues = color / 2 * (2 * torch.rand(b, generator=generator, dtype=torch.float64) - 1)
    out = batch
    if flip:
        out = flip_snippets(out, flips)
    if zoom > 0:
        offsets = offsets * (zooms - 1).unsqueeze(1) * offsets.new_tensor([w - 1, h - 1])
        out = zoom_snippets(out, zooms, offsets)
    if color > 0:
        factors = torch.where(jittered, factors, torch.ones_like(factors))
        hues = torch.where(jittered, hues, torch.zeros_like(hues))
        keep = jittered.to(out["target"].device, non_blocking=True)
        out = dict(out)
        for key, name in (("target", "network_target"), ("sources", "network_sources")):
            images = out[key]
            moved = jitter_colors(images, *factors, hues)
            out[name] = torch.where(keep.view(-1, *([1] * (images.dim() - 1))), moved, images)
    return out
