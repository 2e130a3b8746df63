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
    if np.all(np.isfinite(cost)) and np.unique(cols).size == k:
        two = np.partition(cost, 1, axis=1)[:, :2] if m > 1 else None
        if two is None or np.all(two[:, 0] < two[:, 1]):
            return np.arange(k), cols
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment(cost)


@one_blas_thread
def track_modes(modes: ArrayLike, eigenvalues: ArrayLike, *, weight: float = 0.05) -> np.ndarray:
    """Permutations following modes from step to step by their shapes (MAC, with a penalty on
    the eigenvalue's distance from its linear extrapolation), solved as an assignment problem.

    **Arguments:**

    - ``modes``: ``(N, m, m)`` mode shapes at each of ``N`` steps (columns).
    - ``eigenvalues``: ``(N, m)`` their eigenvalues.
    - ``weight``: the weight of the eigenvalue distance in the cost (0: shapes only).

    **Returns:** ``perm`` ``(N, m)`` integers: ``perm[i, j]`` is the index, in the spectrum at
    step ``i``, of the mode that was ``j`` at step 0.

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
    perm = np.zeros((N, m), dtype=int)
    perm[0] = np.arange(m)
    scale = _scale(lam)
    for i in range(1, N):
        lp = lam[i - 1, perm[i - 1]]
        with np.errstate(invalid="ignore"):
            pred = lp if i == 1 else 2 * lp - lam[i - 2, perm[i - 2]]
        cost = assignment_cost(modes[i - 1][:, perm[i - 1]], pred, modes[i], lam[i], weight=weight, scale=scale)
        rows, cols = assign(cost)
        perm[i, rows] = cols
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
