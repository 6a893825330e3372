"""The game layer: the road, its terrain, the rules of a step and the batched engine.

The rules are stated once, in :mod:`~nature_game.game.kernels` (one step of every game, compiled
with numba), and :class:`~nature_game.game.engine.Engine` plays many games at once with them;
:mod:`~nature_game.game.rules` holds a road's settings, :mod:`~nature_game.game.road` reads and
checks roads, :mod:`~nature_game.game.terrain` nature's terrain strategies and
:mod:`~nature_game.game.features` the feature maps of the paper's section II.A.
"""
