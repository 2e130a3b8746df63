r"""Lagrangian mechanics by automatic differentiation, written once for every model.

Notation: ``L(q, qdot, omega)`` is the model's Lagrangian in the rotating frame, ``D(q, qdot)`` its
Rayleigh function. With the momenta :math:`p = \partial L/\partial\dot q` the Euler--Lagrange
equations are

.. math:: \frac{d}{dt}\frac{\partial L}{\partial \dot q} - \frac{\partial L}{\partial q}
          + \frac{\partial D}{\partial \dot q} = 0,

where the total time derivative includes :math:`\dot\omega` when the rotation rate is a prescribed
function of time. Linearised about a rest point (:math:`\dot q = 0`) they read
:math:`M\ddot x + (C + G)\dot x + K x = 0` with

* :math:`M = L_{\dot q\dot q}` (mass), :math:`C = D_{\dot q\dot q}` (damping),
* :math:`G = B - B^T`, :math:`B_{ij} = \partial^2 L/\partial\dot q_i\partial q_j` (gyroscopic, skew),
* :math:`K = -L_{qq}` (stiffness: the Hessian of the effective potential
  :math:`V_\mathrm{eff}(q) = -L(q, 0, \omega)`).

Free rotation adds the rotation rate to the velocities: for planar rotation the angle is cyclic
and :math:`\partial L/\partial\omega` is conserved; in space the body angular velocity obeys the
Euler--Poincare equation :math:`\frac{d}{dt}\partial L/\partial\omega = \partial L/\partial\omega
\times\omega`.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from jax.typing import ArrayLike

from ._compile import filter_jit
from ._model import AbstractModel
from ._validate import as_state, check_model, check_omega, check_rotation


def _check(model, q, qdot, omega):
    """Check and convert the arguments of a public operator (:func:`as_state`'s one rule):
    returns ``(q, qdot, omega)`` as arrays of the model's working dtype."""
    check_model(model)
    n = model.n_dof
    q = as_state("q", q, model=model, size=n)
    if qdot is not None:
        qdot = as_state("qdot", qdot, model=model, size=n)
    if omega is not None:
        check_omega(model, omega)
        omega = jnp.asarray(omega, dtype=q.dtype)
    return q, qdot, omega


def _compiled(fn):
    """Run a public operator as one compiled program when called eagerly (a notebook cell): the
    arguments are checked concretely first (finite states, the model's validity limits, with their
    errors and warnings), then ``fn`` runs under :func:`equinox.filter_jit` with rotjax's compile
    options (compiled once per model structure and shapes, instead of dispatching every primitive
    of its derivatives one by one: seconds on the first call of a chain). Under an outer ``jit``/``vmap``/``grad`` (traced
    arguments) ``fn`` is called as it is."""
    jitted = filter_jit(fn)
    signature = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        if any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves((args, kwargs))):
            return fn(*args, **kwargs)
        bound = signature.bind(*args, **kwargs)
        a = bound.arguments
        q, qdot, omega = _check(a["model"], a["q"], a.get("qdot"), a.get("omega"))
        a["q"] = q
        if a.get("qdot") is not None:
            a["qdot"] = qdot
        if a.get("omega") is not None:
            a["omega"] = omega
        if "qddot" in a:
            a["qddot"] = as_state("qddot", a["qddot"], model=a["model"], size=a["model"].n_dof)
        if "omega_dot" in a:
            a["omega_dot"] = jnp.asarray(a["omega_dot"], dtype=q.dtype)
        out = jitted(*bound.args, **bound.kwargs)
        if not all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree_util.tree_leaves(out)):
            raise ValueError(
                f"rotjax.{fn.__name__}: the result is not finite at these finite arguments."
                + mass_matrix_note(a["model"], q, omega)
            )
        return out

    return wrapper


@filter_jit
def _mass_at_rest(model, q, omega):
    return jax.hessian(model.lagrangian, argnums=1)(q, jnp.zeros_like(q), omega)


def mass_matrix_note(model: AbstractModel, q, omega) -> str:
    """Why the equations of motion of ``model`` can be non-finite at a finite state ``q``: a mass
    matrix that is not finite or not positive definite there (a sentence, or ``""``). Eager only."""
    if omega is None:
        return ""
    m = np.asarray(_mass_at_rest(model, q, jnp.asarray(omega, q.dtype)), dtype=np.float64)
    name = type(model).__name__
    if not np.isfinite(m).all():
        return f" The mass matrix d2L/dqdot2 of {name} is not finite there."
    lam = np.linalg.eigvalsh(0.5 * (m + m.T))
    if lam[0] > m.shape[0] * np.finfo(q.dtype).eps * max(abs(lam[-1]), np.finfo(q.dtype).tiny):
        return ""
    return (
        f" The mass matrix d2L/dqdot2 of {name} is not positive definite there (eigenvalues from "
        f"{lam[0]:.3g} to {lam[-1]:.3g}): coordinates without inertia have no accelerations (e.g. "
        "ExactBeam with rhoI = 0, whose cross-section angles are massless: give rhoI > 0)."
    )


def _zeros_like_q(q):
    return jnp.zeros_like(q)


def _spd_solve(matrix, rhs):
    # Cholesky via jax.scipy rather than lineax: same factorisation, but it compiles about twice as
    # fast inside implicit ODE solvers, where the vector field is traced many times (see
    # scripts/bench_spinup.py).
    return jsl.cho_solve(jsl.cho_factor(matrix), rhs)


@_compiled
def lagrangian(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, omega: ArrayLike) -> jax.Array:
    """The model's Lagrangian ``L(q, qdot, omega)`` in the rotating frame, with argument checks.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** a scalar [J].
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    return model.lagrangian(q, qdot, omega)


@_compiled
def generalized_momentum(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, omega: ArrayLike) -> jax.Array:
    """Momenta conjugate to ``q``: ``p = dL/dqdot``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** ``(n,)``.
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    return jax.grad(model.lagrangian, argnums=1)(q, qdot, omega)


@_compiled
def mass_matrix(model: AbstractModel, q: ArrayLike, omega: ArrayLike, qdot: ArrayLike | None = None) -> jax.Array:
    """Mass matrix ``M = d^2 L / dqdot^2`` at ``(q, qdot)``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).
    - ``qdot``: ``(n,)`` the rates (default: at rest).

    **Returns:** ``(n, n)`` symmetric.
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    qdot = _zeros_like_q(q) if qdot is None else qdot
    return jax.hessian(model.lagrangian, argnums=1)(q, qdot, omega)


@_compiled
def gyroscopic_matrix(model: AbstractModel, q: ArrayLike, omega: ArrayLike) -> jax.Array:
    """Gyroscopic matrix ``G = B - B^T``, ``B = d^2 L/(dqdot dq)``, at the rest point ``(q, 0)``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** ``(n, n)`` skew.

    **Example:** the universal-joint pendulum at ``q = 0``: ``G_12 = (Ix + Iy - Iz) omega`` (the
    gyroscopic term of (49)-(50)):

    >>> import rotjax as rj
    >>> pendulum = rj.models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.2)
    >>> print(rj.gyroscopic_matrix(pendulum, [0.0, 0.0], 2.0))
    [[ 0.   3.2]
     [-3.2  0. ]]
    """
    q, _, omega = _check(model, q, None, omega)
    p = jax.grad(model.lagrangian, argnums=1)
    b = jax.jacfwd(p, argnums=0)(q, _zeros_like_q(q), omega)
    return b - b.T


def equilibrium_residual(model, q, omega):
    """``-dL/dq (q, 0, omega)``: the gradient of the effective potential, zero at a relative
    equilibrium (no argument checks: the inner function of the solvers)."""
    return -jax.grad(model.lagrangian, argnums=0)(q, jnp.zeros_like(q), omega)


def rest_momentum(model, q, omega):
    """``dL/domega (q, 0, omega)``: the angular momentum of the rest point ``(q, 0)`` (no checks)."""
    return jax.grad(model.lagrangian, argnums=2)(q, jnp.zeros_like(q), omega)


@_compiled
def effective_potential(model: AbstractModel, q: ArrayLike, omega: ArrayLike) -> jax.Array:
    """Effective potential ``V_eff(q) = -L(q, 0, omega)``: its critical points are the relative
    equilibria at prescribed ``omega``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** a scalar [J].
    """
    q, _, omega = _check(model, q, None, omega)
    return -model.lagrangian(q, _zeros_like_q(q), omega)


@_compiled
def stiffness_matrix(model: AbstractModel, q: ArrayLike, omega: ArrayLike) -> jax.Array:
    """Stiffness ``K = -d^2 L/dq^2`` at the rest point ``(q, 0)``: the Hessian of the effective
    potential.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** ``(n, n)`` symmetric.

    **Example:** the universal-joint pendulum at ``q = 0``:
    ``K = diag(mgl - (Iy - Iz) omega^2, mgl - (Ix - Iz) omega^2)``:

    >>> import rotjax as rj
    >>> pendulum = rj.models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.2)
    >>> print(rj.stiffness_matrix(pendulum, [0.0, 0.0], 2.0))
    [[-1.4  0. ]
     [ 0.  -2.2]]
    """
    q, _, omega = _check(model, q, None, omega)
    f = lambda q_: -model.lagrangian(q_, _zeros_like_q(q_), omega)
    return jax.hessian(f)(q)


@_compiled
def damping_matrix(model: AbstractModel, q: ArrayLike, qdot: ArrayLike | None = None) -> jax.Array:
    """Damping ``C = d^2 D/dqdot^2`` of the model's Rayleigh function ``D(q, qdot)``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` the rates (default: at rest).

    **Returns:** ``(n, n)`` symmetric.
    """
    q, qdot, _ = _check(model, q, qdot, None)
    qdot = _zeros_like_q(q) if qdot is None else qdot
    return jax.hessian(model.dissipation, argnums=1)(q, qdot)


def _momentum_rate_without_qddot(model, q, qdot, omega, omega_dot):
    """``dp/dt`` with ``qddot = 0``: ``p_q qdot + p_omega omega_dot`` (one forward pass)."""
    p = jax.grad(model.lagrangian, argnums=1)
    zero = _zeros_like_q(qdot)
    return jax.jvp(p, (q, qdot, omega), (qdot, zero, omega_dot))[1]


def _forces(model, q, qdot, omega):
    """``dL/dq - dD/dqdot``."""
    lq = jax.grad(model.lagrangian, argnums=0)(q, qdot, omega)
    dq = jax.grad(model.dissipation, argnums=1)(q, qdot)
    return lq - dq


@_compiled
def euler_lagrange_residual(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike, omega: ArrayLike, *,
                            omega_dot: ArrayLike = 0.0) -> jax.Array:
    """The Euler--Lagrange residual ``d/dt dL/dqdot - dL/dq + dD/dqdot`` for a prescribed rotation;
    zero along solutions.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``qddot``: ``(n,)`` the accelerations.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).
    - ``omega_dot``: the rate of change of ``omega`` [rad/s^2] (shape of ``omega``).

    **Returns:** ``(n,)`` generalised forces.
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    qddot = as_state("qddot", qddot, model=model, size=model.n_dof)
    omega_dot = jnp.broadcast_to(jnp.asarray(omega_dot, dtype=jnp.result_type(omega)), jnp.shape(omega))
    p = jax.grad(model.lagrangian, argnums=1)
    dpdt = jax.jvp(p, (q, qdot, omega), (qdot, qddot, omega_dot))[1]
    return dpdt - _forces(model, q, qdot, omega)


@_compiled
def acceleration(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, omega: ArrayLike, *, omega_dot: ArrayLike = 0.0) -> jax.Array:
    """Accelerations ``qddot`` solving the Euler--Lagrange equations for a prescribed rotation.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).
    - ``omega_dot``: the rate of change of ``omega`` [rad/s^2] (shape of ``omega``).

    **Returns:** ``(n,)`` ``qddot``.
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    omega = jnp.asarray(omega)
    omega_dot = jnp.broadcast_to(jnp.asarray(omega_dot, dtype=omega.dtype), omega.shape)
    m = jax.hessian(model.lagrangian, argnums=1)(q, qdot, omega)
    rhs = _forces(model, q, qdot, omega) - _momentum_rate_without_qddot(model, q, qdot, omega, omega_dot)
    return _spd_solve(m, rhs)


def _free_lagrangian(model):
    """``L`` as a function of ``(q, v)`` with velocities ``v = (qdot, omega)`` stacked."""
    n = model.n_dof

    def lag(q, v):
        qdot, omega = v[:n], v[n:]
        omega = omega if model.spatial else omega[0]
        return model.lagrangian(q, qdot, omega)

    return lag


def _stack(model, qdot, omega):
    return jnp.concatenate([qdot, jnp.reshape(omega, (-1,))])


@_compiled
def free_acceleration(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, omega: ArrayLike) -> tuple[jax.Array, jax.Array]:
    """``(qddot, omega_dot)`` when the rotation is a degree of freedom.

    Planar: ``d/dt dL/domega = 0``. Spatial: ``d/dt dL/domega = dL/domega x omega``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** ``(qddot, omega_dot)``: ``(n,)`` and the shape of ``omega``.
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    n = model.n_dof
    lag = _free_lagrangian(model)
    v = _stack(model, qdot, omega)
    pv = jax.grad(lag, argnums=1)
    mv = jax.hessian(lag, argnums=1)(q, v)
    p_q_qdot = jax.jvp(lambda q_: pv(q_, v), (q,), (qdot,))[1]
    lq = jax.grad(lag, argnums=0)(q, v)
    dq = jax.grad(model.dissipation, argnums=1)(q, qdot)
    rhs_shape = lq - dq
    if model.spatial:
        rhs_rot = jnp.cross(pv(q, v)[n:], omega)
    else:
        rhs_rot = jnp.zeros((1,), dtype=v.dtype)
    rhs = jnp.concatenate([rhs_shape, rhs_rot]) - p_q_qdot
    a = _spd_solve(mv, rhs)
    omega_dot = a[n:] if model.spatial else a[n]
    return a[:n], omega_dot


@_compiled
def momentum(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, omega: ArrayLike) -> jax.Array:
    """Angular momentum ``dL/domega``.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).

    **Returns:** a scalar for planar models, the body-frame 3-vector in space [kg m^2/s].
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    return jax.grad(model.lagrangian, argnums=2)(q, qdot, jnp.asarray(omega, dtype=jnp.result_type(q)))


@_compiled
def energy(model: AbstractModel, q: ArrayLike, qdot: ArrayLike, omega: ArrayLike, *, rotation: str = "prescribed") -> jax.Array:
    """Energy of the motion.

    ``rotation='prescribed'``: the Jacobi integral ``qdot . dL/dqdot - L``, conserved for constant
    prescribed ``omega`` and no damping. ``rotation='free'``: the total energy
    ``qdot . dL/dqdot + omega . dL/domega - L``, conserved along free motions without damping.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``q``: ``(n,)`` the coordinates.
    - ``qdot``: ``(n,)`` their rates.
    - ``omega``: the rotation rate [rad/s] (scalar; the body angular velocity ``(3,)`` for
      spatial models).
    - ``rotation``: ``'prescribed'`` or ``'free'`` (see above).

    **Returns:** a scalar [J].
    """
    q, qdot, omega = _check(model, q, qdot, omega)
    check_rotation(rotation)
    omega = jnp.asarray(omega, dtype=jnp.result_type(q))
    lag = model.lagrangian(q, qdot, omega)
    e = jnp.dot(qdot, jax.grad(model.lagrangian, argnums=1)(q, qdot, omega)) - lag
    if rotation == "free":
        e = e + jnp.sum(omega * jax.grad(model.lagrangian, argnums=2)(q, qdot, omega))
    return e


def vector_field(model: AbstractModel, *, omega: ArrayLike | Callable | None = None, rotation: str = "prescribed") -> Callable:
    """First-order vector field ``f(t, y, args)`` (diffrax signature) of the model's motion.

    **Arguments:**

    - ``model``: a rotjax model (:class:`rotjax.AbstractModel`) with ``n`` coordinates.
    - ``omega``: ``rotation='prescribed'``: the rate [rad/s], a number or a JAX-traceable
      function of ``t`` (its derivative, from autodiff, enters the equations);
      ``rotation='free'``: pass none.
    - ``rotation``: ``'prescribed'``: ``y = (q, qdot)`` ``(2n,)``; ``'free'``:
      ``y = (q, qdot, omega)`` ``(2n + 1,)`` or ``(2n + 3,)``.

    **Returns:** ``f(t, y, args) -> dy/dt`` (``args`` unused).
    """
    check_model(model)
    n = model.n_dof
    if rotation == "prescribed":
        if omega is None:
            raise ValueError("'omega' is required for rotation='prescribed'")
        if callable(omega):
            omega_fn = omega
        else:
            check_omega(model, omega)
            const = jnp.asarray(omega)
            omega_fn = lambda t: const

        def field(t, y, args=None):
            q, qdot = y[:n], y[n:]
            w, wdot = jax.jvp(omega_fn, (t,), (jnp.ones_like(t),))
            return jnp.concatenate([qdot, acceleration(model, q, qdot, w, omega_dot=wdot)])

        return field
    if rotation == "free":
        if omega is not None:
            raise ValueError("'omega' is part of the state for rotation='free'; do not pass it")

        def field(t, y, args=None):
            q, qdot, w = y[:n], y[n : 2 * n], y[2 * n :]
            w = w if model.spatial else w[0]
            qdd, wdot = free_acceleration(model, q, qdot, w)
            return jnp.concatenate([qdot, qdd, jnp.reshape(wdot, (-1,))])

        return field
    check_rotation(rotation)
