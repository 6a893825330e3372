"""FastDiscrete answers exactly as gymnasium's Discrete does, faster."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given
from hypothesis import strategies as st

from nature_game.envs.spaces import FastDiscrete

VALUES = st.one_of(
    st.integers(-5, 25),
    st.integers(-5, 25).map(np.int64),
    st.integers(-5, 25).map(np.int32),
    st.integers(-5, 25).map(np.int16),
    st.booleans(),
    st.floats(-5, 25),
    st.integers(0, 20).map(lambda v: np.array(v)),
    st.integers(0, 20).map(lambda v: np.array([v])),
    st.just("3"),
    st.just(None),
)


@given(st.integers(1, 20), st.integers(-3, 3), VALUES)
def test_property_contains_agrees_with_gymnasium(n, start, value):
    assert FastDiscrete(n, start=start).contains(value) == spaces.Discrete(n, start=start).contains(
        value
    )
    assert type(FastDiscrete(n, start=start).contains(value)) is bool


def test_equal_to_discrete():
    assert FastDiscrete(16) == spaces.Discrete(16)
    assert FastDiscrete(3, start=1) != spaces.Discrete(3)


@given(st.lists(st.booleans(), min_size=1, max_size=20), st.integers(0, 2**32 - 1))
def test_property_masked_samples_are_allowed_actions(mask, seed):
    space = FastDiscrete(len(mask), seed=seed)
    mask = np.array(mask, dtype=np.int8)
    for _ in range(20):
        action = space.sample(mask)
        assert isinstance(action, np.integer)
        if mask.any():
            assert mask[action] == 1
        else:
            assert action == space.start


def test_masked_samples_are_uniform():
    space = FastDiscrete(16, seed=0)
    mask = np.zeros(16, dtype=np.int8)
    mask[[1, 4, 9, 15]] = 1
    counts = np.bincount([space.sample(mask) for _ in range(8000)], minlength=16)
    assert counts[mask == 0].sum() == 0
    assert np.all(np.abs(counts[mask == 1] - 2000) < 5 * np.sqrt(8000 * 0.25 * 0.75))


def test_seeded_spaces_repeat():
    a, b = FastDiscrete(16, seed=3), FastDiscrete(16, seed=3)
    mask = np.ones(16, dtype=np.int8)
    assert [a.sample(mask) for _ in range(50)] == [b.sample(mask) for _ in range(50)]


@pytest.mark.parametrize(
    "mask",
    [
        np.ones(16, dtype=np.int64),
        np.ones(15, dtype=np.int8),
        np.full(16, 2, dtype=np.int8),
        [1] * 16,
    ],
)
def test_bad_masks_are_refused_as_gymnasium_refuses_them(mask):
    with pytest.raises(AssertionError):
        spaces.Discrete(16).sample(mask)
    with pytest.raises(AssertionError):
        FastDiscrete(16).sample(mask)
