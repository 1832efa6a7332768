"""keep_freed_memory: a step's freed memory is reused instead of page-faulted in again."""

from __future__ import annotations

import platform
import subprocess
import sys

import pytest

from depthnormal.sfm.allocator import keep_freed_memory

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"

# Forward and backward of the quick recipe's stage-1 step (random weights and images);
# the faults of the steps after the first two are counted.
_STEPS = """
import resource, sys, torch
from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import QUICK, build_models, training_step
from depthnormal.sfm.allocator import keep_freed_memory
if sys.argv[1] == "keep":
    assert keep_freed_memory()
disp_net, pose_net = build_models(QUICK)
objective = DepthNormalLoss(QUICK.stage_objective(1))
torch.manual_seed(0)
K = torch.tensor([[100.0, 0.0, 104.0], [0.0, 100.0, 32.0], [0.0, 0.0, 1.0]])
images = torch.rand(4, 3, 3, 64, 208)
batch = {"target": images[:, 0], "sources": images[:, 1:], "intrinsics": K.expand(4, 3, 3)}
def step():
    total, _, _ = training_step(disp_net, pose_net, objective, batch, normalize_depth=True)
    total.backward()
step()
step()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(2):
    step()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 2)
"""


def _faults_per_step(setting: str) -> float:
    out = subprocess.run([sys.executable, "-c", _STEPS, setting], check=True, capture_output=True, text=True)
    return float(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not GLIBC, reason="glibc's allocator only")
def test_a_training_step_reuses_the_memory_of_the_step_before():
    # Either setting alone faults more than glibc's default does; both together almost never.
    default, kept = _faults_per_step("default"), _faults_per_step("keep")
    assert default > 1000  # the step does fault its memory in by default
    assert kept < 0.2 * default


@pytest.mark.skipif(not GLIBC, reason="glibc's allocator only")
def test_the_command_line_keeps_freed_memory(monkeypatch):
    from depthnormal.sfm import allocator, cli

    calls = []
    monkeypatch.setattr(allocator, "keep_freed_memory", lambda: calls.append(True) or True)
    with pytest.raises(SystemExit):
        cli.main(["--version"])
    assert calls == [True]


@pytest.mark.parametrize("size", [0, -1, 33 * 1024 * 1024, 1.5, True])
def test_a_block_size_out_of_range_is_refused(size):
    with pytest.raises(ValueError, match="max_block_bytes"):
        keep_freed_memory(max_block_bytes=size)


def test_elsewhere_nothing_changes(monkeypatch):
    monkeypatch.setattr(platform, "libc_ver", lambda: ("", ""))
    assert keep_freed_memory() is False
