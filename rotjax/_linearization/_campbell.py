r"""Campbell diagrams: natural frequencies and growth rates versus the rotation rate.

:func:`campbell` linearises at every ``omega`` about what its target says
(:mod:`rotjax._linearization._targets`: along the equilibrium branch for the exact
linearisation, the undeformed shape, or the series in ``omega``), solves all spectra in one
compiled, batched kernel whose route is planned once (:mod:`rotjax._linearization._plan`), and
follows the modes from one ``omega`` to the next by their shapes
(:mod:`rotjax._linearization._tracking`).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core._model import AbstractModel
from .._core._results import AbstractResult, RESULTS, is_successful, raise_if_failed
from .._core._validate import _user_stacklevel, check_model, check_omega, check_rotation, check_validity
from ._kernel import solve
from ._plan import check_method, plan_batch
from ._stability import STABILITY_LABELS, code_from_spectrum
from ._targets import AbstractLinearizationTarget, resolve_target
from ._tracking import track_modes
from .._core._compile import filter_jit
from .._core._host import first, to_device


class CampbellDiagram(AbstractResult):
    """Frequencies of tracked modes versus ``omega``, returned by :func:`rotjax.campbell`.

    **Fields:**

    - ``omegas``: ``(N,)`` (or ``(N, 3)`` in space), rad per unit time.
    - ``frequencies``, ``growth_rates``, ``eigenvalues``: ``(N, n_modes)``, column ``j`` one mode
      followed by its shape.
    - ``modes``: ``(N, m, n_modes)`` its shapes.
    - ``on_axis``: ``(N, n_modes)`` eigenvalues on the imaginary axis by structure.
    - ``stability``: ``(N,)`` codes of the whole spectrum (0 stable, 1 unstable, 2 linearly
      stable only, see :func:`rotjax.stability`).
    - ``q``: ``(N, n)`` the linearisation points.
    - ``mode_index``: ``(N, n_modes)`` positions of the tracked modes in each sorted spectrum.
    - ``result``: ``(N,)`` the outcome per rate (a :class:`rotjax.RESULTS` item: the equilibrium
      solve's, or ``linearization_nonfinite`` / ``spectrum_nonfinite``).
    - ``kind``, ``order``: what was linearised about.
    """

    omegas: jax.Array
    frequencies: jax.Array
    growth_rates: jax.Array
    eigenvalues: jax.Array
    modes: jax.Array
    on_axis: jax.Array
    stability: jax.Array
    q: jax.Array
    mode_index: jax.Array
    result: RESULTS | None = None
    kind: str = eqx.field(static=True, default="exact")
    order: int | None = eqx.field(static=True, default=None)

    @property
    def labels(self) -> list[str]:
        """Stability labels per ``omega``."""
        return [STABILITY_LABELS[int(c)] for c in np.asarray(self.stability)]

    @property
    def rate(self) -> np.ndarray:
        """The abscissa: ``omegas``, or ``|omega|`` for spatial models."""
        w = np.asarray(self.omegas)
        return w if w.ndim == 1 else np.linalg.norm(w, axis=-1)

    def as_dict(self) -> dict:
        """Plain numpy arrays."""
        return {
            "omegas": np.asarray(self.omegas), "frequencies": np.asarray(self.frequencies),
            "growth_rates": np.asarray(self.growth_rates), "stability": np.asarray(self.stability),
            "q": np.asarray(self.q), "kind": self.kind, "order": self.order,
        }

    def plot(self, ax: Any = None, *, nP: int | Sequence[int] | None = None, growth: bool = False,
             label: str | None = None, color: Any = None, linestyle: str = "-", **kwargs) -> Any:
        """Plot the tracked frequencies against ``omega`` with matplotlib.

        One line per mode; unstable stretches (growth rate above ``1e-9`` times the spectral
        scale) are drawn as markers.

        **Arguments:**

        - ``ax``: the matplotlib axes to draw on (default: a new figure).
        - ``nP``: an integer ``p`` or several: the excitation lines ``nu = p omega``.
        - ``growth``: ``True`` plots the growth rates instead of the frequencies.
        - ``label``, ``color``, ``linestyle``, ``kwargs``: passed to ``ax.plot``.

        **Returns:** the axes.
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(6, 4))
        x = self.rate
        y = np.asarray(self.growth_rates if growth else self.frequencies)
        sig = np.asarray(self.growth_rates)
        lam = np.asarray(self.eigenvalues)
        scale = max(float(np.max(np.abs(np.where(np.isfinite(lam), lam, 0)))), np.finfo(float).tiny)
        for j in range(y.shape[1]):
            lbl = label if (label is not None and j == 0) else None
            (line,) = ax.plot(x, y[:, j], linestyle=linestyle, color=color, label=lbl, **kwargs)
            bad = sig[:, j] > 1e-9 * scale
            if np.any(bad) and not growth:
                ax.plot(x[bad], y[bad, j], "x", ms=3, color=line.get_color(), clip_on=False)  # on y = 0: not clipped
        if nP is not None:
            ps = [nP] if np.isscalar(nP) else list(nP)
            top = float(np.nanmax(y)) if y.size else 1.0
            for p in ps:
                ax.plot(x, p * x, ":", color="0.5", lw=0.8)
                i = np.searchsorted(p * x, top) - 1
                i = int(np.clip(i, 0, len(x) - 1))
                ax.annotate(f"{p}P", (x[i], p * x[i]), fontsize=7, color="0.4")
            ax.set_ylim(bottom=min(0.0, float(np.nanmin(y))), top=1.05 * top)
        ax.set_xlabel("rotation rate omega [rad/s]")
        ax.set_ylabel("growth rate [1/s]" if growth else "frequency [rad/s]")
        return ax


# ---------------------------------------------------------------------------------------------
# Batched spectra (shared with compare_linearizations)


@filter_jit
def _batched_spectrum(M, C, G, K, omega, result, plan):
    def one(M, C, G, K, omega, result):
        sp = solve(M, C, G, K, plan, omega=omega, full=False, derivative=False, normalised=False)
        nan = jnp.any(jnp.isnan(sp.eigenvalues))
        res = RESULTS.where(is_successful(result) & nan, RESULTS.spectrum_nonfinite, result)
        return sp, code_from_spectrum(sp), res

    return jax.vmap(one)(M, C, G, K, omega, result)


def spectra(lins, method: str):
    """``(spectrum, codes, result)`` of a batch of linearisations (leading axis ``N``): one plan
    (or one per group of points needing different routes), one compiled kernel per plan, shared
    by every kind of linearisation. The mode shapes are not normalised (see
    :func:`normalise_columns`)."""
    result = lins.result if lins.result is not None else RESULTS.successful
    result = jax.tree_util.tree_map(lambda a: to_device(np.broadcast_to(np.asarray(a), lins.M.shape[:1])), result)
    omega = lins.omega
    groups = plan_batch(lins.M, lins.C, lins.G, lins.K, method=method, omega=omega)
    if groups[0][0] is None:
        return _batched_spectrum(lins.M, lins.C, lins.G, lins.K, omega, result, groups[0][1])
    parts, order = [], []
    for idx, plan in groups:
        if idx.size:
            take = lambda a: a[idx]
            parts.append(_batched_spectrum(*(take(a) for a in (lins.M, lins.C, lins.G, lins.K, omega)),
                                           jax.tree_util.tree_map(take, result), plan))
            order.append(idx)
    inverse = np.argsort(np.concatenate(order))
    return jax.tree_util.tree_map(lambda *a: jnp.concatenate(a)[inverse], *parts)


def normalise_columns(x: np.ndarray) -> np.ndarray:
    """Unit columns with their largest entry real positive (host twin of the kernel's rule), for
    the ``(..., m, k)`` mode shapes a caller keeps."""
    nrm = np.linalg.norm(x, axis=-2, keepdims=True)
    x = x / np.where(nrm > 0, nrm, 1)
    k = np.argmax(np.abs(x), axis=-2)
    piv = np.take_along_axis(x, k[..., None, :], axis=-2)
    phase = np.where(np.abs(piv) > 0, piv / np.where(np.abs(piv) > 0, np.abs(piv), 1), 1)
    return x / phase


def raise_first_failure(result, *, where: str, omegas, hint: str) -> None:
    """Raise :class:`~rotjax.RotjaxError` naming the first failed rate of a concrete batch."""
    ok = np.asarray(is_successful(result))
    if np.all(ok):
        return
    bad = np.flatnonzero(~ok)
    first = jax.tree_util.tree_map(lambda a: jnp.ravel(a)[bad[0]], result)
    raise_if_failed(first, throw=True, where=where, token=None, details=lambda: (
        f"at {bad.size} of {ok.size} rates (first at omega = {np.asarray(omegas)[bad[0]]}); {hint}"))


# ---------------------------------------------------------------------------------------------
# Entry point


def _check_flag(name, value) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name!r} must be True or False, got {value!r}")


def check_omegas(model, omegas) -> jax.Array:
    """``omegas`` as an ``(N,)`` (planar) or ``(N, 3)`` (spatial) array of finite rates."""
    from .._core._validate import as_state

    want = "(N, 3)" if model.spatial else "(N,)"
    try:
        w = as_state("omegas", omegas, model=model, ndim=None)
    except ValueError as exc:
        raise ValueError(f"'omegas' must be an array of finite real rates of shape {want}: {exc}") from None
    if w.ndim != (2 if model.spatial else 1) or w.shape[0] < 1 or (model.spatial and w.shape[1] != 3):
        raise ValueError(f"'omegas' must have shape {want} with N >= 1, got {w.shape}")
    check_omega(model, first(w), validity=False)
    check_validity_at_rates(model, w)
    return w


def _validity_flags(model, omegas):  # vectorised op by op: an argument check compiles no kernel
    def one(w):
        v = model.validity(w)
        return jnp.asarray(v.ok, bool), jnp.asarray(v.caution, bool)

    ok, caution = jax.vmap(one)(omegas)  # reduced per rate in NumPy
    n = np.shape(ok)[0]
    return np.asarray(ok).reshape(n, -1).all(1), np.asarray(caution).reshape(n, -1).any(1)


def check_validity_at_rates(model, omegas) -> None:
    """The model's validity limits at every rate of a batch, not only the first. The limits are
    evaluated for the whole batch at once (vectorised, not compiled: it is an argument check,
    made before any kernel compiles); the precise messages come from the
    concrete check (:func:`~rotjax._core._validate.check_validity`) at the first rate outside them
    (it raises, naming the rate), else at the largest rate and at the largest rate flagged with a caution
    (each warning category once)."""
    if type(model).validity is AbstractModel.validity:  # no limits: nothing to evaluate
        return
    w = np.asarray(omegas)
    ok, caution = (np.asarray(a) for a in _validity_flags(model, jnp.asarray(omegas)))
    size = np.linalg.norm(w.reshape(w.shape[0], -1), axis=1)
    order = np.argsort(-size, kind="stable")
    bad = [int(i) for i in order if not ok[i]]
    flagged = [int(i) for i in order if caution[i]]
    candidates = bad[:1] or sorted({int(order[0]), *flagged[:1]}, key=lambda i: -size[i])
    seen = set()
    for i in candidates:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_validity(model, omegas[i], where=f"rotjax.campbell at omegas[{i}] = {w[i]}")
        for c in caught:
            if c.category not in seen:
                seen.add(c.category)
                warnings.warn(c.message, c.category, stacklevel=_user_stacklevel())


def check_n_modes(n_modes) -> None:
    if n_modes is not None and (isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer))
                                or n_modes < 1):
        raise ValueError(f"'n_modes' must be a positive integer (or None: all), got {n_modes!r}")


def campbell(
    model: AbstractModel,
    omegas: ArrayLike,
    *,
    about: AbstractLinearizationTarget | None = None,
    n_modes: int | None = 4,
    kind: str | None = None,
    order: int | None = None,
    guess: ArrayLike | Callable | None = None,
    rotation: str = "prescribed",
    method: str = "auto",
    track: bool = True,
    throw: bool = True,
    **equilibrium_options,
) -> CampbellDiagram:
    """Campbell diagram of ``model`` over ``omegas``.

    **Arguments:**

    - ``model``: a rotjax model; ``omegas``: ``(N,)`` rotation rates (``(N, 3)`` body angular
      velocities for spatial models), rad per unit time.
    - ``about``: what to linearise about at each rate (:class:`rotjax.AboutEquilibrium`, the
      default: along the branch from ``guess``; :class:`rotjax.AboutUndeformed`;
      :class:`rotjax.SeriesInOmega`; :class:`rotjax.AboutPoint`), or the alias ``kind``
      (``'exact'``, ``'undeformed'``, ``'series'`` with ``order``, ``'point'``) with ``guess``
      (``(n,)``, ``(N, n)`` or a function of omega) and the ``equilibrium_options``.
    - ``n_modes``: how many modes to follow (the lowest at ``omegas[0]``; larger values are
      clamped to the number of modes; ``None``: all). Only these are tracked: at each rate they
      are matched against every mode of the next (:func:`rotjax.track_modes` with ``n_modes``).
    - ``rotation``: ``'prescribed'`` or ``'free'``; ``method``: spectrum route
      (:func:`rotjax.spectrum`), planned once for the whole batch.
    - ``track``: follow modes by shape (MAC); ``False`` sorts by frequency at each omega.
    - ``throw``: raise :class:`~rotjax.RotjaxError` if a solve fails at some rate; ``False``
      returns the diagram with the outcome per rate in ``.result``.

    **Returns:** a :class:`CampbellDiagram` (``frequencies``, ``growth_rates``: ``(N, n_modes)``).
    Every argument is checked before anything is compiled.

    **Example:** the planar pendulum's naive (undeformed) linearisation (55) has the frequency
    ``sqrt(1 - 1.5 omega^2)`` below the pitchfork and the growth rate ``sqrt(1.5 omega^2 - 1)``
    above it:

    >>> import jax.numpy as jnp
    >>> import numpy as np
    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> cd = rj.campbell(pendulum, jnp.array([0.0, 0.4, 1.0]), kind="undeformed")
    >>> print(np.round(cd.frequencies[:, 0], 6), np.round(cd.growth_rates[:, 0], 6))
    [1.      0.87178 0.     ] [0.       0.       0.707107]
    >>> cd.labels
    ['stable', 'stable', 'unstable']
    """
    check_model(model)
    check_rotation(rotation)
    check_method(method)
    check_n_modes(n_modes)
    _check_flag("track", track)
    _check_flag("throw", throw)
    target = resolve_target(about, kind=kind, guess=guess, order=order,
                            equilibrium_options=equilibrium_options, default="exact")
    omegas = check_omegas(model, omegas)
    target = target.validate(model, omegas.shape[0])
    lins = target.linearize_batch(model, omegas, rotation, throw)
    m = lins.M.shape[-1]
    n_modes = m if n_modes is None else min(int(n_modes), m)
    sp, codes, result = spectra(lins, method)
    if throw:
        raise_first_failure(result, where="rotjax.campbell", omegas=omegas,
                            hint="check the model at these rates, or pass throw=False")
    lam = np.asarray(sp.eigenvalues)
    N = lam.shape[0]
    modes_all = np.asarray(sp.modes)
    perm = track_modes(modes_all, lam, n_modes=n_modes) if track else np.tile(np.arange(n_modes), (N, 1))
    rows = np.arange(N)[:, None]
    lam_t = lam[rows, perm]
    modes = normalise_columns(np.take_along_axis(modes_all, perm[:, None, :], axis=2))
    return CampbellDiagram(
        omegas=omegas,
        frequencies=to_device(lam_t.imag),
        growth_rates=to_device(lam_t.real),
        eigenvalues=to_device(lam_t),
        modes=to_device(modes),
        on_axis=to_device(np.asarray(sp.on_axis)[rows, perm]),
        stability=to_device(codes),
        q=lins.q,
        mode_index=to_device(perm),
        result=result,
        kind=target.kind,
        order=getattr(target, "order", None),
    )
