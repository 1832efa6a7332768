import os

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
