"""Children of a seed that do not depend on what was drawn from it before.

``SeedSequence.spawn`` counts the children it has given, so spawning twice
from one object gives different children: passing the same seed object to
two runs would give two different results. :func:`children` gives the first
``n`` children a fresh ``SeedSequence`` with the same entropy and spawn key
would spawn, every time: results depend on the seed's value alone.

Example:
    >>> import numpy as np
    >>> seed = np.random.SeedSequence(5)
    >>> a = children(seed, 2)
    >>> b = children(seed, 2)
    >>> bool((a[1].generate_state(2) == b[1].generate_state(2)).all())
    True
    >>> fresh = np.random.SeedSequence(5).spawn(2)
    >>> bool((a[1].generate_state(2) == fresh[1].generate_state(2)).all())
    True
"""

from __future__ import annotations

import numpy as np

__all__ = ["as_seed_sequence", "child", "children"]


def as_seed_sequence(seed: int | np.random.SeedSequence | None) -> np.random.SeedSequence:
    """``seed`` as a ``SeedSequence`` (an int or None makes a new one)."""
    return seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)


def child(seed: np.random.SeedSequence, *key: int) -> np.random.SeedSequence:
    """The child at ``key`` of ``seed``'s spawn tree.

    ``child(s, i, j)`` is ``s.spawn(i + 1)[i].spawn(j + 1)[j]`` of a fresh ``s``.
    """
    return np.random.SeedSequence(
        seed.entropy, spawn_key=(*seed.spawn_key, *key), pool_size=seed.pool_size
    )


def children(seed: np.random.SeedSequence, n: int) -> list[np.random.SeedSequence]:
    """The first ``n`` children of ``seed`` (what a fresh ``seed.spawn(n)`` gives)."""
    return [child(seed, index) for index in range(n)]
