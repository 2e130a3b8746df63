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
``16 n eps`` of each matrix's size (and every matrix is finite); otherwise (a rate-dependent potential, a model written with
higher powers of the rate) every rate gets its own Hessian, as before.

Spatial rates use this along a ray, ``omega = s d`` (``s`` the abscissa on the unit direction
``d``); rates that are not on one ray get one Hessian each.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core._results import RESULTS
from ._operators import Linearization, operators
from .._core._compile import filter_jit
from .._core._host import to_device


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


@filter_jit
def _node_operators(model, q, nodes, direction, rotation, kind):
    """``(M, C, G, K)`` about ``q`` at the rates ``nodes`` (times ``direction`` in space), stacked:
    the only compiled program of the polynomial path (the interpolation is host NumPy: a
    program evaluating it at every rate would compile for longer than it runs)."""
    rate = (lambda x: x) if direction is None else (lambda x: x * direction)
    return jax.vmap(lambda x: operators(model, q, rate(x), rotation))(nodes)


def _fit(X, h, t, tol):
    """The quadratic through ``X[0..2]`` at ``-h, 0, h`` and whether it gives ``X[3]`` at ``t``."""
    lo, mid, hi, check = X
    c1 = (hi - lo) / (2 * h)
    c2 = (hi + lo - 2 * mid) / (2 * h * h)
    size = np.max(np.abs(X[:3]))
    ok = bool(np.max(np.abs(mid + t * (c1 + t * c2) - check)) <= tol * size)
    return (mid, c1, c2), ok


def _horner(x, c0, c1, c2):
    """``c0 + x (c1 + x c2)`` in place (a batch of 200 matrices of 64 x 64: 8 ms -> 3 ms)."""
    out = x * c2
    out += c1
    out *= x
    out += c0
    return out


def quadratic_about(model, q, omegas, rotation, kind) -> Linearization | None:
    """The batch of linearisations about ``q`` at ``omegas`` from three Hessians (module
    docstring), or ``None`` when the operators are not a quadratic in the rate along them (or
    spatial rates are not on one ray, or a matrix is not finite): the caller then computes one
    Hessian per rate. Host code: decides on concrete rates."""
    dt = np.dtype(q.dtype)
    if model.spatial:
        ray = rates_on_a_ray(omegas)
        if ray is None:
            return None
        d, s = ray
        direction = to_device(d, dt)
    else:
        direction, s = None, np.asarray(omegas, np.float64)
    s = s.astype(dt)
    h = np.max(np.abs(s))
    h = h if h > 0 else dt.type(1)
    t = h / np.sqrt(dt.type(3))
    nodes = np.array([-h, 0, h, t], dt)
    at = [np.asarray(X) for X in _node_operators(model, q, to_device(nodes), direction, rotation, kind)]
    if not all(np.all(np.isfinite(X)) for X in at):
        return None
    tol = 16 * q.shape[0] * np.finfo(dt).eps
    fits = [_fit(X, nodes[2], nodes[3], tol) for X in (at[0], at[2], at[3])]
    if not all(ok for _, ok in fits):
        return None
    x = s[:, None, None]
    M, G, K = (_horner(x, c0, c1, c2) for (c0, c1, c2), _ in fits)
    C = np.broadcast_to(at[1][1], M.shape)  # the Rayleigh function does not depend on the rate
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(G)) and np.all(np.isfinite(K))):
        return None
    n = s.shape[0]
    result = jax.tree_util.tree_map(lambda a: np.broadcast_to(a, (n,)), RESULTS.successful)
    return Linearization(to_device(M), to_device(C), to_device(G), to_device(K),
                         to_device(np.broadcast_to(np.asarray(q), (n, q.shape[0]))),
                         to_device(omegas, dt), kind=kind, rotation=rotation, result=result)


__all__ = ["quadratic_about", "rates_on_a_ray"]
