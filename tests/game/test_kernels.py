"""The compiled kernels against plain statements of what they compute.

The learners' kernels against the numpy formulas they replace, equal bit for bit; the game's
step on its named groups, against a step worked out by hand.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.special import softmax as scipy_softmax
from support import z_bound

from agents.kernels import (
    _pairwise_sum,
    add_advantages,
    add_importance_weighted,
    choose,
    exp_weights,
    positive_part,
    row_max,
    share_maxima,
    softmax,
)
from nature_game.game import kernels as game

# rows up to 300 long: numpy's pairwise summation changes form at 8 and at 128
SHAPES = st.tuples(st.integers(1, 4), st.sampled_from([1, 2, 5, 7, 8, 9, 16, 31, 128, 129, 300]))
FINITE = st.floats(-1e3, 1e3, allow_nan=False)


def masks(shape: tuple[int, int]) -> st.SearchStrategy:
    """Each copy has its first ``n_c >= 1`` strategies (as :class:`agents.base.Batch` lays out)."""
    k, n = shape
    return st.lists(st.integers(1, n), min_size=k, max_size=k).map(
        lambda sizes: np.arange(n)[None, :] < np.array(sizes)[:, None]
    )


def numpy_softmax(logits: np.ndarray) -> np.ndarray:
    """The numpy softmax the kernels replaced (agents/learners.py before numba)."""
    out = np.subtract(logits, np.maximum.reduce(logits, axis=1, keepdims=True))
    np.exp(out, out=out)
    return np.divide(out, np.add.reduce(out, axis=1, keepdims=True), out=out)


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.integers(1, 700), elements=st.floats(-1e6, 1e6)))
def test_the_pairwise_sum_is_numpys_to_the_last_bit(values):
    rows = np.stack([values, values[::-1]])
    for r in range(2):
        assert _pairwise_sum(rows, r, 0, len(values)) == np.add.reduce(rows[r])


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_exp_weights_is_hedges_numpy_softmax_to_the_last_bit(data):
    shape = data.draw(SHAPES)
    valid = data.draw(masks(shape))
    values = np.where(valid, data.draw(arrays(np.float64, shape, elements=FINITE)), -np.inf)
    extra = np.where(valid, data.draw(arrays(np.float64, shape, elements=FINITE)), 0.0)
    scale = data.draw(arrays(np.float64, shape[0], elements=st.floats(1e-3, 10)))
    multiplier = data.draw(st.floats(1e-3, 1.0))
    out = np.full(shape, np.nan)
    assert exp_weights(values, extra, scale, multiplier, out) is out
    logits = np.add(values, extra) * (scale[:, None] * multiplier)
    np.testing.assert_array_equal(out, numpy_softmax(logits))
    # and the softmax it is (an independent oracle): zero where masked, rows summing to 1
    np.testing.assert_allclose(out, scipy_softmax(logits, axis=1), rtol=1e-12, atol=1e-300)
    assert (out[~valid] == 0).all()


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_softmax_matches_numpy_in_place_and_into_a_strided_view(data):
    shape = data.draw(SHAPES)
    logits = data.draw(arrays(np.float64, shape, elements=FINITE))
    expected = numpy_softmax(logits)
    everyone = np.full((shape[0] + 1, shape[1] + 2), 7.0)
    view = everyone[1:, : shape[1]]  # a batch's columns in everyone's strategies
    softmax(logits, view)
    np.testing.assert_array_equal(view, expected)
    assert (everyone[0] == 7).all() and (everyone[:, shape[1] :] == 7).all()
    softmax(logits, logits)
    np.testing.assert_array_equal(logits, expected)


def test_softmax_does_not_overflow_on_large_logits():
    out = softmax(np.array([[1e6, 1e6 - 1.0, -np.inf]]), np.empty((1, 3)))
    e = np.exp(-1.0)
    np.testing.assert_allclose(out, [[1 / (1 + e), e / (1 + e), 0.0]])


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_positive_part_is_regret_matchings_numpy_policy_to_the_last_bit(data):
    shape = data.draw(SHAPES)
    valid = data.draw(masks(shape))
    regrets = np.where(valid, data.draw(arrays(np.float64, shape, elements=FINITE)), 0.0)
    out = positive_part(regrets, valid, np.full(shape, np.nan))
    positive = np.maximum(regrets, 0.0)
    total = np.add.reduce(positive, axis=1, keepdims=True)
    uniform = valid / valid.sum(axis=1, keepdims=True)
    expected = np.where(total > 0, positive / np.where(total > 0, total, 1.0), uniform)
    np.testing.assert_array_equal(out, expected)


def test_positive_part_with_no_positive_regret_is_uniform_on_the_copys_strategies():
    valid = np.array([[True, True, False], [True, True, True]])
    out = positive_part(np.array([[-1.0, 0.0, 0.0], [0.0, 2.0, 6.0]]), valid, np.empty((2, 3)))
    np.testing.assert_array_equal(out, [[0.5, 0.5, 0.0], [0.0, 0.25, 0.75]])


@settings(max_examples=60, deadline=None)
@given(data=st.data(), floor=st.booleans())
def test_add_advantages_is_regret_matchings_numpy_update_to_the_last_bit(data, floor):
    shape = data.draw(SHAPES)
    regrets = data.draw(arrays(np.float64, shape, elements=FINITE))
    gains = data.draw(arrays(np.float64, shape, elements=st.floats(0, 1)))
    played = data.draw(arrays(np.float64, shape, elements=st.floats(0, 1)))
    means = np.vecdot(gains, played)
    expected = regrets + (gains - means[:, None])
    if floor:  # regret matching+
        expected = np.maximum(expected, 0.0)
    add_advantages(regrets, gains, means, floor)
    np.testing.assert_array_equal(regrets, expected)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_share_maxima_is_fictitious_plays_numpy_policy_to_the_last_bit(data):
    shape = data.draw(SHAPES)
    valid = data.draw(masks(shape))
    # few distinct values, so that ties (and near-ties within 1e-12) are common
    levels = st.sampled_from([0.0, 1.0, 1.0 - 1e-13, 1.0 - 1e-11, 2.5])
    values = np.where(valid, data.draw(arrays(np.float64, shape, elements=levels)), -np.inf)
    best = values >= values.max(axis=1, keepdims=True) - 1e-12
    out = share_maxima(values, np.full(shape, np.nan))
    np.testing.assert_array_equal(out, best / best.sum(axis=1, keepdims=True))


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_choose_is_the_numpy_cumulative_sum_rule_to_the_last_bit(data):
    shape = data.draw(SHAPES)
    weights = data.draw(arrays(np.float64, shape, elements=st.floats(0, 1)))
    weights[:, 0] += 1e-3
    strategies = weights / weights.sum(axis=1, keepdims=True)
    u = data.draw(arrays(np.float64, shape[0], elements=st.floats(0, 1, exclude_max=True)))
    expected = np.minimum((np.cumsum(strategies, axis=1) <= u[:, None]).sum(axis=1), shape[1] - 1)
    np.testing.assert_array_equal(choose(strategies, u), expected)


def test_choose_draws_with_the_strategys_probabilities():
    u = np.random.default_rng(0).random(100_000)
    picks = choose(np.tile([0.2, 0.5, 0.3], (len(u), 1)), u)
    p = np.array([0.2, 0.5, 0.3])
    # each share within z_bound(3) of its binomial standard error (0.0013 to 0.0016)
    atol = z_bound(3) * np.sqrt(p * (1 - p) / len(u))
    assert np.all(np.abs(np.bincount(picks) / len(u) - p) <= atol)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_add_importance_weighted_is_exp3s_numpy_update_to_the_last_bit(data):
    k, n = data.draw(SHAPES)
    log_w = data.draw(arrays(np.float64, (k, n), elements=FINITE))
    played = data.draw(arrays(np.float64, (k, n), elements=st.floats(1e-3, 1)))
    actions = np.array(data.draw(st.lists(st.integers(0, n - 1), min_size=k, max_size=k)))
    gains = data.draw(arrays(np.float64, k, elements=st.floats(0, 1)))
    sizes = np.full(k, float(n))
    gamma = data.draw(st.floats(1e-3, 1))
    expected = log_w.copy()
    copies = np.arange(k)
    expected[copies, actions] += gamma * gains / (sizes * played[copies, actions])
    add_importance_weighted(log_w, actions, gains, sizes, played, gamma)
    np.testing.assert_array_equal(log_w, expected)


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_row_max_is_the_masked_numpy_maximum_to_the_last_bit(data):
    shape = data.draw(SHAPES)
    values = data.draw(arrays(np.float64, shape, elements=FINITE))
    valid = data.draw(arrays(np.bool_, shape))
    expected = np.where(valid, values, -np.inf).max(axis=1)
    np.testing.assert_array_equal(row_max(values, valid), expected)


# -- the game's step --------------------------------------------------------------------


def three_lane_step():
    """Two games on a 5 x 3 road (lane 2 unpaved), horizon 2: the step's groups, by hand."""
    ints = functools.partial(np.array, dtype=np.int64)
    navigability = np.ones((1, 5, 3))
    navigability[:, :, 2] = 0.0
    groups = {
        "state": game.State(
            row=ints([0, 4]), lane=ints([0, 2]), distance=ints([[3, 1, 3], [2, 3, 3]])
        ),
        "actions": game.Actions(driver=ints([2, 0]), spawn=ints([0b100, 0])),
        "tables": game.Tables(
            next_lane=ints([0, 0, 1, 0, 1, 2, 1, 2, 2]),  # lane * 3 + action
            next_row=ints([1, 2, 3, 4, 0]),
            closer=ints([-1, 3, 1, 3]),  # a car at 1 leaves; 3 is none
            horizon=2,
            threshold=0.5,
            paved_reward=0.0,
            unpaved_reward=-1.0,
            collision_reward=-10.0,
        ),
        "terrain": game.Terrain(
            navigability=navigability, table=np.zeros((0, 0, 1, 3)), choice=ints([])
        ),
    }
    out = game.Outcome(
        row=ints([0, 0]),
        lane=ints([0, 0]),
        distance=ints([[0] * 3] * 2),
        paved=np.zeros(2, dtype=bool),
        collision=np.zeros(2, dtype=bool),
        reward=np.zeros(2),
    )
    return groups, out


def test_the_step_kernel_plays_the_rules_on_named_groups():
    groups, out = three_lane_step()
    game.step(**groups, out=out)
    # game 0 moves right into lane 1, where the car at distance 1 reaches it; a car
    # comes in lane 2. Game 1 moves left into lane 1 at row 0; its car comes closer.
    assert out.row.tolist() == [1, 0] and out.lane.tolist() == [1, 1]
    assert out.distance.tolist() == [[3, 3, 2], [1, 3, 3]]
    assert out.collision.tolist() == [True, False] and out.paved.tolist() == [True, True]
    assert out.reward.tolist() == [-10.0, 0.0]


def test_the_step_kernel_writes_natures_region_where_a_game_enters_it_past_row_0():
    """Terrain control on a 6 x 2 road of two regions of 3 rows: regions not square.

    Game 0 enters region 1 at row 3 under choice 1, game 1 enters region 0 again at row 0
    (the road wraps) under choice 0, game 2 moves within region 1 (row 3 to 4). A region's
    length is the table's third axis (3 rows), not its fourth (2 lanes), and a game enters
    a region where its new row is a multiple of it (`new_row % length == 0`), not only at 0.
    """
    ints = functools.partial(np.array, dtype=np.int64)
    regions = np.arange(24, dtype=np.float64).reshape(2, 2, 3, 2) / 24  # every cell its own
    navigability = np.full((3, 6, 2), -1.0)  # each game's terrain, unwritten
    groups = {
        "state": game.State(
            row=ints([2, 5, 3]), lane=ints([0, 1, 0]), distance=ints([[3] * 2] * 3)
        ),
        "actions": game.Actions(driver=ints([1, 1, 1]), spawn=ints([0, 0, 0])),  # stay
        "tables": game.Tables(
            next_lane=ints([0, 0, 1, 0, 1, 1]),
            next_row=ints([1, 2, 3, 4, 5, 0]),
            closer=ints([-1, 3, 1, 3]),  # 3 is no car
            horizon=2,
            threshold=0.5,
            paved_reward=0.0,
            unpaved_reward=-1.0,
            collision_reward=-10.0,
        ),
        "terrain": game.Terrain(navigability=navigability, table=regions, choice=ints([1, 0, 1])),
    }
    out = game.Outcome(
        row=ints([0] * 3),
        lane=ints([0] * 3),
        distance=ints([[0] * 2] * 3),
        paved=np.zeros(3, dtype=bool),
        collision=np.zeros(3, dtype=bool),
        reward=np.zeros(3),
    )
    game.step(**groups, out=out)
    expected = np.full((3, 6, 2), -1.0)
    expected[0, 3:6] = regions[1, 1]  # all three rows of region 1, choice 1
    expected[1, 0:3] = regions[0, 0]
    np.testing.assert_array_equal(navigability, expected)
    assert out.row.tolist() == [3, 0, 4] and out.lane.tolist() == [0, 1, 0]
    # game 0's cell (row 3, lane 0) is 18/24, paved; game 1's (row 0, lane 1) 1/24, and game
    # 2's, never written, -1: unpaved
    assert out.paved.tolist() == [True, False, False]
    assert out.reward.tolist() == [0.0, -1.0, -1.0]
    assert not out.collision.any() and (out.distance == 3).all()


def test_the_step_kernel_refuses_a_group_in_another_groups_place():
    """The kernel of 41 positional arguments took ``row`` for ``out_row`` without a word."""
    groups, out = three_lane_step()
    state = groups.pop("state")
    with pytest.raises(TypeError):
        game.step(state=out, out=state, **groups)
    with pytest.raises(TypeError):  # a strided array where the kernel reads contiguous ones
        game.step(state=state._replace(lane=np.arange(4)[::2]), out=out, **groups)


@pytest.mark.parametrize(
    ("bad_row", "status"),
    [
        (None, 0),  # every row a distribution, greedy rows (zeros) among them
        ([0.5, 0.6, -0.1], 1),  # sums to 1, one probability negative
        ([np.nan, 0.5, 0.5], 1),
        ([np.inf, 0.0, 0.0], 1),
        ([0.5, 0.5, 0.1], 2),  # no probability wrong, the sum 1.1
        ([0.5, 0.5, 2e-9], 2),  # the sum past the tolerance of 1e-9
        ([0.5, 0.5, 5e-10], 0),  # within it
    ],
)
def test_check_table_reads_every_row_of_a_table(bad_row, status):
    """Five rows, the last one the row tested: a table longer than its three actions."""
    table = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.2, 0.3, 0.5]] * 2)
    table = np.ascontiguousarray(table[:5])
    if bad_row is not None:
        table[4] = bad_row
    assert game.check_table(table, 1e-9) == status


def test_check_table_takes_a_sum_off_by_the_tolerance_itself():
    """Dyadic numbers, so every sum is exact: ``1 + 2^-20`` is within a tolerance of ``2^-20``."""
    table = np.array([[0.5, 0.25, 0.25 + 2.0**-20], [0.5, 0.25, 0.25 + 2.0**-19]])
    assert game.check_table(table[:1].copy(), 2.0**-20) == 0
    assert game.check_table(table, 2.0**-20) == 2


def test_check_table_says_a_bad_probability_before_a_bad_sum():
    """Status 1 wins over 2 whichever row comes first: a bad sum, then a negative probability."""
    table = np.array([[0.5, 0.5, 0.5], [1.0, 0.0, 0.0], [1.5, -0.5, 0.0]])
    assert game.check_table(table, 1e-9) == 1


def test_sample_rows_draws_each_action_on_its_half_open_interval():
    """``[0, p_0)`` is action 0, ``[p_0, p_0 + p_1)`` action 1, the rest action 2 (dyadic
    probabilities, so the partial sums are exact): ``u`` on a partial sum takes the next
    action, and an action of probability 0 is never drawn, not even at ``u = 0``."""
    table = np.array([[0.5, 0.25, 0.25], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    rows = np.array([0, 0, 0, 0, 0, 1, 1, 2, 2], dtype=np.int64)
    u = np.array([0.0, 0.5 - 2**-53, 0.5, 0.75 - 2**-53, 0.75, 0.0, 1 - 2**-53, 0.0, 0.5])
    out = np.empty(rows.size, dtype=np.int64)
    game.sample_rows(table, rows, u, out)
    np.testing.assert_array_equal(out, [0, 0, 1, 1, 2, 1, 1, 2, 2])


@pytest.mark.parametrize("row", [-1, 3])
def test_sample_rows_refuses_a_row_outside_the_table_in_its_words(row):
    table, out = np.full((3, 3), 1 / 3), np.empty(1, dtype=np.int64)
    with pytest.raises(IndexError, match=r"^a state index outside the policy's table$"):
        game.sample_rows(table, np.array([row], dtype=np.int64), np.array([0.5]), out)


@pytest.mark.parametrize(
    ("p", "u_on", "spawned"), [(0.5, 0.5, 0), (0.5, 0.5 - 2**-53, 1), (0.0, 0.0, 0)]
)
def test_a_car_comes_when_the_draw_is_below_p(p, u_on, spawned):
    """``random_lane`` on three free lanes: a car when ``u < p`` (so never at ``p = 0``, not even
    at ``u = 0``), in the lane ``floor(3 u_lane)``: lane 0 (bit 1) for ``u_lane = 0.2``."""
    count, nth = game.lane_tables(3)
    out = np.empty(1, dtype=np.int64)
    game.spawn_bits(
        np.array([game.RANDOM_LANE], dtype=np.int64),
        np.array([p]),
        np.zeros(1, dtype=np.int64),
        np.zeros(1, dtype=np.int64),
        np.array([[u_on], [0.2]]),
        np.array([0b111], dtype=np.int64),
        np.array([0b111], dtype=np.int64),
        count,
        nth,
        out,
    )
    assert out[0] == spawned
