import pytest
import torch

from depthnormal.synthetic import FAMILIES, Scene, make_scene


def test_same_seed_same_scene_different_seeds_differ():
    for family in FAMILIES:
        a, b = make_scene(family, 5), make_scene(family, 5)
        assert a.names == b.names
        assert torch.equal(a.primitives.box_center, b.primitives.box_center)
        assert torch.equal(a.materials.params, b.materials.params)
        assert torch.equal(a.trajectory.world_to_camera(4), b.trajectory.world_to_camera(4))
        assert not torch.equal(
            a.trajectory.world_to_camera(4), make_scene(family, 6).trajectory.world_to_camera(4)
        )
    assert len(make_scene("street", 5).primitives) != len(
        make_scene("street", 6).primitives
    ) or not torch.equal(
        make_scene("street", 5).primitives.box_center, make_scene("street", 6).primitives.box_center
    )


def test_scenes_are_float64_on_the_cpu_and_convert():
    for family in FAMILIES:
        scene = make_scene(family, 0)
        assert isinstance(scene, Scene)
        assert (scene.family, scene.seed) == (family, 0)
        assert scene.primitives.dtype == torch.float64
        assert len(scene.names) == len(scene.primitives) == scene.materials.unlit.numel()
        converted = scene.to(torch.float32)
        assert converted.primitives.dtype == torch.float32
        assert converted.materials.params.dtype == torch.float32
        assert converted.names == scene.names


def test_make_scene_uses_no_global_random_state():
    torch.manual_seed(7)
    state = torch.get_rng_state()
    make_scene("street", 2)
    make_scene("room", 2)
    assert torch.equal(torch.get_rng_state(), state)


def test_make_scene_checks():
    with pytest.raises(ValueError, match="family"):
        make_scene("forest", 0)
    with pytest.raises(ValueError, match="seed"):
        make_scene("room", -1)
    with pytest.raises(TypeError, match="seed"):
        make_scene("room", 1.0)
    with pytest.raises(TypeError, match="frames"):
        make_scene("room", 1, True)
    with pytest.raises(ValueError, match="frames"):
        make_scene("street", 1, 0)
