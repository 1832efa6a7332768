import math

import pytest
import torch

from depthnormal.geometry import euler_to_rotation_matrix
from depthnormal.synthetic import Box, Cylinder, Plane, Primitives, Sphere
from depthnormal.synthetic.shapes import KIND_BOX, KIND_CYLINDER, KIND_PLANE, KIND_SPHERE

D = torch.float64


def test_from_shapes_groups_by_kind_in_input_order():
    turned = euler_to_rotation_matrix(torch.tensor([0.0, 0.3, 0.0]))
    shapes = [Plane((0.0, -1.0, 0.0), -1.0), Box((0.0, 0.0, 4.0), (1.0, 1.0, 1.0))]
    shapes += [Sphere((2.0, 0.0, 6.0), 1.0), Cylinder((-2.0, 0.0, 6.0), 0.5, 2.0)]
    prims = Primitives.from_shapes([*shapes, Box((0.0, 0.0, 9.0), (1.0, 1.0, 1.0), turned)])
    assert len(prims) == 5
    assert prims.kind.tolist() == [KIND_PLANE, KIND_BOX, KIND_SPHERE, KIND_CYLINDER, KIND_BOX]
    assert prims.index.tolist() == [0, 0, 0, 0, 1]
    assert prims.box_ids.tolist() == [1, 4]
    assert prims.box_aligned.tolist() == [True, False]
    assert torch.equal(prims.box_rotation[0], torch.eye(3, dtype=D))
    assert prims.dtype == D
    assert prims.to(torch.float32).box_center.dtype == torch.float32
    assert prims.to(torch.float32).kind.dtype == torch.int64


def test_plane_normals_and_texture_axes_are_orthonormal():
    prims = Primitives.from_shapes(
        [Plane((0.0, 0.0, -2.0), -5.0), Plane((1.0, -1.0, 0.5), 1.0, (0.0, 0.0, 1.0))]
    )
    n, axes = prims.plane_normal, prims.plane_axes
    assert torch.allclose(n.norm(dim=-1), torch.ones(2, dtype=D))
    assert prims.plane_offset.tolist() == [-5.0, 1.0]
    for k in range(2):
        frame = torch.stack([axes[k, 0], axes[k, 1], n[k]])
        assert torch.allclose(frame @ frame.T, torch.eye(3, dtype=D), atol=1e-12)
        assert torch.allclose(torch.linalg.cross(n[k], axes[k, 0]), axes[k, 1])


def test_rotations_as_tensors_or_nested_rows_are_the_same():
    R = euler_to_rotation_matrix(torch.tensor([0.3, -0.5, 0.8], dtype=D))
    a = Primitives.from_shapes([Box((0.0, 0.0, 5.0), (1.0, 2.0, 3.0), R), Cylinder((0, 0, 5), 1.0, 1.0, R)])
    b = Primitives.from_shapes(
        [Box((0.0, 0.0, 5.0), (1.0, 2.0, 3.0), R.tolist()), Cylinder((0, 0, 5), 1.0, 1.0, R.tolist())]
    )
    assert torch.equal(a.box_rotation, b.box_rotation)
    assert torch.equal(a.cylinder_rotation[0], R)


def test_bounding_boxes_enclose_the_bounded_primitives():
    R = euler_to_rotation_matrix(torch.tensor([0.0, 0.0, math.pi / 2], dtype=D))
    prims = Primitives.from_shapes(
        [
            Cylinder((1.0, 0.0, 5.0), 0.5, 2.0, R),
            Plane((0.0, -1.0, 0.0), -1.0),
            Sphere((0.0, 0.0, 9.0), 3.0),
            Box((0.0, 1.0, 4.0), (1.0, 2.0, 3.0)),
        ]
    )
    ids, center, rotation, half = prims.bounding_boxes()
    assert ids.tolist() == [3, 2, 0]  # boxes, spheres, cylinders; no planes
    assert center.tolist() == [[0.0, 1.0, 4.0], [0.0, 0.0, 9.0], [1.0, 0.0, 5.0]]
    assert half.tolist() == [[1.0, 2.0, 3.0], [3.0, 3.0, 3.0], [0.5, 2.0, 0.5]]
    assert torch.equal(rotation[2], R)
    assert torch.equal(rotation[:2], torch.eye(3, dtype=D).expand(2, 3, 3))


def test_from_shapes_checks():
    with pytest.raises(ValueError, match="shapes must not be empty"):
        Primitives.from_shapes([])
    with pytest.raises(ValueError, match=r"shapes\[0\].half_size"):
        Primitives.from_shapes([Box((0, 0, 0), (1.0, -1.0, 1.0))])
    with pytest.raises(ValueError, match=r"shapes\[1\].radius"):
        Primitives.from_shapes([Sphere((0, 0, 0), 1.0), Sphere((0, 0, 0), 0.0)])
    with pytest.raises(ValueError, match=r"shapes\[0\].half_height"):
        Primitives.from_shapes([Cylinder((0, 0, 0), 1.0, float("inf"))])
    with pytest.raises(ValueError, match="normal"):
        Primitives.from_shapes([Plane((0.0, 0.0, 0.0), 1.0)])
    with pytest.raises(ValueError, match=r"shapes\[0\].rotation"):
        Primitives.from_shapes([Box((0, 0, 0), (1.0, 1.0, 1.0), torch.eye(4))])
    with pytest.raises(TypeError, match=r"shapes\[0\]"):
        Primitives.from_shapes(["box"])
