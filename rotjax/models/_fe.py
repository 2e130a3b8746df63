r"""One-dimensional finite elements for the continuum models on ``[0, length]``.

Everything here is static bookkeeping (Python integers and NumPy tables computed at trace time)
plus a few JAX functions that evaluate a discretised field and its ``x``-derivatives at the
quadrature points of every element at once, *without assembling matrices*: the element dofs are
gathered with a connectivity table and contracted with the reference shape-function tables, so a
Lagrangian written in terms of these values costs ``O(n)`` and autodiff produces the (banded)
matrices.

Building blocks
---------------
* :func:`gauss_legendre` -- ``k``-point Gauss--Legendre rule on ``[-1, 1]`` (exact to degree
  ``2k - 1``).
* :class:`Lagrange` -- ``C^0`` elements of order ``p`` (equispaced nodes, ``p = 1, 2, ...``);
  global dofs are the nodal values, ordered left to right (``n p + 1`` of them).
* :class:`Hermite` -- ``C^1`` cubic elements; global dofs ``(w_0, w'_0, w_1, w'_1, ...)``
  (``2 (n + 1)``), the slopes in physical units.
* :class:`Space` -- an element type on a uniform mesh of ``n`` elements with the first ``fixed``
  global dofs clamped to zero (the root ``x = 0``: ``fixed=1`` for a value, ``fixed=2`` for value and
  slope of a Hermite field). The state vector holds the remaining ``n_free`` dofs.
* :func:`points` -- physical quadrature points ``x`` ``(n, k)`` and weights ``w`` ``(n, k)`` (the
  Jacobian ``h/2`` included), so that :math:`\int_0^l f\,dx \approx \sum f(x)\,w`.
* :func:`midpoints` -- element midpoints (what a per-element section value stands for);
  :func:`centreline_points` -- the displaced centre line ``(x + u_1, u_2)`` at reference points.
* :func:`second_difference` -- the discrete second difference of rows (for the locality
  transform of a chain of links).

The mechanics built on these (kinetic, strain and dissipation energies) is in
:mod:`rotjax.models._continuum`.

Example (a clamped-free rod, energy :math:`\tfrac12\int EA\,u_x^2`)::

    space = Space(Lagrange(1), n=16, fixed=1)
    xi, wq = gauss_legendre(2)
    ux, = space.evaluate(q, length, xi, derivs=(1,))
    energy = 0.5 * EA * jnp.sum(ux**2 * weights(16, length, wq))
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np


@functools.lru_cache(maxsize=None)
def _gauss(k: int):
    x, w = np.polynomial.legendre.leggauss(k)
    return x, w


def gauss_legendre(k: int):
    """``k``-point Gauss--Legendre points and weights on ``[-1, 1]`` (NumPy float64 arrays)."""
    if not isinstance(k, int) or k < 1:
        raise ValueError(f"'k' (number of quadrature points) must be a positive integer, got {k!r}")
    x, w = _gauss(k)
    return x.copy(), w.copy()


def _poly_tables(coeffs, xi, max_deriv):
    """Values of the polynomials ``coeffs[j]`` (power basis, low to high) and their derivatives at
    ``xi``: array ``(max_deriv + 1, len(xi), n_poly)``."""
    out = np.zeros((max_deriv + 1, len(xi), len(coeffs)))
    for j, c in enumerate(coeffs):
        p = np.polynomial.Polynomial(c)
        for d in range(max_deriv + 1):
            out[d, :, j] = p.deriv(d)(xi) if d else p(xi)
    return out


@dataclasses.dataclass(frozen=True)
class Lagrange:
    """``C^0`` Lagrange element of order ``order`` with equispaced nodes on ``[-1, 1]``."""

    order: int = 1

    def __post_init__(self):
        if not isinstance(self.order, int) or self.order < 1:
            raise ValueError(f"'order' of a Lagrange element must be a positive integer, got {self.order!r}")

    continuity = 0

    @property
    def n_local(self) -> int:
        return self.order + 1

    def n_global(self, n: int) -> int:
        return n * self.order + 1

    def connectivity(self, n: int) -> np.ndarray:
        e = np.arange(n)[:, None] * self.order
        return e + np.arange(self.order + 1)[None, :]

    @property
    def stride(self) -> int:
        """Global-index offset between consecutive elements."""
        return self.order

    def local_scale(self, h):
        """Multiplier of the gathered element dofs before contraction with the tables."""
        return None

    def value_dofs(self, n: int) -> np.ndarray:
        """Global indices of the nodal values, left to right (``n p + 1``)."""
        return np.arange(self.n_global(n))

    @functools.lru_cache(maxsize=None)
    def _coeffs(self):
        nodes = np.linspace(-1.0, 1.0, self.order + 1)
        coeffs = []
        for j, xj in enumerate(nodes):
            others = np.delete(nodes, j)
            p = np.polynomial.Polynomial.fromroots(others)
            coeffs.append(p.coef / p(xj))
        return tuple(tuple(c) for c in coeffs)

    def tables(self, xi, max_deriv: int = 2) -> np.ndarray:
        """Reference tables ``(max_deriv + 1, len(xi), n_local)`` of ``d^k N_j / d xi^k``."""
        return _poly_tables(self._coeffs(), np.asarray(xi, dtype=float), max_deriv)


@dataclasses.dataclass(frozen=True)
class Hermite:
    """``C^1`` cubic Hermite element: local dofs ``(w_a, w'_a, w_b, w'_b)`` with physical slopes."""

    continuity = 1

    @property
    def n_local(self) -> int:
        return 4

    def n_global(self, n: int) -> int:
        return 2 * (n + 1)

    def connectivity(self, n: int) -> np.ndarray:
        return 2 * np.arange(n)[:, None] + np.arange(4)[None, :]

    stride = 2

    def local_scale(self, h):
        # reference shape functions multiply d w / d xi = (h / 2) w'
        half = h / 2
        return (1.0, half, 1.0, half)

    def value_dofs(self, n: int) -> np.ndarray:
        return 2 * np.arange(n + 1)

    _COEFFS = (
        (0.5, -0.75, 0.0, 0.25),  # (2 - 3 xi + xi^3) / 4
        (0.25, -0.25, -0.25, 0.25),  # (1 - xi - xi^2 + xi^3) / 4
        (0.5, 0.75, 0.0, -0.25),  # (2 + 3 xi - xi^3) / 4
        (-0.25, -0.25, 0.25, 0.25),  # (-1 - xi + xi^2 + xi^3) / 4
    )

    def tables(self, xi, max_deriv: int = 2) -> np.ndarray:
        return _poly_tables(self._COEFFS, np.asarray(xi, dtype=float), max_deriv)


@dataclasses.dataclass(frozen=True)
class Space:
    """A field discretised by ``element`` on ``n`` uniform elements of ``[0, length]``, its first
    ``fixed`` global dofs clamped to zero; the state holds the other ``n_free`` dofs."""

    element: Lagrange | Hermite
    n: int
    fixed: int = 1

    def __post_init__(self):
        if not isinstance(self.n, int) or isinstance(self.n, bool) or self.n < 1:
            raise ValueError(f"'n' (number of elements) must be a positive integer, got {self.n!r}")
        if not 0 <= self.fixed < self.element.n_global(self.n):
            raise ValueError(f"'fixed' must be in [0, {self.element.n_global(self.n)}), got {self.fixed!r}")

    @property
    def n_global(self) -> int:
        return self.element.n_global(self.n)

    @property
    def n_free(self) -> int:
        return self.n_global - self.fixed

    def full(self, free):
        """All global dofs (clamped ones as zeros) from the free ones (last axis)."""
        pad = jnp.zeros(free.shape[:-1] + (self.fixed,), dtype=free.dtype)
        return jnp.concatenate([pad, free], axis=-1)

    def evaluate(self, free, length, xi, derivs=(0, 1)):
        r"""The field's ``x``-derivatives of the orders in ``derivs`` at the reference points ``xi``
        of every element: a tuple of ``(n, len(xi))`` arrays (order 0 is the value)."""
        xi = np.asarray(xi, dtype=float)
        tab = self.element.tables(xi, max(derivs))
        h = jnp.asarray(length, dtype=free.dtype) / self.n
        full = self.full(free)
        stride = self.element.stride
        # element dof j of every element is a strided slice (cheaper to differentiate and compile
        # than a gather with the connectivity table); the element dofs side by side, (..., n, n_local)
        local = jnp.stack([full[..., j : j + stride * (self.n - 1) + 1 : stride] for j in range(self.element.n_local)],
                          axis=-1)
        scale = self.element.local_scale(h)
        if scale is not None:
            local = local * jnp.stack([jnp.asarray(s, dtype=free.dtype) for s in scale])
        # one contraction with the constant table per order: a few primitives whatever the element,
        # so that every derivative of the energies traces and compiles small
        out = []
        for d in derivs:
            vals = local @ np.asarray(tab[d].T, dtype=free.dtype)  # (..., n, len(xi))
            out.append(vals * (2.0 / h) ** d if d else vals)
        return tuple(out)

    def nodal_values(self, free):
        """Field values at the ``n p + 1`` (Lagrange) or ``n + 1`` (Hermite) nodes."""
        return self.full(free)[..., self.element.value_dofs(self.n)]

    def tip(self, free):
        """Field value at ``x = length``."""
        return self.full(free)[..., self.element.value_dofs(self.n)[-1]]

    def node_positions(self, length):
        """Positions of the value nodes, shape ``(len(value_dofs),)``."""
        k = len(self.element.value_dofs(self.n))
        return jnp.linspace(0.0, 1.0, k) * length

    def interpolate(self, f, length, dfdx=None):
        """Free dofs interpolating ``f`` (a NumPy/JAX function of ``x``) at the nodes; a Hermite
        field also needs ``dfdx``. ``f`` should vanish on the clamped dofs."""
        x = self.node_positions(length)
        if isinstance(self.element, Hermite):
            if dfdx is None:
                raise ValueError("'dfdx' is required to interpolate a Hermite field")
            g = jnp.stack([f(x), dfdx(x)], axis=-1).reshape(-1)
        else:
            g = f(x)
        return jnp.asarray(g)[self.fixed :]


def points(n: int, length, xi):
    """Physical coordinates ``(n, len(xi))`` of the reference points ``xi`` in each element."""
    xi = np.asarray(xi, dtype=float)
    length = jnp.asarray(length)
    h = length / n
    left = jnp.arange(n, dtype=length.dtype)[:, None] * h
    return left + (jnp.asarray(xi, dtype=length.dtype)[None, :] + 1.0) * (h / 2)


def weights(n: int, length, w):
    """Quadrature weights ``(n, len(w))`` in ``x`` (``w h / 2``)."""
    length = jnp.asarray(length)
    w = jnp.asarray(np.asarray(w, dtype=float), dtype=length.dtype)
    return jnp.broadcast_to(w * (length / n / 2), (n, w.shape[0]))


def rule(k: int, n: int, length):
    """Physical Gauss--Legendre rule: ``(xi, x, w)`` with ``x, w`` of shape ``(n, k)``."""
    xi, wq = gauss_legendre(k)
    return xi, points(n, length, xi), weights(n, length, wq)


def rule_weights(k: int, n: int, length):
    """The weights ``(n, k)`` of :func:`rule` alone (its points are not computed: a model's
    energies are traced under every derivative, and unused values are traced too)."""
    return weights(n, length, gauss_legendre(k)[1])


def midpoints(n: int, length):
    """Element midpoints ``(n,)``: the abscissae a per-element section value stands for."""
    length = jnp.asarray(length)
    return (jnp.arange(n, dtype=length.dtype) + 0.5) * (length / n)


def centreline_points(n: int, length, xi, u1=None, u2=None):
    """Body-frame positions ``(n, len(xi), 2)`` of the centre line at the reference points ``xi``
    of every element, ``(x + u_1, u_2)``; ``u1``, ``u2`` are ``(Space, free dofs)`` pairs, or
    ``None`` for a displacement that is identically zero."""
    x = points(n, length, xi)
    v1, v2 = (jnp.zeros_like(x) if u is None else u[0].evaluate(u[1], length, xi, (0,))[0] for u in (u1, u2))
    return jnp.stack([x + v1, v2], axis=-1)


def second_difference(n):
    """Second difference of rows: ``T`` ``(n - 2, n)`` and, for each row, its centre column."""
    t = np.zeros((max(n - 2, 0), n))
    for i in range(n - 2):
        t[i, i : i + 3] = (1.0, -2.0, 1.0)
    return t, np.arange(1, n - 1)


__all__ = ["Hermite", "Lagrange", "Space", "centreline_points", "gauss_legendre", "midpoints", "points", "rule",
           "rule_weights", "second_difference", "weights"]
