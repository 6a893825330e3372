"""Policies: who acts in the game, and what playing them gives.

The policy protocol (:mod:`~nature_game.policies.policy`), nature's strategies, the expert,
tabular drivers, episodes and rollouts, feature expectations by rollouts, and the meta-game
estimated by playing every pair (:mod:`~nature_game.policies.metagame`).
"""
