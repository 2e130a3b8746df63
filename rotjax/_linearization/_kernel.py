"""The compiled spectrum kernel: one function from a pencil and a
:class:`~rotjax._linearization._plan.SpectrumPlan` to a :class:`Spectrum` (the mathematics is in
:mod:`rotjax._linearization._spectrum`). Its LAPACK calls run one after the other
(:mod:`rotjax._linearization._lapack`)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._lapack import Sequence
from ._plan import CONDENSED, SHIFT_INVERT, SpectrumPlan
from ._routes import (GENERIC, GYRO_DEFINITE, GYRO_KREIN, INF_J, ROUTE_FNS, ROUTES, SYMMETRIC,
                      condense, normalise, route_generic_singular, stiffness_structure)


class Spectrum(eqx.Module):
    """Modes of ``lambda^2 M + lambda (C + G) + K``, one eigenvalue per mode.

    Returned by :func:`rotjax.spectrum` and :func:`rotjax.pencil_spectrum` (see
    :mod:`rotjax._linearization._spectrum` for the routes).

    **Fields:**

    - ``eigenvalues``: ``(n,)`` complex, ``sigma + i nu`` with ``nu >= 0``, ascending ``nu``
      [rad per unit time].
    - ``modes``: ``(n, n)`` unit right eigenvectors (columns, displacement part).
    - ``left_modes``: ``(n, n)`` left eigenvectors (``P(lambda)^H y = 0``).
    - ``on_axis``: ``(n,)`` ``True`` where the eigenvalue is purely imaginary by structure.
    - ``krein``: ``(n,)`` Krein signature (+1/-1) of on-axis eigenvalues of undamped pencils,
      0 else.
    - ``route``: index into ``ROUTES`` (see :attr:`route_name`).
    - ``full``: the ``2n`` eigenvalues (see :meth:`all_eigenvalues`).
    - ``stiffness_definite``: whether ``K`` is positive definite (scale-aware test, see
      :mod:`rotjax._linearization._spectrum`).
    """

    eigenvalues: jax.Array
    modes: jax.Array | None
    left_modes: jax.Array | None
    on_axis: jax.Array
    krein: jax.Array
    route: jax.Array
    full: jax.Array | None
    stiffness_definite: jax.Array | None = None

    @property
    def frequencies(self) -> jax.Array:
        """``Im lambda`` per mode (ascending), rad per unit time."""
        return jnp.imag(self.eigenvalues)

    @property
    def growth_rates(self) -> jax.Array:
        """``Re lambda`` per mode (exactly 0 for eigenvalues on the imaginary axis by structure)."""
        return jnp.real(self.eigenvalues)

    @property
    def growth_rate(self) -> jax.Array:
        """Largest real part of the spectrum."""
        return jnp.max(self.growth_rates, axis=-1)

    def all_eigenvalues(self) -> jax.Array:
        """The full spectrum (``2n``), sorted by imaginary then real part: for undamped pencils
        the modes and their partners (the conjugate of a complex eigenvalue, ``-lambda`` of a real
        one: Hamiltonian symmetry), so on-axis eigenvalues stay exactly imaginary; for damped
        (``'generic'``) pencils all eigenvalues of the state matrix as computed."""
        if self.full is None:
            raise ValueError("this Spectrum was computed without the full spectrum")
        return self.full

    @property
    def route_name(self) -> str:
        """The name of the eigen-route that computed it (``'symmetric'``, ``'gyroscopic'``, ...;
        concrete, unbatched spectra only)."""
        return ROUTES[int(self.route)]


class _Options:
    """What the routes compute (trace-time constants, and the kernel's definiteness test)."""

    def __init__(self, vectors, full, krein_tol, zero_tol, k_definite, k_singular, omega2, complex_vectors=False):
        self.vectors, self.full, self.omega2 = vectors, full, omega2
        self.complex_vectors = complex_vectors
        self.krein_tol, self.zero_tol = krein_tol, zero_tol
        self.k_definite, self.k_singular = k_definite, k_singular


def _sort_all(lam):
    return lam[jnp.lexsort((jnp.real(lam), jnp.imag(lam)))]


def _quad(yh, A, x):
    """``y_k^H A x_k`` for every column ``k`` (one matrix product)."""
    return jnp.sum(yh * (A.astype(x.dtype) @ x), axis=0)


@jax.custom_jvp
def _with_derivative(lam, x, y, M, C, G, K):
    """The eigenvalues ``lam`` (computed elsewhere, no derivative of their own), given the
    first-order perturbation formula as their derivative with respect to the matrices."""
    return lam


@_with_derivative.defjvp
def _with_derivative_jvp(primals, tangents):
    lam, x, y, M, C, G, K = primals
    dM, dC, dG, dK = tangents[3:]
    finite = jnp.isfinite(lam)  # infinite eigenvalues (massless coordinates): no derivative
    lam0 = jnp.where(finite, lam, 0)
    yh = jnp.conj(y)
    num = lam0**2 * _quad(yh, dM, x) + lam0 * _quad(yh, dC + dG, x) + _quad(yh, dK, x)
    den = 2 * lam0 * _quad(yh, M, x) + _quad(yh, C + G, x)
    den = jnp.where(jnp.abs(den) > 0, den, 1)
    return lam, jnp.where(finite, -num / den, 0).astype(lam.dtype)


def _attach_derivative(lam, x, y, M, C, G, K):
    sg = jax.lax.stop_gradient
    return _with_derivative(sg(lam), sg(x), sg(y), M, C, G, K)


def _run_route(fn, args, token, opts):
    """One route with its own chain of LAPACK calls (started after ``token``); undamped routes
    get their partners (Hamiltonian symmetry) as the full spectrum."""
    Mt, C0, G0, Kt = args
    seq = Sequence(token)
    lam, x, y, on, krein, full, k_definite = fn(Mt, C0, G0, Kt, seq, opts)
    if not opts.vectors:
        x = y = None
    elif opts.complex_vectors:  # routes behind one switch return one dtype
        same = y is x
        x = x.astype(lam.dtype)
        y = x if same else y.astype(lam.dtype)
    if opts.full and full is None:
        cplx = jnp.imag(lam) != 0
        pair = lambda v: jnp.where(cplx[None, :], jnp.conj(v), v)
        full = (jnp.concatenate([lam, jnp.where(cplx, jnp.conj(lam), -lam)]),
                jnp.concatenate([x, pair(x)], 1), jnp.concatenate([y, pair(y)], 1))
    out_token = jnp.real(jnp.ravel(seq.token)[0]).astype(Mt.dtype)
    return (lam, x, y, on, krein, full, jnp.asarray(k_definite)), out_token


def _select_route(fns, chosen, args, token, opts):
    """The route whose ``chosen`` flag is true, as a chain of ``lax.cond``: one route runs
    (unbatched), and under ``vmap`` (where a switch or cond runs every branch) the routes' LAPACK
    calls still run one after the other (each route starts from the previous one's token; a
    ``lax.switch`` would give them independent chains)."""
    shape = jax.eval_shape(lambda a, t: _run_route(fns[0], a, t, opts), args, token)
    out = (jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shape[0]), token)
    for fn, c in zip(fns, chosen):
        out = jax.lax.cond(c, lambda o, f=fn: _run_route(f, args, o[1], opts), lambda o: o, out)
    return out


def _nan(a):
    """NaN like ``a`` (both parts of a complex array, so that frequencies are NaN too)."""
    nan = complex(np.nan, np.nan) if jnp.iscomplexobj(a) else np.nan
    return jnp.full_like(a, nan)


def _physical(lam, x, y, T, P):
    """Back to physical coordinates; the fake (massless) modes become infinite eigenvalues."""
    cd = x.dtype
    fake = jnp.sum(jnp.abs(P.astype(cd) @ x) ** 2, 0) > 0.5 * jnp.sum(jnp.abs(x) ** 2, 0)
    x_out = jnp.where(fake[None, :], 0, T.astype(cd) @ x)
    y_out = x_out if y is x else jnp.where(fake[None, :], 0, T.astype(cd) @ y)
    inf = jnp.where(jnp.imag(lam) >= 0, INF_J, -INF_J)
    return jnp.where(fake, inf, lam).astype(lam.dtype), x_out, y_out, fake


def solve(M, C, G, K, plan: SpectrumPlan, krein_tol=None, zero_tol=None, *, omega=None,
          vectors: bool = True, full: bool = True, derivative: bool = True,
          normalised: bool = True) -> Spectrum:
    """The spectrum of one pencil by ``plan`` (works under ``jit``/``vmap``).

    ``omega``: the rotation rate the pencil was linearised at (scalar or 3-vector; ``None`` if
    unknown): centrifugal terms of size ``omega^2 M`` in ``K`` set the scale against which its
    zero and definite eigenvalues are judged (:mod:`rotjax._linearization._routes`).
    ``vectors``: compute mode shapes (``False``: ``modes`` and ``left_modes`` are ``None`` and no
    derivative is attached); ``full``: the ``2n`` spectrum (needs ``vectors``); ``derivative``:
    attach the eigenvalue derivative rule.
    """
    full = full and vectors
    derivative = derivative and vectors
    sg = jax.lax.stop_gradient
    M0, C0, G0, K0 = sg(M), sg(C), sg(G), sg(K)
    n, dt = M.shape[-1], M.dtype
    seq = Sequence()
    condensing = plan.mass in (CONDENSED, None)
    switch = plan.static_route is None
    if condensing:
        Mt, Kt, T, P, has, algebraic = condense(M0, C0, G0, K0, seq)
        if plan.mass is None:  # traced: shift-and-invert (which also handles a regular M) when
            keep = has & ~algebraic  # the massless equations are not algebraic
            eye = jnp.eye(n, dtype=dt)
            Mt, Kt = jnp.where(keep, M0, Mt), jnp.where(keep, K0, Kt)
            T, P = jnp.where(keep, eye, T), jnp.where(keep, 0, P)
    else:
        Mt, Kt = M0, K0
    # definiteness of the (condensed) stiffness: the symmetric route reads it off its own
    # eigenvalues; the others need it beforehand (route choice, Krein zeros, stability)
    omega2 = None if omega is None else jnp.sum(jnp.real(sg(jnp.asarray(omega))) ** 2).astype(dt)
    if plan.mass == SHIFT_INVERT or any(r != SYMMETRIC for r in plan.routes):
        k_definite, k_singular = stiffness_structure(Kt, Mt, omega2, seq)
    else:
        k_definite = k_singular = None
    opts = _Options(vectors or condensing, full, krein_tol, zero_tol, k_definite, k_singular, omega2)
    fns = ROUTE_FNS
    if plan.mass is None:
        fns = ROUTE_FNS[:GENERIC] + (route_generic_singular,)
    args = (Mt, C0, G0, Kt)
    if plan.mass == SHIFT_INVERT:
        (lam, x, y, on, krein, fl, kd), _ = _run_route(route_generic_singular, args, seq.token, opts)
        idx = GENERIC
    elif not switch:
        idx = plan.static_route
        (lam, x, y, on, krein, fl, kd), _ = _run_route(fns[idx], args, seq.token, opts)
    else:
        gyro = jnp.where(k_definite, GYRO_DEFINITE, GYRO_KREIN)
        idx = jnp.where(jnp.all(C0 == 0), jnp.where(jnp.all(G0 == 0), SYMMETRIC, gyro), GENERIC)
        if plan.method == "gyroscopic":
            idx = gyro
        if plan.mass is None and plan.method == "auto":
            idx = jnp.where(keep, GENERIC, idx)
        token = jnp.real(jnp.ravel(seq.token)[0]).astype(dt)
        opts.complex_vectors = True
        (lam, x, y, on, krein, fl, kd), _ = _select_route([fns[r] for r in plan.routes],
                                                          [idx == r for r in plan.routes], args, token, opts)
    if condensing:
        lam, x, y, fake = _physical(lam, x, y, T, P)
        on, krein = on & ~fake, jnp.where(fake, 0, krein)
        if fl is not None:
            fl = _physical(*fl, T, P)[:3]
    if not switch and plan.static_route == SYMMETRIC and not condensing:
        order = None  # eigh's order (see route_symmetric)
    else:
        order = jnp.lexsort((-jnp.real(lam), jnp.imag(lam)))
        lam, on, krein = lam[order], on[order], krein[order]
    if vectors:
        same = y is x
        norm = normalise if normalised else (lambda v: v)
        x = norm(x if order is None else x[:, order])
        y = x if same else norm(y if order is None else y[:, order])
    else:
        x = y = None
    # a pencil with NaN or inf entries has no spectrum (LAPACK's answer for one is arbitrary: the
    # symmetric route returned 0 for K = [[nan]]): NaN, which Campbell diagrams report as
    # spectrum_nonfinite and pencil_spectrum refuses for concrete matrices
    finite = jnp.all(jnp.isfinite(M0)) & jnp.all(jnp.isfinite(C0)) & jnp.all(jnp.isfinite(G0)) & jnp.all(jnp.isfinite(K0))
    lam = jnp.where(finite, lam, _nan(lam))
    if fl is not None:
        fl = (jnp.where(finite, fl[0], _nan(fl[0])),) + tuple(fl[1:])
    if derivative:
        lam = _attach_derivative(lam, x, y, M, C, G, K)
    flam = None
    if fl is not None:
        flam, fx, fy = fl
        if derivative:
            flam = _attach_derivative(flam, normalise(fx), normalise(fy), M, C, G, K)
        flam = _sort_all(flam)
    return Spectrum(lam, x, y, on, krein, jnp.asarray(idx, jnp.int32), flam, kd)


__all__ = ["ROUTES", "Spectrum", "solve"]
