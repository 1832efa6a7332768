import numpy as np
import pytest
import torch

from depthnormal import (
    DepthToNormal,
    back_project,
    depth_to_normal,
    normal_to_depth,
    pixel_rays,
    plane_fit_normal,
    project,
    scale_intrinsics,
)

K = torch.tensor([[10.0, 0.0, 3.0], [0.0, 12.0, 2.0], [0.0, 0.0, 1.0]])
DEPTH = torch.ones(2, 1, 5, 6)
IMAGE = torch.rand(2, 3, 5, 6)
NORMALS = torch.tensor([0.0, 0.0, -1.0]).view(1, 3, 1, 1).expand(2, 3, 5, 6)


def call_d2n(depth=DEPTH, intrinsics=K, image=IMAGE, **kw):
    return depth_to_normal(depth, intrinsics, image, **kw)


def call_n2d(depth=DEPTH, intrinsics=K, image=IMAGE, normals=NORMALS, **kw):
    return normal_to_depth(depth, normals, intrinsics, image, **kw)


def call_fit(depth=DEPTH, intrinsics=K, image=IMAGE, **kw):
    return plane_fit_normal(depth, intrinsics, image, **kw)


def call_back_project(depth=DEPTH, intrinsics=K, image=None):
    return back_project(depth, intrinsics)


LAYERS = [call_d2n, call_n2d, call_fit]
ALL = [*LAYERS, call_back_project]


def singular(fx=0.0):
    k = K.clone()
    k[0, 0] = fx
    return k


DEPTH_CASES = {
    "rank 3": (torch.ones(2, 5, 6), ValueError),
    "two channels": (torch.ones(2, 2, 5, 6), ValueError),
    "integer dtype": (torch.ones(2, 1, 5, 6, dtype=torch.int64), TypeError),
    "numpy array": (np.ones((2, 1, 5, 6), dtype=np.float32), TypeError),
    "zero depth": (torch.zeros(2, 1, 5, 6), ValueError),
    "negative depth": (-DEPTH, ValueError),
    "nan depth": (torch.full((2, 1, 5, 6), float("nan")), ValueError),
    "inf depth": (torch.full((2, 1, 5, 6), float("inf")), ValueError),
    "empty batch": (torch.ones(0, 1, 5, 6), ValueError),
}


@pytest.mark.parametrize("op", ALL, ids=lambda f: f.__name__)
@pytest.mark.parametrize("case", sorted(DEPTH_CASES))
def test_bad_depth_names_depth(op, case):
    depth, error = DEPTH_CASES[case]
    with pytest.raises(error, match="depth"):
        op(depth=depth)


INTRINSICS_CASES = {
    "shape 3x4": torch.zeros(3, 4),
    "shape 2x3x3x1": torch.zeros(2, 3, 3, 1),
    "batch 3 for depth batch 2": K.expand(3, 3, 3),
    "zero focal": singular(0.0),
    "negative focal": singular(-5.0),
    "nan focal": singular(float("nan")),
    "skew": torch.tensor([[10.0, 0.5, 3.0], [0.0, 12.0, 2.0], [0.0, 0.0, 1.0]]),
    "bad last row": torch.tensor([[10.0, 0.0, 3.0], [0.0, 12.0, 2.0], [0.0, 1.0, 1.0]]),
}


@pytest.mark.parametrize("op", ALL, ids=lambda f: f.__name__)
@pytest.mark.parametrize("case", sorted(INTRINSICS_CASES))
def test_bad_intrinsics_names_intrinsics(op, case):
    with pytest.raises(ValueError, match="intrinsics"):
        op(intrinsics=INTRINSICS_CASES[case])


@pytest.mark.parametrize("op", ALL, ids=lambda f: f.__name__)
def test_integer_intrinsics_are_a_type_error(op):
    with pytest.raises(TypeError, match="intrinsics"):
        op(intrinsics=K.long())


@pytest.mark.parametrize("op", LAYERS, ids=lambda f: f.__name__)
@pytest.mark.parametrize(
    "image",
    [
        torch.rand(1, 3, 5, 6),
        torch.rand(2, 3, 5, 7),
        torch.rand(2, 3, 5),
        torch.ones(2, 3, 5, 6, dtype=torch.uint8),
    ],
    ids=["batch", "width", "rank", "dtype"],
)
def test_bad_image_names_image(op, image):
    with pytest.raises((ValueError, TypeError), match="image"):
        op(image=image)


@pytest.mark.parametrize(
    "normals",
    [
        torch.ones(2, 2, 5, 6),
        torch.ones(2, 3, 4, 6),
        torch.ones(1, 3, 5, 6),
        torch.full((2, 3, 5, 6), float("nan")),
    ],
    ids=["channels", "height", "batch", "nan"],
)
def test_bad_normals_names_normals(normals):
    with pytest.raises(ValueError, match="normals"):
        call_n2d(normals=normals)


@pytest.mark.parametrize("op", ALL, ids=lambda f: f.__name__)
def test_device_mismatch_names_the_argument(op):
    with pytest.raises(ValueError, match=r"intrinsics.*device"):
        op(intrinsics=K.to("meta"))


@pytest.mark.parametrize("op", LAYERS, ids=lambda f: f.__name__)
def test_image_device_mismatch(op):
    with pytest.raises(ValueError, match=r"image.*device"):
        op(image=IMAGE.to("meta"))


@pytest.mark.parametrize(
    ("op", "kwargs", "name"),
    [
        (call_d2n, {"neighbors": 6}, "neighbors"),
        (call_d2n, {"dilation": 0}, "dilation"),
        (call_d2n, {"dilation": 3}, "dilation"),
        (call_d2n, {"alpha": -1.0}, "alpha"),
        (call_d2n, {"alpha": float("nan")}, "alpha"),
        (call_n2d, {"max_ratio": 1.0}, "max_ratio"),
        (call_n2d, {"eps": -1.0}, "eps"),
        (call_n2d, {"neighbors": 2}, "neighbors"),
        (call_fit, {"alpha": float("inf")}, "alpha"),
    ],
)
def test_bad_options_name_the_option(op, kwargs, name):
    with pytest.raises(ValueError, match=name):
        op(**kwargs)


def test_alpha_must_be_a_number():
    with pytest.raises(TypeError, match="alpha"):
        DepthToNormal(alpha="10")


def test_too_small_for_layers():
    with pytest.raises(ValueError, match="depth"):
        call_d2n(depth=torch.ones(1, 1, 1, 6), image=None)
    with pytest.raises(ValueError, match="depth"):
        call_fit(depth=torch.ones(1, 1, 5, 1), image=None)


def test_camera_helpers_check_their_inputs():
    with pytest.raises(ValueError, match="points"):
        project(torch.ones(2, 2, 5), K)
    with pytest.raises(TypeError, match="points"):
        project(torch.ones(2, 3, 5, dtype=torch.int32), K)
    with pytest.raises(ValueError, match="intrinsics"):
        pixel_rays(singular(), 3, 4)
    with pytest.raises(ValueError, match="height"):
        pixel_rays(K, 0, 4)
    with pytest.raises(ValueError, match="factor"):
        scale_intrinsics(K, 0.0)
    with pytest.raises(ValueError, match="intrinsics"):
        scale_intrinsics(torch.ones(3, 4), 2.0)


def test_intrinsics_within_rounding_of_a_pinhole_matrix_are_accepted_and_errors_show_values():
    nearly = K.clone()
    nearly[2, 2] = 1 + 1e-7
    torch.testing.assert_close(call_d2n(intrinsics=nearly), call_d2n())
    skewed = K.clone()
    skewed[0, 1] = 0.5
    with pytest.raises(ValueError, match=r"intrinsics must be a pinhole matrix.*0\.5"):
        call_d2n(intrinsics=skewed)


def test_kornias_four_by_four_intrinsics_are_read_through_their_three_by_three_block():
    pinhole = torch.eye(4, dtype=K.dtype)
    pinhole[:3, :3] = K
    torch.testing.assert_close(call_d2n(intrinsics=pinhole), call_d2n())
    torch.testing.assert_close(call_n2d(intrinsics=pinhole[None]), call_n2d())


def test_a_wrong_intrinsics_shape_is_reported_as_given():
    with pytest.raises(ValueError, match=r"got \(2, 3\)$"):
        call_d2n(intrinsics=K[:2])
    with pytest.raises(ValueError, match=r"batch size 1 or \d+ to match depth, got \(5, 4, 4\)"):
        call_d2n(intrinsics=torch.eye(4, dtype=K.dtype).expand(5, 4, 4))


def test_a_single_pose_warps_the_whole_batch():
    from depthnormal import inverse_warp

    source = torch.rand(3, 2, 12, 16, dtype=K.dtype)
    depth = torch.full((3, 1, 12, 16), 4.0, dtype=K.dtype)
    shift = torch.eye(4, dtype=K.dtype)
    shift[0, 3] = 0.1
    one = inverse_warp(source, depth, shift, K)
    each = inverse_warp(source, depth, shift.expand(3, 4, 4), K)
    torch.testing.assert_close(one.warped, each.warped)
    assert torch.equal(one.valid, each.valid)
