r"""The rotating string of Section 5.2: centrifugal stiffening from linearising about the true
equilibrium.

A string of natural length ``l`` is fixed at the rotation axis and at the point ``sigma l``
(``sigma > 1``) of a platform turning at rate :math:`\omega`; its tension is proportional to its
elongation. The exact equilibrium and the exact transverse stiffness :math:`c(x)` of the
linearisation about it are known in closed form (:meth:`RotatingString.exact_equilibrium`,
:meth:`RotatingString.transverse_stiffness`); both become singular at the critical speed
:math:`\omega_c = \pi\sqrt{k/\rho}/(2l)`, the limit of the model's validity
(:meth:`RotatingString.validity`): :func:`rotjax.equilibrium` refuses rates at or above it.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .._core._model import AbstractModel, Validity, ValidityWarning
from .._core._validate import _concrete, check_validity, option, parameter
from . import _fe
from .hub import Hub
from .._core._compile import filter_jit


def _sinc(z):
    r""":math:`\sin z / z`, with its Taylor polynomial near 0 so that every derivative is right."""
    small = jnp.abs(z) < 0.1
    zs = jnp.where(small, 1.0, z)
    z2 = z * z
    series = 1.0 - z2 / 6 * (1.0 - z2 / 20 * (1.0 - z2 / 42 * (1.0 - z2 / 72)))
    return jnp.where(small, series, jnp.sin(zs) / zs)


class StringSpeedWarning(ValidityWarning):
    """The rotation rate is close to the string's critical speed: its equilibrium is compressed
    near the outer end (negative tension), where the string model is not meaningful."""


def _slack_speed_factor(sigma: float) -> float:
    """``z`` in ``(0, pi/2)`` with ``z cot z = 1/sigma``: ``omega_slack = z sqrt(k/rho)/l``."""
    lo, hi = 1e-12, np.pi / 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid / np.tan(mid) > 1.0 / sigma:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _num(x) -> str:
    v = _concrete(x)
    return f"{float(np.max(np.abs(v))):g}" if v is not None else ""


class RotatingString(AbstractModel):
    r"""A string fixed at the rotation axis (``x = 0``) and at ``(sigma l, 0)`` on a platform
    rotating at rate :math:`\omega` (Section 5.2).

    **Parameters**: ``n`` elements (Lagrange order ``degree``, default 1); ``k`` the stiffness
    (tension per unit elongation, the paper's :math:`k`) [N]; ``sigma`` :math:`\sigma > 1` the
    stretch of the supports; ``length`` the natural length :math:`l` [m]; ``rhoA`` the line
    density :math:`\rho` [kg/m] (the paper takes 1); ``damping`` the Kelvin--Voigt retardation time
    :math:`\tau` [s] of the tension, :math:`T = k(\varepsilon + \tau\dot\varepsilon)`,
    :math:`\varepsilon = |u_x| - 1`: :math:`D = \tfrac\tau2\int_0^l k\,\dot\varepsilon^2 dx`. At the
    straight equilibrium it damps longitudinal mode ``j`` with ratio :math:`\tau\omega_j/2` and,
    to first order, not the transverse modes (their stiffness is the tension, not an elongation).

    **Coordinates** ``q = (u_1(x_1..x_{m}), u_2(x_1..x_m))``: the displacements of the interior
    nodes, particle ``x`` (material coordinate, :math:`0 \le x \le l`) being at
    :math:`u = (x + u_1, u_2)`; the end nodes are fixed at :math:`u(0) = 0`,
    :math:`u(l) = (\sigma l, 0)`.

    **Lagrangian** (kinetic energy through a pinned :class:`~rotjax.models.Hub` of radius 0; the
    potential is the paper's :math:`V` of Section 5.2)

    .. math:: L = \tfrac12\int_0^l\rho|\dot u + \omega J u|^2 dx
              - \frac{k}{2}\int_0^l(|u_x| - 1)^2 dx .

    Its equations, :math:`\rho(\ddot u + 2\omega J\dot u - \omega^2 u) = -\delta V/\delta u`,
    carry the Coriolis term with the sign for counter-clockwise :math:`\omega`; the paper's (37),
    (38), (41), (42) carry the opposite sign (clockwise rotation); spectra do not depend on it.

    **Known results** (Section 5.2, corrected; tested against closed forms and an independent
    Chebyshev solve of (41)-(42)): equilibrium
    :math:`x + u_1 = \sigma l\sin(a x)/\sin(a l)`, :math:`a = \omega\sqrt{\rho/k}`, :math:`u_2 = 0`;
    transverse stiffness of the linearisation :math:`c(x) = k(1 - 1/|u_x|)
    = k\big(1 - \frac{\sin a l}{\sigma a l\cos a x}\big)
    = k(1 - \tfrac1\sigma) + \frac{\rho\omega^2}{\sigma}\big(\tfrac{l^2}{6} - \tfrac{x^2}{2}\big)
    + O(\omega^4)`; critical speed :math:`\omega_c = \pi\sqrt{k/\rho}/(2l)`; at rest the transverse
    and longitudinal frequencies are :math:`j\pi\sqrt{c/\rho}/l` and :math:`j\pi\sqrt{k/\rho}/l`
    ((39)-(40)).

    **Validity**: :math:`|\omega| < \omega_c` (:meth:`validity`); above the slack speed
    (:attr:`slack_speed`) the equilibrium is compressed near the outer end and a
    :class:`StringSpeedWarning` is issued. The equilibrium of the discrete model is
    ``rj.equilibrium(string, omega=w, guess=string.exact_equilibrium(w))``.

    **Tested** against the closed-form equilibrium and transverse stiffness under refinement
    (``tests/test_rod_string.py::test_string_equilibrium_and_stiffness_converge``,
    ``tests/test_rod_string.py::test_string_closed_forms_of_the_library``), the series of
    :math:`c(x)` in :math:`\omega` (``tests/test_rod_string.py::test_string_series_orders_and_sign``,
    ``tests/test_strength_string_series.py::test_hand_coefficients_match_a_fit_of_the_exact_c``),
    the frequencies (39)--(40) and the Coriolis sign
    (``tests/test_rod_string.py::test_string_spectrum_and_coriolis_sign``), the critical and slack
    speeds (``tests/test_rod_string.py::test_string_critical_speed_refuses_and_warns``) and the
    damping ratio :math:`\tau\omega_j/2` (``tests/test_rod_string.py::test_string_damping_is_a_retardation_time``).
    """

    n: int = option(32, minimum=1, what="number of elements")
    k: jax.Array = parameter("positive", default=1.0, doc="stiffness: tension per unit elongation [N]")
    sigma: jax.Array = parameter("finite", default=1.5, above=1.0, why="the supports stretch the string")
    length: jax.Array = parameter("positive", default=1.0, doc="natural length l [m]")
    rhoA: jax.Array = parameter("positive", default=1.0, kw_only=True, doc="line density [kg/m]")
    degree: int = option(1, minimum=1, maximum=8, kw_only=True, what="finite-element order")
    damping: jax.Array = parameter("nonnegative", default=0.0, kw_only=True,
                                   doc="Kelvin-Voigt retardation time [s]")

    def __check_init__(self):
        # equinox runs this before AbstractModel's field checks, which report wrong types
        if isinstance(self.n, int) and isinstance(self.degree, int) and self.n * self.degree < 2:
            raise ValueError(f"'n' (number of elements) must be >= 2 with degree 1 (the string needs an "
                             f"interior node), got {self.n!r}")

    # -- discretisation -------------------------------------------------------------------------

    @property
    def _space(self):
        return _fe.Space(_fe.Lagrange(self.degree), self.n, fixed=0)

    @property
    def n_interior(self) -> int:
        """Number of interior nodes (each carries ``u_1`` and ``u_2``)."""
        return self.n * self.degree - 1

    def _nodal(self, q):
        m = self.n_interior
        z = jnp.zeros((1,), q.dtype)
        end = ((self.sigma - 1.0) * self.length).astype(q.dtype)[None]
        u1 = jnp.concatenate([z, q[:m], end])
        u2 = jnp.concatenate([z, q[m:], z])
        return u1, u2

    def _fields(self, q, derivs, points=None):
        xi, x, w = _fe.rule(points or self.degree + 1, self.n, self.length.astype(q.dtype))
        u1, u2 = self._nodal(q)
        a = self._space.evaluate(u1, self.length, xi, derivs=derivs)
        b = self._space.evaluate(u2, self.length, xi, derivs=derivs)
        return x.reshape(-1), w.reshape(-1), [(p.reshape(-1), r.reshape(-1)) for p, r in zip(a, b)]

    def _points(self, q):
        x, w, ((u1, u2),) = self._fields(q, (0,))
        return jnp.stack([x + u1, u2], axis=-1), w

    def _stretch(self, q, points=None):
        """Quadrature points ``x``, weights ``w`` and the tangent :math:`u_x` ``(N, 2)``."""
        x, w, ((d1, d2),) = self._fields(q, (1,), points)
        return x, w, jnp.stack([1.0 + d1, d2], axis=-1)

    def _strain(self, q):
        """Elongation :math:`\\varepsilon = |u_x| - 1` at the quadrature points."""
        _, _, ux = self._stretch(q)
        return jnp.sqrt(jnp.sum(ux * ux, axis=-1)) - 1.0

    def energy_density(self, ux: jax.Array) -> jax.Array:
        r"""The strain-energy density :math:`\mathcal V(u_x) = \tfrac k2(|u_x| - 1)^2`.

        **Arguments:**

        - ``ux``: ``(..., 2)`` tangents :math:`u_x`.

        **Returns:** ``(...)`` [J/m].
        """
        return 0.5 * self.k * (jnp.sqrt(jnp.sum(ux * ux, axis=-1)) - 1.0) ** 2

    def elastic_energy(self, q: jax.Array) -> jax.Array:
        """The potential :math:`V = \\int_0^l \\mathcal V(u_x)\\,dx`.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates.

        **Returns:** a scalar [J].
        """
        _, w, ux = self._stretch(q)
        return jnp.sum(w * self.energy_density(ux))

    def lagrangian(self, q: jax.Array, qdot: jax.Array, omega: jax.Array) -> jax.Array:
        (r, w), (rdot, _) = jax.jvp(self._points, (q,), (qdot,))
        return Hub().kinetic_energy(r, rdot, self.rhoA * w, omega) - self.elastic_energy(q)

    def dissipation(self, q: jax.Array, qdot: jax.Array) -> jax.Array:
        w = _fe.rule_weights(self.degree + 1, self.n, self.length.astype(qdot.dtype))
        _, rate = jax.jvp(self._strain, (q,), (qdot,))
        return 0.5 * self.damping * jnp.sum(w.reshape(-1) * self.k * rate**2)

    def undeformed(self) -> jax.Array:
        r"""The straight string stretched uniformly between the supports, :math:`u_1 = (\sigma - 1)x`
        (the equilibrium at rest)."""
        x = self.nodes()
        return jnp.concatenate([(self.sigma - 1.0) * x, jnp.zeros_like(x)])

    def nodes(self) -> jax.Array:
        """Material abscissae of the interior nodes [m], shape ``(n_interior,)``."""
        return jnp.linspace(0.0, 1.0, self.n * self.degree + 1, dtype=jnp.result_type(self.length))[1:-1] * self.length

    def split(self, q: jax.Array) -> tuple[jax.Array, jax.Array]:
        """The two displacement fields at the interior nodes.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates.

        **Returns:** ``(u_1, u_2)``, each ``(n_interior,)`` [m].
        """
        return q[: self.n_interior], q[self.n_interior :]

    def tip(self, q: jax.Array) -> jax.Array:
        """Body-frame position of the outer end (fixed at ``(sigma l, 0)``).

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates (only their dtype is used).

        **Returns:** ``(2,)`` [m].
        """
        return jnp.stack([self.sigma * self.length, jnp.zeros_like(self.length)]).astype(q.dtype)

    # -- validity ---------------------------------------------------------------------------------

    @property
    def critical_speed(self) -> jax.Array:
        r""":math:`\omega_c = \pi\sqrt{k/\rho}/(2l)` [rad/s]: the equilibrium folds (:math:`u_x(l) = 0`)."""
        return 0.5 * jnp.pi * jnp.sqrt(self.k / self.rhoA) / self.length

    @property
    def slack_speed(self) -> jax.Array:
        r"""Rotation rate [rad/s] above which the equilibrium's tension is negative near the outer
        end (:math:`c(l) < 0`): :math:`a l\cot a l = 1/\sigma`. Always below :attr:`critical_speed`.
        Needs a concrete ``sigma``."""
        s = _concrete(self.sigma)
        if s is None:
            raise ValueError("'slack_speed' needs a concrete 'sigma'")
        return _slack_speed_factor(float(s)) * jnp.sqrt(self.k / self.rhoA) / self.length

    def validity(self, omega: jax.Array) -> Validity:
        r"""The string is meaningful for :math:`|\omega| < \omega_c`; above :attr:`slack_speed` (a
        concrete ``sigma``) it warns with a :class:`StringSpeedWarning`.

        **Arguments:**

        - `omega`: the rotation rate [rad/s].

        **Returns:** a :class:`rotjax.Validity`.
        """
        w = jnp.abs(jnp.asarray(omega))
        wc = self.critical_speed
        wn, wcn = _num(omega), _num(wc)
        if wn and wcn:
            reason = (f"'omega' = {wn} is at or above the string's critical speed omega_c = pi sqrt(k/rhoA)/(2 l)"
                      f" = {wcn}: there the equilibrium folds (u_x vanishes at the outer end) and the"
                      " transverse stiffness c(x) is singular; the string model has no meaningful equilibrium")
        else:
            reason = ("'omega' is at or above the string's critical speed omega_c = pi sqrt(k/rhoA)/(2 l):"
                      " the string model has no meaningful equilibrium there")
        caution, caution_reason = False, ""
        if _concrete(self.sigma) is not None and wn and wcn:
            ws = self.slack_speed
            caution = w > ws
            caution_reason = (
                f"'omega' = {wn} is above the slack speed {_num(ws)} (critical speed {wcn}): the"
                " equilibrium is compressed near the outer end (c(x) < 0 there), where the string model"
                " (tension proportional to elongation, also in compression) is transversely unstable"
                " and its discrete spectrum depends on the resolution")
        return Validity(ok=w < wc, reason=reason, caution=caution, caution_reason=caution_reason,
                        caution_category=StringSpeedWarning)

    def _check(self, where, omega, x=None):
        """The closed forms hold where the model does (:meth:`validity`) and on ``0 <= x <= l``."""
        check_validity(self, omega, where=f"RotatingString.{where}")
        xv, lv = _concrete(x), _concrete(self.length)
        if x is not None and xv is not None and lv is not None:
            tol = 1e-12 * float(lv)
            if xv.size and not np.all((xv >= -tol) & (xv <= float(lv) + tol)):
                bad = xv[(xv < -tol) | (xv > float(lv) + tol)]
                raise ValueError(f"RotatingString.{where}: 'x' (material abscissa) must lie in [0, l] = "
                                 f"[0, {float(lv):g}], got {bad.ravel()[0]:g}")

    # -- closed forms (Section 5.2) -------------------------------------------------------------

    def _a(self, omega):
        return jnp.asarray(omega) * jnp.sqrt(self.rhoA / self.k)

    def exact_position(self, x: jax.Array, omega: jax.Array) -> jax.Array:
        r"""Exact equilibrium position :math:`x + u_1 = \sigma l\sin(a x)/\sin(a l)` of the
        continuous string.

        **Arguments:**

        - ``x``: material abscissae in ``[0, l]`` [m], any shape.
        - ``omega``: the rotation rate, :math:`|\omega| < \omega_c` [rad/s].

        **Returns:** :math:`x + u_1(x)` [m], the shape of ``x``.
        """
        self._check("exact_position", omega, x)
        a = self._a(omega)
        x = jnp.asarray(x)
        return self.sigma * x * _sinc(a * x) / _sinc(a * self.length)

    def exact_equilibrium(self, omega: jax.Array) -> jax.Array:
        """The exact (continuous) equilibrium sampled at the nodes, as a state vector: the guess
        for ``rj.equilibrium`` of the discrete string (error :math:`O(h^2)`).

        **Arguments:**

        - ``omega``: the rotation rate, :math:`|\\omega| < \\omega_c` [rad/s].

        **Returns:** ``(n_dof,)`` [m].
        """
        x = self.nodes()
        return jnp.concatenate([self.exact_position(x, omega) - x, jnp.zeros_like(x)])

    def transverse_stiffness(self, x: jax.Array, omega: jax.Array) -> jax.Array:
        r"""Exact :math:`c(x) = k\big(1 - \frac{\sin a l}{\sigma\,a l\cos a x}\big)` [N],
        :math:`a = \omega\sqrt{\rho/k}` (the paper's formula with the missing ``l`` restored), for
        ``x`` in ``[0, l]`` and :math:`|\omega| < \omega_c`.

        **Arguments:**

        - ``x``: material abscissae in ``[0, l]`` [m], any shape.
        - ``omega``: the rotation rate [rad/s].

        **Returns:** :math:`c(x)` [N], the shape of ``x``.
        """
        self._check("transverse_stiffness", omega, x)
        a = self._a(omega)
        x = jnp.asarray(x)
        return self.k * (1.0 - _sinc(a * self.length) / (self.sigma * jnp.cos(a * x)))

    def transverse_stiffness_series(self, x: jax.Array, omega: jax.Array, order: int = 2) -> jax.Array:
        r"""Taylor polynomial [N] of :math:`c(x)` in :math:`\omega` of ``order`` 0, 2 or 4:
        :math:`k(1 - 1/\sigma) + \frac{\rho\omega^2}{\sigma}(\frac{l^2}{6} - \frac{x^2}{2})
        - \frac{\rho^2\omega^4}{k\sigma}(\frac{5x^4}{24} - \frac{l^2x^2}{12} + \frac{l^4}{120})`;
        same limits as :meth:`transverse_stiffness` (the series approximates a function that does
        not exist at or above :math:`\omega_c`).

        **Arguments:**

        - ``x``: material abscissae in ``[0, l]`` [m], any shape.
        - ``omega``: the rotation rate [rad/s].
        - ``order``: 0, 2 or 4.

        **Returns:** the truncated :math:`c(x)` [N], the shape of ``x``.
        """
        if order not in (0, 2, 4):
            raise ValueError(f"'order' must be 0, 2 or 4, got {order!r}")
        self._check("transverse_stiffness_series", omega, x)
        x = jnp.asarray(x)
        a2 = self._a(omega) ** 2
        l2 = self.length**2
        f = jnp.ones_like(x * a2)
        if order >= 2:
            f = f + a2 * (x**2 / 2 - l2 / 6)
        if order >= 4:
            f = f + a2**2 * (5 * x**4 / 24 - l2 * x**2 / 12 + l2**2 / 120)
        return self.k * (1.0 - f / self.sigma)

    # -- the discrete model's stiffness ---------------------------------------------------------

    def discrete_transverse_stiffness(self, q: jax.Array) -> tuple[jax.Array, jax.Array]:
        r"""``(x, c)``: the transverse stiffness :math:`\partial^2\mathcal V/\partial u_{2x}^2` [N]
        of a state ``q`` (from autodiff of :meth:`energy_density`) at the ``degree``-point Gauss
        points ``x`` of every element, where the finite-element tangent is superconvergent
        (:math:`O(h^{p+1})`).

        **Arguments:**

        - ``q``: ``(n_dof,)`` a state (e.g. an equilibrium).

        **Returns:** ``(x, c)``: the Gauss points [m] and the stiffness there [N], each
        ``(n degree,)``.
        """
        return _discrete_transverse_stiffness(self, q)


@filter_jit
def _discrete_transverse_stiffness(model, q):
    x, _, ux = model._stretch(q, model.degree)
    hess = jax.vmap(jax.hessian(model.energy_density))(ux)
    # transverse: the direction normal to the tangent
    t = ux / jnp.linalg.norm(ux, axis=-1, keepdims=True)
    nrm = jnp.stack([-t[:, 1], t[:, 0]], axis=-1)
    return x, jnp.einsum("ni,nij,nj->n", nrm, hess, nrm)
