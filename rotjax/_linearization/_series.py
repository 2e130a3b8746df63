r"""The exact linearisation as a power series in the rotation rate (Section 5, equation (36) to
any order), by the implicit function theorem and Taylor-mode automatic differentiation.

With the residual :math:`R(q, s) = \partial V_\mathrm{eff}/\partial q` at :math:`\omega = s\,d`
(``d`` the direction: 1 for planar models) and the branch :math:`q(s) = \sum_k q_k s^k`,
:math:`R(q(s), s) = 0` order by order gives

.. math:: K_0\, q_k = -\big[s^k\big]\, R\Big(\sum_{j<k} q_j s^j,\ s\Big),

:math:`K_0` the stiffness at :math:`(q_0, 0)`. The Taylor coefficients are Taylor-mode automatic
derivatives (``jax.experimental.jet``; nested forward mode when a primitive has no jet rule, e.g.
a ``lax.scan`` in the Lagrangian: exponential in the order, slow to compile), never finite
differences; then :math:`M_k, C_k, G_k, K_k` are the Taylor coefficients of the operators along
:math:`(q(s), s\,d)` and the order-``n`` series is :math:`\sum_{k\le n} A_k s^k`.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import jet
from jax.typing import ArrayLike

from .._core._mechanics import equilibrium_residual
from .._core._model import AbstractModel
from .._core._validate import check_model, check_omega, check_rotation
from ._operators import Linearization, finite_result, operators, undeformed_state
from .._core._compile import filter_jit

TAYLOR_MODES = ("auto", "jet", "jvp")


def _taylor(f, order, dtype, mode):
    """``[f(0), f'(0), f''(0)/2!, ...]`` up to ``order`` for ``f: scalar -> pytree``."""
    s0 = jnp.zeros((), dtype)
    if order == 0:
        return [f(s0)]
    if mode in ("auto", "jet"):
        try:
            terms = (jnp.ones((), dtype),) + (jnp.zeros((), dtype),) * (order - 1)
            y0, ys = jet.jet(f, (s0,), (terms,))
            leaves0, tdef = jax.tree_util.tree_flatten(y0)
            series = jax.tree_util.tree_leaves(ys, is_leaf=lambda x: isinstance(x, list))
            out = [y0]
            for k in range(1, order + 1):
                leaves = [series[i][k - 1] / math.factorial(k) for i in range(len(leaves0))]
                out.append(jax.tree_util.tree_unflatten(tdef, leaves))
            return out
        except Exception:
            if mode == "jet":
                raise
    out = [f(s0)]
    g = f
    for k in range(1, order + 1):
        g = (lambda h: (lambda s: jax.jvp(h, (s,), (jnp.ones_like(s),))[1]))(g)
        out.append(jax.tree_util.tree_map(lambda a: a / math.factorial(k), g(s0)))
    return out


def _poly(coeffs, s):
    return sum(c * s**k for k, c in enumerate(coeffs))


class LinearizationSeries(eqx.Module):
    """Taylor coefficients of the exact linearisation's operators along the equilibrium branch
    through the undeformed shape, returned by :func:`rotjax.series_coefficients` (index ``k`` =
    power of ``s``, ``omega = s * direction``).

    **Fields:**

    - ``M``, ``C``, ``G``, ``K``: ``(order + 1, m, m)``.
    - ``q``: ``(order + 1, n)`` the branch's coefficients.
    - ``direction``: ``1`` (planar) or the unit ``(3,)`` (spatial).
    - ``rotation``: ``'prescribed'`` or ``'free'``.
    """

    M: jax.Array
    C: jax.Array
    G: jax.Array
    K: jax.Array
    q: jax.Array
    direction: jax.Array
    rotation: str = eqx.field(static=True, default="prescribed")

    @property
    def order(self) -> int:
        """The highest power of ``s`` held."""
        return self.M.shape[0] - 1

    def evaluate(self, s: ArrayLike, order: int | None = None) -> Linearization:
        """The series truncated at ``order`` at ``omega = s * direction``.

        **Arguments:**

        - ``s``: the scalar along ``direction``.
        - ``order``: the truncation order (an integer in ``[0, self.order]``; default: all terms).

        **Returns:** a :class:`~rotjax.Linearization` (``kind='series'``), matrices ``(m, m)``.
        """
        n = self.order if order is None else order
        if not isinstance(n, int) or not 0 <= n <= self.order:
            raise ValueError(f"'order' must be an integer between 0 and {self.order}, got {n!r}")
        s = jnp.asarray(s, dtype=self.M.dtype)
        w = s ** jnp.arange(n + 1, dtype=self.M.dtype)
        ev = lambda a: jnp.tensordot(w, a[: n + 1], axes=1)
        M, C, G, K = ev(self.M), ev(self.C), ev(self.G), ev(self.K)
        return Linearization(M, C, G, K, ev(self.q), s * self.direction, kind="series",
                             rotation=self.rotation, order=n, result=finite_result(M, C, G, K))

    def at(self, omega: ArrayLike, order: int | None = None) -> Linearization:
        """Planar models (``direction = 1``): the truncated series at rotation rate ``omega``.

        **Arguments:**

        - ``omega``: the rotation rate (scalar) [rad per unit time].
        - ``order``: the truncation order (default: all terms).

        **Returns:** a :class:`~rotjax.Linearization` (``kind='series'``), matrices ``(m, m)``.
        """
        if jnp.ndim(self.direction) != 0:
            raise ValueError("'at' is for planar models; for spatial ones use evaluate(s), omega = s * direction")
        return self.evaluate(omega, order)


def _branch_residual(model, direction):
    return lambda q, s: equilibrium_residual(model, q, s * direction)


def _base(model, direction):
    q0 = undeformed_state(model).astype(direction.dtype)
    residual = _branch_residual(model, direction)
    zero = jnp.zeros((), q0.dtype)
    return q0, residual(q0, zero), jax.jacfwd(residual)(q0, zero)


_base_jit = filter_jit(_base)


@filter_jit
def _coefficients(model, order, direction, rotation, taylor):
    q0, _, K0 = _base(model, direction)
    dtype = q0.dtype
    residual = _branch_residual(model, direction)
    coeffs = [q0]
    for k in range(1, order + 1):
        lower = tuple(coeffs)
        rk = _taylor(lambda s: residual(_poly(lower, s), s), k, dtype, taylor)[k]
        coeffs.append(-jnp.linalg.solve(K0, rk))
    qs = tuple(coeffs)
    ops = _taylor(lambda s: operators(model, _poly(qs, s), s * direction, rotation), order, dtype, taylor)
    stack = lambda i: jnp.stack([o[i] for o in ops])
    return LinearizationSeries(stack(0), stack(1), stack(2), stack(3), jnp.stack(qs), direction, rotation=rotation)


def check_series_args(order, taylor) -> None:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 0:
        raise ValueError(f"'order' must be a non-negative integer, got {order!r}")
    if taylor not in TAYLOR_MODES:
        raise ValueError(f"'taylor' must be one of {TAYLOR_MODES}, got {taylor!r}")


def _check_branch(model, direction) -> None:
    """The series needs the branch through the undeformed shape: an equilibrium at omega = 0 with
    a nonsingular stiffness (checked when the model is concrete)."""
    q0, r0, K0 = _base_jit(model, direction)
    if isinstance(r0, jax.core.Tracer) or isinstance(K0, jax.core.Tracer):
        return
    q0, r0, K0 = (np.asarray(a, dtype=np.float64) for a in (q0, r0, K0))
    eps = float(jnp.finfo(direction.dtype).eps)
    scale = max(float(np.max(np.abs(K0))), 1.0) * max(float(np.max(np.abs(q0))), 1.0)
    if float(np.max(np.abs(r0))) > 1e3 * eps * scale:
        raise ValueError(
            "the undeformed shape is not an equilibrium at omega = 0 (residual "
            f"{float(np.max(np.abs(r0))):.3e}): the series needs the branch through it"
        )
    # singular relative to each coordinate's own stiffness scale (Jacobi-scaled eigenvalues)
    n = K0.shape[0]
    K0 = 0.5 * (K0 + K0.T)
    d = np.abs(np.diagonal(K0))
    s = np.where(d > n * eps * np.max(d), 1 / np.sqrt(np.where(d > 0, d, 1)), 0.0)
    kev = np.linalg.eigvalsh(s[:, None] * K0 * s[None, :])
    if float(np.min(np.abs(kev))) <= 1e3 * n * eps:
        raise ValueError(
            "the stiffness at the undeformed shape and omega = 0 is singular: the equilibrium "
            "branch is not a function of omega there (no series)"
        )


def _direction(model, direction):
    dtype = undeformed_state(model).dtype
    if direction is None:
        if model.spatial:
            raise ValueError(f"'direction' (a 3-vector) is required for the spatial model {type(model).__name__}")
        return jnp.ones((), dtype)
    check_omega(model, direction, validity=False)  # a direction, not a rate: no validity limits apply
    return jnp.asarray(direction, dtype)


def series_coefficients(model: AbstractModel, *, order: int = 2, direction: ArrayLike | None = None, rotation: str = "prescribed",
                        taylor: str = "auto") -> LinearizationSeries:
    """Taylor coefficients of the exact linearisation in powers of ``s``, ``omega = s * direction``,
    along the equilibrium branch through ``model.undeformed()`` at ``omega = 0``.

    **Arguments:**

    - ``model``: a rotjax model.
    - ``order``: highest power of ``s`` (a non-negative integer).
    - ``direction``: ``None`` (1) for planar models; a 3-vector (required) for spatial ones.
    - ``rotation``: ``'prescribed'`` or ``'free'`` (see :func:`rotjax.linearize`).
    - ``taylor``: ``'auto'`` (Taylor mode, ``jax.experimental.jet``, falling back to nested
      forward mode when a primitive has no jet rule), ``'jet'`` or ``'jvp'``.

    **Returns:** a :class:`LinearizationSeries` (``.at(omega, order)`` / ``.evaluate(s, order)``
    give the truncated series as a :class:`~rotjax.Linearization`).

    Raises ``ValueError`` if the undeformed shape is not an equilibrium at ``omega = 0`` or the
    stiffness there is singular (checked when the model is concrete).

    **Example:** the planar pendulum's hanging point is an equilibrium at every rate, so its
    stiffness ``mgl - (Iy - Iz) omega^2`` is its own series:

    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> series = rj.series_coefficients(pendulum, order=2)
    >>> print(series.K[:, 0, 0] + 0.0)           # coefficients of 1, omega, omega^2
    [ 1.   0.  -1.5]
    >>> print(series.at(0.5).K)
    [[0.625]]
    """
    check_model(model)
    check_rotation(rotation)
    check_series_args(order, taylor)
    direction = _direction(model, direction)
    _check_branch(model, direction)
    return _coefficients(model, int(order), direction, rotation, taylor)


def series_at(model, omega, order: int, rotation: str, taylor: str) -> Linearization:
    """The truncated series at one ``omega`` (spatial models: along the ray through ``omega``,
    evaluated at ``s = 1``)."""
    if model.spatial:
        return series_coefficients(model, order=order, direction=omega, rotation=rotation, taylor=taylor).evaluate(1.0)
    return series_coefficients(model, order=order, rotation=rotation, taylor=taylor).at(omega)


__all__ = ["LinearizationSeries", "series_at", "series_coefficients"]
