"""The base layer: what every other layer may use, and which imports none of them.

* :mod:`~nature_game.base.errors`: the exceptions, one per kind of bad input;
* :mod:`~nature_game.base.checks`: the argument checks (one place for each);
* :mod:`~nature_game.base.seeding`: every random draw's ``SeedSequence``;
* :mod:`~nature_game.base.plugins`: ``module:Name`` imports of a user's classes;
* :mod:`~nature_game.base.matrix_game`: the matrix games
  (:class:`~nature_game.base.matrix_game.MatrixGame`) and payoff files;
* :mod:`~nature_game.base.inputs`: the readers shared by every input file;
* :mod:`~nature_game.base.rundir`: results directories (atomic, locked);
* :mod:`~nature_game.base.workers`: process pools that Ctrl-C stops cleanly.
"""
