r"""Spectra of the quadratic pencil :math:`P(\lambda) = \lambda^2 M + \lambda(C + G) + K`.

``M`` symmetric positive (semi)definite, ``C`` symmetric (damping), ``G`` skew (gyroscopic),
``K`` symmetric (stiffness). A *mode* is one eigenvalue of each pair: :math:`\lambda_k = \sigma_k +
i\nu_k` with :math:`\nu_k \ge 0` (frequency) and :math:`\sigma_k` (growth rate); for a real pair
the one with the larger real part. Modes are sorted by ascending frequency (then descending growth
rate). Four routes, chosen by structure (``method='auto'``; planned once by
:func:`rotjax._linearization._plan.plan_spectrum`):

``'symmetric'`` (``C = 0``, ``G = 0``)
    :math:`\mu = -\lambda^2` are the eigenvalues of the real symmetric
    :math:`L^{-1}KL^{-T}` (:math:`M = LL^T`): :math:`\mu \ge 0` gives :math:`\lambda = i\sqrt\mu`
    *exactly* imaginary, :math:`\mu < 0` a real pair (divergence).

``'gyroscopic'`` (``C = 0``, ``G != 0``), two sub-routes:

    * ``K`` positive definite: with :math:`z = (x, \dot x)` the system reads :math:`Bz' = Az`,
      :math:`B = \mathrm{diag}(K, M)` symmetric positive definite and
      :math:`A = [[0, K], [-K, -G]]` skew. With :math:`B = L_BL_B^T` the matrix
      :math:`iL_B^{-1}AL_B^{-T}` is Hermitian: its real eigenvalues :math:`w` give
      :math:`\lambda = -iw` exactly imaginary (Lagrange--Dirichlet: stable).
    * ``K`` indefinite (gyroscopic stabilisation possible): the eigenvalues of the state matrix are
      classified by their **Krein signature**. The energy :math:`E(z) = \dot x^HM\dot x + x^HKx`
      is conserved, so along :math:`e^{\lambda t}z` it vanishes unless :math:`\operatorname{Re}
      \lambda = 0`; an eigenvalue whose normalised energy
      :math:`\epsilon = E/(|\lambda|^2x^HMx + |x^HKx|)` is bounded away from zero
      (:math:`|\epsilon| >` ``krein_tol``) has definite Krein signature and, by Krein's theorem,
      cannot leave the imaginary axis under small Hamiltonian perturbations (round-off of the
      eigensolver included). Such eigenvalues are put on the axis, :math:`\lambda = i\nu` with
      :math:`\nu` the real root of the Rayleigh functional :math:`x^HP(i\nu)x = 0`
      (:math:`P(i\nu)` is Hermitian), nearest the computed one (second-order accurate in the
      eigenvector). Eigenvalues with :math:`\epsilon \approx 0` are off the axis (flutter,
      divergence) or at a Krein collision and keep their computed value.

``'generic'`` (``C != 0``)
    Eigenvalues of the first-order state matrix (LAPACK ``geev``).

**Singular mass matrix** (massless coordinates, e.g. beams without rotary inertia): where ``C``
and ``G`` vanish on the null space ``N`` of ``M`` the equations there are algebraic and are
condensed statically (exact Schur complement of ``K``; the structured routes still apply); the
massless coordinates appear as modes at infinite frequency (``inf * 1j``, sorted last, zero mode
vectors). Otherwise (damping or gyroscopic terms on ``N``: first-order equations) the generic
route works on the first-order pencil ``A z = lambda B z``, ``B = diag(I, M)``, by
shift-and-invert, infinite eigenvalues again ``inf * 1j``.

**Scales.** Definiteness, singularity and masslessness are judged relative to each coordinate's
own scale (:mod:`rotjax._linearization._routes`), so a wide spread of stiffnesses (``EI / EA`` of
``1e-12``) is resolved, not rounded to zero. Zero eigenvalues: when ``K`` is numerically singular
(not positive definite, for the symmetric route), eigenvalues with :math:`|\lambda| \le`
``zero_tol`` times the spectral scale are set to zero (on the axis).

**Derivatives.** Every route is computed on ``stop_gradient``-ed matrices and the first-order
perturbation formula is attached to the eigenvalues as their ``jax.custom_jvp`` rule (no cost
unless differentiated),

.. math:: d\lambda = -\frac{y^H\,(\lambda^2 dM + \lambda\,(dC + dG) + dK)\,x}{y^H(2\lambda M + C + G)x},

with right/left eigenvectors :math:`P(\lambda)x = 0`, :math:`P(\lambda)^Hy = 0` (``y = x`` on the
imaginary axis of an undamped pencil, where :math:`P(i\nu)` is Hermitian). So ``jax.grad`` and
``jax.jvp`` of eigenvalues, frequencies and growth rates work on every route, for simple
eigenvalues. :func:`eigenvalue_derivatives` evaluates the formula for given matrix tangents.
"""

from __future__ import annotations

from typing import Protocol

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._kernel import Spectrum, solve
from ._plan import METHODS, SpectrumPlan, _is_concrete, check_method, plan_spectrum
from ._routes import ROUTES
from .._core._compile import filter_jit
from .._core._validate import check_param



class Pencil(Protocol):
    """What the spectrum functions read: the ``(m, m)`` matrices of
    ``M x'' + (C + G) x' + K x = 0`` (a :class:`~rotjax.Linearization`, or anything with these
    fields; ``omega``, when present, sets the scale of the structure tests)."""

    M: jax.Array
    C: jax.Array
    G: jax.Array
    K: jax.Array

__all__ = ["METHODS", "ROUTES", "Spectrum", "SpectrumPlan", "eigenvalue_derivatives", "mac",
           "pencil_spectrum", "plan_spectrum", "spectrum"]


_solve_jit = filter_jit(solve)


def _as_pencil(M, C, G, K):
    M, C, G, K = (jnp.asarray(a) for a in (M, C, G, K))
    dtype = jnp.result_type(M, C, G, K)
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.result_type(float)
    M, C, G, K = (a if a.dtype == dtype else a.astype(dtype) for a in (M, C, G, K))
    n = M.shape[-1] if M.ndim else 0
    for name, a in (("M", M), ("C", C), ("G", G), ("K", K)):
        if a.shape != (n, n) or n == 0:
            raise ValueError(f"matrix {name!r} must have shape (n, n) with n = {n} >= 1 (that of 'M'), got {a.shape}")
    return M, C, G, K


def pencil_spectrum(M: ArrayLike, C: ArrayLike, G: ArrayLike, K: ArrayLike, *, method: str = "auto",
                    krein_tol: float | None = None, zero_tol: float | None = None,
                    omega: ArrayLike | None = None) -> Spectrum:
    """Spectrum of ``lambda^2 M + lambda (C + G) + K`` (see the module docstring for the routes).

    **Arguments:**

    - ``M, C, G, K``: ``(n, n)`` mass, damping, gyroscopic and stiffness matrices.
    - ``method``: ``'auto'`` (by structure), ``'symmetric'`` (assumes ``C = G = 0``),
      ``'gyroscopic'`` (assumes ``C = 0``), ``'generic'`` (plain eigensolve of the state matrix).
    - ``krein_tol`` (default ``10 sqrt(eps)``): normalised Krein energy above which an eigenvalue
      of an undamped gyroscopic pencil is on the imaginary axis.
    - ``zero_tol`` (default ``10 sqrt(eps)``): relative size below which eigenvalues of a
      singular ``K`` are zero.
    - ``omega``: the rotation rate the pencil was linearised at (scalar or 3-vector), if known:
      centrifugal terms of size ``omega^2 M`` cancel against elastic ones in ``K`` near a
      bifurcation, which sets the scale against which a zero or a definite ``K`` is judged
      (:func:`spectrum` passes the linearisation's own).

    **Returns:** a :class:`Spectrum`. With concrete matrices the route is chosen before compiling;
    under ``jit``/``vmap`` with ``method='auto'`` or ``'gyroscopic'`` it is a ``lax.switch`` on the
    traced structure.

    **Example:** an isotropic gyroscopic pencil ``M = 1``, ``G = [[0, -g], [g, 0]]``, ``K = k 1``
    has the frequencies ``sqrt(k + g^2/4) -+ g/2`` (here ``k = 1``, ``g = 1.5``: 0.5 and 2):

    >>> import jax.numpy as jnp
    >>> import rotjax as rj
    >>> G = jnp.array([[0.0, -1.5], [1.5, 0.0]])
    >>> spec = rj.pencil_spectrum(jnp.eye(2), jnp.zeros((2, 2)), G, jnp.eye(2))
    >>> print(jnp.round(spec.frequencies, 6))
    [0.5 2. ]
    """
    check_method(method)
    M, C, G, K = _as_pencil(M, C, G, K)
    if omega is not None:
        omega = jnp.asarray(omega, M.dtype)
        if omega.shape not in ((), (3,)):
            raise ValueError(f"'omega' must be a scalar rate or a 3-vector, got shape {omega.shape}")
    concrete = _is_concrete(M, C, G, K, omega)
    if concrete:
        for name, a in (("M", M), ("C", C), ("G", G), ("K", K)):
            if not np.all(np.isfinite(np.asarray(a))):
                raise ValueError(f"{name!r} must be finite (no NaN or inf entries): a pencil with them has no spectrum")
    for name, tol in (("krein_tol", krein_tol), ("zero_tol", zero_tol)):
        check_param(name, tol, rule="nonnegative", shape=(), optional=True)
    # arrays, not Python floats: another tolerance reuses the compiled kernel
    krein_tol, zero_tol = (None if t is None else jnp.asarray(t, M.dtype) for t in (krein_tol, zero_tol))
    plan = plan_spectrum(M, C, G, K, method=method, omega=omega)
    if concrete:
        return _solve_jit(M, C, G, K, plan, krein_tol, zero_tol, omega=omega)
    return solve(M, C, G, K, plan, krein_tol, zero_tol, omega=omega)


def _check_pencil(lin, name: str = "lin") -> None:
    if not all(hasattr(lin, a) for a in ("M", "C", "G", "K")):
        raise ValueError(f"{name!r} must be a rotjax Linearization (anything with M, C, G, K), got {type(lin).__name__}")


def spectrum(lin: Pencil, *, method: str = "auto", krein_tol: float | None = None,
             zero_tol: float | None = None) -> Spectrum:
    """Spectrum of a :class:`~rotjax.Linearization`: its modes, frequencies and growth rates.

    **Arguments:**

    - ``lin``: a :class:`~rotjax.Linearization` (anything with ``(m, m)`` matrices ``M, C, G, K``,
      and its ``omega`` if it has one).
    - ``method``, ``krein_tol``, ``zero_tol``: as for :func:`pencil_spectrum`.

    **Returns:** a :class:`~rotjax.Spectrum`: ``eigenvalues`` ``(m,)`` (one per mode, frequency
    ``>= 0``) [rad per unit time], ``modes`` ``(m, m)`` (columns), ``frequencies`` and
    ``growth_rates`` ``(m,)``.

    **Example:** the planar pendulum (55) at ``phi = 0`` has the frequency
    ``sqrt((mgl - (Iy - Iz) omega^2) / Ix)`` (here ``sqrt(1 - 1.5 / 4)``):

    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> spec = rj.spectrum(rj.linearize(pendulum, [0.0], omega=0.5))
    >>> print(f"{float(spec.frequencies[0]):.6f}")
    0.790569
    """
    _check_pencil(lin)
    return pencil_spectrum(lin.M, lin.C, lin.G, lin.K, method=method, krein_tol=krein_tol, zero_tol=zero_tol,
                           omega=getattr(lin, "omega", None))


def eigenvalue_derivatives(spec: Spectrum, lin: Pencil, tangent: Pencil) -> jax.Array:
    r"""Directional derivatives of the mode eigenvalues ``spec.eigenvalues`` of ``lin`` along the
    matrix tangents ``tangent`` (anything with ``M, C, G, K``: e.g. the tangent output of
    ``jax.jvp`` of a function returning a Linearization), by the left/right eigenvector formula

    .. math:: d\lambda = -\frac{y^H(\lambda^2 dM + \lambda(dC + dG) + dK)x}{y^H(2\lambda M + C + G)x}.

    Valid for simple eigenvalues.

    **Arguments:**

    - ``spec``: the :class:`~rotjax.Spectrum` of ``lin``.
    - ``lin``: the :class:`~rotjax.Linearization` (matrices ``(m, m)``).
    - ``tangent``: the directions ``dM, dC, dG, dK`` (anything with ``M, C, G, K`` of shape
      ``(m, m)``).

    **Returns:** ``(m,)`` complex: ``d lambda`` of each mode of ``spec``.

    **Example:** the planar pendulum's ``lambda = i sqrt(1 - 1.5 omega^2)`` has
    ``d lambda / d omega = -1.5 i omega / sqrt(1 - 1.5 omega^2)`` (``-0.948683 i`` at 0.5):

    >>> import jax
    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> at = lambda w: rj.linearize(pendulum, [0.0], omega=w)
    >>> lin, dlin = jax.jvp(at, (0.5,), (1.0,))
    >>> dlam = rj.eigenvalue_derivatives(rj.spectrum(lin), lin, dlin)
    >>> print(f"{float(dlam[0].imag):.6f}")
    -0.948683
    """
    lam, x, y = spec.eigenvalues, spec.modes, spec.left_modes
    yh = jnp.conj(y)
    q = lambda a: jnp.einsum("ik,ij,jk->k", yh, a, x)
    num = lam**2 * q(tangent.M) + lam * q(tangent.C + tangent.G) + q(tangent.K)
    den = 2 * lam * q(lin.M) + q(lin.C + lin.G)
    return -num / den


def mac(a: ArrayLike, b: ArrayLike) -> jax.Array:
    """Modal assurance criterion ``|a_i^H b_j|^2 / (|a_i|^2 |b_j|^2)`` between the columns of
    ``a`` and ``b``.

    **Arguments:**

    - ``a``: ``(n, k)`` mode shapes (columns), real or complex.
    - ``b``: ``(n, l)`` mode shapes (columns).

    **Returns:** ``(k, l)`` in ``[0, 1]``: 1 for parallel shapes, 0 for orthogonal ones.

    **Example:** ``(1, 1)`` makes 45 degrees with both axes (MAC ``1/2``):

    >>> import jax.numpy as jnp
    >>> import rotjax as rj
    >>> print(rj.mac(jnp.eye(2), jnp.array([[1.0, 1.0], [0.0, 1.0]])))
    [[1.  0.5]
     [0.  0.5]]
    """
    num = jnp.abs(jnp.conj(a).T @ b) ** 2
    na = jnp.sum(jnp.abs(a) ** 2, axis=0)
    nb = jnp.sum(jnp.abs(b) ** 2, axis=0)
    return num / (na[:, None] * nb[None, :])
