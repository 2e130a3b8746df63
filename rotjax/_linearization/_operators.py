r"""The linearised operators about a rest point, from one Hessian of the Lagrangian, and the
:class:`Linearization` that holds them.

**Free rotation** (``rotation='free'``): the rotation is a degree of freedom too. The matrices
are ``(n + r, n + r)`` in the coordinates ``(q, theta)``: ``r = 1`` for planar models (``theta``
the rotation angle, cyclic, so its rows and columns of ``K`` vanish), ``r = 3`` in space
(``theta`` the attitude perturbation :math:`\xi`, :math:`R = R_0 e^{\hat\xi}`, of the body from
the steady rotation :math:`R_0(t) = e^{t\hat\omega}`, whose body angular velocity is
:math:`\Omega = \omega - \xi\times\omega + \tfrac12\xi\times(\xi\times\omega) + \dot\xi -
\tfrac12\xi\times\dot\xi + O(3)`). The coupling blocks ``M[:n, n:]`` (inertial) and
``G[:n, n:]`` (Coriolis) connect the shape to the rotation; ``C`` acts on the shape only. Its
spectrum is that of the full motion: the spectrum of the Jacobian of the free first-order
equations (:func:`rotjax.vector_field` with ``rotation='free'``) plus the rotation coordinates'
own eigenvalues, one zero (the angle) in the plane, and ``0, +-i|omega|`` in space (a fixed
rotation of the whole steady motion, seen from the rotating frame).
:func:`rotjax.free_linearization` is the Routh reduction at fixed momentum.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .._core._model import AbstractModel
from .._core._results import AbstractResult, RESULTS
from .._core._validate import as_state
from . import _spectrum as spec
from ._routes import state_matrix
from .._core._compile import filter_jit


class Linearization(AbstractResult):
    """Matrices of the linearised equations ``M x'' + (C + G) x' + K x = 0`` about ``(q, omega)``.

    Returned by :func:`rotjax.linearize` (and :func:`rotjax.free_linearization`); ``m = n`` for
    prescribed rotation, ``n + 1`` (planar) or ``n + 3`` (spatial) for free rotation.

    **Fields:**

    - ``M``: ``(m, m)`` mass (symmetric positive semidefinite).
    - ``C``: ``(m, m)`` damping (symmetric positive semidefinite).
    - ``G``: ``(m, m)`` gyroscopic (skew).
    - ``K``: ``(m, m)`` stiffness (symmetric: the Hessian of the effective potential).
    - ``q``: ``(n,)`` the point linearised about.
    - ``omega``: the rotation rate (scalar; body 3-vector for spatial models), rad per unit time.
    - ``kind``: what it was linearised about (``'point'``, ``'exact'``, ``'undeformed'``,
      ``'series'``; see :func:`rotjax.linearize`).
    - ``rotation``: ``'prescribed'`` or ``'free'``.
    - ``order``: the truncation order of a series (else ``None``).
    - ``result``: the outcome (a :class:`rotjax.RESULTS` item: the equilibrium solve's for
      ``'exact'``; ``linearization_nonfinite`` if a matrix is not finite).
    """

    M: jax.Array
    C: jax.Array
    G: jax.Array
    K: jax.Array
    q: jax.Array
    omega: jax.Array
    kind: str = eqx.field(static=True, default="point")
    rotation: str = eqx.field(static=True, default="prescribed")
    order: int | None = eqx.field(static=True, default=None)
    result: RESULTS | None = None

    @property
    def n(self) -> int:
        """The size ``m`` of the matrices."""
        return self.M.shape[-1]

    def state_matrix(self) -> jax.Array:
        """First-order matrix ``A`` ``(2m, 2m)`` of ``d/dt (x, x') = A (x, x')`` (``M`` must be
        invertible)."""
        return state_matrix(self.M, self.C, self.G, self.K)

    def spectrum(self, *, method: str = "auto", **kwargs) -> spec.Spectrum:
        """Modes of the pencil (structure-preserving when undamped; see :func:`rotjax.spectrum`).

        **Arguments:**

        - ``method``: the spectrum route, as for :func:`rotjax.spectrum`.
        - ``kwargs``: ``krein_tol``, ``zero_tol``, as for :func:`rotjax.pencil_spectrum`.

        **Returns:** a :class:`~rotjax.Spectrum` (``m`` modes).
        """
        return spec.spectrum(self, method=method, **kwargs)

    def eigenvalues(self, *, method: str = "auto") -> jax.Array:
        """Eigenvalues of the quadratic pencil ``lambda^2 M + lambda (C + G) + K``.

        **Arguments:**

        - ``method``: the spectrum route, as for :func:`rotjax.spectrum`.

        **Returns:** ``(2m,)`` complex, sorted by imaginary part then real part; exactly
        imaginary where the structure says so [rad per unit time].
        """
        return self.spectrum(method=method).all_eigenvalues()

    def growth_rate(self, *, method: str = "auto") -> jax.Array:
        """Largest real part of the spectrum.

        **Arguments:**

        - ``method``: the spectrum route, as for :func:`rotjax.spectrum`.

        **Returns:** a real scalar [1 per unit time]: positive means unstable.
        """
        return self.spectrum(method=method).growth_rate

    def frequencies(self, *, method: str = "auto") -> jax.Array:
        """Natural frequencies ``Im lambda >= 0`` of the modes.

        **Arguments:**

        - ``method``: the spectrum route, as for :func:`rotjax.spectrum`.

        **Returns:** ``(m,)`` ascending, rad per unit time (0 for real eigenvalues).
        """
        return self.spectrum(method=method).frequencies


class _FreePlanar(AbstractModel):
    """Coordinates ``(q, theta)``: the rotation angle ``theta`` of a planar model, rate ``omega +
    theta_dot`` (``theta`` measured from the steady rotation at ``omega``)."""

    base: AbstractModel

    def lagrangian(self, x, xdot, omega):
        n = x.shape[0] - 1
        return self.base.lagrangian(x[:n], xdot[:n], omega + xdot[n])

    def dissipation(self, x, xdot):
        n = x.shape[0] - 1
        return self.base.dissipation(x[:n], xdot[:n])

    def undeformed(self):
        q0 = self.base.undeformed()
        return jnp.concatenate([q0, jnp.zeros(1, q0.dtype)])


class _FreeSpatial(AbstractModel):
    """Coordinates ``(q, xi)``: attitude ``R = R_0 exp(hat xi)`` relative to the steady rotation at
    body rate ``omega``; body angular velocity exact to second order in ``(xi, xi_dot)`` (all the
    linearisation needs)."""

    spatial = True
    base: AbstractModel

    def lagrangian(self, x, xdot, omega):
        n = x.shape[0] - 3
        xi, xid = x[n:], xdot[n:]
        big_omega = (
            omega - jnp.cross(xi, omega) + 0.5 * jnp.cross(xi, jnp.cross(xi, omega))
            + xid - 0.5 * jnp.cross(xi, xid)
        )
        return self.base.lagrangian(x[:n], xdot[:n], big_omega)

    def dissipation(self, x, xdot):
        n = x.shape[0] - 3
        return self.base.dissipation(x[:n], xdot[:n])

    def undeformed(self):
        q0 = self.base.undeformed()
        return jnp.concatenate([q0, jnp.zeros(3, q0.dtype)])


def undeformed_state(model) -> jax.Array:
    """``model.undeformed()`` as a state of the model's working dtype (:func:`as_state`'s rule)."""
    return as_state("model.undeformed()", model.undeformed(), model=model, size=model.n_dof)


def _augment(model, q, rotation):
    if rotation == "prescribed":
        return model, q
    aug = _FreeSpatial(model) if model.spatial else _FreePlanar(model)
    r = 3 if model.spatial else 1
    return aug, jnp.concatenate([q, jnp.zeros(r, q.dtype)])


def operators(model, q, omega, rotation):
    """``(M, C, G, K)`` at the rest point ``(q, 0)``: one Hessian of ``L`` in ``(q, qdot)`` (the
    same matrices as :func:`rotjax.mass_matrix` and friends, in one pass)."""
    m, x = _augment(model, q, rotation)
    n = x.shape[0]
    zero = jnp.zeros_like(x)
    h = jax.hessian(lambda z: m.lagrangian(z[:n], z[n:], omega))(jnp.concatenate([x, zero]))
    b = h[n:, :n]
    c = jax.hessian(lambda v: m.dissipation(x, v))(zero)
    return h[n:, n:], c, b - b.T, -h[:n, :n]


def finite_result(M, C, G, K, result=None) -> RESULTS:
    """``result`` (default success), or ``linearization_nonfinite`` if a matrix is not finite."""
    ok = jnp.all(jnp.isfinite(M)) & jnp.all(jnp.isfinite(C)) & jnp.all(jnp.isfinite(G)) & jnp.all(jnp.isfinite(K))
    base = RESULTS.successful if result is None else result
    return RESULTS.where(ok, base, RESULTS.linearization_nonfinite)


def about(model, q, omega, rotation, kind, result=None) -> Linearization:
    """The :class:`Linearization` about the rest point ``(q, 0)`` at ``omega`` (no checks: the
    inner function of every target)."""
    M, C, G, K = operators(model, q, omega, rotation)
    return Linearization(M, C, G, K, q, omega, kind=kind, rotation=rotation,
                         result=finite_result(M, C, G, K, result))


about_jit = filter_jit(about)
