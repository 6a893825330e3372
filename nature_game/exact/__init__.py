"""The exact model: the game against a stationary nature as a finite MDP (``docs/exact.md``).

:mod:`~nature_game.exact.model` enumerates a road's states and transitions and solves them
(value iteration, backward induction, exact feature expectations and meta-games);
:mod:`~nature_game.exact.best_response` solves nature's side: its exact best response to a
known driver, and the driver's exploitability; :mod:`~nature_game.exact.switching` brackets
it for the switch composite, whose action depends on a hidden draw;
:mod:`~nature_game.exact.minimax` the
zero-sum game's exact value and its optimal policies, each state's matrix game solved by
:mod:`~nature_game.exact.matrix_game`. Their public names are here too.
"""

from nature_game.exact.best_response import *  # noqa: F403 (its __all__)
from nature_game.exact.best_response import __all__ as _best_response_all
from nature_game.exact.matrix_game import *  # noqa: F403 (its __all__)
from nature_game.exact.matrix_game import __all__ as _matrix_game_all
from nature_game.exact.minimax import *  # noqa: F403 (its __all__)
from nature_game.exact.minimax import __all__ as _minimax_all
from nature_game.exact.model import *  # noqa: F403 (its __all__)
from nature_game.exact.model import __all__ as _model_all
from nature_game.exact.switching import *  # noqa: F403 (its __all__)
from nature_game.exact.switching import __all__ as _switching_all

__all__ = [*_model_all, *_best_response_all, *_switching_all, *_minimax_all, *_matrix_game_all]
