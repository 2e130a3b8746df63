"""Linear stability of a rest point from its spectrum: the labels, written once.

Codes (jit-compatible integers) and labels: ``0`` ``'stable'``, ``1`` ``'unstable'``, ``2``
``'linearly_stable'`` (spectrum on the imaginary axis with an indefinite or singular stiffness:
gyroscopic stabilisation or a neutral direction, which linear analysis cannot decide).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import jax
import jax.numpy as jnp

from ._kernel import Spectrum, solve
from ._plan import _is_concrete, check_method, plan_spectrum
from ._spectrum import _check_pencil
from .._core._compile import filter_jit

if TYPE_CHECKING:  # annotations only
    from ._operators import Linearization

STABLE, UNSTABLE, LINEARLY_STABLE = "stable", "unstable", "linearly_stable"
STABILITY_LABELS = (STABLE, UNSTABLE, LINEARLY_STABLE)
"""The stability labels, indexed by the integer codes of :func:`stability_code`: ``0``
``'stable'`` (``K`` positive definite, or every eigenvalue strictly in the left half plane),
``1`` ``'unstable'`` (an eigenvalue with real part above ``rtol`` times the spectral scale),
``2`` ``'linearly_stable'`` (spectrum on the imaginary axis with an indefinite or singular
stiffness: linear analysis cannot decide)."""


def code_from_spectrum(sp: Spectrum, rtol: float = 1e-7) -> jax.Array:
    """The stability code of a spectrum computed by the kernel (it carries the definiteness of
    ``K``): unstable if an eigenvalue has real part above ``rtol`` times the spectral scale
    (largest finite ``|lambda|``); stable if ``K`` is positive definite or every eigenvalue is
    strictly in the left half plane; linearly stable only otherwise."""
    lam = sp.eigenvalues
    finite = jnp.isfinite(lam)  # massless coordinates: infinite eigenvalues
    tiny = jnp.finfo(jnp.real(lam).dtype).tiny
    scale = jnp.maximum(jnp.max(jnp.where(finite, jnp.abs(lam), 0)), tiny)
    re = jnp.max(jnp.where(finite, jnp.real(lam), -jnp.inf))
    unstable = re > rtol * scale
    left = re < -rtol * scale
    return jnp.where(unstable, 1, jnp.where(sp.stiffness_definite | left, 0, 2)).astype(jnp.int32)


def _check(lin, rtol, method) -> None:
    _check_pencil(lin)
    check_method(method)
    if not (isinstance(rtol, (int, float)) and not isinstance(rtol, bool) and math.isfinite(rtol) and rtol >= 0):
        raise ValueError(f"'rtol' must be a non-negative number, got {rtol!r}")


@filter_jit
def _code_jit(M, C, G, K, omega, plan, rtol):
    return code_from_spectrum(solve(M, C, G, K, plan, omega=omega, vectors=False, full=False), rtol)


def stability_code(lin: Linearization, *, rtol: float = 1e-7, method: str = "auto") -> jax.Array:
    """Stability as an integer code (jit-compatible): 0 stable, 1 unstable, 2 linearly stable only.

    **Arguments:**

    - ``lin``: a :class:`~rotjax.Linearization` (anything with ``M, C, G, K``).
    - ``rtol``: relative size of a real part (against the largest ``|lambda|``) that counts as
      growth.
    - ``method``: spectrum route, as for :func:`rotjax.spectrum`.

    From the structure-preserving spectrum (undamped pencils have their imaginary-axis
    eigenvalues exactly imaginary, so round-off does not decide): unstable if an eigenvalue has
    real part above ``rtol * scale``; stable if ``K`` is positive definite (the energy is a
    Lyapunov function; with damping also asymptotically stable; tested relative to each
    coordinate's stiffness scale, so a wide spread of scales is not mistaken for a singular
    ``K``) or every eigenvalue is strictly in the left half plane; linearly stable only
    otherwise.

    **Returns:** an ``int32`` scalar (an array under ``vmap``).

    **Example:** the hanging pendulum above its pitchfork ``omega^2 = 2/3`` is unstable:

    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> int(rj.stability_code(rj.linearize(pendulum, [0.0], omega=2.0)))
    1
    """
    _check(lin, rtol, method)
    omega = getattr(lin, "omega", None)
    plan = plan_spectrum(lin.M, lin.C, lin.G, lin.K, method=method, omega=omega)
    if _is_concrete(lin.M, lin.C, lin.G, lin.K, omega):
        return _code_jit(lin.M, lin.C, lin.G, lin.K, omega, plan, jnp.asarray(rtol, float))  # data: no recompile
    return code_from_spectrum(solve(lin.M, lin.C, lin.G, lin.K, plan, omega=omega, vectors=False, full=False), rtol)


def stability(lin: Linearization, *, rtol: float = 1e-7, method: str = "auto") -> str:
    """Stability label of a linearisation: ``'stable'``, ``'unstable'`` or ``'linearly_stable'``.

    The label of :func:`stability_code`, for concrete (not traced) linearisations.

    **Arguments:**

    - ``lin``: a :class:`~rotjax.Linearization` (anything with ``(m, m)`` matrices
      ``M, C, G, K``).
    - ``rtol``, ``method``: as for :func:`stability_code`.

    **Returns:** one of :data:`rotjax.STABILITY_LABELS` (a ``str``).

    **Example:** the planar pendulum hangs stably below its pitchfork
    ``omega^2 = mgl / (Iy - Iz) = 2/3``, is unstable there above it, and leans out stably:

    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> rj.stability(rj.linearize(pendulum, [0.0], omega=0.5))
    'stable'
    >>> rj.stability(rj.linearize(pendulum, [0.0], omega=2.0))
    'unstable'
    >>> rj.stability(rj.linearize(pendulum, omega=2.0, kind="exact", guess=[1.0]))
    'stable'
    """
    _check(lin, rtol, method)
    return STABILITY_LABELS[int(stability_code(lin, rtol=rtol, method=method))]
