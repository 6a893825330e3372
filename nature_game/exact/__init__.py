"""The exact model: the game against a stationary nature as a finite MDP (``docs/exact.md``).

:mod:`~nature_game.exact.model` enumerates a road's states and transitions and solves them
(value iteration, backward induction, exact feature expectations and meta-games); its public
names are here too.
"""

from nature_game.exact.model import *  # noqa: F403 (its __all__)
from nature_game.exact.model import __all__ as __all__
