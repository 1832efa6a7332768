r"""Which way round: a depth against its reversal, by the photometric term with the poses refitted.

Seen through a narrow lens, a rigid scene and its reflection in depth move nearly
alike. To first order in the image coordinates, the flow of a point at inverse depth
:math:`\rho` under a small sideways translation :math:`t_x` and yaw :math:`\omega_y` is
:math:`u \approx f (t_x \rho - \omega_y)`; the *reversed* depth

.. math::

    \rho' = 2 \rho_f - \rho, \qquad D' = \frac{1}{2 / z_f - 1 / D},

the inverse depth reflected about that of a point :math:`z_f` (the one the camera keeps
in view), gives the same flow with the translation reversed and the rotation changed by
:math:`2 t_x \rho_f`. This is the depth-reversal ambiguity of affine structure from
motion, which no number of affine views resolves (Huang & Lee, *Motion and structure
from orthographic projections*, TPAMI 1989; Koenderink & van Doorn, *Affine structure
from motion*, JOSA A 1991); perspective (the :math:`x^2 / f^2` terms of a rotation's
flow, which a translation lacks) and motion along the optical axis (a magnification that
depends on depth, which no rotation makes) break it. A network trained on slow
hand-held footage can settle in either branch, and training on seldom brings it across:
the depths between the two are flatter, which the loss likes less than either.

:func:`check_reversal` asks the photometric term which branch explains the frames
better. A depth only counts as explaining them if some pose does, so for the depth and
for its reversal it fits a correction to every source's pose by Adam, starting from the
given poses (for the reversal, from those with the translation reversed and from those
as given, the lower kept), and compares the lowest photometric terms found (SSIM share
0.85 + L1, one scale, every pixel the warp fills). :func:`check_run_reversal` does it
for a trained run's networks on a batch of snippets, at the scale training saw them
(depth over its per-image mean).

The check tells only which branch the frames prefer; it says nothing of the relief
(how far the near points are in front of the far ones), which the same footage leaves
loosely constrained.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from depthnormal._checks import check_depth, check_number, check_positive_int
from depthnormal.geometry.pose import pose_vec_to_matrix
from depthnormal.losses.objective import DepthNormalLoss, ObjectiveConfig
from depthnormal.sfm.models import disparity_to_depth

#: The photometric term the check compares: SSIM share 0.85 + L1, one scale, no mask.
REVERSAL_PHOTOMETRIC = ObjectiveConfig(
    depth_normal=False, smoothness_weight=0.0, ssim_weight=0.85, explainability_weight=0.0
)


def reverse_depth(depth: Tensor, fixation: Tensor | float | None = None) -> Tensor:
    """The depth with its inverse reflected about ``1 / fixation`` (see the module notes).

    Args:
        depth: positive, finite depth ``(B, 1, H, W)``.
        fixation: the depth reflected onto itself: a number, a tensor that broadcasts
            against ``depth``, or None for each image's median inverse depth's.

    Returns:
        :math:`1 / (2 / z_f - 1 / D)` ``(B, 1, H, W)``. Where the reflection would put a
        point behind the camera (depth beyond ``2 fixation``) the inverse depth is
        clamped to a tenth of the image's smallest inverse depth: very far, not
        negative. Each image is reversed on its own: the result does not depend on the
        other images of the batch.

    Example:
        >>> depth = torch.tensor([1.0, 2.0, 4.0]).view(1, 1, 1, 3)
        >>> reverse_depth(depth, fixation=1.6).flatten().tolist()   # near and far swap
        [4.0, 1.3333333730697632, 1.0]
        >>> reverse_depth(depth, fixation=2.0).flatten().tolist()   # 1 m would go to infinity
        [40.0, 2.0, 1.3333333730697632]
    """
    depth = check_depth(depth)
    if fixation is None:
        # The midpoint median (not torch.median's lower one): reversing twice then gives the depth back.
        fixation = 1.0 / torch.quantile((1.0 / depth).flatten(1), 0.5, dim=1).view(-1, 1, 1, 1)
    farthest = depth.amax(dim=(1, 2, 3), keepdim=True)
    return 1.0 / torch.maximum(2.0 / fixation - 1.0 / depth, 0.1 / farthest)


class ReversedDepthNetwork(nn.Module):
    """A depth network whose depth comes out reversed (:func:`reverse_depth`, per image).

    For a run whose depth :func:`check_reversal` finds inverted: it predicts what the
    network predicts with near and far swapped, each image's inverse depth reflected
    about its median, at every scale. It drops in wherever the network does
    (evaluation, prediction); the relief is the network's, mirrored. The wrapped
    network is a submodule, so ``eval()`` and ``to()`` reach it.

    Args:
        disp_net: a depth network: ``(B, 3, H, W)`` images to a list of disparities
            ``(B, 1, h, w)``, positive (a :class:`~depthnormal.sfm.DispNet`).

    Example:
        >>> from depthnormal.sfm import DispNet
        >>> disp_net = DispNet(width=0.125).eval()
        >>> image = torch.rand(1, 3, 32, 32, generator=torch.Generator().manual_seed(0))
        >>> own = disparity_to_depth(disp_net(image)[0])
        >>> flipped = disparity_to_depth(ReversedDepthNetwork(disp_net)(image)[0])
        >>> torch.allclose(flipped, reverse_depth(own))
        True
    """

    def __init__(self, disp_net: nn.Module) -> None:
        super().__init__()
        self.disp_net = disp_net

    def forward(self, image: Tensor) -> list[Tensor]:
        """The reversed disparities, finest scale first, as the wrapped network orders them."""
        return [1.0 / reverse_depth(disparity_to_depth(d)) for d in self.disp_net(image)]


def refitted_photometric(
    target: Tensor,
    sources: Tensor,
    intrinsics: Tensor,
    depth: Tensor,
    poses: Tensor,
    *,
    steps: int = 150,
    lr: float = 2e-3,
) -> float:
    """The lowest photometric term of ``depth`` that refitting the poses finds.

    Adam on a 6-vector per source (Euler angles and translation,
    :func:`~depthnormal.geometry.pose.pose_vec_to_matrix`) composed on the left of
    ``poses``; the lowest term over its ``steps``, that of ``poses`` itself included.

    Args:
        target: ``(B, 3, H, W)`` frames in ``[0, 1]``.
        sources: ``(B, S, 3, H, W)``.
        intrinsics: ``(B, 3, 3)`` or ``(3, 3)``, at ``H x W``.
        depth: the target's depth ``(B, 1, H, W)``, positive.
        poses: the starting ``T_target_to_source`` ``(B, S, 4, 4)``.
        steps: Adam steps, at least 1.
        lr: Adam's learning rate, positive.

    Returns:
        The term (SSIM share 0.85 + L1, :data:`REVERSAL_PHOTOMETRIC`) as a float.

    Example:
        >>> target = torch.rand(1, 3, 24, 32, generator=torch.Generator().manual_seed(0))
        >>> K = torch.tensor([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])
        >>> still = torch.eye(4).expand(1, 2, 4, 4)
        >>> refitted_photometric(target, target[:, None].repeat(1, 2, 1, 1, 1), K,
        ...                      torch.ones(1, 1, 24, 32), still, steps=2) < 1e-6
        True
    """
    depth = check_depth(depth)
    check_positive_int(steps, "steps")
    check_number(lr, "lr", low=0.0, strict=True)
    objective = DepthNormalLoss(REVERSAL_PHOTOMETRIC)
    b, s = poses.shape[:2]
    correction = torch.zeros(b * s, 6, dtype=poses.dtype, device=poses.device, requires_grad=True)
    optimizer = torch.optim.Adam([correction], lr=lr)
    lowest = float("inf")
    for _ in range(steps + 1):
        refitted = pose_vec_to_matrix(correction, "euler").reshape(b, s, 4, 4) @ poses
        _, terms = objective(target, sources, [depth], refitted, intrinsics)
        loss = terms["photometric"]
        lowest = min(lowest, float(loss.detach()))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return lowest


@dataclass(frozen=True)
class ReversalCheck:
    """What :func:`check_reversal` found.

    Attributes:
        own: the refitted photometric term of the depth.
        reversed: that of its reversal (:func:`reverse_depth`).
        reversed_depth: the reversal ``(B, 1, H, W)``.
    """

    own: float
    reversed: float
    reversed_depth: Tensor

    @property
    def prefers_reversal(self) -> bool:
        """Whether the frames are explained better by the reversed depth."""
        return self.reversed < self.own


def check_reversal(
    target: Tensor,
    sources: Tensor,
    intrinsics: Tensor,
    depth: Tensor,
    poses: Tensor,
    *,
    steps: int = 150,
    lr: float = 2e-3,
) -> ReversalCheck:
    """Compare a depth with its reversal about each image's median inverse depth (module notes).

    Args:
        target: ``(B, 3, H, W)`` frames in ``[0, 1]``.
        sources: ``(B, S, 3, H, W)``.
        intrinsics: ``(B, 3, 3)`` or ``(3, 3)``, at ``H x W``.
        depth: the target's depth ``(B, 1, H, W)``, positive.
        poses: ``T_target_to_source`` ``(B, S, 4, 4)`` in the depth's scale: they start
            the depth's fit, and the reversal's fits start from them with the
            translation reversed and as given.
        steps: Adam steps of each fit, at least 1.
        lr: Adam's learning rate, positive.

    Returns:
        A :class:`ReversalCheck`.

    Example:
        >>> target = torch.rand(1, 3, 24, 32, generator=torch.Generator().manual_seed(0))
        >>> K = torch.tensor([[30.0, 0.0, 15.5], [0.0, 30.0, 11.5], [0.0, 0.0, 1.0]])
        >>> check = check_reversal(target, target[:, None].repeat(1, 2, 1, 1, 1), K,
        ...                        torch.ones(1, 1, 24, 32), torch.eye(4).expand(1, 2, 4, 4), steps=1)
        >>> check.prefers_reversal   # a flat depth is its own reversal
        False
    """
    reversed_depth = reverse_depth(depth)
    backwards = poses.clone()
    backwards[..., :3, 3] = -backwards[..., :3, 3]
    own = refitted_photometric(target, sources, intrinsics, depth, poses, steps=steps, lr=lr)
    reversal = min(
        refitted_photometric(target, sources, intrinsics, reversed_depth, start, steps=steps, lr=lr)
        for start in (backwards, poses)
    )
    return ReversalCheck(own, reversal, reversed_depth)


def run_depth_and_poses(
    disp_net: nn.Module, pose_net: nn.Module, target: Tensor, sources: Tensor
) -> tuple[Tensor, Tensor]:
    """A trained run's depth of snippet targets and its poses, as the check scores them.

    Args:
        disp_net: the run's depth network (evaluation mode is set).
        pose_net: its pose network (evaluation mode is set).
        target: ``(B, 3, H, W)`` snippet targets at the run's training size, in ``[0, 1]``
            (any floating dtype: the networks see them in theirs).
        sources: ``(B, S, 3, H, W)`` their sources.

    Returns:
        ``(depth, poses)`` in float64: the depth ``(B, 1, H, W)`` over its per-image mean
        (the scale the poses are in, as training with ``normalize_depth`` sees it) and
        ``T_target_to_source`` ``(B, S, 4, 4)``.

    Example:
        >>> from depthnormal.sfm import TrainConfig, build_models
        >>> disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
        >>> frames = torch.rand(1, 3, 3, 32, 32, generator=torch.Generator().manual_seed(0))
        >>> depth, poses = run_depth_and_poses(disp_net, pose_net, frames[:, 1], frames[:, ::2])
        >>> poses.shape, poses.dtype, round(float(depth.mean()), 6)
        (torch.Size([1, 2, 4, 4]), torch.float64, 1.0)
    """
    disp_net.eval()
    pose_net.eval()
    dtype = next(disp_net.parameters()).dtype  # the networks run in their own precision, the fits in float64
    with torch.no_grad():
        depth = disparity_to_depth(disp_net(target.to(dtype))[0]).double()
        pose_vec, _ = pose_net(target.to(dtype), sources.to(dtype))
    depth = depth / depth.mean(dim=(-2, -1), keepdim=True)
    return depth, pose_vec_to_matrix(pose_vec.double(), "euler")


def check_run_reversal(
    disp_net: nn.Module,
    pose_net: nn.Module,
    target: Tensor,
    sources: Tensor,
    intrinsics: Tensor,
    *,
    steps: int = 150,
    lr: float = 2e-3,
) -> tuple[Tensor, ReversalCheck]:
    """:func:`check_reversal` of a trained run's depth of snippets, with its pose network's poses.

    Args:
        disp_net: the run's depth network (evaluation mode is set).
        pose_net: its pose network.
        target: ``(B, 3, H, W)`` snippet targets at the run's training size, in ``[0, 1]``
            (any floating dtype: the networks see them in theirs).
        sources: ``(B, S, 3, H, W)`` their sources.
        intrinsics: ``(B, 3, 3)`` or ``(3, 3)`` at that size.
        steps: Adam steps of each fit, at least 1.
        lr: Adam's learning rate, positive.

    Returns:
        ``(depth, check)``: the run's depth over its per-image mean (the scale its poses
        are in, as training with ``normalize_depth`` sees it) and the check, both in
        float64.

    Example:
        >>> from depthnormal.sfm import TrainConfig, build_models
        >>> disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
        >>> frames = torch.rand(1, 3, 3, 32, 32, generator=torch.Generator().manual_seed(0))
        >>> K = torch.tensor([[30.0, 0.0, 15.5], [0.0, 30.0, 15.5], [0.0, 0.0, 1.0]])
        >>> depth, check = check_run_reversal(disp_net, pose_net, frames[:, 1], frames[:, ::2], K, steps=1)
        >>> depth.shape, round(float(depth.mean()), 6)
        (torch.Size([1, 1, 32, 32]), 1.0)
    """
    depth, poses = run_depth_and_poses(disp_net, pose_net, target, sources)
    check = check_reversal(
        target.double(), sources.double(), intrinsics.double(), depth, poses, steps=steps, lr=lr
    )
    return depth, check
