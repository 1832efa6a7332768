import math

import torch

from depthnormal.synthetic import Lighting, Material, MaterialTable
from depthnormal.synthetic.textures import albedo, shade

D = torch.float64


def sample(material, s, t, footprint=0.0, face=0):
    table = MaterialTable.from_materials([material])
    n = s.numel()
    uv = torch.stack([s.reshape(-1), t.reshape(-1)], dim=-1).to(D)
    return albedo(
        table,
        torch.zeros(n, dtype=torch.int64),
        torch.full((n,), face, dtype=torch.int64),
        uv,
        torch.full((n,), footprint, dtype=D),
    )


def grid(n=200, extent=4.0):
    x = torch.linspace(0, extent, n, dtype=D)
    return torch.meshgrid(x, x, indexing="ij")


def test_plain_material_is_its_color():
    s, t = grid(20)
    a = sample(Material((0.2, 0.4, 0.6), noise=0.0), s, t)
    assert torch.allclose(a, torch.tensor([0.2, 0.4, 0.6], dtype=D).expand_as(a))


def test_stripes_are_sharp_two_color_square_waves():
    m = Material(
        (0.1, 0.1, 0.1), accent=(0.9, 0.8, 0.7), pattern="stripes", frequency=(1.0, 0.0), duty=0.25, noise=0.0
    )
    s = torch.tensor([0.05, 0.2, 0.3, 0.9, 1.1, 1.6], dtype=D)
    a = sample(m, s, torch.zeros_like(s))
    accent = torch.tensor([0.9, 0.8, 0.7], dtype=D)
    base = torch.tensor([0.1, 0.1, 0.1], dtype=D)
    inside = torch.tensor([True, True, False, False, True, False])
    assert torch.allclose(a[inside], accent.expand(int(inside.sum()), 3))
    assert torch.allclose(a[~inside], base.expand(int((~inside).sum()), 3))


def test_checks_xor_and_grid_and():
    kwargs = {"frequency": (1.0, 0.0), "frequency_2": (0.0, 1.0), "duty": 0.5, "duty_2": 0.5, "noise": 0.0}
    checks = Material((0.0, 0.0, 0.0), accent=(1.0, 1.0, 1.0), pattern="checks", **kwargs)
    windows = Material((0.0, 0.0, 0.0), accent=(1.0, 1.0, 1.0), pattern="grid", **kwargs)
    s = torch.tensor([0.25, 0.75, 0.25, 0.75], dtype=D)
    t = torch.tensor([0.25, 0.25, 0.75, 0.75], dtype=D)
    assert sample(checks, s, t)[:, 0].tolist() == [0.0, 1.0, 1.0, 0.0]
    assert sample(windows, s, t)[:, 0].tolist() == [1.0, 0.0, 0.0, 0.0]


def test_noise_varies_deterministically_per_face_and_stays_in_range():
    m = Material((0.5, 0.5, 0.5), noise=0.4, noise_frequency=2.0, seed=3)
    s, t = grid()
    a0, a0_again, a1 = sample(m, s, t), sample(m, s, t), sample(m, s, t, face=1)
    assert torch.equal(a0, a0_again)
    assert a0.std().item() > 0.05
    assert (a0 - a1).abs().mean().item() > 0.03  # another face reads other noise
    assert a0.min().item() >= 0.0
    assert a0.max().item() <= 1.0
    # Value noise is continuous: neighboring samples 2 cm apart differ little.
    step = 4.0 / 199
    diff = (a0.view(200, 200, 3)[1:] - a0.view(200, 200, 3)[:-1]).abs().max().item()
    assert diff < 0.4 * 2 * 2.0 * 7.3 * step * 1.5 + 1e-9


def test_footprint_filtering_fades_fine_detail_to_its_mean():
    stripes = Material(
        (0.0, 0.0, 0.0), accent=(1.0, 1.0, 1.0), pattern="stripes", frequency=(20.0, 0.0), duty=0.3, noise=0.0
    )
    s = torch.linspace(0.0005, 0.9995, 1000, dtype=D)  # no sample on an edge (multiples of 0.05, + 0.015)
    sharp = sample(stripes, s, torch.zeros_like(s), footprint=0.0)[:, 0]
    assert set(sharp.unique().tolist()) == {0.0, 1.0}
    blurred = sample(stripes, s, torch.zeros_like(s), footprint=1.0)[:, 0]  # 20 periods per footprint
    assert torch.allclose(blurred, torch.full_like(blurred, 0.3))
    noisy = Material((0.5, 0.5, 0.5), noise=0.5, noise_frequency=5.0)
    x, y = grid()
    assert sample(noisy, x, y, footprint=10.0).std().item() < 1e-6


def test_shade_is_lambertian_with_ambient_and_unlit():
    light = Lighting(ambient=0.3, directions=((0.0, -1.0, 0.0), (1.0, 0.0, 0.0)), intensities=(0.5, 0.2))
    a = torch.full((4, 3), 0.8, dtype=D)
    n = torch.tensor(
        [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [math.sqrt(0.5), -math.sqrt(0.5), 0.0], [0.0, 0.0, -1.0]], dtype=D
    )
    out = shade(a, n, light, unlit=torch.tensor([False, False, False, True]))
    expected = 0.8 * torch.tensor([0.3 + 0.5, 0.3, 0.3 + (0.5 + 0.2) * math.sqrt(0.5), 1.0], dtype=D)
    assert torch.allclose(out[:, 0], expected)
    bright = shade(torch.ones(1, 3, dtype=D), n[:1], Lighting(1.0, ((0.0, -1.0, 0.0),), (1.0,)))
    assert bright.max().item() == 1.0  # clamped


def test_material_table_packs_one_column_per_material():
    materials = [
        Material((0.1, 0.2, 0.3), seed=1),
        Material((0.5, 0.5, 0.5), pattern="grid", unlit=True, seed=2),
    ]
    table = MaterialTable.from_materials(materials)
    assert table.params.shape[1] == 2
    assert table.pattern.tolist() == [0, 3]
    assert table.unlit.tolist() == [False, True]
    assert table.offsets.shape == (2, 8, 3, 2)
    assert bool(((table.offsets >= 0) & (table.offsets < 256)).all())
    assert not torch.equal(table.offsets[0], table.offsets[1])  # other seeds, other lattice offsets
    again = MaterialTable.from_materials(materials)
    assert torch.equal(again.offsets, table.offsets)
    assert table.to(torch.float32).params.dtype == torch.float32
