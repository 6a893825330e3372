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


def _shares_a_module_fixture(item: pytest.Item) -> bool:
    """Whether ``item`` uses a module- or session-scoped fixture defined in its own module."""
    module = item.nodeid.split("::")[0]
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(
        definitions[-1].scope in ("module", "session") and definitions[-1].baseid == module
        for definitions in info.name2fixturedefs.values()
        if definitions
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The tests that share a module's fixture run in one worker process (``--dist loadgroup``).

    A module-scoped fixture is built once per worker that runs a test using it; pytest-xdist's
    default distribution spreads a module's tests over both workers, so a fixture that runs a
    tournament and writes its report (two minutes on a loaded 2-core machine) was built
    twice. Tests that use no such fixture are spread freely.
    """
    for item in items:
        if _shares_a_module_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split("::")[0]))
