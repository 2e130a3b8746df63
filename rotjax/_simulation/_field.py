r"""The first-order vector field that :func:`rotjax.simulate` hands to diffrax, with a Jacobian
that uses the structure of the Euler--Lagrange equations.

The accelerations solve a linear system whose matrix is the mass matrix:
:math:`g(x, a) = M(x)\,a + g(x, 0) = 0` with :math:`x` the state (coordinates, velocities,
rotation rate and, prescribed, its rate of change) and the residual

.. math:: g(x, a) = \frac{d}{dt}\frac{\partial L}{\partial v} - \text{(forces)},

one forward-mode pass through :math:`\partial L/\partial v` (no mass matrix needed). The primal
forms :math:`M = \partial^2 L/\partial v^2` (autodiff), factors it by Cholesky and solves. The
derivative is the implicit-function theorem on :math:`g = 0`:

.. math:: \dot a = -M^{-1}\,\partial_x g(x, a)\,\dot x,

one forward-mode pass through the residual at the fixed :math:`a`, then a solve with the
Cholesky factor the primal already made. Differentiating the primal instead (forward mode through
the autodiff mass matrix and its Cholesky factorisation) costs the third derivatives of
:math:`L` assembled as matrices: for the implicit solvers' Jacobian of
``InextensibleBeam(n=32)`` that is ~600 evaluations of the field against ~7 this way
(``scripts/bench_spinup.py``). The rule is exact, not an approximation: it is the derivative
used by ``jax.jvp``, ``jax.grad`` (transposed) and the solver's Newton iterations alike.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import jax.tree_util as jtu

from .._core._model import AbstractModel
from .._core._compile import filter_jit


# --------------------------------------------------------------------------------------------
# One layout for both kinds of rotation: x = (q, v, c, c_dot) with the velocities v and the
# prescribed rotation c (omega) and its rate. Prescribed: v = qdot; free: v = (qdot, omega), and
# c, c_dot are empty (the rotation rate is a velocity).


def _lagrangian(model, free: bool):
    if not free:
        return model.lagrangian

    def lag(q, v, c):
        n = q.shape[0]
        return model.lagrangian(q, v[:n], v[n:] if model.spatial else v[n])

    return lag


def _right_hand_side(model, free, q, v, lq, lv):
    """``dL/dq - dD/dqdot`` and, for free rotation, the rotational part: planar
    ``d/dt dL/domega = 0``, spatial (Euler--Poincare) ``d/dt dL/domega = dL/domega x omega``."""
    n = q.shape[0]
    shape = lq - jax.grad(model.dissipation, argnums=1)(q, v[:n])
    if not free:
        return shape
    rot = jnp.cross(lv[n:], v[n:]) if model.spatial else jnp.zeros((1,), dtype=v.dtype)
    return jnp.concatenate([shape, rot])


def _residual(model, x, a, *, free):
    """``g(x, a) = d/dt dL/dv - rhs``: one forward pass through ``grad L``."""
    q, v, c, cdot = x
    grad = jax.grad(_lagrangian(model, free), argnums=(0, 1))
    (lq, lv), (_, dlv) = jax.jvp(grad, (q, v, c), (v[: q.shape[0]], a, cdot))
    return dlv - _right_hand_side(model, free, q, v, lq, lv)


def _system(model, x, *, free):
    """The mass matrix ``M = d^2 L/dv^2`` and ``g(x, 0)``, from one batch of forward passes
    through ``grad L``: the ``m`` unit directions in ``v`` (the columns of ``M``) and the
    direction ``(qdot, 0, c_dot)`` (the rate of the momenta at zero acceleration)."""
    q, v, c, cdot = x
    n, m = q.shape[0], v.shape[0]
    grad = jax.grad(_lagrangian(model, free), argnums=(0, 1))
    tq = jnp.concatenate([jnp.zeros((m, n), q.dtype), v[None, :n]])
    tv = jnp.concatenate([jnp.eye(m, dtype=v.dtype), jnp.zeros((1, m), v.dtype)])
    tc = jnp.concatenate([jnp.zeros((m,) + c.shape, c.dtype), cdot[None]])
    (lq, lv), (_, dlv) = jax.vmap(lambda a, b, d: jax.jvp(grad, (q, v, c), (a, b, d)),
                                  out_axes=((None, None), 0))(tq, tv, tc)
    return dlv[:m], dlv[m] - _right_hand_side(model, free, q, v, lq, lv)


# --------------------------------------------------------------------------------------------
# The accelerations, with the implicit-function derivative rule.


def _solve(model, x, free):
    mass, g0 = _system(model, x, free=free)
    factor = jsl.cho_factor(mass)
    return -jsl.cho_solve(factor, g0), factor


def _jvp_of_perturbed(fn, primals, tangents):
    """``jax.jvp`` of ``fn(*primals)`` along ``tangents``, where ``None`` marks a leaf that is
    not perturbed (equinox's symbolic zero): those stay closed over, so no derivative is formed
    with respect to them (e.g. the model's parameters when the solver asks for ``d f / d y``)."""
    mask = jtu.tree_map(lambda p, t: t is not None, primals, tangents)
    dynamic, static = eqx.partition(primals, mask)
    t_dynamic, _ = eqx.partition(tangents, mask, is_leaf=lambda t: t is None)
    return jax.jvp(lambda d: fn(*eqx.combine(d, static)), (dynamic,), (t_dynamic,))[1]


@eqx.filter_custom_jvp
def accelerations(model: AbstractModel, x, *, free: bool) -> jax.Array:
    """The accelerations ``a`` (the shape of the velocities ``x[1]``) with ``g(x, a) = 0``."""
    return _solve(model, x, free)[0]


@accelerations.def_jvp
def _accelerations_jvp(primals, tangents, *, free):
    model, x = primals
    a, factor = _solve(model, x, free)
    dg = _jvp_of_perturbed(lambda m, x_: _residual(m, x_, a, free=free), primals, tangents)
    return a, -jsl.cho_solve(factor, dg)


def prescribed_acceleration(model, q, qdot, omega, omega_dot) -> jax.Array:
    """``qddot`` for a prescribed rotation (the equations of :func:`rotjax.acceleration`)."""
    omega_dot = jnp.broadcast_to(jnp.asarray(omega_dot, jnp.result_type(omega)), jnp.shape(omega))
    return accelerations(model, (q, qdot, omega, omega_dot), free=False)


def free_acceleration(model, q, qdot, omega) -> tuple[jax.Array, jax.Array]:
    """``(qddot, omega_dot)`` when the rotation is a degree of freedom (the equations of
    :func:`rotjax.free_acceleration`)."""
    v = jnp.concatenate([qdot, jnp.reshape(omega, (-1,)).astype(qdot.dtype)])
    empty = jnp.zeros((0,), qdot.dtype)
    a = accelerations(model, (q, v, empty, empty), free=True)
    n = q.shape[0]
    return a[:n], (a[n:] if model.spatial else a[n])


# --------------------------------------------------------------------------------------------


class Field(eqx.Module):
    r"""The diffrax vector field on the flat state; the model comes in as ``args``.

    State layout: ``(q, qdot)`` (prescribed) or ``(q, qdot, omega)`` (free; ``omega`` 1 or 3
    entries), then ``theta`` for planar models (:math:`\dot\theta = \omega`).

    A module (not a closure) so that repeated calls hit the jit cache: array leaves (a
    :class:`rotjax.SpinUp`'s parameters) are traced, a user's ``omega`` function is static
    (compared by identity)."""

    omega_fn: Callable | None
    n: int = eqx.field(static=True)
    planar: bool = eqx.field(static=True)
    rotation: str = eqx.field(static=True)

    def __call__(self, t, y, model):
        return _evaluate(self, t, y, model)

    def rotation_rate(self, t, y):
        """``(omega, omega_dot)`` of a prescribed rotation at ``t`` (autodiff of the profile)."""
        w, wdot = jax.jvp(self.omega_fn, (t,), (jnp.ones_like(t),))
        return jnp.asarray(w, y.dtype), jnp.asarray(wdot, y.dtype)

    def split(self, y, spatial: bool):
        """``(q, qdot, omega)`` of a free-rotation state (``omega`` scalar or 3-vector)."""
        n, k = self.n, 3 if spatial else 1
        w = y[2 * n : 2 * n + k]
        return y[:n], y[n : 2 * n], (w if spatial else w[0])

    def rhs(self, t, y, model):
        n = self.n
        if self.rotation == "prescribed":
            w, wdot = self.rotation_rate(t, y)
            q, qdot = y[:n], y[n : 2 * n]
            parts = [qdot, prescribed_acceleration(model, q, qdot, w, wdot)]
            rate = w
        else:
            q, qdot, w = self.split(y, model.spatial)
            qdd, wdot = free_acceleration(model, q, qdot, w)
            parts = [qdot, qdd, jnp.reshape(wdot, (-1,))]
            rate = w
        if self.planar:
            parts.append(jnp.reshape(rate, (1,)))
        return jnp.concatenate([p.astype(y.dtype) for p in parts])


@filter_jit
def _evaluate(field, t, y, model):
    # A jit boundary around the field: the solver calls it from several places (stages, error
    # estimate, initial step, Jacobian); behind one jit they share one lowering.
    return field.rhs(t, y, model)
