"""Learners for both players of the meta-game (the driver and nature).

This package holds the pluggable multiplicative-weights learners and their
registry. The per-step policies that play the driving game itself (nature's
built-in strategies, the random driver) live in :mod:`nature_game.policy`
and :mod:`nature_game.nature`.
"""
