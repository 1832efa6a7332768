import dataclasses
import json
import re
import typing

import pytest

from depthnormal._checks import check_sequence_length
from depthnormal.losses import ObjectiveConfig
from depthnormal.sfm import PAPER, QUICK, RECIPES, TrainConfig, load_config, save_config
from depthnormal.sfm.config import QUICK_OBJECTIVE


def test_recipes_are_named_configurations_of_the_paper_and_the_quick_settings():
    assert RECIPES == {"quick": QUICK, "paper": PAPER}
    assert all(isinstance(recipe, TrainConfig) for recipe in RECIPES.values())
    assert TrainConfig() == QUICK
    assert (PAPER.height, PAPER.width, PAPER.net_width, PAPER.batch_size) == (128, 416, 1.0, 4)
    assert (PAPER.learning_rate, PAPER.beta1, PAPER.beta2) == (2e-4, 0.9, 0.999)
    assert (PAPER.stage1_steps, PAPER.stage2_steps, PAPER.normalize_depth) == (50_000, 10_000, False)
    # The paper's objective is ObjectiveConfig's defaults; the quick one adds SSIM and scales
    # the regularizers.
    assert PAPER.objective == PAPER.stage_objective(2) == ObjectiveConfig()
    assert QUICK.objective == QUICK_OBJECTIVE
    assert (QUICK.objective.ssim_weight, QUICK.objective.smoothness_weight) == (0.85, 0.01)
    assert QUICK.objective.normal_weight == 0.02
    assert PAPER.stage_objective(1) == dataclasses.replace(ObjectiveConfig(), depth_normal=False)
    with pytest.raises(ValueError, match="stage"):
        PAPER.stage_objective(3)


def test_configurations_are_frozen_and_derived_with_replace():
    with pytest.raises(dataclasses.FrozenInstanceError):
        QUICK.height = 128  # type: ignore[misc]
    ablation = dataclasses.replace(QUICK.objective, layer_alpha=0.0)
    merged = dataclasses.replace(QUICK, objective=ablation, stage1_steps=7)
    assert merged.objective == ObjectiveConfig(
        ssim_weight=0.85, smoothness_weight=0.01, normal_weight=0.02, layer_alpha=0.0
    )
    assert merged.stage1_steps == 7
    assert QUICK.stage1_steps == 1500  # the recipe itself is unchanged
    with pytest.raises(ValueError, match="smoothness_order"):  # objective values are checked too
        dataclasses.replace(QUICK, objective=dataclasses.replace(QUICK.objective, smoothness_order=3))


def test_objective_must_be_an_objective_config():
    with pytest.raises(TypeError, match="objective must be an ObjectiveConfig, got dict"):
        TrainConfig(objective={"ssim_weight": 0.85})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("field", "choices"),
    [
        ("data", ("synthetic", "kitti", "frames")),
        ("family", ("street", "room", "mixed")),
        ("device", ("cpu", "cuda")),
    ],
)
def test_choice_fields_are_literals_checked_once(field, choices):
    hint = typing.get_type_hints(TrainConfig)[field]
    assert typing.get_origin(hint) is typing.Literal
    assert typing.get_args(hint) == choices
    with pytest.raises(
        ValueError, match="^" + re.escape(f"{field} must be one of {choices!r}, got 'other'") + "$"
    ):
        TrainConfig(**{field: "other"})


@pytest.mark.parametrize("length", [1, 2, 4, -3])
def test_sequence_length_is_odd_and_at_least_three_everywhere(length):
    message = f"sequence_length must be odd and >= 3, got {length}"
    with pytest.raises(ValueError, match=message):
        TrainConfig(sequence_length=length)
    with pytest.raises(ValueError, match=message):
        check_sequence_length(length)
    assert TrainConfig(sequence_length=5).sequence_length == 5


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"data": "kitti"}, "data_dir"),
        ({"height": 100}, "multiple of 8"),
        ({"stage1_steps": 0, "stage2_steps": 0}, "stage1_steps"),
        ({"stage1_steps": -1}, "stage1_steps"),
        ({"batch_size": 0}, "batch_size"),
        ({"frame_stride": 0}, "frame_stride"),
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"net_width": 0.0}, "net_width"),
        ({"translation_scale": -0.01}, "translation_scale"),
        ({"warmup_steps": -1}, "warmup_steps"),
        ({"max_grad_norm": 0.0}, "max_grad_norm"),
    ],
)
def test_bad_values_name_the_field(changes, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(QUICK, **changes)


def test_families_of_the_family():
    assert TrainConfig(family="mixed").families == ("street", "room")
    assert TrainConfig(family="room").families == ("room",)


def test_dict_round_trip_nests_the_objective():
    config = dataclasses.replace(
        PAPER,
        family="room",
        max_grad_norm=1.0,
        objective=dataclasses.replace(PAPER.objective, gradient_weight=0.3),
    )
    values = config.to_dict()
    assert values["objective"] == dataclasses.asdict(config.objective)
    assert TrainConfig.from_dict(json.loads(json.dumps(values))) == config


def test_from_dict_wants_every_field_and_nothing_else():
    values = QUICK.to_dict()
    with pytest.raises(ValueError, match=r"unknown TrainConfig options \['colour'\]"):
        TrainConfig.from_dict({**values, "colour": 1})
    with pytest.raises(ValueError, match=r"unknown objective options \['alpha'\]"):
        TrainConfig.from_dict({**values, "objective": {**values["objective"], "alpha": 1.0}})
    del values["objective"]["ssim_weight"]
    with pytest.raises(ValueError, match=r"objective options missing: \['ssim_weight'\]"):
        TrainConfig.from_dict(values)
    with pytest.raises(ValueError, match=r"TrainConfig options missing: \['objective'\]"):
        TrainConfig.from_dict({k: v for k, v in QUICK.to_dict().items() if k != "objective"})


def test_config_json_round_trips_with_its_format(tmp_path):
    config = dataclasses.replace(
        PAPER, stage1_steps=11, objective=dataclasses.replace(PAPER.objective, layer_alpha=1.0)
    )
    path = save_config(tmp_path / "config.json", config)
    saved = json.loads(path.read_text())
    assert saved["objective"]["layer_alpha"] == 1.0
    assert saved["stage1_steps"] == 11
    assert load_config(path) == config
