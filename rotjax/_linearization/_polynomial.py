r"""Batched linearisations about one fixed point, from three Hessians instead of one per rate.

For a prescribed rotation the frame velocity is linear in :math:`\omega`, so a Lagrangian of the
usual form (kinetic energy quadratic in the velocities and the rotation rate together, potential
independent of the rate) is a quadratic polynomial in :math:`\omega` at a fixed point ``q``, and so
are the operators about it:

.. math:: M(\omega) = M_0, \qquad G(\omega) = \omega\,G_1, \qquad
          K(\omega) = K_0 + \omega^2 K_2

(with the other coefficients zero for the models of the zoo, but nothing here assumes it). The
undeformed linearisation and the linearisation about a given point of a Campbell diagram
(:class:`rotjax.AboutUndeformed`, :class:`rotjax.AboutPoint` with one point) therefore follow at
every rate from the operators at three rates ``-h, 0, h`` (``h`` the largest rate of the batch):
the interpolating quadratic is exact. That it is a quadratic is not assumed: the operators are
also computed at a fourth rate, :math:`h/\sqrt3` (where the interpolation error of a cubic term is
largest on ``[-h, h]``), and the polynomial is used only if it reproduces them there to
``16 n eps`` of each matrix's size; otherwise (a rate-dependent potential, a model written with
higher powers of the rate) every rate gets its own Hessian, as before.

Spatial rates use this along a ray, ``omega = s d`` (``s`` the abscissa on the unit direction
``d``); rates that are not on one ray get one Hessian each.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._operators import Linearization, about, finite_result


def rates_on_a_ray(omegas) -> tuple[np.ndarray, np.ndarray] | None:
    """``(d, s)`` with ``omegas = s[:, None] * d`` for spatial rates ``(N, 3)`` on one ray through
    the origin (``d`` a unit vector; to ``1e3 eps`` of the largest rate), else ``None`` (also when
    every rate is zero)."""
    w = np.asarray(omegas, dtype=np.float64)
    norms = np.linalg.norm(w, axis=1)
    if not np.any(norms > 0):
        return None
    d = w[int(np.argmax(norms))] / np.max(norms)
    s = w @ d
    if np.max(np.abs(w - s[:, None] * d[None, :])) > 1e3 * np.finfo(float).eps * np.max(norms):
        return None
    return d, s


@eqx.filter_jit
def _quadratic_about(model, q, s, direction, rotation, kind):
    """The linearisations about ``q`` at the rates ``s * direction`` (``direction`` ``None``:
    planar, the rates are ``s``) from the quadratic through ``-h, 0, h``, and whether it
    reproduces the operators at ``h / sqrt(3)`` (module docstring)."""
    dt = q.dtype
    h = jnp.max(jnp.abs(s))
    h = jnp.where(h > 0, h, jnp.ones((), dt))
    nodes = jnp.stack([-h, jnp.zeros((), dt), h, h / jnp.sqrt(jnp.asarray(3.0, dt))])
    rate = (lambda x: x) if direction is None else (lambda x: x * direction)
    at = jax.vmap(lambda x: about(model, q, rate(x), rotation, kind))(nodes)
    tol = 16 * q.shape[0] * jnp.finfo(dt).eps

    def fit(X):
        lo, mid, hi, check = X[0], X[1], X[2], X[3]
        c1 = (hi - lo) / (2 * h)
        c2 = (hi + lo - 2 * mid) / (2 * h * h)
        t = nodes[3]
        size = jnp.max(jnp.abs(X[:3]))
        ok = jnp.max(jnp.abs(mid + t * (c1 + t * c2) - check)) <= tol * size
        return (mid, c1, c2), ok

    coef, ok = zip(*(fit(X) for X in (at.M, at.G, at.K)))
    C = at.C[1]  # the Rayleigh function does not depend on the rate

    def one(x):
        M, G, K = (c0 + x * (c1 + x * c2) for c0, c1, c2 in coef)
        return Linearization(M, C, G, K, q, rate(x), kind=kind, rotation=rotation,
                             result=finite_result(M, C, G, K))

    return jax.vmap(one)(s), ok[0] & ok[1] & ok[2]


def quadratic_about(model, q, omegas, rotation, kind) -> Linearization | None:
    """The batch of linearisations about ``q`` at ``omegas`` from three Hessians (module
    docstring), or ``None`` when the operators are not a quadratic in the rate along them (or
    spatial rates are not on one ray): the caller then computes one Hessian per rate. Host
    code: decides on concrete rates."""
    if model.spatial:
        ray = rates_on_a_ray(omegas)
        if ray is None:
            return None
        d, s = ray
        direction, s = jnp.asarray(d, q.dtype), jnp.asarray(s, q.dtype)
    else:
        direction, s = None, jnp.asarray(omegas, q.dtype)
    lins, ok = _quadratic_about(model, q, s, direction, rotation, kind)
    if not bool(ok):
        return None
    if direction is not None:  # the rates as given, not as reconstructed from the ray
        lins = eqx.tree_at(lambda l: l.omega, lins, jnp.asarray(omegas, q.dtype))
    return lins


__all__ = ["quadratic_about", "rates_on_a_ray"]
