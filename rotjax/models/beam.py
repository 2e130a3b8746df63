r"""Planar beams with two or three displacement fields on a rotating hub (Section 3).

The beam occupies :math:`0 \le x \le l` in its neutral position along the body-frame x axis, its
root clamped to the hub at the body-frame origin. A material point moves to the body-frame position
:math:`r(x) = (x + u_1(x), u_2(x))`; its cross-section turns by :math:`\alpha(x)`. The hub
(:class:`~rotjax.models.Hub`) is pinned (axis at distance ``radius`` behind the root) and turns at a
prescribed or free rate :math:`\omega`, or it floats (linear momentum reduced away).

All three models share the geometrically exact kinetic energy of the rotating frame (Section 3,
the expression before (11)), written once in :mod:`rotjax.models._continuum`:

.. math:: T = T_\mathrm{hub} + \tfrac12\int_0^l \rho\,|\dot r + \omega J (r - a)|^2\,dx
          + \tfrac12\int_0^l \rho I\,(\dot\alpha + \omega)^2\,dx

(pinned hub, axis at body point :math:`a = (-\text{radius}, 0)`), and differ in the strain energy:

* :class:`ExactBeam` -- fields :math:`(u_1, u_2, \alpha)`, strains
  :math:`\varepsilon_1 = \cos\alpha(1 + u_{1x}) + \sin\alpha\,u_{2x} - 1`,
  :math:`\varepsilon_2 = -\sin\alpha(1 + u_{1x}) + \cos\alpha\,u_{2x}`,
  :math:`\Gamma = \alpha_x`; equations (11)--(14).
* :class:`NoShearBeam` -- :math:`\varepsilon_2 \equiv 0` eliminates :math:`\alpha`
  (:math:`\tan\alpha = u_{2x}/(1 + u_{1x})`), exact :math:`\varepsilon_1` and :math:`\Gamma` of
  Section 3.1.
* :class:`EulerBernoulliBeam` -- the first-order strains (15)--(16),
  :math:`\varepsilon_1 \approx u_{1x}`, :math:`\Gamma \approx u_{2xx}` (the 'naive' model).

The potential is Hooke's law :math:`V = \tfrac12\int_0^l(\mu_1\varepsilon_1^2 + \mu_2\varepsilon_2^2
+ \kappa\Gamma^2)\,dx` with :math:`\mu_1 = EA`, :math:`\mu_2 = GA`, :math:`\kappa = EI`,
:math:`\rho = \rho A`. Optional Kelvin--Voigt damping with retardation time :math:`\tau`
(``damping``, seconds): :math:`D = \tfrac12\int_0^l\tau(\mu_1\dot\varepsilon_1^2
+ \mu_2\dot\varepsilon_2^2 + \kappa\dot\Gamma^2)\,dx` (each mode of the undeformed beam is damped
with ratio :math:`\tau\omega_k/2`).

**Sections**: ``EI``, ``EA``, ``GA``, ``rhoA``, ``rhoI`` and ``damping`` are scalars or arrays of
shape ``(n,)``, one value per element, root to tip, constant on each element
(:meth:`~rotjax.models._continuum.AbstractContinuum.section_points` gives the element midpoints,
where a smooth section should be sampled: the sampling error is then :math:`O(h^2)`, which
dominates the :math:`O(h^4)` of the cubic elements for a tapered beam). ``mass()`` is the total
mass of beam and hub.
"""

from __future__ import annotations

import abc

import jax
import jax.numpy as jnp
import numpy as np

from .._core._validate import option
from . import _fe
from ._continuum import AbstractContinuum, section

# Default (rtol, atol) of rj.simulate for beams with axial strain: the velocity error estimate
# has a floor near 5e-8 (stiff axial/shear modes), so a smaller atol collapses the step size
# (measured in rotjax/_simulate.py's docstring and tests/test_simulate.py).
_SIMULATION_TOLERANCES = (1e-8, 1e-6)


class ExactBeam(AbstractContinuum):
    r"""The geometrically exact planar beam (Section 3, equations (11)--(14)): extension, shear and
    bending, fields :math:`(u_1, u_2, \alpha)`.

    **Discretisation**: each field in ``C^0`` Lagrange elements of degree ``degree`` on ``n`` uniform
    elements; clamped root :math:`u_1(0) = u_2(0) = \alpha(0) = 0`, free tip (natural conditions).
    ``integration='reduced'`` (default) evaluates the strain energy with ``degree`` Gauss points per
    element (uniform reduced integration in the manner of Simo & Vu-Quoc): it removes shear and
    membrane locking, so that very stiff ``GA``, ``EA`` approach the inextensible, unshearable
    beam; ``'full'`` uses ``degree + 1`` points (locks for thin beams; kept for comparison). The
    kinetic energy is integrated exactly (``degree + 1`` points).

    **Coordinates** ``q = (u1_1..u1_N, u2_1..u2_N, alpha_1..alpha_N)``, nodal values at the
    ``N = n * degree`` free nodes, left to right (:meth:`split`, :meth:`dofs`).

    **Lagrangian** (:math:`r = (x + u_1, u_2)`, :math:`x_{eq}, w_{eq}` Gauss points and weights)

    .. math:: L = T_\mathrm{hub} + \sum_{e,q} w_{eq}\Big[\tfrac{\rho}{2}|\dot r
              + \omega J(r - a)|^2 + \tfrac{\rho I}{2}(\dot\alpha + \omega)^2\Big]
              - \sum_{e,q'} w_{eq'}\,\tfrac12\big(\mu_1\varepsilon_1^2 + \mu_2\varepsilon_2^2
              + \kappa\Gamma^2\big),

    .. math:: \varepsilon_1 = \cos\alpha\,(1 + u_{1x}) + \sin\alpha\,u_{2x} - 1,\quad
              \varepsilon_2 = -\sin\alpha\,(1 + u_{1x}) + \cos\alpha\,u_{2x},\quad
              \Gamma = \alpha_x .

    **Known results**: non-rotating, linearised about ``q = 0``: Timoshenko beam (shear stiffness
    :math:`\mu_2`, rotary inertia :math:`\rho I`), tending to the Euler--Bernoulli cantilever
    :math:`\omega_k = (\beta_k l)^2\sqrt{\kappa/\rho}/l^2`, :math:`\cos\beta l\cosh\beta l = -1`, as
    :math:`\mu_2 \to \infty`; axial modes :math:`(2k - 1)\pi\sqrt{\mu_1/\rho}/(2l)`. Rotating about a
    pinned hub of radius ``r``: the straight relative equilibrium :math:`u_2 = \alpha = 0` with
    :math:`\mu_1 u_1'' + \rho\omega^2(u_1 + x + r) = 0`, :math:`u_1(0) = u_1'(l) = 0`
    (Theorem 3.3, (25)--(26)); its linearisation stiffens the bending modes (centrifugal
    stiffening).

    ``rhoI = 0`` (default) makes the :math:`\alpha` dofs massless: the mass matrix is singular
    (the discrete equations are differential-algebraic). Spectra then need a solver that condenses
    massless dofs; time integration needs ``rhoI > 0`` (a homogeneous section has
    :math:`\rho I = \rho A\,\kappa/\mu_1`).

    ``damping`` is a Kelvin--Voigt retardation time (see :mod:`rotjax.models.beam`); every section
    property may vary per element.

    **Resolution limit**: the shear-deformable elements resolve the root boundary layer of a
    fast-turning beam (width :math:`\delta = \sqrt{EI_0/N_0}`, :meth:`boundary_layer`) on coarse
    meshes: the lowest frequency is within 1 % of converged at node spacing
    :math:`h/\text{degree} = 22\,\delta` and 7--12 % off at :math:`44\,\delta` (measured at
    :math:`\omega = 10^3`, ``EA = GA = 1e8``); a :class:`rotjax.ResolutionWarning` above
    :math:`16\,\delta`.

    **Tested** against the Euler--Bernoulli cantilever (``tests/test_beams.py::test_cantilever_bending_converges``), the
    axial modes (``tests/test_beams.py::test_axial_frequencies_converge``), the straight relative
    equilibrium (25)--(26) (``tests/test_beams.py::test_rotating_equilibrium_closed_form``), the
    damping ratio :math:`\tau\omega_k/2` (``tests/test_beams.py::test_damping_ratio_is_tau_omega_over_two``),
    the Timoshenko beam's rotary inertia (``tests/test_beams.py::test_rotary_inertia_against_timoshenko``),
    centrifugal stiffening (``tests/test_beams.py::test_centrifugal_stiffening``), the stiff limit
    without locking (``tests/test_beams.py::test_stiff_limit_no_locking``) and the no-shear strains
    of Section 3.1 as its :math:`\varepsilon_2 = 0` case
    (``tests/test_beams.py::test_section_3_1_strains_are_the_exact_beam_without_shear``).
    """

    simulation_tolerances = _SIMULATION_TOLERANCES
    EI: jax.Array = section(1.0, doc="bending stiffness [N m^2]")
    EA: jax.Array = section(1e4, doc="axial stiffness [N]")
    GA: jax.Array = section(1e4, doc="shear stiffness [N]")
    degree: int = option(1, minimum=1, what="polynomial degree of the elements", kw_only=True)
    integration: str = option("reduced", choices=("reduced", "full"), kw_only=True)

    @property
    def space(self) -> _fe.Space:
        """The (common) finite-element space of ``u1``, ``u2`` and ``alpha``."""
        return _fe.Space(_fe.Lagrange(self.degree), self.n, fixed=1)

    def _fields(self):
        k = self.space.n_free
        return (("u1", k), ("u2", k), ("alpha", k))

    def _n_elastic(self):
        return self.degree if self.integration == "reduced" else self.degree + 1

    def _mass_points(self, q):
        xi, x, _ = _fe.rule(self.degree + 1, self.n, self.length)
        v1, v2, va = (self.space.evaluate(f, self.length, xi, (0,))[0] for f in self.split(q))
        return jnp.stack([x + v1, v2], axis=-1), va

    def _mass_weights(self):
        return _fe.rule_weights(self.degree + 1, self.n, self.length)

    def strains(self, q: jax.Array, xi: np.ndarray | None = None) -> tuple[jax.Array, ...]:
        r"""The strains ``(eps1, eps2, Gamma)`` at the reference points ``xi`` of every element.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates.
        - ``xi``: ``(k,)`` reference abscissae in ``[-1, 1]`` (default: the strain-energy Gauss
          points).

        **Returns:** ``(eps1, eps2, Gamma)``, each ``(n, k)`` (``Gamma`` in 1/m).
        """
        if xi is None:
            xi, _ = _fe.gauss_legendre(self._n_elastic())
        u1, u2, a = self.split(q)
        sp = self.space
        (u1x,) = sp.evaluate(u1, self.length, xi, (1,))
        (u2x,) = sp.evaluate(u2, self.length, xi, (1,))
        al, ax = sp.evaluate(a, self.length, xi, (0, 1))
        c, s = jnp.cos(al), jnp.sin(al)
        # cos(a) - 1 = -2 sin^2(a/2): no cancellation for small strains (float32)
        eps1 = c * u1x + s * u2x - 2.0 * jnp.sin(0.5 * al) ** 2
        eps2 = c * u2x - s * (1.0 + u1x)
        return eps1, eps2, ax

    def _moduli(self):
        return tuple(map(self._at_strain_points, (self.EA, self.GA, self.EI)))

    def _strain_weights(self):
        return _fe.rule_weights(self._n_elastic(), self.n, self.length)

    def _positions(self, q, xi):
        u1, u2, _ = self.split(q)
        return _fe.centreline_points(self.n, self.length, xi, (self.space, u1), (self.space, u2))

    def _node_xi(self):
        return np.linspace(-1.0, 1.0, self.degree + 1)

    def _section_points(self):
        return _fe.midpoints(self.n, self.length)

    # the shear-deformable elements resolve the root layer on much coarser meshes (measured: the
    # lowest frequency within 1 % of converged at node spacing h / degree = 22 delta, 7-12 % at 44)
    _layer_factor = 16.0

    def _root_spacing(self):
        return float(self.length) / (self.n * self.degree)

    def _refinement(self, delta):
        return f"Use n * degree >= {int(np.ceil(float(self.length) / (self._layer_factor * delta)))}."


# --------------------------------------------------------------------------------------------
# Beams without shear: u1, u2 in C^1 cubic Hermite elements (Gamma needs u_xx of both fields).

_MASS_POINTS = 4  # exact for |r|^2 of cubic fields (degree 6)
_ELASTIC_POINTS = 3  # exact for the linearised strain energy (u1x^2 of degree 4)


class _HermiteBeam(AbstractContinuum):
    """Fields ``u1``, ``u2`` in cubic Hermite elements, the cross section normal to the centre
    line; the strain measure is the subclass's."""

    simulation_tolerances = _SIMULATION_TOLERANCES
    EI: jax.Array = section(1.0, doc="bending stiffness [N m^2]")
    EA: jax.Array = section(1e4, doc="axial stiffness [N]")

    @property
    def n_free_u1(self) -> int:
        """Number of free ``u1`` dofs, ``2n + 1`` (the root slope is free)."""
        return 2 * self.n + 1

    def _spaces(self):
        # u1(0) = 0 only (the root strain u1'(0) is free); u2(0) = u2'(0) = 0 (clamp: alpha(0) = 0)
        return _fe.Space(_fe.Hermite(), self.n, fixed=1), _fe.Space(_fe.Hermite(), self.n, fixed=2)

    def _fields(self):
        return (("u1", self.n_free_u1), ("u2", 2 * self.n))

    def _derivs(self, q, xi, derivs):
        """``x``-derivatives of ``u1`` and ``u2`` (orders ``derivs``) at ``xi`` of every element."""
        return tuple(s.evaluate(u, self.length, xi, derivs) for s, u in zip(self._spaces(), self.split(q)))

    def _mass_points(self, q):
        xi, x, _ = _fe.rule(_MASS_POINTS, self.n, self.length)
        (v1, d1), (v2, d2) = self._derivs(q, xi, (0, 1))
        # the cross-section stays normal to the centre line (no shear)
        return jnp.stack([x + v1, v2], axis=-1), jnp.arctan2(d2, 1.0 + d1)

    def _mass_weights(self):
        return _fe.rule_weights(_MASS_POINTS, self.n, self.length)

    @abc.abstractmethod
    def strains(self, q: jax.Array, xi: np.ndarray | None = None) -> tuple[jax.Array, ...]:
        """The strains ``(eps1, Gamma)`` at the reference points ``xi`` of every element.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates.
        - ``xi``: ``(k,)`` reference abscissae in ``[-1, 1]`` (default: the strain Gauss points).

        **Returns:** ``(eps1, Gamma)``, each ``(n, k)``.
        """

    def _moduli(self):
        return tuple(map(self._at_strain_points, (self.EA, self.EI)))

    def _strain_weights(self):
        return _fe.rule_weights(_ELASTIC_POINTS, self.n, self.length)

    def _positions(self, q, xi):
        s1, s2 = self._spaces()
        u1, u2 = self.split(q)
        return _fe.centreline_points(self.n, self.length, xi, (s1, u1), (s2, u2))

    def _section_points(self):
        return _fe.midpoints(self.n, self.length)


class NoShearBeam(_HermiteBeam):
    r"""The beam without shear, :math:`\varepsilon_2 \equiv 0` (Section 3.1): extension and
    bending with the exact strains, fields :math:`(u_1, u_2)`.

    **Discretisation**: :math:`u_1` and :math:`u_2` in ``C^1`` cubic Hermite elements (the
    curvature needs :math:`u_{1xx}` and :math:`u_{2xx}`), ``n`` uniform elements; clamped root
    :math:`u_1(0) = u_2(0) = u_{2x}(0) = 0`; free tip. Strain energy with 3, kinetic energy with 4
    Gauss points per element.

    **Coordinates** ``q = (u1 dofs, u2 dofs)``: Hermite dofs (value, slope) per node, left to
    right, without the clamped ones: ``u1'(0), u1(x_1), u1'(x_1), ...`` (``2n + 1``) then
    ``u2(x_1), u2'(x_1), ...`` (``2n``).

    **Lagrangian** (:math:`r = (x + u_1, u_2)`, :math:`\tan\alpha = u_{2x}/(1 + u_{1x})`)

    .. math:: L = T_\mathrm{hub} + \sum_{e,q} w_{eq}\Big[\tfrac{\rho}{2}|\dot r
              + \omega J(r - a)|^2 + \tfrac{\rho I}{2}(\dot\alpha + \omega)^2\Big]
              - \sum_{e,q} w_{eq}\,\tfrac12\big(\mu_1\varepsilon_1^2 + \kappa\Gamma^2\big),

    .. math:: \varepsilon_1 = \sqrt{(1 + u_{1x})^2 + u_{2x}^2} - 1,\qquad
              \Gamma = \frac{u_{2xx}(1 + u_{1x}) - u_{2x}u_{1xx}}{(1 + u_{1x})^2 + u_{2x}^2}.

    **Known results**: non-rotating, linearised: the Euler--Bernoulli cantilever (with rotary
    inertia :math:`\rho I` if given) and the axial rod; rotating: the straight equilibrium of
    Theorem 3.3 (25)--(26) and centrifugal stiffening of the bending modes; as
    :math:`\mu_1 \to \infty` the inextensible beam (18)--(20).

    **Resolution limit**: the bending boundary layer at the clamp of a fast-turning beam, width
    :math:`\sqrt{EI_0/N_0}` (:meth:`boundary_layer`), must be resolved: measured lowest-frequency error
    about :math:`0.07\,\%\,(h/\delta)^3` (4 % at :math:`h = 4.4\,\delta`); a
    :class:`rotjax.ResolutionWarning` (every entry point, through :meth:`validity`) above
    :math:`h = 4\delta`. (:class:`EulerBernoulliBeam` has no tension in its bending, hence no layer.)

    **Tested** against the Euler--Bernoulli cantilever (``tests/test_beams.py::test_cantilever_bending_converges``), the
    axial modes (``tests/test_beams.py::test_axial_frequencies_converge``), the straight relative
    equilibrium (25)--(26) (``tests/test_beams.py::test_rotating_equilibrium_closed_form``), the
    damping ratio :math:`\tau\omega_k/2` (``tests/test_beams.py::test_damping_ratio_is_tau_omega_over_two``),
    centrifugal stiffening against a hand-derived tensioned beam
    (``tests/test_beams.py::test_centrifugal_stiffening``), the Southwell coefficient
    (``tests/test_beams.py::test_small_omega_southwell_coefficient``) and the inextensible beam as
    the stiff limit (``tests/test_beams.py::test_stiff_limit_against_inextensible_model``,
    ``tests/test_beams.py::test_bent_equilibrium_approaches_inextensible_beam``).
    """

    # measured: lowest frequency off by ~0.07 % (h / delta)^3 (4 % at h = 4.4 delta)
    _layer_factor = 4.0

    def strains(self, q: jax.Array, xi: np.ndarray | None = None) -> tuple[jax.Array, ...]:
        r"""The exact strains ``(eps1, Gamma)`` of Section 3.1 at the reference points ``xi``.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates.
        - ``xi``: ``(k,)`` reference abscissae in ``[-1, 1]`` (default: the strain Gauss points).

        **Returns:** ``(eps1, Gamma)``, each ``(n, k)``.
        """
        if xi is None:
            xi, _ = _fe.gauss_legendre(_ELASTIC_POINTS)
        (a, b), (c, d) = self._derivs(q, xi, (1, 2))
        # a = u1x, b = u1xx, c = u2x, d = u2xx
        s2 = (1.0 + a) ** 2 + c**2
        eps1 = (2.0 * a + a**2 + c**2) / (1.0 + jnp.sqrt(s2))  # = sqrt(s2) - 1, no cancellation
        gamma = (d * (1.0 + a) - c * b) / s2
        return eps1, gamma


class EulerBernoulliBeam(_HermiteBeam):
    r"""The 'naive' rotating Euler--Bernoulli beam (Section 3.1, (15)--(16)): first-order strains
    :math:`\varepsilon_1 \approx u_{1x}`, :math:`\Gamma \approx u_{2xx}` in the strain energy, but
    the exact kinetic energy of the rotating frame.

    **Discretisation** and **Coordinates** as :class:`NoShearBeam` (cubic Hermite ``u1``, ``u2``).

    **Lagrangian**

    .. math:: L = T_\mathrm{hub} + \sum_{e,q} w_{eq}\Big[\tfrac{\rho}{2}|\dot r
              + \omega J(r - a)|^2 + \tfrac{\rho I}{2}(\dot\alpha + \omega)^2\Big]
              - \sum_{e,q} w_{eq}\,\tfrac12\big(\mu_1 u_{1x}^2 + \kappa u_{2xx}^2\big)

    (the paper prints :math:`V = \int(\mu_1u_{1x}^2 + \kappa u_{2xx}^2)dx` without the factor
    :math:`\tfrac12` of its general :math:`V`; see docs/paper-notes.md).

    **Known results**: the straight equilibrium of (25)--(26) (identical to the exact models', the
    axial problem is linear in both); the linearised bending operator
    :math:`\kappa u_{2xxxx} - \rho\omega^2 u_2` has no tension term, so the bending frequencies
    *fall* with :math:`\omega`: :math:`\omega_k^2 \approx \omega_{k0}^2 - \omega^2` (up to the
    Coriolis coupling with the axial modes), instead of rising as in the exact models -- the
    missing centrifugal stiffening of Section 5.

    **Tested** against the Euler--Bernoulli cantilever (``tests/test_beams.py::test_cantilever_bending_converges``), the
    axial modes (``tests/test_beams.py::test_axial_frequencies_converge``), the straight relative
    equilibrium (25)--(26) (``tests/test_beams.py::test_rotating_equilibrium_closed_form``), the
    damping ratio :math:`\tau\omega_k/2` (``tests/test_beams.py::test_damping_ratio_is_tau_omega_over_two``),
    the falling frequencies :math:`\omega_1^2 \approx \omega_{10}^2 - \omega^2` and the spurious
    divergence (``tests/test_beams.py::test_centrifugal_stiffening``), and as the linearisation of
    :class:`NoShearBeam` about its undeformed shape
    (``tests/test_beams.py::test_undeformed_linearisation_is_the_naive_model``).
    """

    def strains(self, q: jax.Array, xi: np.ndarray | None = None) -> tuple[jax.Array, ...]:
        r"""The first-order strains ``(u1x, u2xx)`` of (15)--(16) at the reference points ``xi``.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the coordinates.
        - ``xi``: ``(k,)`` reference abscissae in ``[-1, 1]`` (default: the strain Gauss points).

        **Returns:** ``(u1x, u2xx)``, each ``(n, k)``.
        """
        if xi is None:
            xi, _ = _fe.gauss_legendre(_ELASTIC_POINTS)
        (u1x, _), (_, u2xx) = self._derivs(q, xi, (1, 2))
        return u1x, u2xx
