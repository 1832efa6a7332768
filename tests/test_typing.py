"""Typed callers: a user script exercising the public API passes ``mypy --strict``."""

import pathlib
import subprocess
import sys

import pytest

SCRIPT = pathlib.Path(__file__).parent / "typing" / "user_script.py"


def test_a_user_script_passes_mypy_strict():
    pytest.importorskip("mypy")
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "--no-error-summary", str(SCRIPT)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_user_script_runs():
    # What mypy accepts must also run: the script is executed, not only type-checked.
    subprocess.run([sys.executable, str(SCRIPT)], check=True, capture_output=True)
