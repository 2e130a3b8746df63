r"""Relative equilibria (steady rotations) by Newton's method on the autodiff equations.

A relative equilibrium is a rest point :math:`\dot q = 0` of the shape in the rotating frame.

* **Prescribed rotation rate** ``omega``: :math:`\partial L/\partial q\,(q, 0, \omega) = 0`, i.e. a
  critical point of the effective potential :math:`V_\mathrm{eff}(q) = -L(q, 0, \omega)`.
* **Free planar rotation at angular momentum** ``M``: the unknowns are ``(q, omega)`` and the
  system is :math:`\partial L/\partial q = 0,\ \partial L/\partial\omega = M`. Eliminating
  :math:`\omega` through the second equation gives the *amended potential* (Routh)

  .. math:: V_M(q) = \omega(q)\,M - L(q, 0, \omega(q)),\qquad
            \partial_\omega L(q, 0, \omega(q)) = M,

  whose critical points are the same equilibria (:math:`\nabla V_M = -\partial_q L` by the
  envelope theorem) and whose Hessian is the Schur complement
  :math:`K_M = -L_{qq} + L_{q\omega} L_{\omega\omega}^{-1} L_{\omega q}`: the stiffness of the
  motion at fixed angular momentum. :func:`rotjax.free_linearization` builds the whole reduced (Routh)
  linearisation the same way, by eliminating :math:`\omega` from the Hessian of
  :math:`L(q, \dot q, \omega)`.

Every solve respects the model's validity limits (:meth:`rotjax.AbstractModel.validity`): a
concrete ``omega`` outside them is refused before anything is compiled; a traced one (or the
rate found for a given momentum) gives the outcome ``RESULTS.outside_model_validity``.

Solves are differentiable with respect to everything in ``model`` and to ``omega`` / ``momentum``
by the implicit function theorem (``optimistix.ImplicitAdjoint``), in forward and reverse mode.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jax.typing import ArrayLike

from .._core._mechanics import equilibrium_residual, rest_momentum
from .._core._model import AbstractModel
from .._core._results import AbstractResult, RESULTS, raise_if_failed
from .._core._validate import _concrete, as_state, check_int, check_model, check_omega, check_param
from .._core._compile import filter_jit


class Equilibrium(AbstractResult):
    """A relative equilibrium ``(q, qdot = 0)`` at rotation rate ``omega``.

    **Fields:**

    - `q`: the shape, ``(n_dof,)`` (``(..., n_dof)`` under ``vmap``).
    - `omega`: the rotation rate [rad/s] (the prescribed one, or the one found for `momentum`).
    - `momentum`: ``dL/domega`` there (scalar for planar models, body 3-vector in space).
    - `residual`: the 2-norm of the equilibrium equations at `q`.
    - `result`: the outcome, a :class:`rotjax.RESULTS` item: ``successful``,
      ``newton_max_steps``, ``newton_nonfinite``, ``newton_failed`` or
      ``outside_model_validity`` (see `message`).
    - `num_steps`: the Newton iterations used.
    """

    q: jax.Array
    omega: jax.Array
    momentum: jax.Array
    residual: jax.Array
    result: RESULTS
    num_steps: jax.Array


def _tolerances(dtype, rtol, atol):
    small = jnp.finfo(dtype).eps ** 0.625  # ~1.6e-10 in float64, ~4.7e-5 in float32
    return (small if rtol is None else rtol), (small if atol is None else atol)


def _omega_residual(q, args):
    model, omega = args
    return equilibrium_residual(model, q, omega)


def _momentum_residual(y, args):
    model, m = args
    q, omega = y[:-1], y[-1]
    fw = rest_momentum(model, q, omega) - m
    return jnp.concatenate([equilibrium_residual(model, q, omega), jnp.reshape(fw, (1,))])


def _omega_for_momentum(model, q, m, omega0):
    """One Newton step on ``dL/domega (q, 0, omega) = M`` from ``omega0`` (exact when ``L`` is
    quadratic in the velocities, as for every mechanical Lagrangian)."""
    lw, lww = jax.jvp(lambda w: rest_momentum(model, q, w), (omega0,), (jnp.ones_like(omega0),))
    return omega0 - (lw - m) / lww


def _slaved_omega(model, q, m):
    """``omega`` with ``dL/domega (q, 0, omega) = M``: three Newton steps from 0 (the first is
    exact for Lagrangians quadratic in the velocities)."""
    w = jnp.zeros((), q.dtype)
    for _ in range(3):
        w = _omega_for_momentum(model, q, m, w)
    return w


def _reduced_residual(q, args):
    model, m = args
    return equilibrium_residual(model, q, _slaved_omega(model, q, m))


def _result(model, sol, resid, y, omega) -> RESULTS:
    """The solve's outcome: the model's validity limits first, then optimistix's outcome, with a
    non-finite state or residual (which Newton can report as success) and any other failure
    (singular Jacobian, divergence) named."""
    ok = sol.result == optx.RESULTS.successful
    maxed = sol.result == optx.RESULTS.nonlinear_max_steps_reached
    r = RESULTS.where(ok, RESULTS.successful,
                      RESULTS.where(maxed, RESULTS.newton_max_steps, RESULTS.newton_failed))
    finite = jnp.all(jnp.isfinite(y)) & jnp.isfinite(resid)
    r = RESULTS.where(finite, r, RESULTS.newton_nonfinite)
    valid = jnp.all(jnp.asarray(model.validity(omega).ok, dtype=bool))
    return RESULTS.where(valid, r, RESULTS.outside_model_validity)


def _newton(fn, solver, y0, args, max_steps):
    """Root of ``fn(y, args)`` from ``y0`` (differentiable by the implicit function theorem) and
    the norm of its residual there."""
    sol = optx.root_find(fn, solver, y0, args, max_steps=max_steps, throw=False, adjoint=optx.ImplicitAdjoint())
    return sol, jnp.linalg.norm(fn(sol.value, args))


@filter_jit
def _solve_omega(model, omega, guess, solver, max_steps):
    sol, resid = _newton(_omega_residual, solver, guess, (model, omega), max_steps)
    q = sol.value
    m = rest_momentum(model, q, omega)
    return Equilibrium(q, omega, m, resid, _result(model, sol, resid, q, omega), sol.stats["num_steps"])


@filter_jit
def _solve_momentum(model, m, guess, w0, solver, max_steps):
    if w0 is None:
        # Newton on the amended-potential gradient in q alone (omega slaved to M), whose basins
        # are those of the guess's shape; then polish (q, omega) on the full system below.
        sol0 = optx.root_find(_reduced_residual, solver, jax.lax.stop_gradient(guess),
                              jax.lax.stop_gradient((model, m)), max_steps=max_steps, throw=False)
        ok = jnp.all(jnp.isfinite(sol0.value))
        guess = jnp.where(ok, sol0.value, guess)
        w0 = _slaved_omega(model, guess, jax.lax.stop_gradient(m))
    y0 = jnp.concatenate([guess, jnp.reshape(w0, (1,))])
    sol, resid = _newton(_momentum_residual, solver, y0, (model, m), max_steps)
    y = sol.value
    return Equilibrium(y[:-1], y[-1], m, resid, _result(model, sol, resid, y, y[-1]), sol.stats["num_steps"])


def _boundary(model: AbstractModel, eq: Equilibrium, throw: bool, what: str) -> Equilibrium:
    def details():
        if jnp.ndim(eq.residual) > 0:
            return f"({what})"
        if eq.result == RESULTS.outside_model_validity:
            reason = model.validity(eq.omega).reason
            return f"({what}, omega = {float(eq.omega):g}): {reason}"
        return (f"({what}): residual {float(eq.residual):.3e} after {int(eq.num_steps)} steps, "
                f"last q = {eq.q}, omega = {eq.omega}. Try a better 'guess', a larger "
                "'max_steps', or throw=False.")

    q = raise_if_failed(eq.result, throw=throw, where="rotjax.equilibrium", token=eq.q, details=details)
    return eqx.tree_at(lambda e: e.q, eq, q) if q is not eq.q else eq


def equilibrium(
    model: AbstractModel,
    *,
    omega: ArrayLike | None = None,
    momentum: ArrayLike | None = None,
    guess: ArrayLike,
    omega_guess: ArrayLike | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    max_steps: int = 64,
    solver: optx.AbstractRootFinder | None = None,
    throw: bool = True,
) -> Equilibrium:
    """Solve for a relative equilibrium of ``model``: a shape at rest in the rotating frame.

    **Arguments:** (all keyword-only but `model`)

    - `model`: a rotjax model (:class:`rotjax.AbstractModel`).
    - `omega`: the prescribed rotation rate [rad/s] (scalar; a 3-vector of body angular velocity
      for spatial models). Solves ``dL/dq (q, 0, omega) = 0`` for ``q``.
    - `momentum`: instead of `omega`, the angular momentum ``M`` of a freely rotating planar
      model. Solves ``dL/dq = 0, dL/domega = M`` for ``(q, omega)``.
    - `guess`: initial ``q``, shape ``(n_dof,)`` (lists and integer arrays are accepted and
      computed in the model's floating dtype).
    - `omega_guess` (momentum only): initial ``omega``; by default the rate at which the shape
      found from `guess` has momentum ``M``.
    - `rtol`, `atol`: tolerances of the default Newton solver, positive (default ``eps**0.625``
      of the dtype: 1.6e-10 in float64, 4.7e-5 in float32). Changing them does not recompile.
    - `max_steps`: the most Newton iterations (an integer >= 1).
    - `solver`: any optimistix root finder, least-squares solver or minimiser (default
      ``optimistix.Newton(rtol, atol)``); it carries
      its own tolerances (passing `rtol`/`atol` as well is an error).
    - `throw`: if the solve fails, raise :class:`rotjax.RotjaxError` (under ``jit``: an equinox
      runtime error); ``False`` returns the :class:`rotjax.Equilibrium` with its `result` set.

    **Returns:**

    A :class:`rotjax.Equilibrium`. Its `result` is ``RESULTS.outside_model_validity`` when the
    rate (traced, or found for `momentum`) is outside the model's validity limits
    (:meth:`rotjax.AbstractModel.validity`).

    **Raises:**

    ``ValueError`` before any compilation for bad arguments, including a concrete `omega` outside
    the model's validity limits (a model's caution, e.g. the string's slack speed, is a warning).

    Differentiable (forward and reverse mode) with respect to the model's parameters and to
    `omega` / `momentum` through the implicit function theorem; ``jax.vmap`` over `omega`,
    `momentum`, `guess` or the model's parameters batches the solves.

    **Example:** the planar pendulum spun past its pitchfork leans out to
    ``cos(phi) = mgl / ((Iy - Iz) omega^2)`` (here ``1/6``):

    >>> import jax.numpy as jnp
    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> eq = rj.equilibrium(pendulum, omega=2.0, guess=[1.0])
    >>> print(f"{float(jnp.cos(eq.q[0])):.6f}", eq.message)
    0.166667 converged
    """
    check_model(model)
    if (omega is None) == (momentum is None):
        raise ValueError("pass exactly one of 'omega' (prescribed rotation) or 'momentum' (free rotation)")
    max_steps = check_int("max_steps", max_steps, minimum=1)
    if not isinstance(throw, bool):
        raise ValueError(f"'throw' must be True or False, got {throw!r}")
    guess = as_state("guess", guess, model=model, size=model.n_dof)
    dtype = guess.dtype
    if solver is None:
        check_param("rtol", rtol, rule="positive", shape=(), optional=True)
        check_param("atol", atol, rule="positive", shape=(), optional=True)
        rtol, atol = _tolerances(dtype, rtol, atol)
        # arrays, not Python floats: another tolerance then reuses the compiled solve
        solver = optx.Newton(rtol=jnp.asarray(rtol, dtype), atol=jnp.asarray(atol, dtype))
    elif rtol is not None or atol is not None:
        raise ValueError("'rtol'/'atol' configure the default Newton solver; with 'solver' given, put "
                         "the tolerances in it (e.g. optimistix.Newton(rtol=..., atol=...))")
    elif not isinstance(solver, (optx.AbstractRootFinder, optx.AbstractLeastSquaresSolver, optx.AbstractMinimiser)):
        raise ValueError("'solver' must be an optimistix root finder, least-squares solver or minimiser (what "
                         f"optimistix.root_find takes), got {type(solver).__name__}")
    if omega is not None:
        check_omega(model, omega, where="rotjax.equilibrium")
        omega = jnp.asarray(omega, dtype=dtype)
        eq = _solve_omega(model, omega, guess, solver, max_steps)
        what = f"omega = {omega}" if _concrete(omega) is not None else "traced omega"
        return _boundary(model, eq, throw, what)
    if model.spatial:
        raise ValueError(
            f"'momentum' is supported for planar free-rotation models only; {type(model).__name__} "
            "rotates in space (pass 'omega' instead)"
        )
    if jnp.shape(momentum) != ():
        raise ValueError(f"'momentum' must be a scalar, got shape {jnp.shape(momentum)}")
    m = as_state("momentum", momentum, model=model, ndim=0).astype(dtype)
    w0 = None
    if omega_guess is not None:
        check_omega(model, omega_guess, validity=False)
        w0 = jnp.asarray(omega_guess, dtype=dtype)
    eq = _solve_momentum(model, m, guess, w0, solver, max_steps)
    what = f"momentum = {m}" if _concrete(m) is not None else "traced momentum"
    return _boundary(model, eq, throw, what)


def amended_potential(model: AbstractModel, q: ArrayLike, momentum: ArrayLike) -> jax.Array:
    r"""Amended potential :math:`V_M(q) = \omega(q) M - L(q, 0, \omega(q))` [J] of a freely
    rotating planar model, :math:`\omega(q)` solving :math:`\partial L/\partial\omega(q, 0, \omega) = M`
    (by Newton's method; differentiable by the implicit function theorem).

    **Arguments:**

    - `model`: a planar rotjax model.
    - `q`: the shape, ``(n_dof,)``.
    - `momentum`: the angular momentum ``M`` (scalar).

    **Returns:**

    The scalar :math:`V_M(q)`. Its critical points are the relative equilibria at angular
    momentum ``M`` and its Hessian there is the stiffness at fixed ``M``
    (``free_linearization(...).K``).

    **Example:** the radial spring disc (29)-(30): with ``I = m = m1 = k = r = 1``
    (``alpha = 1/2``) the shape ``x = 1`` has ``omega = M / (I + alpha x^2)`` and
    ``V_M = M^2 / (2 (I + alpha x^2)) + k (x - r)^2 / 2`` (here ``M = 3``: ``V_M = 3``):

    >>> import rotjax as rj
    >>> disc = rj.models.RadialSpringDisc(I=1.0, m=1.0, m1=1.0, k=1.0, r=1.0)
    >>> print(f"{float(rj.amended_potential(disc, [1.0], 3.0)):.6f}")
    3.000000
    """
    check_model(model)
    if model.spatial:
        raise ValueError("amended_potential is for planar models (scalar omega)")
    q = as_state("q", q, model=model, size=model.n_dof)
    m = jnp.asarray(momentum, dtype=q.dtype)

    def fn(w, args):
        q_, m_ = args
        return rest_momentum(model, q_, w) - m_

    rtol, atol = _tolerances(q.dtype, None, None)
    w0 = _omega_for_momentum(model, jax.lax.stop_gradient(q), jax.lax.stop_gradient(m), jnp.zeros((), q.dtype))
    w = optx.root_find(fn, optx.Newton(rtol=rtol, atol=atol), w0, (q, m), max_steps=32,
                       throw=False, adjoint=optx.ImplicitAdjoint()).value
    return w * m - model.lagrangian(q, jnp.zeros_like(q), w)
