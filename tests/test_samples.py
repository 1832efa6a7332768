import numpy as np
import pytest
import torch

from depthnormal.inpaint import fill_invalid_depth
from depthnormal.samples import middlebury_motorcycle


def test_motorcycle_depth_follows_the_stereo_formula():
    import skimage.data

    _, _, disparity = skimage.data.stereo_motorcycle()
    full = middlebury_motorcycle(step=1)
    sample = middlebury_motorcycle(step=2)
    v, u = 100, 150
    d = disparity[v, u]
    assert np.isfinite(d)
    assert full.depth[0, 0, v, u].item() == pytest.approx(994.978 * 0.193001 / (d + 31.086))
    assert bool(full.valid[0, 0, v, u])
    # Downsampled: the mean disparity of each fully measured 2x2 block.
    block = disparity[2 * v : 2 * v + 2, 2 * u : 2 * u + 2]
    assert np.isfinite(block).all()
    assert sample.depth[0, 0, v, u].item() == pytest.approx(994.978 * 0.193001 / (block.mean() + 31.086))
    assert bool(sample.valid[0, 0, v, u])
    assert bool((sample.depth > 0).all())
    assert bool(torch.isfinite(sample.depth).all())
    assert sample.image.shape == (1, 3, 250, 370)
    assert float(sample.image.min()) >= 0.0
    assert float(sample.image.max()) <= 1.0
    # The library's one rescaling rule: f / s and (c + 0.5) / s - 0.5.
    assert sample.intrinsics[0, 0].item() == pytest.approx(994.978 / 2)
    assert sample.intrinsics[0, 2].item() == pytest.approx((311.193 + 0.5) / 2 - 0.5)
    assert sample.image[0, :, v, u].tolist() == pytest.approx(
        full.image[0, :, 2 * v : 2 * v + 2, 2 * u : 2 * u + 2].mean((1, 2)).tolist()
    )
    # About 7% of the pixels have no measurement.
    assert 0.85 < float(sample.valid.double().mean()) < 0.97


def test_fill_keeps_measured_pixels_and_fills_the_rest():
    g = torch.Generator().manual_seed(0)
    depth = torch.rand(2, 1, 9, 9, generator=g) + 1
    valid = torch.rand(2, 1, 9, 9, generator=g) > 0.6
    filled = fill_invalid_depth(depth, valid)
    assert torch.equal(filled[valid], depth[valid])
    assert bool((filled >= depth[valid].min()).all())
    assert bool((filled <= depth[valid].max()).all())


def test_fill_rejects_an_image_without_measurements():
    with pytest.raises(ValueError, match="valid"):
        fill_invalid_depth(torch.ones(1, 1, 3, 3), torch.zeros(1, 1, 3, 3, dtype=torch.bool))
