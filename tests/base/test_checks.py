"""The argument checks (nature_game.base.checks): one meaning of integer, number, probability
and flag, the same in every module, and the one-line refusals' wording."""

from __future__ import annotations

import doctest
import json
import math
import re
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import scenarios
from agents import learner
from analysis.reports.browser import check_in_browser
from analysis.reports.document import Heading
from analysis.tournaments.run import SchedulerError, connect
from analysis.tournaments.spec import Tournament
from nature_game.base import checks
from nature_game.base.errors import ParameterError
from nature_game.game.rules import Rules
from nature_game.learning.primitives import rules_signature

INTEGER_TYPES = (np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64)
#: numpy's floats with the width of their values, for hypothesis.
FLOAT_TYPES = ((np.float16, 16), (np.float32, 32), (np.float64, 64))
#: Every check that returns a number, with a name.
NUMBER_CHECKS = (
    checks.integer,
    checks.positive_integer,
    checks.finite,
    checks.positive,
    checks.probability,
)
NOT_NUMBERS = st.one_of(
    st.none(),
    st.text(max_size=5),
    st.complex_numbers(),
    st.decimals(allow_nan=False),
    st.fractions(),
    st.lists(st.integers(), max_size=2),
)


def refusal(check, *args, **options) -> str:
    """The message of the ParameterError that ``check(*args, **options)`` raises."""
    with pytest.raises(ParameterError) as raised:
        check(*args, **options)
    return str(raised.value)


def test_the_module_examples_run():
    result = doctest.testmod(checks, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


# -- what each kind of value is ---------------------------------------------------------------


@given(st.booleans(), st.sampled_from([bool, np.bool_]))
def test_a_bool_is_never_an_integer_nor_a_number(value, kind):
    b = kind(value)
    assert not checks.is_integer(b) and not checks.is_number(b)
    assert not checks.is_finite(b) and not checks.is_positive(b) and not checks.is_probability(b)
    assert refusal(checks.integer, "horizon", b) == f"horizon must be an integer, not {b!r}"
    for check in NUMBER_CHECKS:
        refusal(check, "x", b)


@given(st.data())
def test_numpy_integers_are_integers(data):
    kind = data.draw(st.sampled_from(INTEGER_TYPES))
    info = np.iinfo(kind)
    value = data.draw(st.integers(int(info.min), int(info.max)))
    assert checks.is_integer(kind(value)) and checks.is_number(kind(value))
    got = checks.integer("n", kind(value))
    assert type(got) is int and got == value


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_a_float_is_never_an_integer_even_a_whole_one(value):
    assert not checks.is_integer(value) and checks.is_number(value)
    assert refusal(checks.integer, "n", value) == f"n must be an integer, not {value!r}"


@given(NOT_NUMBERS)
def test_what_is_not_a_real_number_is_refused(value):
    assert not checks.is_number(value) and not checks.is_integer(value)
    for check in NUMBER_CHECKS:
        assert refusal(check, "x", value).endswith(f", not {value!r}")


def test_decimals_and_fractions_are_not_numbers_here():
    """Only ints, floats and numpy's: a Decimal or a Fraction is refused, not converted."""
    assert not checks.is_number(Decimal("0.5")) and not checks.is_number(Fraction(1, 2))


@given(st.data())
def test_finite_refuses_nan_and_infinity(data):
    kind, width = data.draw(st.sampled_from(FLOAT_TYPES))
    value = kind(data.draw(st.floats(width=width, allow_nan=True, allow_infinity=True)))
    assert checks.is_finite(value) == math.isfinite(value)
    if math.isfinite(value):
        got = checks.finite("paved_reward", value)
        assert type(got) is float and got == value
    else:
        assert checks.is_number(value) and not checks.is_positive(value)
        message = refusal(checks.finite, "paved_reward", value)
        assert message == f"paved_reward must be a finite number, not {value!r}"
        refusal(checks.positive, "eta", value)


@given(st.integers(-(2**1000), 2**1000))
def test_an_integer_a_float_can_hold_is_finite(value):
    assert checks.is_finite(value) and checks.finite("r", value) == float(value)


@given(st.integers(min_value=2**1024), st.sampled_from([1, -1]))
def test_an_integer_past_the_largest_float_is_not_finite(value, sign):
    assert checks.is_number(sign * value) and not checks.is_finite(sign * value)
    assert refusal(checks.finite, "r", sign * value).startswith("r must be a finite number, not ")


@given(st.one_of(st.integers(), st.floats(allow_nan=True)))
def test_positive_means_above_zero_and_finite(value):
    if checks.is_finite(value) and value > 0:
        assert checks.positive("eta", value) == float(value)
    elif checks.is_finite(value):
        assert refusal(checks.positive, "eta", value) == f"eta must be positive, not {value}"
    else:
        refusal(checks.positive, "eta", value)


@given(st.one_of(st.integers(-3, 3), st.floats(allow_nan=True, allow_infinity=True)))
def test_a_probability_is_a_number_in_the_unit_interval(value):
    assert checks.is_probability(value) == (0 <= value <= 1)
    if 0 <= value <= 1:
        assert checks.probability("epsilon", value) == value
    else:
        message = refusal(checks.probability, "epsilon", value)
        assert message == f"epsilon must be in [0, 1], not {value!r}"


@given(st.one_of(st.integers(), st.floats(allow_nan=True), st.text(max_size=3), st.none()))
def test_a_flag_is_true_or_false_and_nothing_else(value):
    message = refusal(checks.flag, "terrain_control", value)
    assert message == f"terrain_control must be True or False, not {value!r}"


@pytest.mark.parametrize("value", [True, False, np.True_, np.False_])
def test_a_flag_comes_back_a_bool(value):
    got = checks.flag("terrain_control", value)
    assert type(got) is bool and got == value


# -- the wording of a refusal -----------------------------------------------------------------


@given(st.integers(-200, 200), st.integers(-50, 50), st.integers(0, 100))
def test_an_integer_out_of_range_is_told_the_range(value, low, width):
    high = low + width
    if low <= value <= high:
        assert checks.integer("k", value, low=low, high=high) == value
    else:
        message = refusal(checks.integer, "k", value, low=low, high=high)
        assert message == f"k must be in {low}..{high}, not {value}"
    if value < low:
        assert (
            refusal(checks.integer, "k", value, low=low) == f"k must be at least {low}, not {value}"
        )
    if value > high:
        assert (
            refusal(checks.integer, "k", value, high=high)
            == f"k must be at most {high}, not {value}"
        )


@given(st.one_of(st.integers(-5, 5), st.floats(allow_nan=True), st.booleans()))
def test_what_makes_one_message_for_every_refusal(value):
    if checks.is_integer(value) and value >= 1:
        assert checks.positive_integer("steps", value) == value
    else:
        message = refusal(checks.positive_integer, "steps", value)
        assert message == f"steps must be a positive integer, not {value!r}"


def test_an_out_of_range_numpy_integer_is_shown_as_a_number():
    """Without ``what`` the range is told with the value as written (``5``, not ``np.int64(5)``)."""
    assert refusal(checks.integer, "horizon", np.int64(0), low=1, high=100) == (
        "horizon must be in 1..100, not 0"
    )


def test_without_a_name_the_message_starts_at_must():
    assert refusal(checks.positive_integer, None, 0) == "must be a positive integer, not 0"
    assert refusal(checks.integer, None, "x", low=0) == "must be an integer, not 'x'"


# -- defects the checks mended ----------------------------------------------------------------


def test_a_reward_too_large_for_a_float_is_refused_in_one_line():
    """``paved_reward=10**400`` raised numpy's TypeError from ``np.isfinite``."""
    with pytest.raises(ParameterError, match=r"^paved_reward must be a finite number, not 1000"):
        Rules(scenarios.get("R1"), paved_reward=10**400)


def test_a_learning_rate_too_large_for_a_float_is_refused_in_one_line():
    """``eta=10**400`` raised an OverflowError from ``math.isfinite`` (as a LearnerError)."""
    with pytest.raises(ParameterError, match=r"^eta must be a finite number, not 1000"):
        learner("hedge", eta=10**400).reset(3)


def test_rules_given_numpy_values_can_be_written_with_a_library():
    """A numpy horizon was kept as it was (a library's JSON could not hold it: TypeError),
    and a numpy float reward or a numpy bool were refused."""
    rules = Rules(
        scenarios.get("R1"),
        horizon=np.int64(4),
        max_spawn=np.int32(1),
        unpaved_reward=np.float32(-1.0),
        terrain_control=np.False_,
    )
    signature = rules_signature(rules)
    assert json.loads(json.dumps(signature)) == signature
    assert (rules.horizon, rules.max_spawn, rules.unpaved_reward) == (4, 1, -1.0)
    assert type(rules.horizon) is int and type(rules.terrain_control) is bool


def test_numpy_integers_are_integers_wherever_one_is_asked():
    """A tournament, a learner's rounds and a heading refused numpy integers the engine took."""
    tournament = Tournament.from_dict(
        {
            "drivers": ["hedge"],
            "natures": ["uniform"],
            "scenarios": [{"kind": "payoffs", "source": "g.csv"}],
            "iterations": np.int64(10),
            "seeds": np.int32(2),
            "batch": np.uint8(4),
        }
    )
    assert (tournament.iterations, tournament.seeds, tournament.batch) == (10, 2, 4)
    assert all(type(v) is int for v in (tournament.iterations, tournament.seeds, tournament.batch))
    learner("mw", rounds=np.int64(5)).reset(3)
    assert Heading(np.int64(2), "Results").level == 2


def test_a_scheduler_timeout_of_true_is_refused():
    """``timeout=True`` passed ``isinstance(x, int | float)`` and reached Dask, which said
    ``Invalid time unit: True`` as if no scheduler answered."""
    with pytest.raises(SchedulerError, match=re.escape("timeout must be a positive number of")):
        connect("tcp://127.0.0.1:1", timeout=True)


@pytest.mark.parametrize("timeout", ["5", True, math.inf])
def test_a_browser_timeout_that_is_no_number_of_seconds_is_refused(tmp_path, timeout):
    """``timeout="5"`` raised a TypeError from ``timeout > 0``, ``inf`` an OverflowError, and
    ``True`` ran the browser for one second."""
    page = tmp_path / "page.html"
    page.write_text("<html></html>")
    with pytest.raises(ValueError, match=r"^timeout should be a positive number of seconds"):
        check_in_browser(page, timeout=timeout)
