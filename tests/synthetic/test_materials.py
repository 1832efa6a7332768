import pytest

from depthnormal.synthetic import Lighting, Material
from depthnormal.synthetic.materials import PATTERNS


def test_defaults_and_patterns():
    m = Material((0.5, 0.5, 0.5))
    assert (m.pattern, m.unlit, m.accent) == ("none", False, (0.0, 0.0, 0.0))
    assert PATTERNS == ("none", "stripes", "checks", "grid")
    for pattern in PATTERNS:
        assert Material((0.5, 0.5, 0.5), pattern=pattern).pattern == pattern
    light = Lighting()
    assert len(light.directions) == len(light.intensities)


def test_material_checks():
    with pytest.raises(ValueError, match="pattern"):
        Material((0.5, 0.5, 0.5), pattern="dots")
    with pytest.raises(ValueError, match="color"):
        Material((1.5, 0.5, 0.5))
    with pytest.raises(ValueError, match="duty"):
        Material((0.5, 0.5, 0.5), duty=1.0)
    with pytest.raises(ValueError, match="intensities"):
        Lighting(0.4, ((0.0, -1.0, 0.0),), (0.5, 0.5))
