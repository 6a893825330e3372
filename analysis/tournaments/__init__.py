"""Tournaments between learners, from what plays to who won.

What plays (:mod:`~analysis.tournaments.spec`), how it is played
(:mod:`~analysis.tournaments.run`, on processes or Dask), where it is kept
(:mod:`~analysis.tournaments.store`) and who won (:mod:`~analysis.tournaments.leaderboard`).
"""
