import math

import torch

from depthnormal.synthetic import make_scene
from depthnormal.synthetic.shapes import KIND_PLANE, KIND_SPHERE

SEEDS = (0, 1, 2)


def test_room_has_the_described_contents():
    for seed in range(4):
        room = make_scene("room", seed)
        assert {
            "far wall",
            "left wall",
            "right wall",
            "back wall",
            "floor",
            "ceiling",
            "table",
            "ball",
        } <= set(room.names)
        assert int((room.primitives.kind == KIND_PLANE).sum()) == 6
        assert bool((room.primitives.kind == KIND_SPHERE).any())
        assert bool(room.materials.unlit.logical_not().all())
        assert room.names.count("table") == 5  # a top on four legs
        assert {"bin", "lamp"} & set(room.names)


def test_room_table_legs_stand_under_the_turned_top():
    for seed in range(4):
        room = make_scene("room", seed)
        p = room.primitives
        top, *legs = room.ids_named("table")
        b = p.index[top]
        center, R, half = p.box_center[b], p.box_rotation[b], p.box_half_size[b]
        for leg in legs:
            c = p.cylinder_center[p.index[leg]]
            local = R.T @ (c - center)  # in the table's frame: near a corner, below the top
            assert abs(abs(local[0].item()) - (half[0].item() - 0.08)) < 1e-9
            assert abs(abs(local[2].item()) - (half[2].item() - 0.08)) < 1e-9
            assert local[1].item() > 0


def test_room_far_wall_is_nearly_fronto_parallel(float64_sequences):
    for seed in SEEDS:
        seq = float64_sequences[("room", seed)]
        wall = make_scene("room", seed).ids_named("far wall")[0]
        on_wall = (seq.labels[:, 0] // 8) == wall
        assert on_wall.double().mean().item() > 0.15
        for t in range(3):
            expected = seq.world_to_camera[t, :3, :3] @ torch.tensor([0.0, 0.0, -1.0], dtype=torch.float64)
            n = seq.normals[t][:, on_wall[t]]
            assert torch.allclose(n, expected[:, None].expand_as(n), atol=1e-9)
            assert expected[2].item() < -0.9  # within 25 degrees of (0, 0, -1)


def test_room_motion_is_small_and_hand_held(float64_sequences):
    for seed in SEEDS:
        pose = float64_sequences[("room", seed)].relative_pose(0, 1)
        assert 0.002 < pose[:3, 3].norm().item() < 0.1
        angle = torch.acos(((torch.diagonal(pose[:3, :3]).sum() - 1) / 2).clamp(-1, 1))
        assert angle.item() < math.radians(3.0)
