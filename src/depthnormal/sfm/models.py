r"""The paper's networks: DispNet for depth and PoseExpNet for pose and explainability.

Both follow SfMLearner (Zhou et al., 2017), which the paper adopts unchanged:

* :class:`DispNet` -- an encoder of seven stride-2 stages (two convolutions each:
  7x7, 5x5, then 3x3; 32 to 512 channels) and a decoder of seven transposed
  convolutions with skip connections, predicting disparity at four scales
  (full, 1/2, 1/4, 1/8 resolution) as :math:`10\,\sigma(x) + 0.01`, so depth is
  :math:`1 / (10\,\sigma(x) + 0.01) \in (0.1, 100)`. The coarser disparity is
  upsampled into the next decoder stage. ``head="exp"`` reads the prediction as a
  log disparity instead (see :class:`DispNet`).
* :class:`PoseExpNet` -- the target and source frames stacked along channels,
  seven stride-2 convolutions (16 to 256 channels), a 1x1 convolution to
  ``6 * S`` values averaged over the image and scaled by 0.01 (the pose
  6-vectors ``[tx, ty, tz, rx, ry, rz]``, read with the ``"euler"``
  parametrization), and a decoder of transposed convolutions giving one
  explainability logit per source view at four scales.

Both networks map their input images from ``[0, 1]`` to ``[-1, 1]`` first, as
SfMLearner's preprocessing does. All convolutions but the prediction layers are
followed by ReLU; no batch normalization (the paper found none helpful). Weights are Xavier-initialized with
zero biases, as in SfMLearner. ``width`` multiplies every channel count (smaller
networks); at ``width=1`` the two networks have the parameter counts given
by :func:`count_parameters` (the paper quotes 34 million in total).
"""

from __future__ import annotations

import math
import typing
from typing import Literal

import torch
import torch.nn.functional as F
from torch import Tensor, nn

_DISP_SCALE = 10.0
_MIN_DISP = 0.01
# The exp head: the sigmoid head's disparity at a zero output, so both start at depth 0.2.
_EXP_DISP_AT_ZERO = _DISP_SCALE * 0.5 + _MIN_DISP
# Log-disparity bound of the exp head: 1000x either way from the start, far beyond what
# training reaches, only so that exp() stays finite.
_EXP_LOG_BOUND = math.log(1000.0)

#: How DispNet maps its prediction layers' outputs ``x`` to disparity: ``"sigmoid"``
#: (SfMLearner's :math:`10\,\sigma(x) + 0.01`) or ``"exp"`` (:math:`5.01\,e^{x}`, ``x``
#: clamped to :math:`\pm\ln 1000`).
DisparityHead = Literal["sigmoid", "exp"]
#: Scales at which both networks predict (full resolution first).
NUM_SCALES = 4


def disparity_to_depth(disparity: Tensor) -> Tensor:
    """Depth ``1 / disparity`` (DispNet's disparities lie in (0.01, 10.01) with its sigmoid head).

    Example:
        >>> disparity_to_depth(torch.tensor([0.5, 2.0]))
        tensor([2.0000, 0.5000])
    """
    return 1.0 / disparity


def check_image_size(height: int, width: int, multiple: int = 2 ** (NUM_SCALES - 1)) -> None:
    """Raise ``ValueError`` unless ``height`` and ``width`` are positive multiples of ``multiple``.

    The four prediction scales must halve the image exactly (``H / 8`` at the
    coarsest), so that each scale's intrinsics are those of an exact resize.

    Example:
        >>> check_image_size(128, 416)
        >>> check_image_size(100, 416)
        Traceback (most recent call last):
        ...
        ValueError: image height must be a positive multiple of 8 for 4 prediction scales, got 100
    """
    for name, size in (("height", height), ("width", width)):
        if size <= 0 or size % multiple:
            raise ValueError(
                f"image {name} must be a positive multiple of {multiple} for {NUM_SCALES} prediction scales, "
                f"got {size}"
            )


def count_parameters(module: nn.Module) -> int:
    """Number of trainable parameters.

    Example:
        >>> count_parameters(nn.Linear(3, 2))
        8
    """
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


def _channels(base: int, width: float) -> int:
    return max(4, round(base * width))


def _conv(cin: int, cout: int, kernel: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, kernel, stride, padding=kernel // 2), nn.ReLU(inplace=True))


def _upconv(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.ConvTranspose2d(cin, cout, 3, stride=2, padding=1, output_padding=1), nn.ReLU(inplace=True)
    )


def _crop_to(x: Tensor, like: Tensor) -> Tensor:
    return x[..., : like.shape[-2], : like.shape[-1]]


def _init(module: nn.Module) -> None:
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
            nn.init.xavier_uniform_(m.weight)
            if m.bias is not None:
                nn.init.zeros_(m.bias)


def _check_input(x: Tensor, channels: int, name: str) -> None:
    if not isinstance(x, Tensor) or x.dim() != 4 or x.shape[1] != channels:
        shape = tuple(x.shape) if isinstance(x, Tensor) else type(x).__name__
        raise ValueError(f"{name} must have shape (B, {channels}, H, W), got {shape}")
    check_image_size(x.shape[-2], x.shape[-1])


class DispNet(nn.Module):
    r"""Single-image disparity network with four output scales (SfMLearner's DispNet).

    The head maps each prediction layer's output :math:`x` to a disparity:

    * ``"sigmoid"`` (SfMLearner's): :math:`10\,\sigma(x) + 0.01 \in (0.01, 10.01)`.
      Its derivative vanishes at both ends, and so does the *relative* one,
      :math:`\partial_x \log(\text{disparity})`, at the top: a loss that prefers
      flat disparity is lowered by pushing every pixel into saturation, where no
      gradient returns (the collapse the training docs measure).
    * ``"exp"``: :math:`5.01\,e^{x}` (the same start, depth 0.2 at :math:`x = 0`), a
      log-disparity head: :math:`\partial_x \log(\text{disparity}) = 1` everywhere,
      so no shift of :math:`x` flattens the relative disparity. :math:`x` is clamped
      to :math:`\pm\ln 1000` only to keep the exponential finite.

    Args:
        width: channel multiplier (1.0 is the paper's network).
        head: ``"sigmoid"`` or ``"exp"`` (above).

    Shape:
        - input: ``(B, 3, H, W)`` images in ``[0, 1]``, ``H`` and ``W`` multiples of 8.
        - output: list of 4 disparities ``(B, 1, H / 2^l, W / 2^l)``, finest first,
          in ``(0.01, 10.01)`` (``"sigmoid"``) or ``[0.00501, 5010]`` (``"exp"``);
          depth is their reciprocal.

    Example:
        >>> net = DispNet(width=0.25)
        >>> [tuple(d.shape) for d in net(torch.rand(1, 3, 64, 208))]
        [(1, 1, 64, 208), (1, 1, 32, 104), (1, 1, 16, 52), (1, 1, 8, 26)]
        >>> DispNet(width=0.125, head="exp").head
        'exp'
    """

    def __init__(self, width: float = 1.0, head: DisparityHead = "sigmoid") -> None:
        super().__init__()
        if not width > 0:
            raise ValueError(f"width must be positive, got {width}")
        if head not in typing.get_args(DisparityHead):
            raise ValueError(f"head must be 'sigmoid' or 'exp', got {head!r}")
        self.width = width
        self.head = head
        enc = [_channels(c, width) for c in (32, 64, 128, 256, 512, 512, 512)]
        kernels = (7, 5, 3, 3, 3, 3, 3)
        self.encoder = nn.ModuleList()
        cin = 3
        for cout, k in zip(enc, kernels, strict=True):
            self.encoder.append(nn.Sequential(_conv(cin, cout, k, stride=2), _conv(cout, cout, k)))
            cin = cout
        dec = [_channels(c, width) for c in (512, 512, 256, 128, 64, 32, 16)]
        skips = [enc[5], enc[4], enc[3], enc[2], enc[1], enc[0], 0]
        self.upconvs = nn.ModuleList()
        self.iconvs = nn.ModuleList()
        self.predictions = nn.ModuleList()
        cin = enc[6]
        for stage, (cout, skip) in enumerate(zip(dec, skips, strict=True)):
            self.upconvs.append(_upconv(cin, cout))
            # Stages 4-6 (1/4, 1/2, full resolution) also see the upsampled coarser disparity.
            extra = 1 if stage >= 4 else 0
            self.iconvs.append(_conv(cout + skip + extra, cout, 3))
            if stage >= 3:
                self.predictions.append(nn.Conv2d(cout, 1, 3, padding=1))
            cin = cout
        _init(self)

    def forward(self, image: Tensor) -> list[Tensor]:
        """Disparities at four scales, finest first."""
        _check_input(image, 3, "image")
        features = []
        x = 2.0 * image - 1.0
        for stage in self.encoder:
            x = stage(x)
            features.append(x)
        skips = [features[5], features[4], features[3], features[2], features[1], features[0], None]
        disparities: list[Tensor] = []
        for stage in range(7):
            x = self.upconvs[stage](x)
            like = skips[stage] if skips[stage] is not None else image
            x = _crop_to(x, like)
            parts = [x] if skips[stage] is None else [x, skips[stage]]
            if stage >= 4:
                parts.append(
                    F.interpolate(disparities[-1], size=x.shape[-2:], mode="bilinear", align_corners=False)
                )
            x = self.iconvs[stage](torch.cat(parts, dim=1))
            if stage >= 3:
                disparities.append(self._disparity(self.predictions[stage - 3](x)))
        return disparities[::-1]

    def _disparity(self, x: Tensor) -> Tensor:
        if self.head == "exp":
            return _EXP_DISP_AT_ZERO * torch.exp(x.clamp(-_EXP_LOG_BOUND, _EXP_LOG_BOUND))
        return _DISP_SCALE * torch.sigmoid(x) + _MIN_DISP

    def extra_repr(self) -> str:
        """The options, for ``repr``."""
        return f"width={self.width}, head={self.head!r}"


class PoseExpNet(nn.Module):
    """Relative poses and explainability masks from a snippet (SfMLearner's PoseExpNet).

    Args:
        num_sources: source frames per snippet ``S`` (2 for 3-frame snippets).
        width: channel multiplier.
        explainability: also predict explainability logits.
        translation_scale: factor on the translation outputs (SfMLearner and the
            paper: 0.01, like the rotation's). Monocular depth and translation share
            one unknown scale, and this factor sets how fast the translation can grow
            against the depth's initial ``1 / 5.01``.

    Shape:
        - target ``(B, 3, H, W)``, sources ``(B, S, 3, H, W)``, ``H, W`` multiples of 8.
        - output: ``(pose, logits)`` with ``pose`` ``(B, S, 6)`` vectors
          ``[tx, ty, tz, rx, ry, rz]`` of ``T_target_to_source`` (Euler ``Rx Ry Rz``)
          and ``logits`` a list of 4 maps ``(B, S, H / 2^l, W / 2^l)`` (None without
          explainability); the masks are ``sigmoid(logits)``.

    Example:
        >>> net = PoseExpNet(num_sources=2, width=0.25)
        >>> pose, logits = net(torch.rand(1, 3, 64, 208), torch.rand(1, 2, 3, 64, 208))
        >>> tuple(pose.shape), [tuple(m.shape) for m in logits]
        ((1, 2, 6), [(1, 2, 64, 208), (1, 2, 32, 104), (1, 2, 16, 52), (1, 2, 8, 26)])
    """

    def __init__(
        self,
        num_sources: int = 2,
        width: float = 1.0,
        explainability: bool = True,
        translation_scale: float = 0.01,
    ) -> None:
        super().__init__()
        if not translation_scale > 0:
            raise ValueError(f"translation_scale must be positive, got {translation_scale}")
        if not (isinstance(num_sources, int) and num_sources >= 1):
            raise ValueError(f"num_sources must be a positive int, got {num_sources!r}")
        if not width > 0:
            raise ValueError(f"width must be positive, got {width}")
        self.num_sources = num_sources
        self.width = width
        self.explainability = explainability
        self.register_buffer(
            "output_scale", torch.tensor([translation_scale] * 3 + [0.01] * 3), persistent=False
        )
        enc = [_channels(c, width) for c in (16, 32, 64, 128, 256, 256, 256)]
        kernels = (7, 5, 3, 3, 3, 3, 3)
        self.encoder = nn.ModuleList()
        cin = 3 * (1 + num_sources)
        for cout, k in zip(enc, kernels, strict=True):
            self.encoder.append(_conv(cin, cout, k, stride=2))
            cin = cout
        self.pose = nn.Conv2d(enc[6], 6 * num_sources, 1)
        if explainability:
            dec = [_channels(c, width) for c in (256, 128, 64, 32, 16)]
            self.upconvs = nn.ModuleList()
            cin = enc[4]
            for cout in dec:
                self.upconvs.append(_upconv(cin, cout))
                cin = cout
            self.masks = nn.ModuleList(nn.Conv2d(c, num_sources, 3, padding=1) for c in dec[1:])
        _init(self)

    def forward(self, target: Tensor, sources: Tensor) -> tuple[Tensor, list[Tensor] | None]:
        """Pose vectors ``(B, S, 6)`` and explainability logits (or None)."""
        _check_input(target, 3, "target")
        b, _, h, w = target.shape
        if sources.dim() != 5 or sources.shape != (b, self.num_sources, 3, h, w):
            raise ValueError(
                f"sources must have shape ({b}, {self.num_sources}, 3, {h}, {w}), got {tuple(sources.shape)}"
            )
        x = 2.0 * torch.cat([target, sources.flatten(1, 2)], dim=1) - 1.0
        features = []
        for stage in self.encoder:
            x = stage(x)
            features.append(x)
        pose = self.pose(x).mean(dim=(2, 3)).view(b, self.num_sources, 6) * self.output_scale
        if not self.explainability:
            return pose, None
        y = features[4]
        logits: list[Tensor] = []
        for stage, up in enumerate(self.upconvs):
            y = up(y)
            if stage >= 1:
                size = (h // 2 ** (4 - stage), w // 2 ** (4 - stage))
                y = y[..., : size[0], : size[1]]
                logits.append(self.masks[stage - 1](y))
        return pose, logits[::-1]
