"""Small statistics shared by the tables and the figures (no plotting imports).

:func:`confidence_interval` gives a Student t confidence interval of a mean;
:func:`t_quantile` the quantile it uses (scipy's ``special.stdtrit``, the inverse of
Student's t distribution function; ``scipy.special`` loads in a third of the time
``scipy.stats`` takes).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy import special

__all__ = ["confidence_interval", "t_quantile"]


def confidence_interval(values: Iterable[float], level: float = 0.95) -> tuple[float, float]:
    """The mean of ``values`` and the half-width of its Student t confidence interval.

    The half-width is ``t_{(1 + level) / 2, n - 1} * s / sqrt(n)``, with ``s`` the sample
    standard deviation (``ddof=1``) and the t quantile scipy's; no normal approximation is
    used, so that a handful of seeds gets the wide interval it should.

    With a single value the interval is undefined and the half-width is ``nan`` (not 0, which
    would claim certainty); plots then draw no error bar and tables show no half-width.

    Args:
        values: the sample, e.g. one metric over seeds. ``nan`` values propagate.
        level: the confidence level, in ``(0, 1)``.

    Returns:
        ``(mean, half_width)``.

    Raises:
        ValueError: for an empty sample or a level outside ``(0, 1)``.

    Example:
        >>> mean, half = confidence_interval([1.0, 2.0, 3.0])
        >>> float(mean), round(float(half), 3)
        (2.0, 2.484)
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f"the confidence level must lie in (0, 1), not {level!r}")
    sample = np.asarray(list(values), dtype=float)
    if sample.size == 0:
        raise ValueError("a confidence interval needs at least one value")
    mean = float(sample.mean())
    if sample.size == 1:
        return mean, math.nan
    sem = float(sample.std(ddof=1)) / math.sqrt(sample.size)
    return mean, t_quantile((1.0 + level) / 2.0, sample.size - 1) * sem


def t_quantile(p: float, df: float) -> float:
    """The ``p`` quantile of Student's t distribution with ``df`` degrees of freedom (scipy).

    Args:
        p: the probability, in ``(0, 1)``.
        df: the degrees of freedom, positive.

    Returns:
        The quantile ``t`` with ``P(T <= t) = p``.
    """
    if not 0.0 < p < 1.0:
        raise ValueError(f"a quantile needs p in (0, 1), not {p!r}")
    if df <= 0:
        raise ValueError(f"the degrees of freedom must be positive, not {df!r}")
    return float(special.stdtrit(df, p))
