"""Outcomes of rotjax's solvers, and the one place where a failed outcome becomes an error.

Every solve-like entry point (:func:`rotjax.equilibrium`, :func:`rotjax.continuation`,
:func:`rotjax.campbell`, :func:`rotjax.simulate`, ...) returns its outcome in a ``.result``
field: a :class:`RESULTS` item, which is data inside ``jax.jit`` and ``jax.vmap`` (an integer
array underneath) and reads as a message (``rj.RESULTS[result]``). With ``throw=True`` (the
default) the entry point passes the outcome to :func:`raise_if_failed` at its boundary, which
raises :class:`RotjaxError` (concrete results) or an equinox runtime error (traced results).
Mistakes in the arguments (wrong shapes, non-finite values, unknown options) are plain
``ValueError`` raised before anything is compiled.

:class:`RESULTS` extends ``diffrax.RESULTS`` (itself an ``optimistix.RESULTS``), so the outcome
of any optimistix or diffrax solve is promoted to it without loss
(``RESULTS.promote(sol.result)``). A new outcome is one new line in this class.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import numpy as np

from . import _deferred


class RotjaxError(RuntimeError):
    """A numerical procedure failed (e.g. "Newton solve did not converge ...")."""


class RESULTS(diffrax.RESULTS):  # pyright: ignore[reportGeneralTypeIssues]
    """The outcomes of rotjax's solvers: those of optimistix and diffrax, and these."""

    successful = ""
    # Newton solves (equilibria, continuation correctors)
    newton_max_steps = "Newton solve did not converge within max_steps"
    newton_nonfinite = "Newton solve went non-finite (NaN or inf in the state or the residual)"
    newton_failed = "Newton solve failed (singular Jacobian or divergence)"
    # models
    outside_model_validity = ("the rotation rate is outside the model's validity limits (model.validity(omega) "
                              "says why, e.g. at or above a string's critical speed)")
    # sweeps
    sweep_nonfinite = "the swept function returned NaN or inf at this point"
    sweep_raised = "the swept function raised an error at this point (the sweep's 'errors' attribute says which)"
    sweep_pending = "not computed yet: the sweep was interrupted before this point (run the same sweep again to finish it)"
    # continuation
    continuation_no_start = "no starting equilibrium: the corrector did not converge from the guess"
    continuation_step_failed = "a branch stopped inside the range: the step fell below min_step"
    continuation_max_points = "a branch stopped inside the range after max_points points"
    continuation_max_branches = "branch points were left unfollowed: max_branches branches were traced"
    continuation_switch_failed = "a branch point was located but the branch crossing it could not be followed"
    # linearisation, spectra, Campbell diagrams
    linearization_nonfinite = "the linearised matrices are not finite (NaN or inf in M, C, G or K)"
    spectrum_nonfinite = "the spectrum is not finite (NaN eigenvalues: a factorisation failed or the matrices are not finite)"
    # simulation
    simulation_diverged = "simulation stopped: the solution diverged (the moment of inertia about the rotation axis grew beyond the DivergenceGuard's bound)"
    simulation_nonfinite = "simulation stopped: the state became non-finite (NaN or inf; with a fixed step size the step may be too large for stability)"
    # design (rj.critical_speed, rj.optimize)
    critical_max_steps = "the critical-speed Newton solve did not converge within max_steps"
    critical_failed = "the critical-speed Newton solve failed: no divergence (singular stiffness) near omega_guess, or the instability there is a flutter"
    critical_nonfinite = "the critical-speed Newton solve went non-finite (NaN or inf)"
    critical_not_equilibrium = "the critical point found is not an equilibrium (not a symmetric branch point; try point='fold')"
    design_max_steps = "the optimisation did not converge within max_steps (see .kkt and .violation)"
    design_infeasible = "the constraints cannot be satisfied: the penalty reached its limit with the violation above tol (infeasible problem?)"
    design_unbounded = "the objective decreased without bound (unbounded problem? add bounds or constraints)"
    design_nonfinite = "the objective, a constraint or a gradient became non-finite (NaN or inf)"
    # accuracy (rj.converge, rj.choose_model)
    converge_max_resolution = "the estimated error did not meet the tolerance by the largest allowed resolution n_max"
    converge_not_asymptotic = "the resolutions are not in the asymptotic range (observed orders of convergence inconsistent, or the differences change sign): no trustworthy error estimate"
    converge_spectral = "the observed order of convergence keeps growing (spectral or faster-than-power convergence): a Richardson (power-law) error estimate does not apply"
    converge_roundoff = "the differences between resolutions stopped decreasing at the round-off floor before the tolerance was met"
    converge_stalled = "the differences between resolutions do not decrease: the quantity does not converge with the resolution"
    converge_nonfinite = "the quantity is not finite (NaN or inf) at some resolution"
    choose_no_candidate = "no candidate model meets the tolerance at every speed"
    # appended (the integer codes of the outcomes above, e.g. in a sweep's store, stay as they were)
    simulation_bad_times = "the save times 'ts' must be finite and strictly increasing (traced ts, checked in the solve)"


def is_successful(result):
    """``True`` where ``result`` is :attr:`RESULTS.successful` (an array under ``vmap``). A
    concrete result is compared in NumPy (no JAX operation is dispatched at a boundary)."""
    value = result._value
    if isinstance(value, jax.core.Tracer):
        return value == RESULTS.successful._value
    return np.asarray(value) == np.asarray(RESULTS.successful._value)


def message(result) -> str:
    """The message of a concrete ``result`` (``"converged"`` for success; for a batch, how many
    failed and the first failure's message; a note for a traced one)."""
    value = result._value
    if isinstance(value, jax.core.Tracer):
        return "the outcome is traced: inspect `result` and `success` outside jit"
    if np.ndim(value) != 0:  # a batch: all good, or how many failed and the first failure's message
        ok = np.asarray(is_successful(result)).reshape(-1)
        if ok.all():
            return "converged"
        first = int(np.argmax(~ok))
        return f"{int(np.sum(~ok))} of {ok.size} failed (first, at flat index {first}: {RESULTS[_item(result, first)]})"
    text = RESULTS[result]
    return text if text else "converged"


class AbstractResult(eqx.Module):
    """What every solve-like result shares: its outcome ``result`` (an :class:`RESULTS` item),
    ``success`` and ``message``.

    A subclass declares the field ``result`` (an :class:`RESULTS` item, batched under ``vmap``)
    where its own field order wants it (this base declares no field, so positional construction
    keeps the subclass's order).
    """

    success_message: ClassVar[str] = "converged"  # what ``message`` says on success

    @property
    def success(self) -> jax.Array:
        """``True`` where the solve succeeded (a boolean array under ``vmap``).

        **Returns:** a boolean array of the batch's shape (``True`` when the result records no
        solve: ``result`` is ``None``).
        """
        return np.True_ if self.result is None else is_successful(self.result)

    @property
    def message(self) -> str:
        """The outcome in words (concrete, unbatched results; a note for traced or batched ones).

        **Returns:** a string.
        """
        if self.result is None:
            return self.success_message
        text = message(self.result)
        return self.success_message if text == "converged" else text


def raise_if_failed(result, *, throw: bool, where: str, token, details: Callable[[], str] | None = None,
                    error: type[RotjaxError] = RotjaxError):
    """The boundary of an entry point: return ``token`` unchanged if ``result`` is successful or
    ``throw`` is false; otherwise raise ``error`` (concrete ``result``) naming ``where`` (the
    entry point, e.g. ``"rotjax.equilibrium"``), the outcome's message and ``details()`` (a
    callable, so the text is only built on failure). For a traced ``result`` (under ``jit``)
    the check is an equinox runtime error attached to ``token`` (any array the caller returns),
    and the returned token must be used in its place; inside a rotjax program that reports
    failures itself (:func:`rotjax._core._deferred.checks_as_nan`) a failure makes the token's
    floating arrays NaN instead (no host callback, so that program can be cached).
    """
    if not throw:
        return token
    if result.is_traced():
        if _deferred.active():
            return _deferred.poison(token, ~is_successful(result))
        return result.error_if(token, ~is_successful(result))
    ok = is_successful(result)
    if ok.ndim == 0:
        if bool(ok):
            return token
        extra = details() if details is not None else ""
        raise error(f"{where}: {message(result)}{(' ' + extra) if extra else ''}")
    if bool(np.all(ok)):
        return token
    bad = int(np.sum(~ok))
    first = np.argmax(~ok.reshape(-1))
    sample = RESULTS[_item(result, int(first))]
    raise error(f"{where}: {bad} of {ok.size} solves failed (first: {sample}); pass throw=False to "
                "get the per-point '.result' instead")


def _item(result, index: int):
    """The ``index``-th outcome of a batched (concrete) ``result``."""
    value = np.asarray(np.asarray(result._value).reshape(-1)[index])  # a 0-d array: a NumPy scalar has no message
    return type(result)(value, result._enumeration)
