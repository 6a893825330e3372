"""Compiled row-wise passes of the learners' rules (numba): softmax, regret matching, ties, draws.

Self-play and tournaments call a learner's rule once per round on a small
batch of copies, where numpy's cost per call (about half a microsecond per
ufunc) outweighs the arithmetic: a softmax took six array operations and a
row-wise ``maximum.reduce``, which numpy does slowly over short rows. Here the
row-wise passes are compiled, and ``exp`` stays numpy's (vectorised, several
times faster on wide rows than a compiled loop of scalar ``exp``).

**Bit for bit the numpy rules.** The kernels do the same floating-point
operations in the same order as the numpy code they replace: the row sums
follow numpy's own pairwise summation (:func:`_pairwise_sum`, its
``pairwise_sum`` of ``numpy/_core/src/umath/loops_utils.h.src``; a sum is the
only operation whose result depends on its order), so MWAL, the composition,
self-play and tournaments give exactly the results they gave before (``tests/
test_kernels.py`` checks the kernels against the numpy formulas with
``array_equal``). ``benchmarks/bench_learners.py`` measures what they buy.

Each rule still lives in one place: :mod:`agents.learners` calls these
kernels from its ``_policy`` and ``_learn``, for a single learner and a batch
alike (and :mod:`analysis.selfplay` takes its regrets' row maxima with
:func:`row_max`). The kernels take float64 arrays of shape ``(k, n)`` (any strides) and write in
place; ``-inf`` logits (strategies a copy does not have) get probability 0.
Compiled code is cached beside this module (``cache=True``), so only the first
run on a machine pays for compiling.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "add_advantages",
    "add_importance_weighted",
    "choose",
    "exp_weights",
    "first_off_simplex",
    "positive_part",
    "row_max",
    "scale_gains",
    "share_maxima",
    "softmax",
]

_BLOCK = 128  # numpy's PW_BLOCKSIZE: rows up to this long are summed with 8 accumulators
# the types, any strides: float64 rows ``(k, n)`` and vectors, bool masks
_TYPES = {"F2": "float64[:, :]", "F1": "float64[:]", "B2": "boolean[:, :]"}


def _compiled(signature: str):
    """``numba.njit`` for ``signature`` only, compiled on import and cached on disk.

    One signature with any strides, rather than numba's compiling on each new
    combination of layouts it meets: nothing compiles in the middle of a run
    (where a Ctrl-C could land inside the compiler), and an array of another
    type is refused with a ``TypeError`` rather than compiled for.
    """
    for name, numba_type in _TYPES.items():
        signature = signature.replace(name, numba_type)
    return njit(signature, cache=True, nogil=True)


@_compiled("float64(F2, int64, int64, int64)")
def _block_sum(a: np.ndarray, r: int, start: int, n: int) -> float:
    """``a[r, start:start + n].sum()`` for ``n <= 128``, as numpy sums it (8 accumulators)."""
    if n < 8:
        total = 0.0
        for j in range(start, start + n):
            total += a[r, j]
        return total
    s0, s1, s2, s3 = a[r, start], a[r, start + 1], a[r, start + 2], a[r, start + 3]
    s4, s5, s6, s7 = a[r, start + 4], a[r, start + 5], a[r, start + 6], a[r, start + 7]
    j = start + 8
    whole = start + n - n % 8
    while j < whole:
        s0 += a[r, j]
        s1 += a[r, j + 1]
        s2 += a[r, j + 2]
        s3 += a[r, j + 3]
        s4 += a[r, j + 4]
        s5 += a[r, j + 5]
        s6 += a[r, j + 6]
        s7 += a[r, j + 7]
        j += 8
    total = ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))
    for i in range(j, start + n):
        total += a[r, i]
    return total


@_compiled("float64(F2, int64, int64, int64)")
def _pairwise_sum(a: np.ndarray, r: int, start: int, n: int) -> float:
    """``a[r, start:start + n].sum()`` in numpy's pairwise order, so with numpy's rounding.

    Longer than 128, numpy sums the halves (the first a multiple of 8 long) and
    adds them. That recursion is walked here with a stack (numba cannot cache
    recursive functions): a node is pushed, then its right and left halves;
    a node seen again adds its halves' sums, the top two of ``sums``.
    """
    if n <= _BLOCK:
        return _block_sum(a, r, start, n)
    half = n // 2
    half -= half % 8
    if n - half <= _BLOCK:  # one split (rows of 129 to 256): no stack needed
        return _block_sum(a, r, start, half) + _block_sum(a, r, start + half, n - half)
    starts = np.empty(128, np.int64)
    sizes = np.empty(128, np.int64)
    again = np.zeros(128, np.bool_)
    sums = np.empty(128)
    top, done = 0, 0
    starts[0], sizes[0] = start, n
    while top >= 0:
        s, m, seen = starts[top], sizes[top], again[top]
        top -= 1
        if m <= _BLOCK:
            sums[done] = _block_sum(a, r, s, m)
            done += 1
        elif seen:
            sums[done - 2] += sums[done - 1]
            done -= 1
        else:
            half = m // 2
            half -= half % 8
            starts[top + 1], sizes[top + 1], again[top + 1] = s, m, True
            starts[top + 2], sizes[top + 2], again[top + 2] = s + half, m - half, False
            starts[top + 3], sizes[top + 3], again[top + 3] = s, half, False
            top += 3
    return sums[0]


@_compiled("int64(F1, float64, float64, float64, F1)")
def scale_gains(
    payoffs: np.ndarray, low: float, high: float, tolerance: float, out: np.ndarray
) -> int:
    """``(payoffs - low) / (high - low)`` clipped to ``[0, 1]``, into ``out``; or what is wrong.

    Returns 0, or 1 when a payoff is not finite (nothing written then), or 2 when a
    gain lies more than ``tolerance`` outside ``[0, 1]``. The numpy statement's
    operations, element by element.
    """
    for j in range(payoffs.size):
        if not np.isfinite(payoffs[j]):
            return 1
    width = high - low
    status = 0
    for j in range(payoffs.size):
        gain = (payoffs[j] - low) / width
        if gain < -tolerance or gain > 1 + tolerance:
            status = 2
        out[j] = min(max(gain, 0.0), 1.0)
    return status


@_compiled("int64(F2, B2, float64)")
def first_off_simplex(strategies: np.ndarray, valid: np.ndarray, tolerance: float) -> int:
    """The first row of ``strategies`` that is not a probability distribution, or -1.

    Row ``r`` is one when every entry where ``valid[r]`` is finite and at least
    ``-tolerance``, every other entry is 0, and the valid entries sum to within
    ``tolerance`` of 1 (a NaN fails every comparison, so it is caught). One pass, no
    allocation: the learners' strategies are checked every round.
    """
    k, n = strategies.shape
    for r in range(k):
        total = 0.0
        for j in range(n):
            p = strategies[r, j]
            if valid[r, j]:
                if not (p >= -tolerance and p < np.inf):
                    return r
                total += p
            elif p != 0.0:
                return r
        if not abs(total - 1.0) <= tolerance:
            return r
    return -1


@_compiled("F2(F2)")
def _normalise(out: np.ndarray) -> np.ndarray:
    """Each row of ``out`` divided by its sum."""
    k, n = out.shape
    for r in range(k):
        total = _pairwise_sum(out, r, 0, n)
        for j in range(n):
            out[r, j] /= total
    return out


@_compiled("void(F2)")
def _subtract_row_max(out: np.ndarray) -> None:
    k, n = out.shape
    for r in range(k):
        top = -np.inf
        for j in range(n):
            top = max(top, out[r, j])
        for j in range(n):
            out[r, j] -= top


@_compiled("void(F2, F2, F1, float64, F2)")
def _scaled_logits(
    values: np.ndarray, extra: np.ndarray, scale: np.ndarray, multiplier: float, out: np.ndarray
) -> None:
    """Row ``r``: ``out[r] = (values[r] + extra[r]) (scale[r] multiplier)``, less its maximum."""
    k, n = values.shape
    for r in range(k):
        eta = scale[r] * multiplier
        for j in range(n):
            out[r, j] = (values[r, j] + extra[r, j]) * eta
    _subtract_row_max(out)


def softmax(logits: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Row-wise softmax of ``logits`` into ``out`` (which may be ``logits``).

    The row's largest logit is subtracted before ``exp``, so no logit can overflow.
    """
    if out is not logits:
        np.copyto(out, logits)
    _subtract_row_max(out)
    np.exp(out, out=out)
    return _normalise(out)


def exp_weights(
    values: np.ndarray,
    extra: np.ndarray,
    scale: np.ndarray,
    multiplier: float,
    out: np.ndarray,
) -> np.ndarray:
    """Row ``r``: ``out[r] = softmax((values[r] + extra[r]) eta_r)``, ``eta_r = scale[r] m``.

    ``m`` is ``multiplier``: Hedge's ``p ∝ exp(eta G)`` with a learning rate per copy.
    """
    _scaled_logits(values, extra, scale, multiplier, out)
    np.exp(out, out=out)
    return _normalise(out)


@_compiled("F2(F2, B2, F2)")
def positive_part(regrets: np.ndarray, valid: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Row ``r``: ``out[r]`` in proportion to ``max(regrets[r], 0)``; uniform on ``valid`` if 0."""
    k, n = regrets.shape
    for r in range(k):
        for j in range(n):
            out[r, j] = max(regrets[r, j], 0.0)
        total = _pairwise_sum(out, r, 0, n)
        if total > 0.0:
            for j in range(n):
                out[r, j] /= total
        else:
            count = 0
            for j in range(n):
                count += valid[r, j]
            for j in range(n):
                out[r, j] = valid[r, j] / count
    return out


@_compiled("void(F2, F2, F1, boolean)")
def add_advantages(regrets: np.ndarray, gains: np.ndarray, means: np.ndarray, floor: bool) -> None:
    """Row ``r``: ``regrets[r] += gains[r] - means[r]``, then floored at 0 if ``floor``.

    ``means`` is each copy's gain of the strategy it played (numpy's ``vecdot``).
    """
    k, n = regrets.shape
    for r in range(k):
        for j in range(n):
            regret = regrets[r, j] + (gains[r, j] - means[r])
            regrets[r, j] = max(regret, 0.0) if floor else regret


@_compiled("F2(F2, F2)")
def share_maxima(values: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Row ``r``: probability shared equally among the entries within 1e-12 of the row's maximum."""
    k, n = values.shape
    for r in range(k):
        top = -np.inf
        for j in range(n):
            top = max(top, values[r, j])
        threshold = top - 1e-12
        count = 0
        for j in range(n):
            count += values[r, j] >= threshold
        for j in range(n):
            out[r, j] = (values[r, j] >= threshold) / count
    return out


@_compiled("int64[:](F2, F1)")
def choose(strategies: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Row ``r``: the pure strategy that uniform ``u[r]`` picks from ``strategies[r]``.

    The number of cumulative probabilities (summed in order, as ``numpy.cumsum``)
    at most ``u[r]``, capped at the last strategy.
    """
    k, n = strategies.shape
    picks = np.empty(k, np.int64)
    for r in range(k):
        cumulative = 0.0
        count = 0
        for j in range(n):
            cumulative += strategies[r, j]
            count += cumulative <= u[r]
        picks[r] = min(count, n - 1)
    return picks


@_compiled("void(F2, int64[:], F1, F1, F2, float64)")
def add_importance_weighted(
    log_w: np.ndarray,
    actions: np.ndarray,
    gains: np.ndarray,
    sizes: np.ndarray,
    played: np.ndarray,
    gamma: float,
) -> None:
    """EXP3's update: row ``r``'s action ``a`` gains ``gamma x / (n p(a))`` in ``log_w``.

    ``x = gains[r]``, ``n = sizes[r]``, ``p = played[r]``.
    """
    for r in range(len(actions)):
        a = actions[r]
        log_w[r, a] += gamma * gains[r] / (sizes[r] * played[r, a])


@_compiled("float64[:](F2, B2)")
def row_max(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Each row's largest ``values`` where ``valid`` (``-inf`` if none): exact, in any order.

    ``np.where(valid, values, -inf).max(axis=1)``, which numpy does slowly over short rows.
    """
    k, n = values.shape
    out = np.empty(k)
    for r in range(k):
        top = -np.inf
        for j in range(n):
            if valid[r, j]:
                top = max(top, values[r, j])
        out[r] = top
    return out
