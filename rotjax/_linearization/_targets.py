r"""What to linearise about: small strategy objects taken by :func:`rotjax.linearize`,
:func:`rotjax.campbell` and :func:`rotjax.compare_linearizations` (keyword ``about=``).

* :class:`AboutPoint` ``(q)``: the rest point ``(q, qdot = 0)`` at each ``omega``, equilibrium or
  not;
* :class:`AboutEquilibrium` ``(guess, ...)``: the relative equilibrium at each ``omega``
  (:func:`rotjax.equilibrium`): the geometrically exact linearisation. Over many rates it is
  continued along the branch (each solve warm-started from the previous equilibrium with the
  tangent predictor :math:`dq/d\omega = -K^{-1}\partial_\omega R`), or solved from one guess per
  rate;
* :class:`AboutUndeformed` ``()``: ``model.undeformed()`` at the same ``omega`` (the naive
  linearisation that misses centrifugal stiffening, Section 5 of the paper);
* :class:`SeriesInOmega` ``(order, taylor)``: the exact linearisation's operators along the
  branch through the undeformed shape at ``omega = 0``, expanded in powers of ``omega`` and
  truncated at ``order`` (equation (36), any order: :mod:`rotjax._linearization._series`); over
  many rates the coefficients are computed once.

Each knows how to linearise at one ``omega`` (:meth:`~AbstractLinearizationTarget.linearize`) and
at an array of them (:meth:`~AbstractLinearizationTarget.linearize_batch`). The strings
``kind='point' | 'exact' | 'undeformed' | 'series'`` are aliases, resolved only by
:func:`resolve_target`. A new target is one new class here.
"""

from __future__ import annotations

from typing import Any, ClassVar, final

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core._mechanics import equilibrium_residual
from .._core._model import AbstractModel
from .._core._results import RESULTS, raise_if_failed
from .._core._validate import as_state
from ._operators import Linearization, about, about_jit, operators, undeformed_state
from ._polynomial import quadratic_about, rates_on_a_ray
from ._series import LinearizationSeries, check_series_args, series_at, series_coefficients
from .._core._compile import filter_jit

KINDS = ("point", "exact", "undeformed", "series")
EQUILIBRIUM_OPTIONS = ("rtol", "atol", "max_steps", "solver")


class AbstractLinearizationTarget(eqx.Module):
    """What to linearise about: the base of :class:`rotjax.AboutPoint`,
    :class:`rotjax.AboutEquilibrium`, :class:`rotjax.AboutUndeformed` and
    :class:`rotjax.SeriesInOmega` (see :mod:`rotjax._linearization._targets`). Subclasses are
    final; a new target implements :meth:`linearize` and :meth:`linearize_batch` (and
    :meth:`validate` if it holds arrays).
    """

    kind: ClassVar[str] = ""

    @property
    def name(self) -> str:
        """Key of this target in :class:`rotjax.Comparison` (``'exact'``, ``'series_2'``, ...)."""
        return self.kind

    def validate(self, model: AbstractModel, n_omegas: int | None = None) -> "AbstractLinearizationTarget":
        """This target with its arrays checked and converted for ``model``.

        **Arguments:**

        - ``model``: the rotjax model it will linearise.
        - ``n_omegas``: the number of rates of a batch, ``None`` for one rate.

        **Returns:** the checked target (of the same class). Raises ``ValueError`` (naming the
        argument) for a wrong shape or value.
        """
        return self

    def linearize(self, model: AbstractModel, omega: ArrayLike, rotation: str, throw: bool) -> Linearization:
        """The linearisation at one rate (called by :func:`rotjax.linearize` after
        :meth:`validate`).

        **Arguments:**

        - ``model``: a rotjax model.
        - ``omega``: the rotation rate (scalar; ``(3,)`` for spatial models).
        - ``rotation``: ``'prescribed'`` or ``'free'``.
        - ``throw``: raise at the boundary if a solve fails (see :func:`rotjax.linearize`).

        **Returns:** a :class:`~rotjax.Linearization`, matrices ``(m, m)``.
        """
        raise NotImplementedError

    def linearize_batch(self, model: AbstractModel, omegas: ArrayLike, rotation: str, throw: bool) -> Linearization:
        """Linearisations at every rate of ``omegas`` (called by :func:`rotjax.campbell`).

        **Arguments:**

        - ``model``: a rotjax model.
        - ``omegas``: ``(N,)`` rates (``(N, 3)`` for spatial models).
        - ``rotation``: ``'prescribed'`` or ``'free'``.
        - ``throw``: raise if a solve fails at some rate.

        **Returns:** a :class:`~rotjax.Linearization` whose arrays have a leading axis ``N``
        (matrices ``(N, m, m)``).
        """
        raise NotImplementedError


_CHUNK = 8  # rates per vectorised step of a batched linearisation


@filter_jit
def _batch_about(model, qs, omegas, rotation, kind):
    # lax.map over chunks of a few rates rather than one vmap over all: the Hessian's
    # intermediates of a whole batch do not stay in cache (40 % slower for PlanarChain(64))
    return jax.lax.map(lambda a: about(model, a[0], a[1], rotation, kind), (qs, omegas), batch_size=_CHUNK)


@final
class AboutPoint(AbstractLinearizationTarget):
    """Linearise about a given rest point ``(q, qdot = 0)``.

    **Arguments:**

    - ``q``: ``(n,)`` the point, or ``(N, n)`` (one point per rate) in a Campbell diagram.
    """

    q: Any
    kind: ClassVar[str] = "point"

    def validate(self, model: AbstractModel, n_omegas: int | None = None) -> "AbstractLinearizationTarget":
        q = as_state("q", self.q, model=model, size=model.n_dof, ndim=None)
        if q.ndim != 1 and not (n_omegas is not None and q.shape == (n_omegas, model.n_dof)):
            want = f"({model.n_dof},)" + ("" if n_omegas is None else f" or ({n_omegas}, {model.n_dof})")
            raise ValueError(f"'q' must have shape {want}, got {q.shape}")
        return AboutPoint(q)

    def linearize(self, model: AbstractModel, omega: ArrayLike, rotation: str, throw: bool) -> Linearization:
        return about_jit(model, self.q, jnp.asarray(omega, self.q.dtype), rotation, "point")

    def linearize_batch(self, model: AbstractModel, omegas: ArrayLike, rotation: str, throw: bool) -> Linearization:
        if self.q.ndim == 1:
            lins = quadratic_about(model, self.q, omegas, rotation, "point")
            if lins is not None:
                return lins
        qs = jnp.broadcast_to(self.q, (omegas.shape[0], model.n_dof))
        return _batch_about(model, qs, omegas, rotation, "point")


@final
class AboutUndeformed(AbstractLinearizationTarget):
    """Linearise about ``model.undeformed()`` at every rate: the naive linearisation (no
    centrifugal deformation of the shape). It takes no arguments."""

    kind: ClassVar[str] = "undeformed"

    def linearize(self, model: AbstractModel, omega: ArrayLike, rotation: str, throw: bool) -> Linearization:
        q0 = undeformed_state(model)
        return about_jit(model, q0, jnp.asarray(omega, q0.dtype), rotation, "undeformed")

    def linearize_batch(self, model: AbstractModel, omegas: ArrayLike, rotation: str, throw: bool) -> Linearization:
        q0 = undeformed_state(model)
        lins = quadratic_about(model, q0, omegas, rotation, "undeformed")
        if lins is not None:
            return lins
        return _batch_about(model, jnp.broadcast_to(q0, (omegas.shape[0], model.n_dof)), omegas, rotation,
                            "undeformed")


# ---------------------------------------------------------------------------------------------
# About the equilibrium (the exact linearisation)


def _equilibrium(model, omega, guess, opts):
    from .._equilibria._equilibrium import equilibrium  # the room below: imported where used

    return equilibrium(model, omega=omega, guess=guess, throw=False, **opts)


@filter_jit
def _exact_one(model, omega, guess, opts, rotation):
    eq = _equilibrium(model, omega, guess, opts)
    return about(model, eq.q, eq.omega, rotation, "exact", result=eq.result), eq.residual


@filter_jit
def _exact_continued(model, omegas, guess, opts, rotation):
    """Equilibria along the branch in one scan: Newton from the tangent predictor, then the
    operators at the solution, whose stiffness is also the next predictor's."""
    n = model.n_dof

    def step(carry, w):
        q_prev, w_prev, K_prev, first = carry
        dres = jax.jvp(lambda w_: equilibrium_residual(model, q_prev, w_), (w_prev,), (w - w_prev,))[1]
        t = -jnp.linalg.solve(K_prev, dres)
        ok = ~first & jnp.all(jnp.isfinite(t))
        eq = _equilibrium(model, w, q_prev + jnp.where(ok, t, jnp.zeros_like(t)), opts)
        lin = about(model, eq.q, eq.omega, rotation, "exact", result=eq.result)
        return (eq.q, w, lin.K[:n, :n], jnp.array(False)), (lin, eq.residual)

    init = (guess, omegas[0], jnp.eye(n, dtype=guess.dtype), jnp.array(True))
    return jax.lax.scan(step, init, omegas)[1]


@filter_jit
def _exact_each(model, omegas, guesses, opts, rotation):
    def one(w, g):
        eq = _equilibrium(model, w, g, opts)
        return about(model, eq.q, eq.omega, rotation, "exact", result=eq.result), eq.residual

    return jax.lax.map(lambda a: one(*a), (omegas, guesses), batch_size=_CHUNK)


@final
class AboutEquilibrium(AbstractLinearizationTarget):
    """The relative equilibrium at each rate (:func:`rotjax.equilibrium`): the geometrically exact
    linearisation.

    **Arguments:**

    - ``guess``: the first Newton guess, ``(n,)`` (default ``model.undeformed()``; over many
      rates the branch is continued from it), ``(N, n)`` one per rate, or a function of
      ``omega`` returning one (then each rate is solved separately).
    - ``rtol``, ``atol``, ``max_steps``, ``solver``: as for :func:`rotjax.equilibrium`.
    """

    guess: Any = None
    rtol: float | None = None
    atol: float | None = None
    max_steps: int = 64
    solver: Any = None
    kind: ClassVar[str] = "exact"

    def _options(self) -> dict:
        # tolerances as arrays: another value reuses the compiled program (a Python float is static)
        tol = {k: None if v is None else jnp.asarray(v, float) for k, v in (("rtol", self.rtol), ("atol", self.atol))}
        opts = {"max_steps": self.max_steps, **tol}
        if self.solver is not None:
            opts["solver"] = self.solver
        return opts

    def validate(self, model: AbstractModel, n_omegas: int | None = None) -> "AbstractLinearizationTarget":
        for name in ("rtol", "atol"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"{name!r} must be a positive number (or None: the default), got {v!r}")
        if self.solver is not None and (self.rtol is not None or self.atol is not None):
            raise ValueError("'rtol'/'atol' configure the default Newton solver; with 'solver' given, put "
                             "the tolerances in it (e.g. optimistix.Newton(rtol=..., atol=...))")
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, (int, np.integer)) or self.max_steps < 1:
            raise ValueError(f"'max_steps' must be a positive integer, got {self.max_steps!r}")
        guess = self.guess
        if guess is None or callable(guess):
            return self
        guess = as_state("guess", guess, model=model, size=model.n_dof, ndim=None)
        if guess.ndim != 1 and not (n_omegas is not None and guess.shape == (n_omegas, model.n_dof)):
            want = f"({model.n_dof},)" + ("" if n_omegas is None else f" or ({n_omegas}, {model.n_dof})")
            raise ValueError(f"'guess' must have shape {want}, got {guess.shape}")
        return AboutEquilibrium(guess, self.rtol, self.atol, self.max_steps, self.solver)

    def _guess(self, model, omegas=None):
        q0 = undeformed_state(model)
        if self.guess is None:
            return q0
        if callable(self.guess):
            ws = np.asarray(omegas) if omegas is not None else None
            if ws is None:
                raise ValueError("a function 'guess' is for Campbell diagrams; pass an array to linearize")
            return jnp.stack([as_state("guess", self.guess(w), model=model, size=model.n_dof) for w in ws])
        return self.guess

    def linearize(self, model: AbstractModel, omega: ArrayLike, rotation: str, throw: bool) -> Linearization:
        guess = self._guess(model)
        lin, resid = _exact_one(model, jnp.asarray(omega, guess.dtype), guess, self._options(), rotation)
        return _boundary(lin, resid, throw, "rotjax.linearize", None)

    def linearize_batch(self, model: AbstractModel, omegas: ArrayLike, rotation: str, throw: bool) -> Linearization:
        guess = self._guess(model, omegas)
        if guess.ndim == 1:
            lins, resid = _exact_continued(model, omegas, guess, self._options(), rotation)
        else:
            lins, resid = _exact_each(model, omegas, guess, self._options(), rotation)
        return _boundary(lins, resid, throw, "rotjax.campbell", omegas)


def _boundary(lin, resid, throw, where, omegas):
    """Raise (``throw``) if an equilibrium solve failed: which rate, which residual, what to try."""
    result = lin.result
    if not throw or result.is_traced():
        tok = raise_if_failed(result, throw=throw, where=where, token=lin.K)
        return lin if tok is lin.K else eqx.tree_at(lambda l: l.K, lin, tok)
    ok = np.asarray(result._value) == RESULTS.successful._value
    if np.all(ok):
        return lin
    bad = np.flatnonzero(~np.ravel(ok))
    first = jax.tree_util.tree_map(lambda a: jnp.ravel(a)[bad[0]] if jnp.ndim(a) else a, result)
    at = "" if omegas is None else f"at {bad.size} of {ok.size} rates (first at omega = {np.asarray(omegas)[bad[0]]}), "
    r = float(np.ravel(np.asarray(resid))[bad[0]])
    hint = ("try a finer omega grid, a better 'guess' (one per omega), or throw=False" if omegas is not None
            else "try a better 'guess', a larger 'max_steps', or throw=False")
    raise_if_failed(first, throw=True, where=where, token=lin.K,
                    details=lambda: f"{at}residual {r:.3e}; {hint}")
    return lin  # pragma: no cover - raise_if_failed raised


# ---------------------------------------------------------------------------------------------
# Series in omega


@filter_jit
def _evaluate_batch(ser, s, order):
    return jax.vmap(lambda x: ser.evaluate(x, order))(s)


@filter_jit
def _series_each(model, omegas, order, rotation, taylor):
    return jax.vmap(lambda w: series_at(model, w, order, rotation, taylor))(omegas)


@final
class SeriesInOmega(AbstractLinearizationTarget):
    """The exact linearisation's operators expanded in powers of ``omega`` along the branch
    through the undeformed shape, truncated (see :func:`rotjax.series_coefficients`).

    **Arguments:**

    - ``order``: the truncation order (a non-negative integer, default 2).
    - ``taylor``: ``'auto'``, ``'jet'`` or ``'jvp'`` (how the coefficients are computed).
    """

    order: int = 2
    taylor: str = "auto"
    kind: ClassVar[str] = "series"

    @property
    def name(self) -> str:
        """Key of this target in :class:`rotjax.Comparison`: ``'series_<order>'``."""
        return f"series_{self.order}"

    def validate(self, model: AbstractModel, n_omegas: int | None = None) -> "AbstractLinearizationTarget":
        check_series_args(self.order, self.taylor)
        return SeriesInOmega(int(self.order), self.taylor)

    def linearize(self, model: AbstractModel, omega: ArrayLike, rotation: str, throw: bool) -> Linearization:
        return series_at(model, omega, self.order, rotation, self.taylor)

    def coefficients(self, model: AbstractModel, omegas: ArrayLike, rotation: str,
                     order: int | None = None) -> tuple[LinearizationSeries, jax.Array] | None:
        """The series coefficients computed once for a batch of rates.

        **Arguments:**

        - ``model``: a rotjax model.
        - ``omegas``: ``(N,)`` rates (``(N, 3)`` for spatial models).
        - ``rotation``: ``'prescribed'`` or ``'free'``.
        - ``order``: the highest power kept (default this target's).

        **Returns:** ``(series, s)``: a :class:`~rotjax.LinearizationSeries` and the abscissae
        ``s`` ``(N,)`` of ``omegas`` on it; ``None`` for spatial rates not on one ray.
        """
        order = self.order if order is None else order
        if not model.spatial:
            ser = series_coefficients(model, order=order, rotation=rotation, taylor=self.taylor)
            return ser, omegas
        ray = rates_on_a_ray(omegas)
        if ray is None:
            return None
        d, s = ray
        ser = series_coefficients(model, order=order, direction=jnp.asarray(d, omegas.dtype),
                                  rotation=rotation, taylor=self.taylor)
        return ser, jnp.asarray(s, omegas.dtype)

    def linearize_batch(self, model: AbstractModel, omegas: ArrayLike, rotation: str, throw: bool,
                        coefficients: tuple | None = None) -> Linearization:
        """Linearisations at every rate of ``omegas`` (called by :func:`rotjax.campbell` and
        :func:`rotjax.compare_linearizations`).

        **Arguments:**

        - ``model``: a rotjax model.
        - ``omegas``: ``(N,)`` rates (``(N, 3)`` for spatial models).
        - ``rotation``: ``'prescribed'`` or ``'free'``.
        - ``throw``: raise if a solve fails at some rate.
        - ``coefficients``: ``(series, s)`` from :meth:`coefficients`, when computed once for
          several orders (default: computed here).

        **Returns:** a :class:`~rotjax.Linearization` with matrices ``(N, m, m)``.
        """
        got = coefficients if coefficients is not None else self.coefficients(model, omegas, rotation)
        if got is None:
            return _series_each(model, omegas, self.order, rotation, self.taylor)
        ser, s = got
        return _evaluate_batch(ser, s, self.order)


# ---------------------------------------------------------------------------------------------
# The strings, resolved once


def resolve_target(about=None, *, kind: str | None = None, q=None, guess=None, order: int | None = None,
                   taylor: str | None = None, equilibrium_options: dict | None = None,
                   default: str | None = None) -> AbstractLinearizationTarget:
    """The target for ``about=`` or its string alias ``kind=`` (with ``q`` for ``'point'``,
    ``guess`` and ``equilibrium_options`` for ``'exact'``, ``order`` and ``taylor`` for
    ``'series'``; ``order``/``taylor`` are checked but unused by other kinds). ``default``: the
    kind when neither is given (``None``: required). Raises ``ValueError``."""
    opts = dict(equilibrium_options or {})
    unknown = sorted(set(opts) - set(EQUILIBRIUM_OPTIONS))
    if unknown:
        raise ValueError(f"unknown option(s) {', '.join(map(repr, unknown))}; the equilibrium "
                         f"options are {EQUILIBRIUM_OPTIONS}")
    if order is not None or taylor is not None:
        check_series_args(2 if order is None else order, "auto" if taylor is None else taylor)
    if about is not None:
        if not isinstance(about, AbstractLinearizationTarget):
            raise ValueError("'about' must be a linearisation target (rj.AboutPoint, rj.AboutEquilibrium, "
                             f"rj.AboutUndeformed, rj.SeriesInOmega), got {type(about).__name__}")
        given = [n for n, v in (("kind", kind), ("q", q), ("guess", guess), ("order", order),
                                ("taylor", taylor)) if v is not None] + sorted(opts)
        if given:
            raise ValueError(f"pass {', '.join(map(repr, given))} inside the target (e.g. "
                             f"rj.{type(about).__name__}(...)), not beside it")
        return about
    if kind is None:
        kind = "point" if q is not None else default
        if kind is None:
            raise ValueError("pass 'q' (linearise about a point), or 'about' / 'kind' "
                             "('exact', 'undeformed', 'series')")
    if kind not in KINDS:
        raise ValueError(f"'kind' must be one of {KINDS}, got {kind!r}")
    if kind != "point" and q is not None:
        raise ValueError(f"'q' is only for kind='point'; for kind={kind!r} pass 'guess' (exact) or nothing")
    if kind != "exact" and guess is not None:
        raise ValueError(f"'guess' is only for kind='exact', not kind={kind!r}")
    if kind != "exact" and opts:
        raise ValueError(f"{', '.join(map(repr, sorted(opts)))}: equilibrium options are only for kind='exact'")
    if kind == "point":
        if q is None:
            raise ValueError("kind='point' needs 'q'")
        return AboutPoint(q)
    if kind == "exact":
        return AboutEquilibrium(guess, **opts)
    if kind == "undeformed":
        return AboutUndeformed()
    return SeriesInOmega(2 if order is None else order, "auto" if taylor is None else taylor)


__all__ = ["AboutEquilibrium", "AboutPoint", "AboutUndeformed", "AbstractLinearizationTarget",
           "KINDS", "LinearizationSeries", "SeriesInOmega", "operators", "resolve_target"]
