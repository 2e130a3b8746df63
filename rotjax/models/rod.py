r"""The one-field beams of Theorem 3.2: the longitudinal rod (23) and the shear beam (24).

Both are the general beam of Section 3 with two of its three strains forced to zero, so that each
particle moves on a straight line in the body frame (Remark 3.3): along the beam axis for the rod
(:math:`\varepsilon_2 = \Gamma \equiv 0`, so :math:`u_2 = \alpha \equiv 0`), across it for the
shear beam (:math:`\varepsilon_1 = \Gamma \equiv 0`, so :math:`u_1 = \alpha \equiv 0`). The
remaining displacement is discretised by ``C^0`` Lagrange finite elements of order ``degree`` on
``n`` uniform elements (:mod:`rotjax.models._fe`), clamped at the root. The kinetic, strain and
Kelvin--Voigt energies are those of every beam (:mod:`rotjax.models._continuum`): the cross
sections do not turn relative to the hub (:math:`\alpha \equiv 0`), so ``rhoI`` only adds
:math:`\tfrac12\int\rho I\,dx\,\omega^2`.
"""

from __future__ import annotations

import abc
from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .._core._validate import option
from . import _fe
from ._continuum import AbstractContinuum, section


class _OneField(AbstractContinuum):
    """A clamped scalar field on ``[0, l]``: particle ``x`` moves along body-frame axis ``axis``
    (0: along the beam, 1: across it)."""

    axis: ClassVar[int]
    n: int = option(16, minimum=1, what="number of elements")
    degree: int = option(2, minimum=1, maximum=8, what="finite-element order", kw_only=True)

    @abc.abstractmethod
    def _modulus(self):
        """The stiffness of the one strain (a section field)."""

    @property
    def space(self) -> _fe.Space:
        """The finite-element space of the field (Lagrange elements of ``degree``, root clamped)."""
        return _fe.Space(_fe.Lagrange(self.degree), self.n, fixed=1)

    def _fields(self):
        return (("u1" if self.axis == 0 else "u2", self.space.n_free),)

    def _positions(self, q, xi):
        u = (self.space, q)
        return _fe.centreline_points(self.n, self.length, xi, *((u, None) if self.axis == 0 else (None, u)))

    def _mass_points(self, q):
        xi, _ = _fe.gauss_legendre(self.degree + 1)
        r = self._positions(q, xi)
        return r, jnp.zeros(r.shape[:-1], r.dtype)  # alpha = 0: cross sections turn with the hub

    def _mass_weights(self):
        return _fe.rule_weights(self.degree + 1, self.n, self.length)

    def strains(self, q: jax.Array) -> tuple[jax.Array]:
        """The one strain (``u_x``) at the Gauss points of every element.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the nodal displacements.

        **Returns:** a one-tuple of ``(n, degree + 1)``.
        """
        xi, _ = _fe.gauss_legendre(self.degree + 1)
        return self.space.evaluate(q, self.length, xi, derivs=(1,))

    def _moduli(self):
        return (self._at_strain_points(self._modulus()),)

    def _strain_weights(self):
        return self._mass_weights()

    def _node_xi(self):
        return np.linspace(-1.0, 1.0, self.degree + 1)

    def _section_points(self):
        return _fe.midpoints(self.n, self.length)

    def nodes(self) -> jax.Array:
        """Body-frame abscissae of the entries of ``q`` (the free finite-element nodes)."""
        return self.space.node_positions(self.length)[1:]

    def displacement(self, q: jax.Array) -> jax.Array:
        """Nodal displacements including the clamped root.

        **Arguments:**

        - ``q``: ``(n_dof,)`` the free nodal displacements.

        **Returns:** ``(n degree + 1,)`` [m].
        """
        return self.space.nodal_values(q)


class LongitudinalRod(_OneField):
    r"""Longitudinal rod: the beam with :math:`\varepsilon_2 = \Gamma \equiv 0` (Theorem 3.2(i)).

    **Parameters**: ``length`` :math:`l`, ``EA`` axial stiffness :math:`\mu_1`, ``rhoA``
    :math:`\rho`, ``rhoI`` :math:`\rho I` (only adds :math:`\tfrac12\rho I l\omega^2`: the cross
    sections turn with the hub), ``hub`` (:class:`~rotjax.models.Hub`, default pinned at the root),
    ``damping`` the Kelvin--Voigt retardation time :math:`\tau` [s]
    (:math:`D = \tfrac12\int\tau\mu_1\dot u_{1x}^2`: mode ``k`` damped with ratio
    :math:`\tau\omega_k/2`), ``n`` elements of order ``degree`` (default 2). ``EA``, ``rhoA``,
    ``rhoI``, ``damping`` are scalars or one value per element, root to tip.

    **Coordinates** ``q``: axial displacements :math:`u_1` at the free nodes (:meth:`nodes`); the
    body-frame position of particle ``x`` is :math:`(x + u_1(x), 0)`.

    **Lagrangian**: :math:`L = T_\mathrm{hub}((x + u_1, 0), (\dot u_1, 0), \rho\,dx, \omega)
    + \tfrac12\rho I l\omega^2 - \tfrac12\int_0^l\mu_1 u_{1x}^2\,dx`; its field equation is (23).

    **Known results** (Theorem 3.3(i), corrected): relative equilibria solve
    :math:`\mu_1 u_1'' + \rho\omega^2(u_1 + x - \bar c_1) = 0`, :math:`u_1(0) = u_1'(l) = 0`, with
    :math:`\bar c_1` the rotation centre: the system's centre of mass (deformed beam included) for a
    floating hub, :math:`-R` for a hub pinned at distance ``radius`` ``R``. With
    :math:`k = \omega\sqrt{\rho/\mu_1}`, :math:`u_1 + x - \bar c_1 = -\bar c_1\cos kx
    + \frac{1 - \bar c_1 k\sin kl}{k\cos kl}\sin kx`; the steady rotation rate varies continuously
    with the angular momentum (Remark 3.4). Free longitudinal frequencies at rest:
    :math:`(2j - 1)\pi\sqrt{\mu_1/\rho}/(2l)`.

    **Tested** against the frequencies at rest
    (``tests/test_rod_string.py::test_rest_frequencies_converge_at_order_2p``, order ``2 degree``),
    the closed-form equilibrium of Theorem 3.3(i) on pinned and floating hubs
    (``tests/test_rod_string.py::test_rod_equilibrium_theorem_3_3``), the continuous dependence of
    the rate on the momentum (``tests/test_rod_string.py::test_rod_rate_varies_continuously_with_momentum``)
    and the hub equation (23) (``tests/test_rod_string.py::test_rod_equation_23_hub_acceleration``).
    """

    axis = 0
    EA: jax.Array = section(1.0, doc="axial stiffness [N]")

    def _modulus(self):
        return self.EA


class ShearBeam(_OneField):
    r"""Shear beam: the beam with :math:`\varepsilon_1 = \Gamma \equiv 0` (Theorem 3.2(ii)).

    **Parameters**: ``length`` :math:`l`, ``GA`` shear stiffness :math:`\mu_2`, ``rhoA``
    :math:`\rho`, ``rhoI`` :math:`\rho I` (adds :math:`\tfrac12\rho I l\omega^2`), ``hub``,
    ``damping`` the retardation time :math:`\tau` (:math:`D = \tfrac12\int\tau\mu_2\dot u_{2x}^2`),
    ``n`` elements of order ``degree``; section properties per element as for the rod.

    **Coordinates** ``q``: transverse displacements :math:`u_2` at the free nodes; particle ``x``
    sits at :math:`(x, u_2(x))` in the body frame: it moves on a line perpendicular to the beam.

    **Lagrangian**: :math:`L = T_\mathrm{hub}((x, u_2), (0, \dot u_2), \rho\,dx, \omega)
    + \tfrac12\rho I l\omega^2 - \tfrac12\int_0^l\mu_2 u_{2x}^2\,dx`; field equation (24).

    **Known results** (Theorem 3.3(ii), corrected): relative equilibria solve
    :math:`\mu_2 u_2'' + \rho\omega^2(u_2 - \bar c_2) = 0`, :math:`u_2(0) = u_2'(l) = 0`, with
    :math:`\bar c_2 = (m_b c_2 + \int\rho u_2)/(m_b + \rho l)` for a floating hub (``c2 = 0``) and
    :math:`\bar c_2 = 0` for a pinned hub. Non-trivial solutions exist only at the discrete rates
    :math:`k = \omega\sqrt{\rho/\mu_2}` with :math:`\tan kl = -m_b k/\rho` (floating) or
    :math:`\cos kl = 0` (pinned, the paper's (27)), whatever the angular momentum (Remark 3.4);
    the angular momentum only fixes the amplitude.

    **Tested** against the frequencies at rest
    (``tests/test_rod_string.py::test_rest_frequencies_converge_at_order_2p``), the discrete rates
    on pinned and floating hubs (``tests/test_rod_string.py::test_shear_beam_discrete_rates``) and
    their independence of the momentum
    (``tests/test_rod_string.py::test_shear_beam_rate_independent_of_momentum``).
    """

    axis = 1
    GA: jax.Array = section(1.0, doc="shear stiffness [N]")

    def _modulus(self):
        return self.GA
