"""Shared test settings and helpers.

Hypothesis runs a modest, fixed number of examples without deadlines, so the
suite stays well inside CI's time limit on a shared 2-core machine; set
``HYPOTHESIS_PROFILE=thorough`` for a longer search. ``.ci/mutation`` sets
``HYPOTHESIS_PROFILE=mutation``: ten examples, derandomized (the same ones for every mutant).
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("thorough", max_examples=500, deadline=None)
# .ci/mutation's: each mutant reruns the tests, so fewer examples, the same ones every time
settings.register_profile(
    "mutation",
    max_examples=10,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
