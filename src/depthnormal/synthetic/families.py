r"""The scene families, drawn from a seed: :func:`make_scene`.

* ``street`` -- a KITTI-like drive (:mod:`depthnormal.synthetic.street`);
* ``room`` -- a closed Manhattan room seen by a hand-held camera
  (:mod:`depthnormal.synthetic.room`).

Both are closed, so every pixel of every view sees a surface at finite depth, and both
draw every random number from streams seeded by the scene seed
(:mod:`depthnormal.synthetic.draws`).
"""

from __future__ import annotations

from depthnormal.synthetic.room import _room
from depthnormal.synthetic.scene import FAMILIES, Scene
from depthnormal.synthetic.street import _street


def make_scene(family: str, seed: int, frames: int = 1) -> Scene:
    """Draw the scene and camera trajectory of ``family`` from ``seed``.

    Args:
        family: ``"street"`` or ``"room"``.
        seed: a non-negative integer; equal seeds give identical scenes.
        frames: how many frames will be rendered; a street layout is extended beyond
            its minimum length (about 100 frames) to cover them. Shorter sequences of
            one seed share the layout, so their frames agree.

    Returns:
        The scene in float64 on the CPU (see :meth:`Scene.to`).

    Raises:
        ValueError: on an unknown family, a negative seed or ``frames < 1``.
        TypeError: if ``seed`` or ``frames`` is not an int.

    Example:
        >>> from depthnormal.synthetic import make_scene
        >>> scene = make_scene("street", 3)
        >>> scene.family, len(scene.primitives) > 50, scene.names[0]
        ('street', True, 'ground')
    """
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {list(FAMILIES)}, got {family!r}")
    for name, value, lo in (("seed", seed, 0), ("frames", frames, 1)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"{name} must be an int, got {type(value).__name__}")
        if value < lo:
            raise ValueError(f"{name} must be >= {lo}, got {value}")
    return _street(seed, frames) if family == "street" else _room(seed)
