r"""Which spectrum route to compile: planned once, in one place, for every caller
(:func:`rotjax.spectrum`, :func:`rotjax.stability_code`, :func:`rotjax.campbell`,
:func:`rotjax.compare_linearizations`).

A :class:`SpectrumPlan` says how the mass matrix is treated (regular, massless coordinates
condensed, shift-and-invert, or decided inside the compiled kernel) and which routes the kernel
contains: one route (chosen before compiling, from the concrete matrices, with NumPy, nothing
compiled) or several behind a ``lax.switch`` on the traced structure (under ``jit``/``vmap``, or a
batch whose points need different routes). The structure tests are the same scale-aware ones the
kernel uses (:mod:`rotjax._linearization._routes`), in NumPy.
"""

from __future__ import annotations

import equinox as eqx
import jax
import numpy as np

from .._core._host import one_blas_thread
from ._routes import GENERIC, GYRO_DEFINITE, GYRO_KREIN, SYMMETRIC, eps_of

METHODS = ("auto", "symmetric", "gyroscopic", "generic")
REGULAR, CONDENSED, SHIFT_INVERT = 0, 1, 2
_FAMILY = {"auto": (SYMMETRIC, GYRO_DEFINITE, GYRO_KREIN, GENERIC), "symmetric": (SYMMETRIC,),
           "gyroscopic": (GYRO_DEFINITE, GYRO_KREIN), "generic": (GENERIC,)}


class SpectrumPlan(eqx.Module):
    """How a spectrum kernel is compiled.

    ``mass``: ``0`` regular ``M``; ``1`` massless coordinates condensed statically; ``2``
    singular ``M`` with damping or gyroscopic terms on its null space (shift-and-invert);
    ``None`` decided inside the kernel (traced matrices). ``routes``: indices into
    :data:`rotjax._linearization._routes.ROUTES` the kernel contains (one: no switch).
    """

    mass: int | None = eqx.field(static=True)
    routes: tuple[int, ...] = eqx.field(static=True)
    method: str = eqx.field(static=True, default="auto")

    @property
    def static_route(self) -> int | None:
        return self.routes[0] if len(self.routes) == 1 else None


def check_method(method) -> None:
    if method not in METHODS:
        raise ValueError(f"'method' must be one of {METHODS}, got {method!r}")


def _is_concrete(*xs) -> bool:
    return not any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(xs))


def np_stiffness_definite(K, M, omega2, eps: float) -> np.ndarray:
    """NumPy twin of :func:`rotjax._linearization._routes.stiffness_structure` (definiteness),
    for one ``(n, n)`` or a stack ``(N, n, n)`` of stiffnesses (``M`` and ``omega2`` alike, or
    ``omega2`` ``None``): eigenvalues first (cheap); only points whose smallest eigenvalue is
    within the a-priori bound are judged a posteriori."""
    K = 0.5 * (K + np.swapaxes(K, -1, -2))
    stack = K.reshape(-1, *K.shape[-2:])
    mstack = np.broadcast_to(M, K.shape).reshape(stack.shape)
    w2 = np.zeros(stack.shape[0]) if omega2 is None else np.broadcast_to(omega2, K.shape[:-2]).reshape(-1)
    n = K.shape[-1]
    kev = np.linalg.eigvalsh(stack)
    bound = 4 * n * eps * (np.max(np.abs(kev), axis=-1) + w2 * np.max(np.abs(mstack), axis=(-2, -1)))
    out = kev[:, 0] > bound
    for i in np.flatnonzero(np.abs(kev[:, 0]) <= bound):
        k = stack[i]
        ev, U = np.linalg.eigh(k)
        res = np.linalg.norm(k @ U - U * ev[None, :], axis=0)
        size = np.sum(np.abs(U) * ((np.abs(k) + w2[i] * np.abs(mstack[i])) @ np.abs(U)), axis=0)
        out[i] = bool(np.all((ev > 0) & (np.abs(ev) > 10 * res + 100 * n * eps * size)))
    return out.reshape(K.shape[:-2])


def np_mass_mode(M, C, G, K, eps: float):
    """``(mode, Mt, Kt)``: ``mode`` 0 regular ``M``, 1 massless coordinates to condense, 2 singular
    ``M`` with damping/gyroscopic terms on its null space; ``Mt, Kt`` the matrices whose structure
    decides the route (the condensed ones for mode 1)."""
    n = M.shape[-1]
    mev, U = np.linalg.eigh(0.5 * (M + M.T))
    own = np.sum(np.abs(U) * (np.abs(M) @ np.abs(U)), axis=0)
    massless = mev <= 100 * n * eps * own
    if not massless.any():
        return REGULAR, M, K
    N = U[:, massless]
    small = lambda A: np.linalg.norm(A @ N) <= 1e3 * n * eps * np.linalg.norm(A)
    if not (small(C) and small(G)):
        return SHIFT_INVERT, M, K
    R = U[:, ~massless]
    Kr = R.T @ K @ R - R.T @ K @ N @ np.linalg.solve(N.T @ K @ N, N.T @ K @ R)
    return CONDENSED, R.T @ M @ R, Kr


def _omega2(omega, batch_shape):
    """``|omega|^2`` per point (planar rates: one number per point; spatial: a 3-vector each)."""
    if omega is None:
        return None
    w = np.asarray(omega, dtype=np.float64)
    npts = int(np.prod(batch_shape))
    w2 = w.reshape(npts) ** 2 if w.size == npts else np.sum(w.reshape(npts, 3) ** 2, axis=-1)
    return w2.reshape(batch_shape)


@one_blas_thread
def plan_spectrum(M, C, G, K, *, method: str = "auto", omega=None) -> SpectrumPlan:
    """The one planner of spectrum routes.

    **Arguments:**

    - ``M, C, G, K``: the pencil's matrices, shape ``(n, n)`` or batched ``(..., n, n)``;
      traced or concrete.
    - ``method``: ``'auto'`` (by structure), ``'symmetric'``, ``'gyroscopic'`` or ``'generic'``.
    - ``omega``: the rotation rate(s) of the linearisation (scale of the centrifugal terms in
      ``K``), or ``None``.

    **Returns:** a :class:`SpectrumPlan`. Concrete matrices: the mass treatment from the (first)
    point; the route from the structure (``C``, ``G`` zero anywhere in the batch; ``K`` positive
    definite at every point for the gyroscopic routes, a switch between the two when the batch is
    mixed). Traced matrices: every route ``method`` allows, selected inside the kernel.
    """
    check_method(method)
    if not _is_concrete(M, C, G, K, omega):
        return SpectrumPlan(None, _FAMILY[method], method)
    eps = eps_of(np.result_type(M.dtype, np.float32))
    M, C, G, K = (np.asarray(a, dtype=np.float64) for a in (M, C, G, K))
    n = M.shape[-1]
    flat = [a.reshape(-1, n, n) for a in (M, C, G, K)]
    mode, Mt, Kt = np_mass_mode(*(a[0] for a in flat), eps)
    if mode == SHIFT_INVERT:
        return SpectrumPlan(SHIFT_INVERT, (GENERIC,), method)
    if method in ("symmetric", "generic"):
        return SpectrumPlan(mode, _FAMILY[method], method)
    if method == "auto":
        if C.any():
            return SpectrumPlan(mode, (GENERIC,), method)
        if not G.any():
            return SpectrumPlan(mode, (SYMMETRIC,), method)
    # gyroscopic family: the definite route where K is positive definite
    w2 = _omega2(omega, (flat[0].shape[0],))
    if mode == REGULAR:
        kpd = np_stiffness_definite(flat[3], flat[0], w2, eps)
    elif flat[0].shape[0] == 1:
        kpd = np.array([np_stiffness_definite(Kt, Mt, None if w2 is None else w2[0], eps)])
    else:
        kpd = np.array([True, False])  # condensed batch: decided in the kernel
    if np.all(kpd):
        return SpectrumPlan(mode, (GYRO_DEFINITE,), method)
    if not np.any(kpd):
        return SpectrumPlan(mode, (GYRO_KREIN,), method)
    return SpectrumPlan(mode, (GYRO_DEFINITE, GYRO_KREIN), method)


@one_blas_thread
def plan_batch(M, C, G, K, *, method: str = "auto", omega=None) -> list[tuple[np.ndarray | None, SpectrumPlan]]:
    """Plans for a concrete batch ``(N, n, n)``: ``[(indices, plan), ...]`` covering the batch, one
    static route per group where the points need different gyroscopic routes (a ``lax.switch``
    under ``vmap`` would run both routes at every point); ``indices`` ``None`` means all."""
    plan = plan_spectrum(M, C, G, K, method=method, omega=omega)
    if plan.static_route is not None or plan.mass != REGULAR or not _is_concrete(M, C, G, K, omega):
        return [(None, plan)]
    eps = eps_of(np.result_type(M.dtype, np.float32))
    kpd = np_stiffness_definite(np.asarray(K, dtype=np.float64), np.asarray(M, dtype=np.float64),
                                _omega2(omega, K.shape[:1]), eps)
    return [(np.flatnonzero(kpd), SpectrumPlan(REGULAR, (GYRO_DEFINITE,), method)),
            (np.flatnonzero(~kpd), SpectrumPlan(REGULAR, (GYRO_KREIN,), method))]
