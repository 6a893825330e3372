"""Multiplicative weights in the form of Rosman & Ramamoorthy's Algorithms 1 and 2.

Freund & Schapire, "Adaptive game playing using multiplicative weights" (Games
and Economic Behavior 29, 1999), as used by Syed & Schapire's MWAL (NIPS 2007)
and by the paper's strategy composition: ``n`` weights start equal; after each
round, weight ``i`` is multiplied by ``beta ** loss_i`` for a loss in
``[0, 1]``, and the strategy is the normalised weights. With ``T`` rounds
planned, the paper sets ``beta = 1 / (1 + sqrt(2 ln n / T))``.

Weights are kept as logarithms, so that a thousand rounds cannot underflow.
"""

from __future__ import annotations

import math

import numpy as np

from nature_game.errors import ParameterError

__all__ = ["MultiplicativeWeights", "paper_beta"]


def paper_beta(n: int, rounds: int) -> float:
    """``beta = 1 / (1 + sqrt(2 ln n / T))`` of the paper's Algorithms 1 and 2."""
    if n < 1 or rounds < 1:
        raise ParameterError(f"beta needs n >= 1 strategies and T >= 1 rounds, not {n}, {rounds}")
    return 1.0 / (1.0 + math.sqrt(2.0 * math.log(n) / rounds))


class MultiplicativeWeights:
    """A multiplicative-weights learner over ``n`` pure strategies (losses in ``[0, 1]``).

    Args:
        n: the number of pure strategies.
        beta: the multiplicative factor in ``(0, 1]``; by default the paper's,
            from ``n`` and ``rounds``.
        rounds: ``T``, the rounds planned (for the default ``beta``).

    Example:
        >>> mw = MultiplicativeWeights(2, beta=0.5)
        >>> mw.update([1.0, 0.0])
        >>> mw.strategy().round(4).tolist()
        [0.3333, 0.6667]
    """

    def __init__(self, n: int, *, beta: float | None = None, rounds: int | None = None) -> None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ParameterError(f"n must be a positive integer, not {n!r}")
        if beta is None:
            if rounds is None:
                raise ParameterError("give beta, or the number of rounds for the paper's beta")
            beta = paper_beta(n, rounds)
        if not 0 < beta <= 1:
            raise ParameterError(f"beta must be in (0, 1], not {beta!r}")
        self.n = n
        self.beta = float(beta)
        self.log_weights_ = np.zeros(n)
        self.rounds_ = 0

    def strategy(self) -> np.ndarray:
        """The normalised weights ``w = W / sum(W)``, float ``(n,)``."""
        shifted = np.exp(self.log_weights_ - self.log_weights_.max())
        return shifted / shifted.sum()

    def update(self, losses: np.ndarray | list[float]) -> None:
        """``W(i) <- W(i) * beta ** loss(i)`` for losses in ``[0, 1]``, float ``(n,)``."""
        loss = np.asarray(losses, dtype=np.float64)
        if loss.shape != (self.n,):
            raise ParameterError(f"need {self.n} losses, got shape {loss.shape}")
        if not np.all(np.isfinite(loss)) or loss.min() < -1e-12 or loss.max() > 1 + 1e-12:
            raise ParameterError(f"losses must lie in [0, 1]; got {loss.min()}..{loss.max()}")
        self.log_weights_ = self.log_weights_ + loss * math.log(self.beta)
        self.rounds_ += 1
