import pytest
import torch

from depthnormal.geometry import euler_to_rotation_matrix
from depthnormal.synthetic import Box, Cylinder, Plane, Primitives, Sphere, cast_rays
from depthnormal.synthetic.intersect import BIG, intersect, kind_groups, planes_dense
from depthnormal.synthetic.shapes import KIND_BOX, KIND_CYLINDER, KIND_PLANE, KIND_SPHERE

D = torch.float64
ORIGIN = torch.zeros(3, dtype=D)


def test_intersect_matches_cast_rays_and_kinds():
    shapes = [
        Plane((0.0, -1.0, 0.0), -1.0),
        Box((0.0, 0.0, 4.0), (1.0, 1.0, 1.0)),
        Sphere((2.0, 0.0, 6.0), 1.0),
        Cylinder((-2.0, 0.0, 6.0), 0.5, 2.0),
        Box(
            (0.0, 0.0, 9.0), (1.0, 1.0, 1.0), euler_to_rotation_matrix(torch.tensor([0.0, 0.3, 0.0], dtype=D))
        ),
    ]
    prims = Primitives.from_shapes(shapes)
    assert prims.kind.tolist() == [KIND_PLANE, KIND_BOX, KIND_SPHERE, KIND_CYLINDER, KIND_BOX]
    assert prims.box_aligned.tolist() == [True, False]
    assert [(k, ids.tolist()) for k, ids in kind_groups(prims)] == [
        (0, [0]),
        (1, [1]),
        (1, [4]),
        (2, [2]),
        (3, [3]),
    ]
    d = torch.randn(64, 3, generator=torch.Generator().manual_seed(1), dtype=D)
    best = cast_rays(prims, ORIGIN, d)
    for i in range(len(shapes)):
        kind = int(prims.kind[i])
        local = prims.index[torch.full((64,), i)]
        t = intersect(prims, kind, local, ORIGIN, d)
        won = best.primitive == i
        assert torch.equal(t[won], best.t[won])
        assert bool((t >= best.t).all())


def test_planes_dense_is_the_pair_kernel_on_every_pair():
    prims = Primitives.from_shapes(
        [Plane((0.0, -1.0, 0.0), -1.5), Sphere((0, 0, 5), 1.0), Plane((0.3, 0.0, -1.0), -8.0)]
    )
    d = torch.randn(40, 3, generator=torch.Generator().manual_seed(2), dtype=D)
    origin = torch.tensor([0.1, -0.2, 0.3], dtype=D)
    dense = planes_dense(prims, torch.tensor([0, 1]), origin, d.T.contiguous())
    assert dense.shape == (2, 40)
    assert bool((dense == BIG).any())  # misses are the finite BIG
    for k in range(2):
        pairs = intersect(prims, KIND_PLANE, torch.full((40,), k), origin, d)
        assert torch.equal(torch.where(dense[k] >= BIG, torch.inf, dense[k]), pairs)


def test_intersect_checks():
    prims = Primitives.from_shapes([Sphere((0, 0, 5), 1.0)])
    with pytest.raises(ValueError, match="kind"):
        intersect(prims, 7, torch.zeros(1, dtype=torch.int64), ORIGIN, torch.ones(1, 3, dtype=D))
