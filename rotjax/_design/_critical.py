r"""Critical speeds: the rotation rate at which the linearisation about the equilibrium branch
becomes singular (a divergence), found by Newton's method on an extended system, not by scanning.

**Notation.** :math:`R(q, \omega) = \partial V_\mathrm{eff}/\partial q = -\partial L/\partial q\,
(q, 0, \omega)` is the equilibrium residual and :math:`K = \partial R/\partial q` the stiffness (the
Hessian of the effective potential, symmetric). At a critical speed :math:`K` has a null vector
:math:`\varphi`: an eigenvalue ``lambda = 0`` of the linearisation, a mode of zero frequency.

**Extended systems** (``kind='exact'``). The unknowns are :math:`y = (q, \varphi, \omega, \mu)`
(``2n + 2`` numbers) and the equations

.. math:: R(q, \omega) + \mu\varphi = 0,\qquad K(q, \omega)\varphi = 0,\qquad
          c\cdot\varphi = 1,\qquad e_4 = 0,

with :math:`c` the starting null-vector guess (the normalisation) and

* a **fold** (limit point) of the branch: :math:`e_4 = \mu`. This is the Moore--Spence system
  (the multiplier :math:`\mu` vanishes), regular at a quadratic fold;
* a **branch point**: :math:`e_4 = \varphi\cdot\partial_\omega R(q, \omega)`, the regular system
  of Moore (1980) for simple bifurcation points (the unfolding term :math:`\mu\varphi` makes the
  Jacobian regular where two branches cross; :math:`\mu = 0` at the solution, checked). The
  Moore--Spence system is singular at a branch point (the crossing branch's tangent is a null
  vector of its Jacobian), which is why both are needed. Symmetry-breaking pitchforks -- the usual
  divergence of a rotating structure, e.g. the universal-joint pendulum's
  :math:`\omega^2 = 1/(I_x - I_z)` or a straight beam buckling sideways -- are branch points
  with :math:`\varphi\perp\partial_\omega R` along the whole symmetric branch.

``point='auto'`` (default) decides from the start: a branch point when the starting null vector
is orthogonal to :math:`\partial_\omega R` (relative size below ``1e-8``), a fold otherwise.

``kind='undeformed'`` (the naive linearisation about ``model.undeformed()``) and
``kind='series'`` (the truncated series in :math:`\omega`, :func:`rotjax.series_coefficients`)
have no equilibrium to follow: unknowns :math:`(\varphi, \omega)`, equations
:math:`K(\omega)\varphi = 0`, :math:`c\cdot\varphi = 1`.

**Start.** The equilibrium at ``omega_guess`` (:func:`rotjax.equilibrium` from ``guess``), the
eigenvectors :math:`v_i` of its stiffness, and for each eigenvalue the rate at which a linear
extrapolation (:math:`d\lambda_i/d\omega \approx v_i^T(\partial K/\partial\omega)v_i`, a secant
in :math:`\omega` at the starting equilibrium: the branch's own motion is neglected) puts it at
zero; the eigenvector whose predicted crossing is nearest ``omega_guess`` is the starting null
vector (``mode`` overrides it).

**Derivatives.** The root is differentiated by the implicit function theorem
(``optimistix.ImplicitAdjoint``) with respect to everything in ``model``, forward and reverse.

**Flutter** (``point='flutter'``, undamped linearisations). A flutter is not a singularity of
:math:`K`: two eigenvalues :math:`i\nu` of opposite Krein signature collide on the imaginary axis and
leave it. With :math:`H(\nu) = K - \nu^2 M + i\nu G` (Hermitian) and the real function
:math:`g(\nu, \omega)` from the bordered system :math:`\begin{pmatrix}H & b\\ b^H & 0\end{pmatrix}
\begin{pmatrix}v\\ g\end{pmatrix} = \begin{pmatrix}0\\ 1\end{pmatrix}` (zero exactly where
:math:`H` is singular), the collision is a double root in :math:`\nu`: the unknowns are
:math:`(q, \nu, \omega)` and the equations :math:`R = 0`, :math:`g = 0`,
:math:`\partial g/\partial\nu = 0` (regular at a generic collision); ``b`` is the shape of the
colliding pair at ``omega_guess`` (the most unstable mode if the spectrum is off the axis there,
else the nearest adjacent pair of opposite Krein signature). ``.frequency`` is the collision
frequency. A damped linearisation is refused: with complete damping a Lagrangian model with
Rayleigh dissipation loses stability only where :math:`K` becomes singular (Kelvin--Tait--Chetaev),
which ``point='auto'`` finds. With ``point='auto'`` near a flutter the Newton solve fails
(``RESULTS.critical_failed``) and the error message says that the instability is a flutter.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.typing import ArrayLike

from .._core._mechanics import equilibrium_residual
from .._core._model import AbstractModel
from .._core._results import AbstractResult, RESULTS, is_successful, raise_if_failed
from .._core._validate import _concrete, as_state, check_model, check_param
from .._equilibria._equilibrium import equilibrium
from .._linearization._linearize import linearize
from .._linearization._series import series_coefficients
from .._core._compile import filter_jit

KINDS = ("exact", "undeformed", "series")
POINTS = ("auto", "fold", "branch_point", "flutter")
_SYMMETRY_TOL = 1e-8


class CriticalSpeed(AbstractResult):
    """A critical speed of ``model``: the rate ``omega`` at which the stiffness of the
    linearisation (of kind ``kind``) is singular. Returned by :func:`rotjax.critical_speed`.

    **Fields:**

    - ``omega``: the critical rotation rate (rad per unit time, scalar).
    - ``q``: ``(n,)`` the equilibrium there (``kind='exact'``; the undeformed shape otherwise).
    - ``mode``: ``(n,)`` the unit null vector of the stiffness (the shape of the divergence; for
      a flutter the complex shape of the colliding pair).
    - ``branch_point``: ``True`` where the branch point system was solved, ``False`` for a fold
      (and otherwise).
    - ``residual``: the max norm of the (scaled) extended system.
    - ``result``: the outcome (a :class:`rotjax.RESULTS` item).
    - ``num_steps``: Newton iterations.
    - ``frequency``: the frequency of that mode (0 for a divergence; the collision frequency of
      a flutter).
    - ``kind``: the linearisation (``'exact'``, ``'undeformed'``, ``'series'``).
    - ``instability``: ``'divergence'`` or ``'flutter'``.
    """

    omega: jax.Array
    q: jax.Array
    mode: jax.Array
    branch_point: jax.Array
    residual: jax.Array
    result: RESULTS
    num_steps: jax.Array
    frequency: jax.Array
    kind: str = eqx.field(static=True, default="exact")
    instability: str = eqx.field(static=True, default="divergence")


def _stop(tree):
    return jax.tree_util.tree_map(lambda x: jax.lax.stop_gradient(x) if eqx.is_array(x) else x, tree)


def _stiffness(model, q, w):
    return jax.jacfwd(lambda q_: equilibrium_residual(model, q_, w))(q)


def _pick_mode(kmat, dk, mode):
    """Starting null vector: ``mode`` if given, else the eigenvector of ``kmat`` whose eigenvalue
    a linear extrapolation with the rate ``dk`` (a matrix, dK/domega) puts at zero nearest."""
    lam, vec = jnp.linalg.eigh(0.5 * (kmat + kmat.T))
    slope = jnp.einsum("ji,jk,ki->i", vec, 0.5 * (dk + dk.T), vec)
    tiny = jnp.finfo(lam.dtype).tiny
    shift = jnp.where(jnp.abs(slope) > tiny, -lam / jnp.where(jnp.abs(slope) > tiny, slope, 1.0), jnp.inf)
    i = jnp.argmin(jnp.abs(shift))
    phi = vec[:, i] if mode is None else mode / jnp.linalg.norm(mode)
    scale = jnp.maximum(jnp.max(jnp.abs(lam)), tiny)
    return phi, scale


@filter_jit
def _start_exact(model, w, guess, mode, max_steps):
    model = _stop(model)
    eq = equilibrium(model, omega=w, guess=guess, throw=False, max_steps=max_steps)
    q = jnp.where(jnp.all(jnp.isfinite(eq.q)), eq.q, guess)
    # secants in omega at the starting equilibrium (one more Hessian, no third derivatives)
    dw = 1e-4 * jnp.maximum(jnp.abs(w), 1.0)
    ws = jnp.stack([w, w + dw])
    ks = jax.vmap(lambda w_: _stiffness(model, q, w_))(ws)
    rs = jax.vmap(lambda w_: equilibrium_residual(model, q, w_))(ws)
    kmat, dk, rw = ks[0], (ks[1] - ks[0]) / dw, (rs[1] - rs[0]) / dw
    phi, scale = _pick_mode(kmat, dk, mode)
    tiny = jnp.finfo(q.dtype).tiny
    sym = jnp.abs(phi @ rw) <= _SYMMETRY_TOL * jnp.maximum(jnp.linalg.norm(rw), tiny)
    return q, phi, sym, scale


def _exact_residual(y, args):
    model, c, bp, kscale, wscale = args
    n = c.shape[0]
    q, phi, w, mu = y[:n], y[n : 2 * n], y[2 * n], y[2 * n + 1]
    r, lin = jax.linearize(lambda q_, w_: equilibrium_residual(model, q_, w_), q, w)
    kphi = lin(phi, jnp.zeros_like(w))
    rw = lin(jnp.zeros_like(q), jnp.ones_like(w))
    e4 = jnp.where(bp, (phi @ rw) * wscale, mu) / kscale
    return jnp.concatenate([(r + mu * phi) / kscale, kphi / kscale, jnp.reshape(c @ phi - 1, (1,)),
                            jnp.reshape(e4, (1,))])


class _PencilStiffness(eqx.Module):
    """``K(omega)`` without an equilibrium: about the undeformed shape, or the truncated series."""

    model: AbstractModel
    coefficients: jax.Array | None  # (order + 1, n, n) for the series

    def __call__(self, w):
        if self.coefficients is None:
            return _stiffness(self.model, self.model.undeformed().astype(w.dtype), w)
        powers = w ** jnp.arange(self.coefficients.shape[0], dtype=w.dtype)
        return jnp.tensordot(powers, self.coefficients, axes=1)


@filter_jit
def _start_pencil(stiff, w, mode):
    stiff = _stop(stiff)
    kmat, dk = jax.jvp(stiff, (w,), (jnp.ones_like(w),))
    return _pick_mode(kmat, dk, mode)


def _pencil_residual(y, args):
    stiff, c, kscale = args
    n = c.shape[0]
    phi, w = y[:n], y[n]
    return jnp.concatenate([stiff(w) @ phi / kscale, jnp.reshape(c @ phi - 1, (1,))])


def _outcome(sol, y, resid):
    ok = sol.result == optx.RESULTS.successful
    maxed = sol.result == optx.RESULTS.nonlinear_max_steps_reached
    r = RESULTS.where(ok, RESULTS.successful,
                      RESULTS.where(maxed, RESULTS.critical_max_steps, RESULTS.critical_failed))
    finite = jnp.all(jnp.isfinite(y)) & jnp.isfinite(resid)
    return RESULTS.where(finite, r, RESULTS.critical_nonfinite)


@filter_jit
def _solve_exact(model, w0, q0, phi0, bp, kscale, solver, max_steps, atol):
    n = q0.shape[0]
    wscale = jnp.maximum(jnp.abs(w0), 1.0)
    args = (model, jax.lax.stop_gradient(phi0), bp, jax.lax.stop_gradient(kscale), wscale)
    y0 = jnp.concatenate([q0, phi0, jnp.stack([w0, jnp.zeros_like(w0)])])
    sol = optx.root_find(_exact_residual, solver, y0, args, max_steps=max_steps, throw=False,
                         adjoint=optx.ImplicitAdjoint())
    y = sol.value
    resid = jnp.max(jnp.abs(_exact_residual(y, args)))
    result = _outcome(sol, y, resid)
    # a branch point system can meet points with R != 0 (mu != 0) where the problem is not symmetric
    spurious = bp & (jnp.abs(y[2 * n + 1]) / kscale > 1e3 * jnp.maximum(atol, 1e-14))
    result = RESULTS.where(is_successful(result) & spurious, RESULTS.critical_not_equilibrium, result)
    phi = y[n : 2 * n]
    return CriticalSpeed(y[2 * n], y[:n], phi / jnp.linalg.norm(phi), bp, resid, result,
                         sol.stats["num_steps"], jnp.zeros_like(y[2 * n]), kind="exact")


@filter_jit
def _solve_pencil(stiff, w0, phi0, kscale, solver, max_steps, kind):
    n = phi0.shape[0]
    args = (stiff, jax.lax.stop_gradient(phi0), jax.lax.stop_gradient(kscale))
    y0 = jnp.concatenate([phi0, jnp.reshape(w0, (1,))])
    sol = optx.root_find(_pencil_residual, solver, y0, args, max_steps=max_steps, throw=False,
                         adjoint=optx.ImplicitAdjoint())
    y = sol.value
    resid = jnp.max(jnp.abs(_pencil_residual(y, args)))
    phi = y[:n]
    q = stiff.model.undeformed().astype(y.dtype)
    return CriticalSpeed(y[n], q, phi / jnp.linalg.norm(phi), jnp.zeros((), bool), resid,
                         _outcome(sol, y, resid), sol.stats["num_steps"], jnp.zeros_like(y[n]), kind=kind)


# ---------------------------------------------------------------------------------------------
# flutter: a collision of two eigenvalues of opposite Krein signature on the imaginary axis


def _bordered(M, G, K, b, nu):
    """``z`` solving ``[[H, b], [b^H, 0]] z = e_{n+1}``, ``H = K - nu^2 M + i nu G`` (Hermitian for
    real symmetric ``M``, ``K`` and skew ``G``, so ``g = z[n]`` is real: minus the eigenvalue of
    ``H`` nearest zero when ``b`` is its eigenvector; ``z[:n]`` is the null vector where ``g = 0``)."""
    n = b.shape[0]
    H = K.astype(b.dtype) - nu**2 * M.astype(b.dtype) + 1j * nu * G.astype(b.dtype)
    big = jnp.block([[H, b[:, None]], [jnp.conj(b)[None, :], jnp.zeros((1, 1), b.dtype)]])
    return jnp.linalg.solve(big, jnp.zeros(n + 1, b.dtype).at[n].set(1.0))


def _flutter_residual(y, args):
    model, b, kscale, nscale = args
    n = b.shape[0]
    q, nu, w = y[:n], y[n], y[n + 1]
    lin = linearize(model, q, w)
    g = lambda nu_: jnp.real(_bordered(lin.M, lin.G, lin.K, b, nu_)[n])
    gv, gnu = jax.jvp(g, (nu,), (jnp.ones_like(nu),))
    return jnp.concatenate([equilibrium_residual(model, q, w) / kscale,
                            jnp.stack([gv / kscale, gnu * nscale / kscale])])


@filter_jit
def _start_flutter(model, w, guess, max_steps):
    """The equilibrium at ``w``, the colliding pair's frequency and shape: the most unstable mode if
    the spectrum is off the axis, else the nearest adjacent pair of opposite Krein signature."""
    model = _stop(model)
    eq = equilibrium(model, omega=w, guess=guess, throw=False, max_steps=max_steps)
    q = jnp.where(jnp.all(jnp.isfinite(eq.q)), eq.q, guess)
    lin = linearize(model, q, w)
    sp = lin.spectrum()
    lam, x, kr, on = sp.eigenvalues, sp.modes, sp.krein, sp.on_axis
    scale = jnp.maximum(jnp.max(jnp.where(jnp.isfinite(lam), jnp.abs(lam), 0.0)), 1.0)
    unstable = jnp.real(lam) > 1e-9 * scale
    i_u = jnp.argmax(jnp.where(jnp.isfinite(lam), jnp.real(lam), -jnp.inf))
    nu = jnp.imag(lam)
    opposite = (kr[1:] * kr[:-1] < 0) & on[1:] & on[:-1]
    j = jnp.argmin(jnp.where(opposite, nu[1:] - nu[:-1], jnp.inf))
    off = jnp.any(unstable)
    nu0 = jnp.where(off, nu[i_u], 0.5 * (nu[j] + nu[j + 1]))
    b = jnp.where(off, x[:, i_u], x[:, j])
    b = b / jnp.linalg.norm(b)
    kscale = jnp.maximum(jnp.max(jnp.abs(jnp.linalg.eigvalsh(lin.K))), jnp.finfo(q.dtype).tiny)
    found = off | jnp.any(opposite)
    return q, nu0, b, kscale, found, jnp.all(lin.C == 0)


@filter_jit
def _solve_flutter(model, w0, q0, nu0, b, kscale, found, solver, max_steps):
    n = q0.shape[0]
    nscale = jnp.maximum(jnp.abs(nu0), 1.0)
    args = (model, jax.lax.stop_gradient(b), jax.lax.stop_gradient(kscale), nscale)
    y0 = jnp.concatenate([q0, jnp.stack([nu0, w0])])
    sol = optx.root_find(_flutter_residual, solver, y0, args, max_steps=max_steps, throw=False,
                         adjoint=optx.ImplicitAdjoint())
    y = sol.value
    resid = jnp.max(jnp.abs(_flutter_residual(y, args)))
    result = RESULTS.where(found, _outcome(sol, y, resid), RESULTS.critical_failed)
    lin = linearize(model, y[:n], y[n + 1])
    v = _bordered(lin.M, lin.G, lin.K, args[1], y[n])[:n]
    return CriticalSpeed(y[n + 1], y[:n], v / jnp.linalg.norm(v), jnp.zeros((), bool), resid, result,
                         sol.stats["num_steps"], y[n], kind="exact", instability="flutter")


def _check_omega_guess(omega_guess, dtype):
    if jnp.ndim(omega_guess) != 0:
        raise ValueError(f"'omega_guess' must be a scalar rotation rate, got shape {jnp.shape(omega_guess)}")
    v = _concrete(omega_guess)
    if v is not None:
        if not np.issubdtype(np.asarray(v).dtype, np.number) or np.iscomplexobj(v):
            raise ValueError(f"'omega_guess' must be a real number, got {omega_guess!r}")
        if not np.isfinite(v):
            raise ValueError(f"'omega_guess' must be finite, got {v}")
    return jnp.asarray(omega_guess, dtype=dtype)


def critical_speed(
    model: AbstractModel,
    omega_guess: ArrayLike,
    *,
    guess: ArrayLike | None = None,
    kind: str = "exact",
    point: str = "auto",
    mode: ArrayLike | None = None,
    order: int = 2,
    rtol: float | None = None,
    atol: float | None = None,
    max_steps: int = 64,
    solver: optx.AbstractRootFinder | None = None,
    throw: bool = True,
) -> CriticalSpeed:
    r"""The critical speed of ``model`` nearest ``omega_guess``: the rotation rate at which the
    stiffness of the linearisation becomes singular (a divergence: a fold or branch point of the
    relative equilibria), by Newton's method on an extended system (see
    :mod:`rotjax._design._critical`).

    **Arguments:**

    - ``model``: a planar rotjax model (scalar rotation rate, prescribed).
    - ``omega_guess``: starting rate (rad per unit time, scalar).
    - ``guess``: ``(n,)`` starting shape of the equilibrium at ``omega_guess``
      (``kind='exact'``; default ``model.undeformed()``).
    - ``kind``: which linearisation: ``'exact'`` (about the equilibrium branch through
      ``guess``), ``'undeformed'`` (about ``model.undeformed()``, the naive linearisation) or
      ``'series'`` (the series in ``omega`` truncated at ``order``).
    - ``point``: ``'auto'``, ``'fold'`` or ``'branch_point'``: which divergence system; or
      ``'flutter'``: the onset of a flutter of an undamped linearisation (``kind='exact'`` only).
    - ``mode``: ``(n,)`` starting null vector (default: chosen by extrapolating the stiffness's
      eigenvalues from ``omega_guess``).
    - ``rtol``, ``atol``: Newton tolerances on the scaled system (default ``eps**0.625`` of the
      dtype: 1.6e-10 in float64); ``max_steps``; ``solver``: any optimistix root finder
      (default ``optimistix.Newton(rtol, atol)``).
    - ``throw``: raise :class:`~rotjax.RotjaxError` if the solve fails (under ``jit``: an
      equinox runtime error); ``False`` returns the result with ``.result`` set.

    **Returns:** a :class:`CriticalSpeed` (``.omega``, ``.q``, ``.mode``, ``.result``).

    ``jax.grad``, ``jax.jvp`` and ``jax.vmap`` work with respect to the model's parameters (implicit
    function theorem). A flutter (eigenvalues colliding on the imaginary axis with the stiffness
    regular) is not a singularity of the stiffness: ``point='auto'`` then fails with
    ``RESULTS.critical_failed`` and a message saying so; ``point='flutter'`` locates it (see the
    module docstring).

    **Example:** the planar pendulum's pitchfork, ``omega^2 = mgl / (Iy - Iz) = 2/3``:

    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> crit = rj.critical_speed(pendulum, 0.7, guess=[0.0])
    >>> print(f"{float(crit.omega):.6f}", bool(crit.branch_point), crit.message)
    0.816497 True converged
    """
    check_model(model)
    if model.spatial:
        raise ValueError(f"critical_speed is for planar models (a scalar rotation rate); {type(model).__name__} "
                         "rotates in space")
    if kind not in KINDS:
        raise ValueError(f"'kind' must be one of {KINDS}, got {kind!r}")
    if point not in POINTS:
        raise ValueError(f"'point' must be one of {POINTS}, got {point!r}")
    if kind != "exact" and point != "auto":
        raise ValueError(f"'point' is for kind='exact' (the equilibrium branch); kind={kind!r} has no branch")
    if point == "flutter" and mode is not None:
        raise ValueError("'mode' is for divergences (a null vector of the stiffness); point='flutter' starts from "
                         "the spectrum at omega_guess")
    if kind != "exact" and guess is not None:
        raise ValueError(f"'guess' is for kind='exact'; kind={kind!r} linearises without an equilibrium")
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps < 1:
        raise ValueError(f"'max_steps' must be a positive integer, got {max_steps!r}")
    n = model.n_dof
    q_und = as_state("model.undeformed()", model.undeformed(), model=model, size=n)
    dtype = q_und.dtype
    w0 = _check_omega_guess(omega_guess, dtype)
    if mode is not None:
        mode = as_state("mode", mode, model=model, size=n)
        v = _concrete(mode)
        if v is not None and not np.any(v != 0):
            raise ValueError("'mode' must be a non-zero vector")
    check_param("rtol", rtol, rule="positive", shape=(), optional=True)
    check_param("atol", atol, rule="positive", shape=(), optional=True)
    if solver is not None and (rtol is not None or atol is not None):
        raise ValueError("'rtol'/'atol' configure the default Newton solver; with 'solver' given, put "
                         "the tolerances in it (e.g. optimistix.Newton(rtol=..., atol=...))")
    small = float(jnp.finfo(dtype).eps) ** 0.625
    # arrays, not Python floats: another tolerance reuses the compiled solve
    rtol = jnp.asarray(small if rtol is None else rtol, dtype)
    atol = jnp.asarray(small if atol is None else atol, dtype)
    if solver is None:
        solver = optx.Newton(rtol=rtol, atol=atol)
    if kind == "exact" and point == "flutter":
        guess = q_und if guess is None else as_state("guess", guess, model=model, size=n)
        q0, nu0, b, kscale, found, undamped = _start_flutter(model, w0, guess, max_steps)
        u = _concrete(undamped)
        if u is not None and not bool(u):
            raise ValueError(
                "point='flutter' locates the collision of two eigenvalues of an undamped (C = 0) linearisation "
                "on the imaginary axis; this model is damped there. With complete damping a Lagrangian model "
                "with Rayleigh dissipation loses stability where its stiffness becomes singular "
                "(Kelvin-Tait-Chetaev): use point='auto'")
        out = _solve_flutter(model, w0, q0, nu0, b, kscale, found, solver, max_steps)
        start = q0
    elif kind == "exact":
        guess = q_und if guess is None else as_state("guess", guess, model=model, size=n)
        q0, phi0, sym, kscale = _start_exact(model, w0, guess, mode, max_steps)
        bp = sym if point == "auto" else jnp.asarray(point == "branch_point")
        out = _solve_exact(model, w0, q0, phi0, bp, kscale, solver, max_steps, atol)
        start = q0
    else:
        if kind == "series":
            if not isinstance(order, int) or isinstance(order, bool) or order < 0:
                raise ValueError(f"'order' must be a non-negative integer, got {order!r}")
            coefficients = series_coefficients(model, order=order).K
        else:
            coefficients = None
        stiff = _PencilStiffness(model, coefficients)
        phi0, kscale = _start_pencil(stiff, w0, mode)
        out = _solve_pencil(stiff, w0, phi0, kscale, solver, max_steps, kind)
        start = q_und
    return _boundary(out, throw, model, start, w0)


def _diagnosis(model, q, w) -> str:
    """Why there may be no divergence near ``omega_guess`` (concrete failures only)."""
    try:
        lin = linearize(model, q, w)
        kev = np.linalg.eigvalsh(np.asarray(lin.K))
        growth = float(lin.growth_rate())
        scale = max(float(np.max(np.abs(kev))), np.finfo(float).tiny)
        lam = np.asarray(lin.eigenvalues())
        ref = max(float(np.max(np.abs(lam[np.isfinite(lam)]), initial=0.0)), 1.0)
    except Exception:  # pragma: no cover - the diagnosis is a courtesy
        return ""
    if growth > 1e-9 * ref and float(np.min(np.abs(kev))) > 1e-6 * scale:
        return (f" At omega_guess the linearisation is unstable (growth rate {growth:.3g}) while its stiffness is "
                f"regular (eigenvalues of K from {kev[0]:.3g} to {kev[-1]:.3g}): the instability there is a flutter "
                "(eigenvalues colliding off the real axis), not a divergence: pass point='flutter' (undamped "
                "linearisations) to locate its onset.")
    return ""


def _boundary(out: CriticalSpeed, throw: bool, model, start, w0) -> CriticalSpeed:
    def details():
        if jnp.ndim(out.residual) > 0:
            return ""
        why = _diagnosis(model, start, w0) if out.instability == "divergence" else ""
        return (f"(kind={out.kind!r}, {out.instability}, omega_guess = {_concrete(w0)}): residual "
                f"{float(out.residual):.3e} after {int(out.num_steps)} steps, last omega = {float(out.omega):.6g}.{why} "
                "Try another 'omega_guess' (a Campbell diagram or rotjax.continuation shows where the stiffness "
                "becomes singular), a 'mode' guess, or throw=False.")

    omega = raise_if_failed(out.result, throw=throw, where="rotjax.critical_speed", token=out.omega,
                            details=details)
    return eqx.tree_at(lambda o: o.omega, out, omega) if omega is not out.omega else out
