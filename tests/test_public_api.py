"""The public surface: one list of names per subpackage, each documented with an example."""

import importlib
import inspect
import pathlib
import re
import subprocess
import sys

import pytest

import depthnormal

ROOT = pathlib.Path(__file__).resolve().parents[1]
API_PAGES = "\n".join(p.read_text() for p in (ROOT / "docs" / "api").glob("*.rst"))

# Each public namespace and the prefix under which the API pages document it.
NAMESPACES = {
    "depthnormal": "depthnormal",
    "depthnormal.losses": "depthnormal.losses",
    "depthnormal.metrics": "depthnormal.metrics",
    "depthnormal.viz": "depthnormal.viz",
    "depthnormal.samples": "depthnormal.samples",
    "depthnormal.formats.kitti": "depthnormal.formats.kitti",
    "depthnormal.synthetic": "depthnormal.synthetic",
    "depthnormal.synthetic.export": "depthnormal.synthetic.export",
    "depthnormal.sfm": "depthnormal.sfm",
    "depthnormal.sfm.data": "depthnormal.sfm.data",
}


def public_objects():
    for namespace in NAMESPACES:
        module = importlib.import_module(namespace)
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                yield namespace, name, obj


PUBLIC = sorted({(ns, name): obj for ns, name, obj in public_objects()}.items())


def test_import_depthnormal_makes_the_library_available_and_nothing_else():
    code = (
        "import sys, depthnormal; "
        "assert depthnormal.losses.DepthNormalLoss and depthnormal.metrics.depth_metrics; "
        "assert depthnormal.viz.save_png and depthnormal.depth_to_normal; "
        "print(sorted({m.split('.')[1] for m in sys.modules if m.startswith('depthnormal.')}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    loaded = set(eval(out))
    assert {"geometry", "losses", "metrics", "viz", "inpaint"} <= loaded
    assert not loaded & {"synthetic", "sfm", "formats", "samples"}


def test_the_top_level_list_is_derived_from_the_subpackage_lists():
    from depthnormal import geometry, inpaint

    assert set(geometry.__all__) | set(inpaint.__all__) <= set(depthnormal.__all__)
    for name in depthnormal.__all__:
        assert hasattr(depthnormal, name), name
    assert len(depthnormal.__all__) == len(set(depthnormal.__all__))


@pytest.mark.parametrize("namespace", sorted(NAMESPACES))
def test_every_listed_name_exists_once(namespace):
    module = importlib.import_module(namespace)
    assert len(module.__all__) == len(set(module.__all__))
    missing = [name for name in module.__all__ if not hasattr(module, name)]
    assert not missing


@pytest.mark.parametrize(("key", "obj"), PUBLIC, ids=[f"{ns}.{n}" for (ns, n), _ in PUBLIC])
def test_every_public_object_has_a_runnable_example(key, obj):
    doc = inspect.getdoc(obj) or ""
    assert ">>> " in doc, f"{key[0]}.{key[1]} has no example in its docstring"


def documented_in_api_pages(namespace: str, name: str) -> bool:
    """An ``.. auto*:: namespace.name`` entry, or ``.. automodule:: namespace`` with all members."""
    path = re.escape(f"{NAMESPACES[namespace]}.{name}")
    if re.search(rf"^\.\. (auto\w+|py:\w+):: {path}\s*$", API_PAGES, re.M):
        return True
    whole = rf"^\.\. automodule:: {re.escape(namespace)}\s*\n(   :[\w-]+:.*\n)*   :members:\s*$"
    return re.search(whole, API_PAGES, re.M) is not None


@pytest.mark.parametrize(("key", "obj"), PUBLIC, ids=[f"{ns}.{n}" for (ns, n), _ in PUBLIC])
def test_every_public_object_is_in_the_api_pages_at_its_import_path(key, obj):
    assert documented_in_api_pages(*key), f"{key[0]}.{key[1]} is not in docs/api/*.rst at its import path"
