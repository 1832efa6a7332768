import os

import pytest
import torch
from hypothesis import HealthCheck, settings

# Two cores here; keep torch from oversubscribing them when pytest-xdist is absent.
torch.set_num_threads(int(os.environ.get("DEPTHNORMAL_TEST_THREADS", "2")))

settings.register_profile(
    "default",
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
    derandomize=True,
)
settings.register_profile("thorough", max_examples=600, deadline=None, derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

# The device sweep: every public op on the CPU, and on CUDA when a GPU is present
# (`pytest -m cuda` runs only the CUDA cases).
DEVICES = [pytest.param("cpu", id="cpu")]
if torch.cuda.is_available():
    DEVICES.append(pytest.param("cuda", id="cuda", marks=pytest.mark.cuda))


@pytest.fixture(params=DEVICES)
def device(request) -> torch.device:
    """Each device the suite can run on: ``cpu`` always, ``cuda`` where present."""
    return torch.device(request.param)
