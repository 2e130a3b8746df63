r"""Linearisation about a point: ``M x'' + (C + G) x' + K x = 0`` from autodiff, and its spectrum.

This is the minimal core used by equilibria and continuation (stability labels); the
linearisation kinds (exact, undeformed, series in omega), structure-preserving spectra and Campbell
diagrams build on it.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from . import _mechanics as mech

STABLE, UNSTABLE, LINEARLY_STABLE = "stable", "unstable", "linearly_stable"


class Linearization(eqx.Module):
    """Matrices of the linearised equations ``M x'' + (C + G) x' + K x = 0`` about ``(q, omega)``.

    ``M`` mass (symmetric positive definite), ``C`` damping (symmetric, PSD), ``G`` gyroscopic
    (skew), ``K`` stiffness (symmetric: Hessian of the effective potential).
    """

    M: jax.Array
    C: jax.Array
    G: jax.Array
    K: jax.Array
    q: jax.Array
    omega: jax.Array

    def state_matrix(self):
        """First-order matrix ``A`` of ``d/dt (x, x') = A (x, x')``."""
        n = self.M.shape[-1]
        minv = jnp.linalg.inv(self.M)
        top = jnp.concatenate([jnp.zeros((n, n), self.M.dtype), jnp.eye(n, dtype=self.M.dtype)], axis=1)
        bottom = jnp.concatenate([-minv @ self.K, -minv @ (self.C + self.G)], axis=1)
        return jnp.concatenate([top, bottom], axis=0)

    def eigenvalues(self):
        """Eigenvalues of the quadratic pencil ``lambda^2 M + lambda (C + G) + K`` (2n, complex),
        sorted by imaginary part then real part."""
        lam = jnp.linalg.eigvals(self.state_matrix())
        order = jnp.lexsort((jnp.real(lam), jnp.imag(lam)))
        return lam[order]

    def growth_rate(self):
        """Largest real part of the spectrum."""
        return jnp.max(jnp.real(jnp.linalg.eigvals(self.state_matrix())))

    def frequencies(self):
        """Natural frequencies ``|Im lambda|`` of the ``n`` modes (ascending), rad per unit time."""
        lam = jnp.linalg.eigvals(self.state_matrix())
        w = jnp.sort(jnp.abs(jnp.imag(lam)))
        # eigenvalues come in conjugate pairs: take one of each pair
        return w[1::2]


def linearize(model, q, omega) -> Linearization:
    """Linearise ``model`` about the rest point ``(q, qdot = 0)`` at rotation rate ``omega``."""
    q = jnp.asarray(q)
    omega = jnp.asarray(omega, dtype=q.dtype)
    return Linearization(
        M=mech.mass_matrix(model, q, omega),
        C=mech.damping_matrix(model, q),
        G=mech.gyroscopic_matrix(model, q, omega),
        K=mech.stiffness_matrix(model, q, omega),
        q=q,
        omega=omega,
    )


def stability_code(lin: Linearization, *, rtol: float = 1e-7):
    """Stability as an integer code (jit-compatible): 0 stable, 1 unstable, 2 linearly stable only.

    * unstable: an eigenvalue with real part above ``rtol * scale``;
    * stable: ``K`` positive definite (the energy is a Lyapunov function; with damping the
      equilibrium is also asymptotically stable), or every eigenvalue strictly in the left half
      plane;
    * linearly stable only: otherwise (spectrum on the imaginary axis with indefinite or singular
      ``K``: gyroscopic stabilisation or a neutral direction), which linear analysis cannot decide.
    """
    lam = jnp.linalg.eigvals(lin.state_matrix())
    scale = jnp.maximum(jnp.max(jnp.abs(lam)), 1.0)
    re = jnp.real(lam)
    unstable = jnp.max(re) > rtol * scale
    kscale = jnp.maximum(jnp.max(jnp.abs(lin.K)), jnp.finfo(lin.K.dtype).tiny)
    k_pd = jnp.min(jnp.linalg.eigvalsh(lin.K)) > rtol * kscale
    left = jnp.max(re) < -rtol * scale
    return jnp.where(unstable, 1, jnp.where(k_pd | left, 0, 2))


STABILITY_LABELS = (STABLE, UNSTABLE, LINEARLY_STABLE)


def stability(lin: Linearization, *, rtol: float = 1e-7) -> str:
    """Stability label: ``'stable'``, ``'unstable'`` or ``'linearly_stable'`` (see
    :func:`stability_code`)."""
    return STABILITY_LABELS[int(stability_code(lin, rtol=rtol))]
