import numpy as np
import pytest
import torch
from PIL import Image

from depthnormal.viz import (
    DEPTH_COLORS,
    colorize,
    depth_to_rgb,
    make_panel,
    normals_to_rgb,
    save_png,
    to_uint8,
)


def luminance(rgb):
    return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]


def test_color_map_endpoints_and_monotone_luminance():
    x = torch.linspace(0, 1, 501, dtype=torch.float64)
    rgb = colorize(x)
    assert rgb.shape == (3, 501)
    assert torch.allclose(rgb[:, 0], torch.tensor(DEPTH_COLORS[0], dtype=torch.float64))
    assert torch.allclose(rgb[:, -1], torch.tensor(DEPTH_COLORS[-1], dtype=torch.float64))
    assert bool((luminance(rgb).diff() > 0).all())
    assert torch.equal(colorize(torch.tensor([-3.0, 7.0])), colorize(torch.tensor([0.0, 1.0])))


def test_depth_to_rgb_near_is_bright_for_inverse_depth():
    depth = torch.linspace(1, 50, 64).view(1, 1, 4, 16)
    inverse = luminance(depth_to_rgb(depth)[0]).flatten()
    direct = luminance(depth_to_rgb(depth, inverse=False)[0]).flatten()
    assert bool((inverse.diff() <= 1e-7).all())
    assert inverse[0] > inverse[-1]
    assert bool((direct.diff() >= -1e-7).all())
    assert direct[0] < direct[-1]
    # Fixed limits: values outside saturate to the end colors.
    fixed = depth_to_rgb(torch.tensor([[[0.5, 2.0, 9.0]]]), vmin=0.25, vmax=1.0)
    assert fixed.shape == (3, 1, 3)
    assert torch.allclose(fixed[:, 0, 0], torch.tensor(DEPTH_COLORS[-1]))
    assert torch.allclose(fixed[:, 0, 2], torch.tensor(DEPTH_COLORS[0]))


def test_depth_to_rgb_invalid_pixels_are_black_and_checks():
    depth = torch.tensor([[[[1.0, 0.0, float("inf"), 3.0]]]])
    valid = torch.tensor([[[[True, True, True, False]]]])
    rgb = depth_to_rgb(depth, valid=valid)
    assert torch.equal(rgb[0, :, 0, 1:], torch.zeros(3, 3))
    assert rgb[0, :, 0, 0].sum() > 0
    with pytest.raises(ValueError, match="depth"):
        depth_to_rgb(torch.ones(1, 3, 4, 4))
    with pytest.raises(ValueError, match="vmax"):
        depth_to_rgb(torch.ones(1, 1, 4, 4), vmin=2.0, vmax=1.0)


def test_normals_to_rgb_exact():
    n = torch.tensor([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]).T.reshape(
        1, 3, 1, 4
    )
    rgb = normals_to_rgb(n)[0, :, 0].T
    assert rgb.tolist() == [[0.5, 0.5, 1.0], [0.0, 0.5, 0.5], [1.0, 0.5, 0.5], [0.5, 1.0, 0.5]]
    assert normals_to_rgb(n[0]).shape == (3, 1, 4)
    with pytest.raises(ValueError, match="normals"):
        normals_to_rgb(torch.ones(2, 2, 4, 4))


def test_panel_layout():
    a = torch.zeros(3, 4, 5)
    b = torch.ones(1, 2, 3)  # smaller, grey: top-left of its cell
    panel = make_panel([a, b, a], columns=2, padding=1, background=100)
    assert panel.shape == (1 + 4 + 1 + 4 + 1, 1 + 5 + 1 + 5 + 1, 3)
    assert panel.dtype == np.uint8
    assert (panel[1:5, 1:6] == 0).all()
    assert (panel[1:3, 7:10] == 255).all()
    assert (panel[3:5, 7:12] == 100).all()
    assert (panel[0] == 100).all()
    assert make_panel([a, a]).shape == (8, 16, 3)
    with pytest.raises(ValueError, match="images"):
        make_panel([])
    with pytest.raises(ValueError, match="columns"):
        make_panel([a], columns=0)


def test_png_round_trip(tmp_path):
    image = torch.rand(3, 7, 9, generator=torch.Generator().manual_seed(0))
    save_png(tmp_path / "x.png", image)
    back = np.asarray(Image.open(tmp_path / "x.png"))
    assert np.array_equal(back, to_uint8(image))
    assert np.abs(back / 255.0 - image.permute(1, 2, 0).numpy()).max() <= 0.5 / 255 + 1e-6
    save_png(tmp_path / "grey.png", torch.zeros(7, 9))
    assert np.asarray(Image.open(tmp_path / "grey.png")).shape == (7, 9, 3)
    with pytest.raises(ValueError, match="image"):
        to_uint8(torch.zeros(2, 3, 4))
    with pytest.raises(TypeError, match="uint8"):
        to_uint8(np.zeros((3, 3), dtype=np.float32))


@pytest.mark.parametrize("shape", [(3, 5, 7), (1, 4, 6), (6, 9)])
def test_save_png_is_read_back_exactly_by_pillow(tmp_path, shape):
    image = torch.rand(*shape, generator=torch.Generator().manual_seed(0))
    save_png(tmp_path / "x.png", image)
    decoded = np.asarray(Image.open(tmp_path / "x.png").convert("RGB"))
    np.testing.assert_array_equal(decoded, to_uint8(image))


def test_save_png_writes_a_greyscale_uint8_array_as_one_channel(tmp_path):
    grey = np.arange(20, dtype=np.uint8).reshape(4, 5)
    save_png(tmp_path / "g.png", grey)
    png = Image.open(tmp_path / "g.png")
    assert png.mode == "L"
    np.testing.assert_array_equal(np.asarray(png), grey)
