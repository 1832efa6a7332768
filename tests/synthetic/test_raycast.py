import math

import pytest
import torch

from depthnormal.geometry import euler_to_rotation_matrix
from depthnormal.synthetic import Box, Cylinder, Plane, Primitives, RayHit, Sphere, cast_rays
from depthnormal.synthetic.raycast import is_planar_face, surface_at

D = torch.float64
ORIGIN = torch.zeros(3, dtype=D)


def yaw(angle):
    return euler_to_rotation_matrix(torch.tensor([0.0, angle, 0.0], dtype=D))


def unit(*v):
    x = torch.tensor(v, dtype=D)
    return x / x.norm()


def rays(*dirs):
    return torch.stack([unit(*d) for d in dirs])


def test_plane_hits_misses_and_texture_axes():
    prims = Primitives.from_shapes([Plane((0.0, -1.0, 0.0), -1.5, s_axis=(1.0, 0.0, 0.0))])
    d = rays((0, 1, 1), (0, 0, 1), (0, -1, 1))  # down, parallel, up (away)
    hit = cast_rays(prims, ORIGIN, d)
    assert hit.t[0].item() == pytest.approx(1.5 * math.sqrt(2))
    assert math.isinf(hit.t[1])
    assert math.isinf(hit.t[2])
    assert hit.primitive.tolist() == [0, -1, -1]
    assert torch.allclose(hit.normal[0], torch.tensor([0.0, -1.0, 0.0], dtype=D))
    # s = x and t = n x s = z on this ground plane.
    point = ORIGIN + hit.t[0] * d[0]
    assert torch.allclose(hit.uv[0], torch.stack([point[0], point[2]]))


def test_box_from_outside_and_from_inside():
    box = Primitives.from_shapes([Box((0.0, 0.0, 5.0), (1.0, 2.0, 1.0))])
    hit = cast_rays(box, ORIGIN, rays((0, 0, 1), (0, 1, 0)))
    assert hit.t[0].item() == pytest.approx(4.0)
    assert hit.face[0].item() == 5  # the -z face
    assert torch.allclose(hit.normal[0], torch.tensor([0.0, 0.0, -1.0], dtype=D))
    assert math.isinf(hit.t[1])
    # Inside a room-sized box: the exit point, normal facing the origin (inwards).
    room = Primitives.from_shapes([Box((0.0, 0.0, 1.0), (2.0, 1.5, 3.0))])
    hit = cast_rays(room, ORIGIN, rays((0, 0, 1), (1, 0, 0), (0, -1, 0)))
    assert hit.t.tolist() == pytest.approx([4.0, 2.0, 1.5])
    assert hit.face.tolist() == [4, 0, 3]
    assert torch.allclose(hit.normal, -rays((0, 0, 1), (1, 0, 0), (0, -1, 0)))


def test_box_face_coordinates_are_fixed_to_the_surface():
    # The same surface point seen from two origins has the same (s, t).
    R = yaw(0.4)
    box = Primitives.from_shapes([Box((0.3, -0.2, 6.0), (1.0, 0.7, 0.5), R)])
    target = torch.tensor([0.3, -0.2, 6.0], dtype=D) + R @ torch.tensor([0.2, 0.3, -0.5], dtype=D)
    origins = [ORIGIN, torch.tensor([1.5, 0.4, 0.5], dtype=D)]
    uvs = []
    for o in origins:
        hit = cast_rays(box, o, (target - o)[None])
        assert torch.allclose(o + hit.t[0] * (target - o), target, atol=1e-12)
        uvs.append(hit.uv[0])
    assert torch.allclose(uvs[0], uvs[1], atol=1e-12)
    assert torch.allclose(uvs[0], torch.tensor([1.2, 1.0], dtype=D))  # (x + e_x, y + e_y) on a z face


def test_rotated_box_equals_aligned_box_in_its_frame():
    g = torch.Generator().manual_seed(0)
    R = euler_to_rotation_matrix(torch.tensor([0.3, -0.5, 0.8], dtype=D))
    center, half = torch.tensor([0.5, -0.3, 6.0], dtype=D), (1.0, 0.6, 1.4)
    rotated = Primitives.from_shapes([Box(center.tolist(), half, R.tolist())])
    aligned = Primitives.from_shapes([Box((0.0, 0.0, 0.0), half)])
    d = torch.randn(500, 3, generator=g, dtype=D) * torch.tensor([0.3, 0.3, 1.0], dtype=D)
    d[:, 2] = d[:, 2].abs() + 1.0
    a = cast_rays(rotated, ORIGIN, d)
    b = cast_rays(aligned, R.T @ (ORIGIN - center), d @ R)
    assert int((a.primitive >= 0).sum()) > 100
    assert torch.equal(a.primitive, b.primitive)
    assert torch.allclose(a.t, b.t, atol=1e-10)
    assert torch.equal(a.face, b.face)
    assert torch.allclose(a.normal @ R, b.normal, atol=1e-10)


def test_sphere_hit_normal_and_tangent_miss():
    prims = Primitives.from_shapes([Sphere((0.0, 0.0, 5.0), 1.0)])
    off = math.asin(1 / 5) * 1.0001
    d = rays((0, 0, 1), (math.sin(0.1), 0, math.cos(0.1)), (math.sin(off), 0, math.cos(off)))
    hit = cast_rays(prims, ORIGIN, d)
    assert hit.t[0].item() == pytest.approx(4.0)
    assert torch.allclose(hit.normal[0], torch.tensor([0.0, 0.0, -1.0], dtype=D))
    point = hit.t[1] * d[1]
    assert (point - torch.tensor([0.0, 0.0, 5.0], dtype=D)).norm().item() == pytest.approx(1.0)
    assert torch.allclose(hit.normal[1], point - torch.tensor([0.0, 0.0, 5.0], dtype=D))
    assert math.isinf(hit.t[2])


def test_cylinder_side_caps_and_orientation():
    prims = Primitives.from_shapes([Cylinder((0.0, 0.0, 5.0), 0.5, 1.0)])  # axis along y
    hit = cast_rays(prims, ORIGIN, rays((0, 0, 1)))
    assert hit.t[0].item() == pytest.approx(4.5)
    assert hit.face[0].item() == 0
    assert torch.allclose(hit.normal[0], torch.tensor([0.0, 0.0, -1.0], dtype=D))
    # From above (y = -3, y points down): the top cap y = -1.
    top = torch.tensor([0.0, -3.0, 5.1], dtype=D)
    hit = cast_rays(prims, top, rays((0, 1, 0)))
    assert hit.t[0].item() == pytest.approx(2.0)
    assert hit.face[0].item() == 1
    assert torch.allclose(hit.normal[0], torch.tensor([0.0, -1.0, 0.0], dtype=D))
    # Passing over the top misses; a cylinder turned onto x is hit on its side from the front.
    assert math.isinf(cast_rays(prims, top, rays((0, 0, 1))).t[0])
    across = euler_to_rotation_matrix(torch.tensor([0.0, 0.0, -math.pi / 2], dtype=D))
    wheel = Primitives.from_shapes([Cylinder((0.0, 0.0, 5.0), 0.5, 1.0, across.tolist())])
    hit = cast_rays(wheel, torch.tensor([0.8, 0.0, 0.0], dtype=D), rays((0, 0, 1)))
    assert hit.t[0].item() == pytest.approx(4.5)
    assert hit.face[0].item() == 0
    hit = cast_rays(wheel, torch.tensor([3.0, 0.0, 5.0], dtype=D), rays((-1, 0, 0)))
    assert hit.t[0].item() == pytest.approx(2.0)
    assert hit.face[0].item() != 0
    assert torch.allclose(hit.normal[0], torch.tensor([1.0, 0.0, 0.0], dtype=D), atol=1e-12)


def test_nearest_of_several_and_ties_to_smaller_id():
    # Two identical boxes in front of a sphere: the first box wins; past the boxes, the sphere.
    box = Box((0.0, 0.0, 5.0), (0.5, 0.5, 0.5))
    shapes = [Sphere((0.0, 0.0, 10.0), 3.0), box, box]
    hit = cast_rays(Primitives.from_shapes(shapes), ORIGIN, rays((0, 0, 1), (0.2, 0, 1)))
    assert hit.primitive.tolist() == [1, 0]
    assert hit.t[0].item() == pytest.approx(4.5)


def test_is_planar_face():
    shapes = [Plane((0.0, -1.0, 0.0), -1.0), Box((0.0, 0.0, 4.0), (1.0, 1.0, 1.0))]
    shapes += [Sphere((2.0, 0.0, 6.0), 1.0), Cylinder((-2.0, 0.0, 6.0), 0.5, 2.0)]
    prims = Primitives.from_shapes(shapes)
    assert is_planar_face(prims, torch.tensor([0, 1, 2, 3, 3]), torch.tensor([0, 3, 0, 0, 2])).tolist() == [
        True,
        True,
        False,
        False,
        True,
    ]


def test_surface_at_matches_the_hits_of_cast_rays():
    shapes = [Plane((0.0, -1.0, 0.0), -1.0), Box((0.0, 0.0, 4.0), (1.0, 1.0, 1.0), yaw(0.3))]
    shapes += [Sphere((2.0, 0.0, 6.0), 1.0), Cylinder((-2.0, 0.0, 6.0), 0.5, 2.0)]
    prims = Primitives.from_shapes(shapes)
    d = torch.randn(256, 3, generator=torch.Generator().manual_seed(3), dtype=D)
    d[:, 2] = d[:, 2].abs()
    hit = cast_rays(prims, ORIGIN, d)
    assert isinstance(hit, RayHit)
    sel = hit.primitive >= 0
    assert len(set(hit.primitive[sel].tolist())) == 4
    face, normal, uv = surface_at(prims, hit.primitive[sel], ORIGIN, d[sel], hit.t[sel])
    assert torch.equal(face, hit.face[sel])
    assert torch.equal(normal, hit.normal[sel])
    assert torch.equal(uv, hit.uv[sel])
    assert bool(((normal * d[sel]).sum(-1) < 0).all())  # facing the ray origin
    assert torch.allclose(normal.norm(dim=-1), torch.ones(int(sel.sum()), dtype=D))


def test_cast_rays_checks():
    prims = Primitives.from_shapes([Sphere((0, 0, 5), 1.0)])
    with pytest.raises(ValueError, match="directions"):
        cast_rays(prims, ORIGIN, torch.zeros(4, 2, dtype=D))
    with pytest.raises(ValueError, match="origin"):
        cast_rays(prims, torch.zeros(2, dtype=D), torch.zeros(4, 3, dtype=D))
    with pytest.raises(TypeError, match="directions"):
        cast_rays(prims, ORIGIN, torch.zeros(4, 3, dtype=torch.int64))
