import math

import pytest
import torch

from depthnormal.synthetic import (
    Box,
    Lighting,
    Material,
    MaterialTable,
    Primitives,
    Scene,
    Sphere,
    Trajectory,
    default_intrinsics,
    make_scene,
    render_frame,
)


def custom_scene():
    """A closed 8 m room (a box seen from inside) with a ball 3 m ahead of the camera."""
    shapes = [Box((0.0, 0.0, 0.0), (4.0, 4.0, 4.0)), Sphere((0.0, 0.0, 3.0), 1.0)]
    materials = [Material((0.5, 0.5, 0.5), noise=0.0), Material((0.9, 0.2, 0.1), noise=0.0)]
    still = Trajectory((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (), (0.0, 0.0, 0.0), ())
    return Scene(
        "room",
        0,
        Primitives.from_shapes(shapes),
        MaterialTable.from_materials(materials),
        Lighting(ambient=1.0, directions=(), intensities=()),
        still,
        ("walls", "ball"),
    )


def test_a_scene_built_from_the_public_names_renders_exactly():
    scene = custom_scene()
    assert scene.ids_named("ball") == [1]
    H, W = 15, 21
    K = default_intrinsics(H, W)
    frame = render_frame(scene, scene.trajectory.world_to_camera(1)[0], K, H, W)
    # Near the principal point: the ball's front, about 2 m away.
    v, u = int(K[1, 2].round()), int(K[0, 2].round())
    ray = torch.tensor([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], 1.0], dtype=torch.float64)
    b = ray @ torch.tensor([0.0, 0.0, 3.0], dtype=torch.float64)
    t = (b - math.sqrt(b * b - (ray @ ray) * 8.0)) / (ray @ ray)  # |t r - c|^2 = 1 with |c|^2 = 9
    assert abs(frame.depth[0, v, u].item() - t.item()) < 1e-12
    assert 1.9 < t.item() < 2.1
    assert frame.labels[0, v, u].item() == 1 * 8 + 0
    assert not frame.planar[0, v, u]
    # Unshaded (ambient 1): the image is the albedo, the ball's color in the middle.
    assert torch.allclose(frame.image[:, v, u], torch.tensor([0.9, 0.2, 0.1], dtype=torch.float64))
    assert torch.equal(frame.image, frame.albedo)
    # The corner pixels see the walls, planar, at a depth below the 4 m half size.
    assert (frame.labels[0, 0, 0] // 8).item() == 0
    assert frame.planar[0, 0, 0]
    assert 0 < frame.depth[0, 0, 0].item() <= 4.0


def test_scene_to_converts_every_tensor():
    scene = custom_scene().to(torch.float32)
    assert scene.primitives.dtype == torch.float32
    assert scene.materials.params.dtype == torch.float32
    assert scene.names == ("walls", "ball")


def test_a_scene_with_a_hole_is_refused():
    base = make_scene("room", 0)
    scene = Scene(
        "room",
        0,
        Primitives.from_shapes([Sphere((0.0, 0.0, 5.0), 1.0)]),
        MaterialTable.from_materials([Material((0.5, 0.5, 0.5))]),
        Lighting(),
        base.trajectory,
        ("ball",),
    )
    with pytest.raises(ValueError, match="hole"):
        render_frame(scene, torch.eye(4, dtype=torch.float64), default_intrinsics(8, 26), 8, 26)
