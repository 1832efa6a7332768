"""Every public op of the core in every floating dtype, on every device, and under autocast.

For each op the answer in float16, bfloat16, float32 and float64 is compared with the
float64 answer on the *same rounded inputs*, so the bound measures the op's own
arithmetic (float32 inside for the half types) rather than the rounding of the
inputs. Results come back in the input dtype (metrics: float64) on the input device.
Under ``torch.autocast`` the ops compute exactly what they compute outside it.
"""

from collections.abc import Callable

import pytest
import torch
import torch.nn.functional as F
from helpers import intrinsics, plane_depth, unit

import depthnormal as dn
from depthnormal import losses, metrics

H, W = 12, 16
HALF_TYPES = (torch.float16, torch.bfloat16)
# Relative to the largest reference value (at least 1): the op's own rounding.
OWN_TOLERANCE = {torch.float16: 4e-3, torch.bfloat16: 3e-2, torch.float32: 2e-5, torch.float64: 1e-12}


def base_inputs(device: torch.device) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    K = intrinsics(20.0, 18.0, 7.6, 5.4)
    depth = plane_depth(unit([0.2, -0.3, -1.0]), -3.0, K, H, W).expand(2, 1, H, W)
    depth = depth * (1 + 0.03 * torch.rand(2, 1, H, W, generator=g, dtype=torch.float64))
    image = torch.rand(2, 3, H, W, generator=g, dtype=torch.float64)
    pose_vec = 0.02 * torch.randn(2, 6, generator=g, dtype=torch.float64)
    inputs = {
        "depth": depth,
        "image": image,
        "other": (image + 0.1 * torch.rand(2, 3, H, W, generator=g, dtype=torch.float64)).clamp(0, 1),
        "K": K,
        "pose_vec": pose_vec,
        "pose": dn.pose_vec_to_matrix(pose_vec, "euler"),
        "angles": 0.3 * torch.randn(2, 3, generator=g, dtype=torch.float64),
        "logits": torch.randn(2, 2, H, W, generator=g, dtype=torch.float64),
        "normals": dn.depth_to_normal(depth, K, image, alpha=4.0),
        "ground_truth": depth * (1 + 0.1 * torch.rand(2, 1, H, W, generator=g, dtype=torch.float64)),
    }
    return {name: t.to(device) for name, t in inputs.items()}


Op = Callable[[dict[str, torch.Tensor]], object]

OPS: dict[str, Op] = {
    "depth_to_normal": lambda x: dn.depth_to_normal(x["depth"], x["K"], x["image"], alpha=4.0),
    "depth_to_normal (holes)": lambda x: dn.depth_to_normal(
        x["depth"], x["K"], x["image"], valid=x["depth"] < x["depth"].amax() * 0.99, alpha=4.0
    ),
    "normal_to_depth": lambda x: dn.normal_to_depth(x["depth"], x["normals"], x["K"], x["image"], alpha=4.0),
    "plane_fit_normal": lambda x: dn.plane_fit_normal(x["depth"], x["K"], x["image"], alpha=4.0),
    "inverse_warp": lambda x: dn.inverse_warp(x["image"], x["depth"], x["pose"], x["K"]),
    "back_project": lambda x: dn.back_project(x["depth"], x["K"]),
    "project": lambda x: dn.project(dn.back_project(x["depth"], x["K"]), x["K"]),
    "pixel_rays": lambda x: dn.pixel_rays(x["K"], H, W),
    "scale_intrinsics": lambda x: dn.scale_intrinsics(x["K"], 2),
    "intrinsics_parameters": lambda x: dn.intrinsics_parameters(x["K"]),
    "pose_vec_to_matrix (euler)": lambda x: dn.pose_vec_to_matrix(x["pose_vec"], "euler"),
    "pose_vec_to_matrix (axis_angle)": lambda x: dn.pose_vec_to_matrix(x["pose_vec"], "axis_angle"),
    "pose_matrix_to_vec": lambda x: dn.pose_matrix_to_vec(x["pose"], "euler"),
    "euler_to_rotation_matrix": lambda x: dn.euler_to_rotation_matrix(x["angles"]),
    "rotation_matrix_to_euler": lambda x: dn.rotation_matrix_to_euler(
        dn.euler_to_rotation_matrix(x["angles"])
    ),
    "invert_pose": lambda x: dn.invert_pose(x["pose"]),
    "check_rigid": lambda x: dn.check_rigid(x["pose"]),
    "fill_invalid_depth": lambda x: dn.fill_invalid_depth(x["depth"], x["image"][:, :1] > 0.3),
    "inpaint_depth": lambda x: dn.inpaint_depth(
        x["depth"], x["image"][:, :1] > 0.3, x["image"], iterations=5
    ),
    "photometric_error": lambda x: losses.photometric_error(x["image"], x["other"], ssim_weight=0.85),
    "photometric_loss": lambda x: losses.photometric_loss(x["image"], x["other"], ssim_weight=0.85),
    "explainability_loss": lambda x: losses.explainability_loss(x["logits"], from_logits=True),
    "smoothness_loss": lambda x: losses.smoothness_loss(1 / x["depth"], x["image"], order=2, mixed=True),
    "gradient_matching_loss": lambda x: losses.gradient_matching_loss(x["image"], x["other"]),
    "DepthNormalLoss": lambda x: losses.DepthNormalLoss()(
        x["image"],
        torch.stack([x["other"], x["image"].flip(-1)], dim=1),
        [x["depth"], F.avg_pool2d(x["depth"], 2)],
        x["pose"][:, None].expand(2, 2, 4, 4),
        x["K"],
        [x["logits"], F.avg_pool2d(x["logits"], 2)],
    ),
    "depth_metrics": lambda x: metrics.depth_metrics(x["depth"], x["ground_truth"]),
    "normal_metrics": lambda x: metrics.normal_metrics(x["normals"], x["normals"].roll(1, dims=-1)),
}

# Metrics report float64 whatever their inputs (they are sums over a whole data set);
# pixel rays of half intrinsics are float32 (bfloat16 cannot hold pixel coordinates).
FLOAT64_RESULTS = {"depth_metrics", "normal_metrics"}
FLOAT32_FOR_HALF = {"pixel_rays"}


def result_dtype(op: str, dtype: torch.dtype) -> torch.dtype:
    if op in FLOAT64_RESULTS:
        return torch.float64
    return torch.float32 if op in FLOAT32_FOR_HALF and dtype in HALF_TYPES else dtype


def flatten(result: object) -> list[torch.Tensor]:
    if isinstance(result, torch.Tensor):
        return [result]
    if isinstance(result, dict):
        return [t for key in sorted(result) for t in flatten(result[key])]
    if isinstance(result, (tuple, list)):
        return [t for item in result for t in flatten(item)]
    raise TypeError(f"unexpected result {type(result).__name__}")


def cast(inputs: dict[str, torch.Tensor], dtype: torch.dtype) -> dict[str, torch.Tensor]:
    return {name: t.to(dtype) for name, t in inputs.items()}


@pytest.mark.parametrize("dtype", list(OWN_TOLERANCE), ids=str)
@pytest.mark.parametrize("op", sorted(OPS))
def test_every_op_in_every_dtype_on_every_device(op, dtype, device):
    rounded = cast(base_inputs(device), dtype)
    got = flatten(OPS[op](rounded))
    # A rounded pose is rigid only to half precision's rounding: no float64 check on it.
    with dn.disable_checks():
        reference = flatten(OPS[op](cast(rounded, torch.float64)))
    assert len(got) == len(reference)
    for value, expected in zip(got, reference, strict=True):
        assert value.device.type == device.type
        if expected.dtype == torch.bool:
            assert value.dtype == torch.bool
            continue
        assert value.dtype == result_dtype(op, dtype), op
        assert bool(torch.isfinite(value).all()), op
        scale = max(1.0, float(expected.abs().max()))
        error = float((value.double() - expected).abs().max())
        assert error <= OWN_TOLERANCE[dtype] * scale, (op, error)


AUTOCAST_TYPES = [("cpu", torch.bfloat16), ("cpu", torch.float16)]
if torch.cuda.is_available():
    AUTOCAST_TYPES += [
        pytest.param("cuda", torch.float16, marks=pytest.mark.cuda),
        pytest.param("cuda", torch.bfloat16, marks=pytest.mark.cuda),
    ]


@pytest.mark.parametrize(("device_type", "autocast_dtype"), AUTOCAST_TYPES, ids=str)
@pytest.mark.parametrize("op", sorted(OPS))
def test_autocast_changes_nothing(op, device_type, autocast_dtype):
    # Autocast would run einsum/matmul/conv in half precision inside the ops (a rotation of
    # 3-D points in bfloat16 moves warped pixels by up to a pixel); the ops switch it off.
    inputs = cast(base_inputs(torch.device(device_type)), torch.float32)
    plain = flatten(OPS[op](inputs))
    with torch.autocast(device_type, dtype=autocast_dtype):
        mixed = flatten(OPS[op](inputs))
    for a, b in zip(mixed, plain, strict=True):
        assert a.dtype == b.dtype
        assert torch.equal(a, b), op


@pytest.mark.parametrize("dtype", HALF_TYPES, ids=str)
@pytest.mark.parametrize("size", [(128, 416), (256, 832)], ids=["paper size", "twice"])
def test_the_layers_in_half_precision_at_real_sizes(dtype, size):
    # B = 4 at the paper's size and at twice it: float32 inside, so the half answer is the
    # float32 answer on the same inputs up to the final rounding.
    h, w = size
    g = torch.Generator().manual_seed(1)
    K = torch.tensor([[0.58 * w, 0.0, w / 2 - 0.5], [0.0, 1.92 * h, h / 2 - 0.5], [0.0, 0.0, 1.0]])
    depth = (1 + 79 * torch.rand(4, 1, h, w, generator=g)).to(dtype)
    image = torch.rand(4, 3, h, w, generator=g).to(dtype)
    normals = dn.depth_to_normal(depth, K, image)
    reference = dn.depth_to_normal(depth.float(), K, image.float())
    assert normals.dtype == dtype
    rounding = torch.finfo(dtype).eps
    assert float((normals.float() - reference).abs().max()) <= rounding
    refined = dn.normal_to_depth(depth, normals, K, image)
    reference_refined = dn.normal_to_depth(depth.float(), normals.float(), K, image.float())
    assert refined.dtype == dtype
    assert float(((refined.float() - reference_refined) / reference_refined).abs().max()) <= rounding
