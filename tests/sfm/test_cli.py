import numpy as np
import pytest
from PIL import Image

from depthnormal.sfm.cli import build_parser, main


def test_render_writes_a_panel_and_the_arrays(tmp_path, capsys):
    out = tmp_path / "render"
    assert (
        main(
            [
                "render",
                "--family",
                "street",
                "--frames",
                "3",
                "--height",
                "32",
                "--width",
                "104",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    assert "panel.png" in capsys.readouterr().out
    panel = np.asarray(Image.open(out / "panel.png"))
    assert panel.shape == (3 * 32 + 4 * 2, 3 * 104 + 4 * 2, 3)
    arrays = np.load(out / "sequence.npz")
    assert arrays["images"].shape == (3, 3, 32, 104)
    assert arrays["depth"].shape == (3, 1, 32, 104)
    assert (arrays["depth"] > 0).all()
    assert arrays["normals"].shape == (3, 3, 32, 104)
    assert arrays["labels"].shape == (3, 1, 32, 104)
    assert arrays["planar"].dtype == bool
    assert arrays["world_to_camera"].shape == (3, 4, 4)
    assert arrays["intrinsics"].shape == (3, 3)
    assert str(arrays["family"]) == "street"
    assert int(arrays["seed"]) == 0


def test_render_room_with_seed(tmp_path):
    assert (
        main(
            [
                "render",
                "--family",
                "room",
                "--seed",
                "4",
                "--frames",
                "1",
                "--height",
                "16",
                "--width",
                "52",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    arrays = np.load(tmp_path / "sequence.npz")
    assert str(arrays["family"]) == "room"
    assert int(arrays["seed"]) == 4


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["render", "--family", "forest", "--out", "x"], "--family: invalid choice: 'forest'"),
        (["render", "--frames", "0", "--out", "x"], "--frames: must be a positive integer, got 0"),
        (["render", "--frames", "two", "--out", "x"], "--frames: must be a positive integer, got 'two'"),
        (["render", "--seed", "-3", "--out", "x"], "--seed: must be a non-negative integer, got -3"),
        (["render", "--frames", "2"], "the following arguments are required: --out"),
        (["paint"], "invalid choice: 'paint'"),
        ([], "the following arguments are required: COMMAND"),
    ],
)
def test_bad_arguments_exit_with_a_message_naming_the_option(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_parser_lists_the_subcommands():
    assert "render" in build_parser().format_help()
