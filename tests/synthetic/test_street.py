import math

import torch

from depthnormal.synthetic import make_scene
from depthnormal.synthetic.shapes import KIND_CYLINDER, KIND_PLANE, KIND_SPHERE

H = 64
SEEDS = (0, 1, 2)


def test_street_has_the_described_contents():
    for seed in range(4):
        street = make_scene("street", seed)
        names = set(street.names)
        assert {"ground", "pavement", "facade", "car", "wheel", "sky", "far wall", "backdrop"} <= names
        kinds = street.primitives.kind
        assert int((kinds == KIND_PLANE).sum()) == 6  # ground, sky, four backdrop walls
        assert bool((~street.primitives.box_aligned).any())
        assert bool(street.primitives.box_aligned.any())
        assert bool((kinds == KIND_CYLINDER).any())
        assert street.ids_named("ground") == [0]
        assert street.materials.unlit[street.ids_named("sky")].all()
        crowns = street.ids_named("crown")
        assert bool((kinds[crowns] == KIND_SPHERE).all())
    trees = [make_scene("street", seed).names.count("crown") for seed in range(4)]
    assert sum(trees) > 0  # spheres in the street too


def test_street_layout_grows_with_the_frames_and_keeps_its_start():
    short, long = make_scene("street", 3, 1), make_scene("street", 3, 400)
    assert len(long.primitives) > len(short.primitives)
    n = len(short.primitives)
    assert long.names[:n] == short.names
    # The segments are independent streams: the first ones are drawn identically (only the
    # pavements, the first two boxes, and the backdrop stretch with the layout).
    a, b = short.primitives, long.primitives
    assert torch.equal(b.plane_ids, a.plane_ids)
    assert torch.equal(b.box_center[2 : len(a.box_ids)], a.box_center[2:])
    assert torch.equal(b.box_rotation[: len(a.box_ids)], a.box_rotation)
    assert torch.equal(b.sphere_center[: len(a.sphere_ids)], a.sphere_center)
    assert torch.equal(b.cylinder_center[: len(a.cylinder_ids)], a.cylinder_center)
    assert torch.equal(long.trajectory.world_to_camera(5), short.trajectory.world_to_camera(5))
    far = long.trajectory.centers_and_angles(400)[0][-1, 2].item()
    backdrop = long.primitives.plane_offset[long.primitives.index[long.ids_named("far wall")]]
    assert far < -backdrop.item() - 100.0  # the last camera is still far from the far wall


def test_wheels_turn_with_their_car():
    scene = make_scene("street", 0)
    p = scene.primitives
    wheels = [p.index[i] for i in scene.ids_named("wheel")]
    axis = p.cylinder_rotation[torch.stack(wheels)][:, :, 1]  # the cylinder axis in the world
    assert torch.allclose(axis[:, 1], torch.zeros(len(wheels), dtype=torch.float64), atol=1e-12)  # level
    assert bool((axis[:, 0].abs() > 0.9).all())  # across the street-aligned cars


def test_street_motion_is_kitti_like(float64_sequences):
    for seed in SEEDS:
        seq = float64_sequences[("street", seed)]
        pose = seq.relative_pose(0, 1)  # frame-0 points in camera 1: the camera moved forward
        assert 0.6 < -pose[2, 3].item() < 1.4
        assert pose[:2, 3].abs().max().item() < 0.1
        angle = torch.acos(((torch.diagonal(pose[:3, :3]).sum() - 1) / 2).clamp(-1, 1))
        assert angle.item() < math.radians(2.0)


def test_street_ground_normal_in_the_bottom_rows(float64_sequences):
    for seed in SEEDS:
        seq = float64_sequences[("street", seed)]
        ground = make_scene("street", seed).ids_named("ground")[0]
        for t in range(3):
            up = seq.world_to_camera[t, :3, :3] @ torch.tensor([0.0, -1.0, 0.0], dtype=torch.float64)
            bottom = slice(int(0.85 * H), H)
            on_ground = (seq.labels[t, 0, bottom] // 8) == ground
            assert on_ground.double().mean().item() > 0.5
            n = seq.normals[t, :, bottom][:, on_ground]
            assert torch.allclose(n, up[:, None].expand_as(n), atol=1e-9)
            assert up[1].item() < -0.99  # the camera is nearly level
