r"""Following modes by their shapes (host code: NumPy, and SciPy's Hungarian algorithm where the
assignment is not plain).

The cost of assigning mode ``i`` of one spectrum to mode ``j`` of another is
:math:`1 - \mathrm{MAC}_{ij} + w\,|\lambda_i - \lambda_j|/s`, with the modal assurance criterion
:math:`\mathrm{MAC}_{ij} = |x_i^Hy_j|^2/(|x_i|^2|y_j|^2)`, a small weight ``w`` on the distance of
the eigenvalues (``s`` the spectral scale) to break ties in degenerate eigenspaces, and infinite
eigenvalues (massless coordinates) matched to each other only. Modes are therefore followed
through crossings (shapes unchanged, frequencies cross) and through veering (shapes exchanged
continuously, frequencies do not cross), never sorted.
"""

from __future__ import annotations

import operator

import numpy as np
from numpy.typing import ArrayLike

from .._core._host import one_blas_thread


def _scale(lam) -> float:
    return max(float(np.max(np.abs(np.where(np.isfinite(lam), lam, 0)))), np.finfo(float).tiny)


def assignment_cost(a, lam_a, b, lam_b, *, weight: float, scale: float, mismatch: float = 10.0):
    """Cost matrix ``(k, m)`` of matching the columns of ``a`` (eigenvalues ``lam_a``) to those of
    ``b`` (``lam_b``)."""
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, 0), np.sum(np.abs(b) ** 2, 0))
    mac = num / np.where(den > 0, den, 1)
    fa, fb = np.isfinite(lam_a), np.isfinite(lam_b)
    both = fa[:, None] & fb[None, :]
    dist = np.abs(np.where(fa, lam_a, 0)[:, None] - np.where(fb, lam_b, 0)[None, :]) / scale
    dist = np.where(both, dist, np.where(~fa[:, None] & ~fb[None, :], 0.0, mismatch))
    return 1 - mac + weight * dist


def assign(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` of the least-cost assignment of the rows of ``cost`` ``(k, m)``, ``k <= m``,
    as ``scipy.optimize.linear_sum_assignment`` gives it. When every row has a unique smallest entry
    and those lie in different columns, that choice is the assignment: the sum of the row minima
    bounds every assignment's cost from below, and any other choice misses some row's unique
    minimum, so it is the only optimum and SciPy returns it too. Only the other steps (modes
    exchanging shapes, ties) call SciPy, whose import alone is a third of a second."""
    k, m = cost.shape
    cols = np.argmin(cost, axis=1)
    if len(set(cols.tolist())) == k and np.isfinite(cost).all():
        if m == 1:
            return np.arange(k), cols
        rows = np.arange(k)
        best = cost[rows, cols]
        rest = cost.copy()
        rest[rows, cols] = np.inf
        if (rest.min(axis=1) > best).all():  # each row's smallest entry is its only smallest
            return rows, cols
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment(cost)


_GUESSES = 16  # batched checks per call (each one after a step where modes changed places)


def _predicted(lam, perm, i):
    """The followed modes' eigenvalues at step ``i`` extrapolated from steps ``i - 1`` and ``i - 2``."""
    lp = lam[i - 1, perm[i - 1]]
    with np.errstate(invalid="ignore"):
        return lp if i == 1 else 2 * lp - lam[i - 2, perm[i - 2]]


def _costs(a, b, power_a, power_b, pred, lam_b, real, weight, scale):
    """:func:`assignment_cost` of finite eigenvalues for a stack of steps: ``a`` ``(L, m, k)``,
    ``b`` ``(L, m, m)``, the columns' squared norms, ``pred`` ``(L, k)``, ``lam_b`` ``(L, m)``."""
    prod = np.matmul(np.swapaxes(a, 1, 2) if real else np.swapaxes(a, 1, 2).conj(), b)
    num = prod * prod if real else np.abs(prod) ** 2
    den = power_a[:, :, None] * power_b[:, None, :]
    dist = np.abs(pred[:, :, None] - lam_b[:, None, :]) / scale
    return 1 - num / np.where(den > 0, den, 1) + weight * dist


def _steps_kept(modes, lam, perm, start, finite, power, real, weight, scale) -> int:
    """How many steps from ``start`` on keep every followed mode at its index of step ``start - 1``
    with the assignment's shortcut (:func:`assign`: unique row minima), checked for all of them at
    once; the steps up to the first that does not are exactly what the step-by-step loop gives."""
    N = lam.shape[0]
    p = perm[start - 1]
    lp = lam[start - 1:N - 1][:, p]
    with np.errstate(invalid="ignore"):  # as _predicted, step by step
        older = 2 * lp[1:] - lam[start - 1:N - 2][:, p]
        first = lp[0] if start == 1 else 2 * lp[0] - lam[start - 2, perm[start - 2]]
    pred = np.concatenate([first[None], older])
    ok = finite[start:] & finite[start - 1:N - 1] & (finite[max(start - 2, 0):N - 2] if start > 1
                                                    else np.concatenate([[True], finite[:N - 2]]))
    if not ok[0]:
        return 0
    cost = _costs(modes[start - 1:N - 1][:, :, p], modes[start:], power[start - 1:N - 1][:, p], power[start:],
                  pred, lam[start:], real, weight, scale)
    rows = np.arange(p.size)
    best = cost[:, rows, p]
    rest = cost.copy()
    rest[:, rows, p] = np.inf
    with np.errstate(invalid="ignore"):
        good = ok & (rest.min(axis=2) > best).all(axis=1) & np.isfinite(cost).all(axis=(1, 2))
    return int(np.argmin(good)) if not good.all() else good.size


@one_blas_thread
def track_modes(modes: ArrayLike, eigenvalues: ArrayLike, *, weight: float = 0.05,
                n_modes: int | None = None) -> np.ndarray:
    """Permutations following modes from step to step by their shapes (MAC, with a penalty on
    the eigenvalue's distance from its linear extrapolation), solved as an assignment problem.

    **Arguments:**

    - ``modes``: ``(N, m, m)`` mode shapes at each of ``N`` steps (columns).
    - ``eigenvalues``: ``(N, m)`` their eigenvalues.
    - ``weight``: the weight of the eigenvalue distance in the cost (0: shapes only).
    - ``n_modes``: follow only the first ``n_modes`` modes of step 0 (``None``: all ``m``). Each
      step then matches those ``k`` modes against all ``m`` of the next spectrum (a ``(k, m)``
      assignment, ``k m^2`` work per step instead of ``m^3``); the untracked modes do not compete
      for a place, so where a followed mode exchanges shapes with an unfollowed one the two
      choices can differ.

    **Returns:** ``perm`` ``(N, k)`` integers (``k = m`` unless ``n_modes``): ``perm[i, j]`` is the
    index, in the spectrum at step ``i``, of the mode that was ``j`` at step 0.

    **Example:** two modes whose frequencies cross between the steps: sorted by frequency they
    swap places, tracked by shape they do not:

    >>> import numpy as np
    >>> import rotjax as rj
    >>> modes = np.array([np.eye(2), np.eye(2)[:, ::-1]])   # step 1: the shapes in swapped order
    >>> eigenvalues = 1j * np.array([[1.0, 2.0], [1.4, 1.6]])
    >>> rj.track_modes(modes, eigenvalues)
    array([[0, 1],
           [1, 0]])
    """
    modes = np.asarray(modes)
    lam = np.asarray(eigenvalues)
    N, m = lam.shape
    try:
        k = m if n_modes is None else operator.index(n_modes)
    except TypeError:
        k = None
    if k is None or not 1 <= k <= m:
        raise ValueError(f"rotjax.track_modes: n_modes must be None or an integer from 1 to the number of "
                         f"modes ({m}); got {n_modes!r}")
    perm = np.zeros((N, k), dtype=int)
    perm[0] = np.arange(k)
    scale = _scale(lam)
    finite = np.isfinite(lam).all(axis=1)
    power = np.sum(np.abs(modes) ** 2, axis=1)  # (N, m): the columns' squared norms, once
    real = not np.iscomplexobj(modes)
    i, guesses = 1, 0
    while i < N:
        if guesses < _GUESSES:  # most steps keep every followed mode in its place: check them at once
            kept = _steps_kept(modes, lam, perm, i, finite, power, real, weight, scale)
            perm[i:i + kept] = perm[i - 1]
            i += kept
            guesses += 1
            if i == N:
                break
        p1 = perm[i - 1]
        pred = _predicted(lam, perm, i)
        if finite[i] and finite[i - 1] and (i == 1 or finite[i - 2]):
            cost = _costs(modes[i - 1][:, p1][None], modes[i][None], power[i - 1, p1][None], power[i][None],
                          pred[None], lam[i][None], real, weight, scale)[0]
        else:
            cost = assignment_cost(modes[i - 1][:, p1], pred, modes[i], lam[i], weight=weight, scale=scale)
        rows, cols = assign(cost)
        perm[i, rows] = cols
        i += 1
    return perm


@one_blas_thread
def match_modes(ref_modes, ref_lam, modes, lam, *, weight: float = 0.05) -> np.ndarray:
    """For each step, the positions in ``lam`` ``(N, m)`` of the modes matching the reference ones
    (``ref_modes`` ``(N, m, k)``, ``ref_lam`` ``(N, k)``) by shape: ``(N, k)`` integers."""
    N, _, k = ref_modes.shape
    idx = np.zeros((N, k), dtype=int)
    scale = _scale(ref_lam)
    for i in range(N):
        cost = assignment_cost(ref_modes[i], ref_lam[i], modes[i], lam[i], weight=weight, scale=scale)
        rows, cols = assign(cost)
        idx[i, rows] = cols
    return idx
