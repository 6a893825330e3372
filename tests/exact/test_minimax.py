"""The game's exact value (nature_game.exact.minimax) and ``nature-game minimax``."""

from __future__ import annotations

import importlib
import itertools
import json
import math

import numpy as np
import pytest
from scipy.optimize import linprog
from support import z_bound

import scenarios
from nature_game import Engine, Rules, exact
from nature_game.base.errors import NatureGameError, SolverError
from nature_game.cli import main
from nature_game.policies.expert import Expert
from nature_game.policies.policy import RandomDriver
from nature_game.policies.rollout import rollout
from nature_game.policies.tabular import StateSpace, TabularPolicy

GAMMA = 0.9


def _lp_value(payoff: np.ndarray) -> float:
    """``max_x min_k x . payoff[:, k]`` over the simplex, by scipy's LP solver."""
    rows, columns = payoff.shape
    result = linprog(
        np.r_[np.zeros(rows), -1.0],
        A_ub=np.c_[-payoff.T, np.ones(columns)],
        b_ub=np.zeros(columns),
        A_eq=[[1.0] * rows + [0.0]],
        b_eq=[1.0],
        bounds=[(0, None)] * rows + [(None, None)],
    )
    assert result.status == 0
    return -result.fun


def _assert_solved(payoff: np.ndarray) -> None:
    """``matrix_game_value`` agrees with scipy's LP and its strategies certify the value."""
    value, x, y = exact.matrix_game_value(payoff)
    assert value == pytest.approx(_lp_value(payoff), abs=1e-9)
    assert x.min() >= 0 and y.min() >= 0
    assert x.sum() == pytest.approx(1) and y.sum() == pytest.approx(1)
    # each strategy guarantees the value: a certificate of optimality
    assert (x @ payoff).min() == pytest.approx(value, abs=1e-9)
    assert (payoff @ y).max() == pytest.approx(value, abs=1e-9)


def test_the_matrix_game_solver_agrees_with_an_lp_and_certifies_its_strategies():
    """Guards the compiled simplex (a wrong pivot, a cycle on ties, the dual misread)."""
    rng = np.random.default_rng(1)
    for trial in range(600):
        payoff = rng.normal(size=(3, int(rng.integers(1, 17)))) * 10
        if trial % 3 == 0:
            payoff = np.round(payoff / 5)  # many ties: degenerate games
        if trial % 7 == 0:
            payoff[:] = payoff[:, :1]  # every column the same
        _assert_solved(payoff)


#: A state's game of the restricted game on fig5 (in a growth from seed 0's library, its
#: alike rows and columns merged): seven basis drivers within 2e-9 of each other in the
#: second column, the column every row's worst. The simplex's duals all rounded to zero or
#: below, and normalising them divided by zero (``nature-game grow fig5`` stopped with a
#: ZeroDivisionError from the compiled sweep).
NEAR_DUPLICATES = [
    [-0.6779711380387573, -0.7278000637806394, -0.68026820176222, -0.7073940349139431],
    [-0.6779711380387573, -0.7278000637870985, -0.68026820176222, -0.7073940349139431],
    [-0.6779711380387572, -0.7278000642657958, -0.6802682017622199, -0.7073940349139431],
    [-0.6779711380387573, -0.7278000655999755, -0.6802682017622199, -0.7073940349139431],
    [-0.6779711380387574, -0.7278000639625732, -0.68026820176222, -0.7073940349139433],
    [-0.6779711380387573, -0.7278000637132567, -0.6802682017622199, -0.7073940349139431],
    [-0.6779711380387573, -0.7278000647239988, -0.6802682017622199, -0.7073940349139431],
]


def test_a_game_of_near_duplicate_strategies_gets_certified_strategies():
    """Where rounding leaves the simplex no dual mass, a pure optimal strategy is given.

    The value agrees with scipy's LP; each strategy guarantees it within the solver's
    ``1e-9`` (the row player's: the pure row of the best guarantee).
    """
    _assert_solved(np.array(NEAR_DUPLICATES))


#: A state's game of the restricted game on road ``c`` (in a growth from seed 0's library,
#: its alike rows and columns merged): eleven basis drivers alike to 1e-6.
#: The compiled simplex's tableau degenerates on it (a slack column enters with a reduced
#: cost of -4 and no positive entry) and it stops with "no pivot row"; scipy's LP solves it.
DEGENERATE_ON_C = [
    [
        -0.3269057369454066,
        -0.2864751524390312,
        -0.3664898611165726,
        -0.3665344556234626,
        -0.2475866367931045,
        -0.36661566438229426,
    ],
    [
        -0.32690514449273167,
        -0.28649962607415613,
        -0.3664914459851021,
        -0.3665352480577273,
        -0.2475832736339973,
        -0.36661645774911433,
    ],
    [
        -0.3269057368562682,
        -0.2864677648405407,
        -0.3664898611165726,
        -0.3665344556234626,
        -0.24758663679310444,
        -0.36661566411505864,
    ],
    [
        -0.3269057370616201,
        -0.2864847839768526,
        -0.3664898611165726,
        -0.36653445562346254,
        -0.2475866367931045,
        -0.36661566473070106,
    ],
    [
        -0.32690573702621706,
        -0.28648184983577607,
        -0.36648986111657267,
        -0.3665344556234626,
        -0.24758663679310455,
        -0.36661566462456285,
    ],
    [
        -0.3269057370678955,
        -0.28648530406151335,
        -0.36648986111657267,
        -0.3665344556234626,
        -0.24758663679310453,
        -0.3666156647495144,
    ],
    [
        -0.32690573706389886,
        -0.2864849728285454,
        -0.36648986111657267,
        -0.3665344556234626,
        -0.24758663679310453,
        -0.36661566473753254,
    ],
    [
        -0.32690573694093333,
        -0.2864747817005506,
        -0.3664898611165727,
        -0.36653445562346265,
        -0.24758663679310453,
        -0.36661566436888343,
    ],
    [
        -0.3269058151977457,
        -0.2864833640142586,
        -0.3664896521531582,
        -0.36653435114175537,
        -0.24758708022244733,
        -0.36661556019139796,
    ],
    [
        -0.326905815080175,
        -0.2864736200026072,
        -0.3664896521531582,
        -0.36653435114175537,
        -0.2475870802224473,
        -0.3666155598389226,
    ],
    [
        -0.3269058149626062,
        -0.2864638761429458,
        -0.3664896521531582,
        -0.36653435114175537,
        -0.2475870802224473,
        -0.3666155594864527,
    ],
]


def test_the_near_degenerate_game_of_road_c_is_solved_by_highs_and_certified():
    """A game the compiled simplex loses its pivot row on is still solved, and certified.

    Guards the fallback of ``nature_game.exact.matrix_game``: the simplex alone returns
    NaN on this game (growth on ``c`` stopped there), HiGHS's answer is certified and
    agrees with an independent LP.
    """
    payoff = np.array(DEGENERATE_ON_C)
    matrix_game = importlib.import_module("nature_game.exact.matrix_game")
    rows, columns = payoff.shape
    compiled = matrix_game._solve_game(
        payoff.copy(),
        rows,
        columns,
        np.empty((rows + 1, rows + columns + 1)),
        np.empty(rows, dtype=np.int64),
        np.empty(rows),
    )
    assert np.isnan(compiled)  # the fallback, not the simplex, is what this test reaches
    _assert_solved(payoff)


def test_the_certified_lp_agrees_with_an_independent_lp_on_random_and_alike_games():
    """``lp_game`` (the fallback) on its own: a wrong dual read, a lost scale or shift."""
    matrix_game = importlib.import_module("nature_game.exact.matrix_game")
    rng = np.random.default_rng(5)
    for trial in range(60):
        payoff = rng.normal(size=(int(rng.integers(1, 13)), int(rng.integers(1, 13))))
        if trial % 2:  # rows within 1e-9 of each other, payoffs of -0.3 as on road c
            payoff = -0.3 + payoff[:1] * 1e-3 + payoff * 1e-9
        value, x, y = matrix_game.lp_game(payoff)
        # the oracle is as exact as HiGHS's default tolerance (1e-7) on the raw payoffs;
        # the certificate below is what pins the value to 1e-9 of the game's range
        assert value == pytest.approx(_lp_value(payoff), abs=1e-7)
        width = max(payoff.max() - payoff.min(), 1e-300)
        assert (x @ payoff).min() >= value - matrix_game.CERTIFIED * width
        assert (payoff @ y).max() <= value + matrix_game.CERTIFIED * width


def test_a_sweep_resumes_after_each_state_the_simplex_could_not_solve():
    """The resumed sweep solves the failing state by LP and goes on from the next one.

    A compiled sweep stand-in fails at positions 1 and 2 of a Gauss-Seidel sweep whose
    cells are visited in the order ``[1, 0]`` (two configurations a cell, so positions
    0..3 are states 2, 3, 0, 1): each failing state gets its game's LP value, the sweep
    restarts after it, the largest change counts the LP's states, and their strategies
    are kept on a recording sweep.
    """
    minimax_module = importlib.import_module("nature_game.exact.minimax")
    order, n = np.array([1, 0]), 2
    failing = {1: 3, 2: 0}  # position -> its state
    games = {s: np.array([[s + 1.0, 0.0], [0.0, s + 2.0]]) for s in range(4)}  # one optimum
    starts, stored = [], {}

    def run(source, target, record, start):
        starts.append(start)
        for p in range(start, len(order) * n):
            if p in failing:
                return 0.25, p
            target[int(order[p // n]) * n + p % n] = 10.0
        return 0.5, -1

    sweep = minimax_module._resumed(
        run,
        lambda s, source: (games[s], f"extra {s}"),
        lambda s, x, y, extra: stored.setdefault(s, (x, y, extra)),
        order,
        n,
    )
    values = np.zeros(4)
    largest = sweep(values, values, True)
    assert starts == [0, 2, 3]
    for s in failing.values():
        value, x, _ = exact.matrix_game_value(games[s])
        assert values[s] == pytest.approx(value, abs=1e-12)
        assert stored[s][2] == f"extra {s}" and stored[s][0] == pytest.approx(x)
    assert values[2] == 10.0 and values[1] == 10.0  # the others, by the compiled sweep
    assert largest == pytest.approx(20 / 9)  # state 3's game [[4, 0], [0, 5]], from 0


def test_a_simplex_that_stops_is_one_line_naming_the_sweep():
    """Where a state's matrix game defeats the simplex, the solver says so and gives nothing.

    The compiled simplex raises ``ArithmeticError`` where rounding lost its pivot row (met
    in the growth on road ``c``); the iteration turns it into a ``SolverError`` (a
    ``NatureGameError``: the command line prints it in one line) naming the sweep.
    """
    minimax_module = importlib.import_module("nature_game.exact.minimax")
    calls = []

    def sweep(source, target, record):
        calls.append(record)
        if len(calls) == 3:
            raise ArithmeticError("the matrix game's simplex found no pivot row (rounding)")
        target[:] = source + 1.0 / len(calls)
        return 1.0 / len(calls)

    with pytest.raises(SolverError) as caught:
        minimax_module._iterate(sweep, 4, 1e-9, 100)
    message = str(caught.value)
    assert message.startswith("the exact solver stopped in sweep 3: the matrix game's simplex")
    assert "\n" not in message and isinstance(caught.value, NatureGameError)


def _games(rules: Rules, model: exact.ExactModel, values: np.ndarray, budget: float):
    """Each state's matrix game ``M_s`` from the engine itself, stepped for every set.

    Independent of the module: the next states come from :class:`Engine` steps and
    :meth:`ExactModel.index`, not from the model's transitions or successor table.
    """
    obs = model.nature_observations()
    row, lane, distance = obs[:, 0], obs[:, 1], obs[:, 2:]
    occupied = distance <= rules.horizon
    sets = rules.lane_sets
    payoff = np.full((model.n_states, 3, len(sets)), np.nan)
    for k, lanes in enumerate(sets):
        if len(lanes) > rules.max_spawn:
            continue
        legal = ~np.any(occupied[:, list(lanes)], axis=1) if lanes else np.ones(len(obs), bool)
        where = np.flatnonzero(legal)
        for a in range(3):
            engine = Engine(rules, batch_size=len(where))
            engine.set_state(row=row[where], lane=lane[where], distance=distance[where])
            step = engine.step_unchecked(
                np.full(len(where), k, dtype=np.int64), np.full(len(where), a, dtype=np.int64)
            )
            after = model.index(engine.row, engine.lane, engine.distance)
            payoff[where, a, k] = step.reward + GAMMA * values[after]
    empty = payoff[:, :, :1]
    reward_free = payoff  # r + gamma W(a, k)
    return (1 - budget) * empty + budget * reward_free


@pytest.mark.parametrize(("road", "horizon"), [("R3", 1), ("NARROW", 2), ("CORNERS", 1)])
@pytest.mark.parametrize("budget", [0.5, 1.0])
def test_the_value_solves_shapleys_equation_state_by_state_with_an_lp(road, horizon, budget):
    """Guards the operator (the budget misweighed, nature moving after the driver, a set
    missed) and the solver: the values are a fixed point of Shapley's equation, each
    state's game built from engine steps and solved by scipy's LP, within the residual.

    A fixed point within ``rho`` is within ``rho / (1 - gamma)`` of the value (a
    contraction), so this is an independent solve of the game.
    """
    rules = Rules(scenarios.get(road), horizon=horizon)
    game = exact.minimax(rules, budget=budget, gamma=GAMMA)
    assert 0 <= game.residual <= 1e-6
    games = _games(rules, game.model, game.values, budget)
    rng = np.random.default_rng(0)
    for s in rng.choice(game.model.n_states, size=min(400, game.model.n_states), replace=False):
        payoff = games[s][:, ~np.isnan(games[s][0])]
        assert _lp_value(payoff) == pytest.approx(game.values[s], abs=game.residual + 1e-8)
    assert game.value == pytest.approx((1 - GAMMA) * game.model.start() @ game.values)


def _drivers(rules: Rules, seed: int) -> dict[str, object]:
    space = StateSpace.of(rules)
    rng = np.random.default_rng(seed)
    return {
        "random": RandomDriver(),
        "expert": Expert(),
        "uniform": TabularPolicy.uniform(space),
        "table": TabularPolicy(rng.dirichlet(np.ones(3), space.n_states), space),
        "deterministic": TabularPolicy(np.eye(3)[rng.integers(0, 3, space.n_states)], space),
    }


class _RandomNature:
    """Random legal spawn distributions with ``q(no car) >= 1 - budget``: in the class."""

    def __init__(self, rules: Rules, budget: float, seed: int) -> None:
        self.rules, self.budget, self.seed = rules, budget, seed

    def spawn_probabilities(self, observation: np.ndarray) -> np.ndarray:
        rules = self.rules
        occupied = (observation[:, 2:] <= rules.horizon).astype(int)
        legal = (occupied @ rules.set_lanes().T.astype(int)) == 0
        legal &= rules.set_lanes().sum(axis=1)[None, :] <= rules.max_spawn
        code = observation @ (7 ** np.arange(observation.shape[1]))
        weight = np.random.default_rng([self.seed, 0]).random(legal.shape[1])
        weight = (np.sin(code[:, None] * 12.9898 + weight[None, :] * 78.233) * 43758.5) % 1.0
        weight = weight * legal
        out = self.budget * weight / weight.sum(axis=1, keepdims=True)
        out[:, 0] += 1 - self.budget
        return out


@pytest.mark.parametrize(("road", "horizon"), [("R3", 2), ("NARROW", 2), ("fig4", 1)])
@pytest.mark.parametrize("budget", [0.5, 1.0])
def test_no_driver_beats_the_value_and_no_nature_holds_the_driver_below_it(road, horizon, budget):
    """Guards the saddle point from both sides: a driver's value against nature's best
    response is at most the game's value, and the driver's optimum (value iteration)
    against any nature of the class is at least it. On ``fig4`` (three regions) the
    bound is that of a full-state driver: the game's drivers stay below it too."""
    rules = Rules(scenarios.get(road), horizon=horizon)
    game = exact.minimax(rules, budget=budget, gamma=GAMMA)
    slack = game.residual + 1e-6
    for name, driver in _drivers(rules, seed=3).items():
        response = exact.best_response_nature(rules, driver, budget=budget, gamma=GAMMA)
        assert response.value <= game.value + slack + response.residual, name
    # the worst-case nature is in the class: no car with at least 1 - budget, legal sets only
    assert np.all(game.nature[:, 0] >= 1 - budget - 1e-12)
    natures = {
        "mixture": "mixture",
        "two_cars": "two_cars",
        "random_paved_lane": "random_paved_lane",
        "random": _RandomNature(rules, budget, seed=5),
        "minimax": game.nature_policy(),
    }
    for name, nature in natures.items():
        model = exact.build_model(rules, nature, p=budget)
        best = exact.value_iteration(model, gamma=GAMMA, tolerance=1e-9)
        assert (1 - GAMMA) * model.start() @ best.values >= game.value - slack, name
    # the two policies meet at the value: each side's best answer gives it back
    against_nature = exact.value_iteration(
        exact.build_model(rules, game.nature_policy()), gamma=GAMMA, tolerance=1e-9
    )
    start = game.model.start()
    assert (1 - GAMMA) * start @ against_nature.values == pytest.approx(game.value, abs=slack)
    response = exact.best_response_nature(rules, game.driver, budget=budget, gamma=GAMMA)
    assert response.value == pytest.approx(game.value, abs=slack + response.residual)


def test_a_larger_budget_is_at_least_as_harsh_and_budget_zero_is_no_car():
    """Guards the nesting of the classes through the solve, and the budget's weight."""
    rules = Rules(scenarios.get("NARROW"), horizon=2)
    values = [exact.minimax(rules, budget=b, gamma=GAMMA).value for b in (0.0, 0.3, 0.5, 1.0)]
    assert all(a >= b - 1e-6 for a, b in itertools.pairwise(values))
    assert values[0] > values[-1] + 0.05
    alone = exact.build_model(rules, "none")
    best = exact.value_iteration(alone, gamma=GAMMA, tolerance=1e-9)
    assert values[0] == pytest.approx((1 - GAMMA) * alone.start() @ best.values, abs=1e-6)


def test_the_minimax_policies_play_in_the_engine_as_the_model_says():
    """Guards the policies as players: the full-state driver reads its row from info on a
    road of three regions, the table nature its state, and rollouts score the model's value."""
    rules = Rules(scenarios.get("fig4"), horizon=2)
    game = exact.minimax(rules, budget=0.5, gamma=GAMMA)
    nature = game.nature_policy()
    frame = rollout(game.driver_policy(seed=0), nature, rules, games=1500, steps=60, seed=8)
    per_game = frame["reward"].to_numpy() / 60
    want = exact.evaluate(exact.build_model(rules, nature), game.driver, steps=60).reward_per_step
    assert abs(per_game.mean() - want) < z_bound(1) * per_game.std(ddof=1) / math.sqrt(1500)


# -- the command -------------------------------------------------------------------------------


def test_minimax_prints_json_and_writes_policies_exploit_gives_the_value_back(tmp_path, capsys):
    assert main(["minimax", "NARROW", "--budget", "0.5", "--out", str(tmp_path)]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert list(printed)[:7] == [
        "road",
        "budget",
        "gamma",
        "value",
        "residual",
        "iterations",
        "seconds",
    ]
    assert printed["road"] == "NARROW" and printed["budget"] == 0.5
    assert (
        main(["exploit", "NARROW", "--driver", str(tmp_path / "driver.npz"), "--budget", "0.5"])
        == 0
    )
    found = json.loads(capsys.readouterr().out)
    assert found["value_best_response"] == pytest.approx(
        printed["value"], abs=printed["residual"] + found["residual"]
    )
    rules = Rules(scenarios.get("NARROW"))
    nature = exact.TableNature.load(tmp_path / "nature.npz")
    model = exact.build_model(rules, nature)
    best = exact.value_iteration(model, gamma=GAMMA, tolerance=1e-9)
    assert (1 - GAMMA) * model.start() @ best.values == pytest.approx(
        printed["value"], abs=printed["residual"] + 1e-6
    )


def test_minimax_refuses_in_one_line(tmp_path, capsys):
    wide = tmp_path / "wide.road"
    wide.write_text(("#" * 9 + "\n") * 5)
    for argv, message in [
        ([str(wide)], "states (at most about"),
        (["R1", "--gamma", "1"], "gamma in [0, 1)"),
    ]:
        assert main(["minimax", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err
