"""Action spaces: gymnasium's ``Discrete``, with faster ``sample(mask)`` and ``contains``.

PettingZoo's loops take a random legal action with ``space.sample(mask)``, and
its ``AssertOutOfBoundsWrapper`` calls ``space.contains(action)`` at every
step. ``gymnasium.spaces.Discrete`` draws a masked sample with
``Generator.choice`` over ``np.where(mask)`` and checks membership through
``np.issubdtype``, which together cost more than a whole step of the game.
:class:`FastDiscrete` gives the same answers (the same distribution for a
sample) in a fraction of the time; anything unusual is left to gymnasium.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

__all__ = ["FastDiscrete"]

_INT8 = np.dtype(np.int8)
_PLAIN_INTEGERS = (int, np.int64, np.int32)


class FastDiscrete(spaces.Discrete):
    """``gymnasium.spaces.Discrete`` with faster ``sample(mask)`` and ``contains``.

    It compares equal to a ``Discrete`` of the same size and start. A mask that
    is not an int8 array of 0s and 1s of the space's shape, or a value that is
    not a plain integer, is left to gymnasium, which checks it and says why.
    """

    def __init__(self, n: int, seed: Any = None, start: int = 0) -> None:
        super().__init__(n, seed=seed, start=start)
        self._mask_shape = (int(n),)
        self._low, self._high = int(start), int(start) + int(n)

    def sample(self, mask: Any = None, probability: Any = None) -> np.int64:
        """A uniform draw among the actions the mask allows (``start`` if it allows none)."""
        if (
            probability is None
            and type(mask) is np.ndarray
            and mask.dtype == _INT8
            and mask.shape == self._mask_shape
        ):
            allowed = np.flatnonzero(mask == 1)
            if allowed.size == np.count_nonzero(mask):  # every value is 0 or 1
                if allowed.size == 0:
                    return self.start
                # floor(u * n) for u uniform on [0, 1): uniform over the allowed actions
                return self.start + allowed[int(self.np_random.random() * allowed.size)]
        return super().sample(mask, probability)

    def contains(self, x: Any) -> bool:
        """Whether ``x`` is an integer of this space, exactly as ``Discrete.contains``."""
        if type(x) in _PLAIN_INTEGERS:
            return bool(self._low <= x < self._high)
        return super().contains(x)
