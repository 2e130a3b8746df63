r"""Time simulation of any model with diffrax: prescribed or free rotation.

:func:`simulate` integrates the first-order system of the model's Euler--Lagrange equations
(autodiff of its Lagrangian, :mod:`rotjax._simulation._field`) with a diffrax solver and returns
a :class:`Solution`: the saved times, shape coordinates and velocities, the rotation state
(``omega`` and its rate, and for planar models the rotation angle ``theta``), the model's energy
and angular momentum along the run, and the outcome (``.result``, a :class:`rotjax.RESULTS`
item) with the solver's statistics.

Failures are data: the solve never raises inside JAX. With ``throw=True`` (default) a failed
outcome becomes a :class:`SimulationError` at the boundary (concrete results) or an equinox
runtime error (under ``jit``/``vmap``), through :func:`rotjax._core._results.raise_if_failed`.
"""

from __future__ import annotations

from collections.abc import Callable

import diffrax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.typing import ArrayLike

from .._core import _mechanics as mech
from .._core._host import first
from .._core._model import AbstractModel
from .._core._results import RESULTS, RotjaxError, raise_if_failed
from .._core._validate import _concrete, as_state, check_model, check_param, check_rotation
from . import _divergence as div
from ._divergence import DivergenceGuard
from ._field import Field
from ._profiles import as_profile
from ._solution import Solution, assemble
from .._core._compile import filter_jit


class SimulationError(RotjaxError):
    """A time integration did not succeed (raised by :func:`simulate` with ``throw=True``)."""


def default_solver(rtol: float | None = None, atol: float | None = None) -> diffrax.AbstractSolver:
    """The default solver of :func:`simulate`: :class:`diffrax.Kvaerno5` (see :func:`simulate`).

    **Arguments:**

    - `rtol`, `atol`: ``None`` (default): the (chord) Newton iteration takes the tolerances of
      the step-size controller. Given (for a fixed step, ``diffrax.ConstantStepSize``): a full
      Newton iteration with these tolerances, since a fixed step cannot be rejected when the
      chord iteration fails.

    **Returns:** the solver (a :class:`diffrax.Kvaerno5` whose step is one compiled function).
    """
    if rtol is None and atol is None:
        return _Kvaerno5()
    return _Kvaerno5(root_finder=optx.Newton(rtol=rtol, atol=atol, norm=optx.rms_norm), root_find_max_steps=20)


class _Kvaerno5(diffrax.Kvaerno5):
    """:class:`diffrax.Kvaerno5` with its step behind a ``jit`` boundary. diffrax traces a
    solver's step four times for one solve (two shape evaluations of the loop body, the loop
    itself, and once more for the dense output an event needs, here the DivergenceGuard's), and
    every trace linearises the implicit stages' vector field. Behind the boundary the later three
    are cache hits: the spin-up of ``ExactBeam(n=2)`` lowers 35-42 % faster with a bitwise-equal
    solution (docs/performance.md)."""

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        return _kvaerno5_step(self, terms, t0, t1, y0, args, solver_state, made_jump)


@filter_jit
def _kvaerno5_step(solver, terms, t0, t1, y0, args, solver_state, made_jump):
    return diffrax.Kvaerno5.step(solver, terms, t0, t1, y0, args, solver_state, made_jump)


def default_stepsize_controller(rtol: float, atol: float) -> diffrax.AbstractStepSizeController:
    """The default controller: a PI controller (``pcoeff=0.3, icoeff=0.3``), the coefficients
    diffrax suggests for error estimates that do not vary smoothly (mildly stiff problems).

    **Arguments:**

    - `rtol`, `atol`: relative and absolute tolerances.

    **Returns:** a :class:`diffrax.PIDController`.
    """
    return diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.3, icoeff=0.3)


def _default_tolerances(model, dtype):
    own = model.simulation_tolerances
    if jnp.finfo(dtype).bits <= 32:
        return (1e-5, 1e-7) if own is None else (max(own[0], 1e-5), max(own[1], 1e-7))
    return (1e-8, 1e-10) if own is None else own


# --------------------------------------------------------------------------------------------
# Argument checks: ValueErrors naming the parameter, before anything is compiled.


def _check_times(ts, dtype):
    try:
        ts = jnp.asarray(ts, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"'ts' must be an array of save times (or a (t0, t1) span), got {ts!r}") from exc
    if ts.ndim != 1 or ts.shape[0] < 2:
        raise ValueError(
            f"'ts' must be a 1-D array of at least 2 increasing times (ts[0] is the start), got shape {ts.shape}"
        )
    v = _concrete(ts)
    if v is not None:
        if not np.all(np.isfinite(v)):
            raise ValueError(f"'ts' must be finite, got {v}")
        if not np.all(np.diff(v) > 0):
            raise ValueError("'ts' must be strictly increasing")
    return ts


def _rotation_state(model, omega0, dtype):
    if omega0 is None:
        raise ValueError("'omega0' (the initial rotation rate) is required for rotation='free'")
    want = (3,) if model.spatial else ()
    if jnp.shape(omega0) != want:
        kind = "a 3-vector of body angular velocity" if model.spatial else "a scalar rotation rate"
        raise ValueError(
            f"'omega0' for {type(model).__name__} must be {kind} (shape {want}), got shape {jnp.shape(omega0)}"
        )
    return jnp.reshape(as_state("omega0", omega0, model=model, ndim=len(want)).astype(dtype), (-1,))


def _rotation_angle(model, theta0, dtype):
    if model.spatial:
        if theta0 is not None:
            raise ValueError(f"'theta0' applies to planar models only; {type(model).__name__} is spatial")
        return []
    theta0 = 0.0 if theta0 is None else theta0
    if jnp.ndim(theta0) != 0:
        raise ValueError(f"'theta0' must be a scalar, got shape {jnp.shape(theta0)}")
    return [jnp.reshape(as_state("theta0", theta0, model=model, ndim=0).astype(dtype), (1,))]


def _strategies(model, dtype, solver, stepsize_controller, rtol, atol, dt0, max_steps, adjoint, divergence):
    """Check the solver options and fill in the defaults."""
    if solver is not None and not isinstance(solver, diffrax.AbstractSolver):
        raise ValueError(f"'solver' must be a diffrax solver, got {type(solver).__name__}")
    if stepsize_controller is not None and not isinstance(stepsize_controller, diffrax.AbstractStepSizeController):
        raise ValueError(
            f"'stepsize_controller' must be a diffrax step-size controller, got {type(stepsize_controller).__name__}"
        )
    fixed_default = solver is None and isinstance(stepsize_controller, diffrax.ConstantStepSize)
    if stepsize_controller is None or fixed_default:
        d_rtol, d_atol = _default_tolerances(model, dtype)
        rtol = d_rtol if rtol is None else rtol
        atol = d_atol if atol is None else atol
        check_param("rtol", rtol, rule="positive", shape=())
        check_param("atol", atol, rule="positive", shape=())
        # arrays, not Python floats: changing a tolerance then reuses the compiled solve
        rtol, atol = jnp.asarray(rtol, dtype), jnp.asarray(atol, dtype)
    elif rtol is not None or atol is not None:
        raise ValueError(
            "'rtol'/'atol' configure the default controller (or, with ConstantStepSize, the default "
            "solver's Newton iteration); put them in your 'stepsize_controller' or solver instead"
        )
    if stepsize_controller is None:
        stepsize_controller = default_stepsize_controller(rtol, atol)
    if solver is None:
        solver = default_solver(rtol, atol) if fixed_default else default_solver()
    if isinstance(stepsize_controller, diffrax.ConstantStepSize) and dt0 is None:
        raise ValueError("'dt0' is required with a constant step size")
    if dt0 is not None:
        check_param("dt0", dt0, rule="positive", shape=())
        dt0 = jnp.asarray(dt0, dtype)  # traced: another step size reuses the compiled solve
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps < 1:
        raise ValueError(f"'max_steps' must be a positive integer, got {max_steps!r}")
    if adjoint is None:
        adjoint = diffrax.RecursiveCheckpointAdjoint()
    elif not isinstance(adjoint, diffrax.AbstractAdjoint):
        raise ValueError(f"'adjoint' must be a diffrax adjoint, got {type(adjoint).__name__}")
    if divergence is not None and not isinstance(divergence, DivergenceGuard):
        raise ValueError(f"'divergence' must be a rotjax.DivergenceGuard or None, got {type(divergence).__name__}")
    return solver, stepsize_controller, dt0, adjoint


# --------------------------------------------------------------------------------------------


def simulate(
    model: AbstractModel,
    ts: ArrayLike,
    q0: ArrayLike,
    qdot0: ArrayLike,
    *,
    omega: ArrayLike | Callable | None = None,
    rotation: str = "prescribed",
    omega0: ArrayLike | None = None,
    theta0: ArrayLike | None = None,
    solver: diffrax.AbstractSolver | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    dt0: float | None = None,
    max_steps: int = 100_000,
    adjoint: diffrax.AbstractAdjoint | None = None,
    divergence: DivergenceGuard | None = DivergenceGuard(),
    throw: bool = True,
) -> Solution:
    r"""Integrate a model in time.

    **Arguments:**

    - `model`: any rotjax model.
    - `ts`: ``(N,)`` increasing save times, ``ts[0]`` the start (a ``(t0, t1)`` span saves the
      two ends).
    - `q0`, `qdot0`: ``(n,)`` initial shape coordinates and velocities (arrays, lists or tuples
      of real numbers; the dtype is their common type with the model's parameters).
    - `omega`: ``rotation='prescribed'`` only: the rotation rate, a number (3-vector for spatial
      models) or a JAX-traceable function of ``t`` returning one, e.g. :class:`rotjax.SpinUp`;
      its derivative (autodiff) enters the equations.
    - `rotation`: ``'prescribed'`` (default) or ``'free'`` (the rotation is a degree of freedom:
      planar models conserve ``dL/domega``, spatial ones obey Euler--Poincare).
    - `omega0`: ``rotation='free'`` only: the initial rotation rate (scalar for planar models,
      body angular velocity 3-vector for spatial ones).
    - `theta0`: planar models only: the initial rotation angle (default 0).
    - `solver`: a diffrax solver; default :func:`default_solver` (``Kvaerno5``).
    - `stepsize_controller`: a diffrax step-size controller; default
      :func:`default_stepsize_controller` built from ``rtol``/``atol`` (pass tolerances inside
      your own controller instead).
    - `rtol`, `atol`: tolerances of the default controller (and of the implicit solver's Newton
      iteration; with ``diffrax.ConstantStepSize`` and the default solver, of the Newton
      iteration alone); defaults ``1e-8, 1e-10`` in float64, ``1e-5, 1e-7`` in float32, or the
      model's ``simulation_tolerances`` (the beams with axial strain: ``1e-8, 1e-6``).
    - `dt0`: initial step (chosen automatically by adaptive controllers when None; required for
      ``diffrax.ConstantStepSize``).
    - `max_steps`: maximum number of solver steps.
    - `adjoint`: a diffrax adjoint; default ``RecursiveCheckpointAdjoint`` (reverse mode). Pass
      ``diffrax.ForwardMode()`` for ``jax.jacfwd``/``jax.jvp``.
    - `divergence`: a :class:`rotjax.DivergenceGuard` (default) that stops a diverging run
      (the moment of inertia about the axis grew 1e4-fold, or the state is not finite) with the
      outcome ``RESULTS.simulation_diverged``; ``None`` integrates whatever the growth.
    - `throw`: raise :class:`SimulationError` (or, under jit, an equinox runtime error) when the
      outcome is not success; with ``throw=False`` inspect ``Solution.result`` / ``.success``.

    **Returns:** a :class:`Solution`. Everything is jit-, vmap- and grad-compatible (gradients
    with respect to model parameters, initial conditions and the parameters of an ``omega``
    module). A run that stopped early keeps what it computed up to ``Solution.t_end`` (NaN
    after).

    **Default solver and why.** ``diffrax.Kvaerno5``, a 5th-order L-stable ESDIRK method with an
    embedded error estimate, with a PI step-size controller. Discretised beams are stiff: their
    axial, shear and rotary-inertia modes have frequencies 10^2-10^5 times the bending modes that
    carry the motion, so an explicit method's steps are bounded by stability, not accuracy
    (``scripts/bench_spinup.py`` measures Kvaerno5 against Tsit5 on the spin-up and on a non-stiff
    chain). For small non-stiff models an explicit ``diffrax.Tsit5()`` is cheaper per step: pass
    it as ``solver``. Neither method is symplectic: energy and momentum drift at the level of the
    tolerances, which the tests measure. The implicit solver's Jacobian uses the structure of
    the equations (the mass matrix's Cholesky factor and one forward pass through the
    Euler--Lagrange residual per direction; :mod:`rotjax._simulation._field`).

    **Accuracy limit of stiff beams.** The absolute tolerance cannot be tightened without bound on
    beams with axial strain (``ExactBeam``, ``NoShearBeam``, ``EulerBernoulliBeam``): on the
    spin-up of ``ExactBeam(n=2)`` (EA = 2.8e7, GA = 1e7, rhoI = 6e-4) the error estimate of the
    velocities has a floor near 5e-8 (axial and shear modes at 1e3-1e5 rad/s), so any
    ``atol`` below it collapses the step size (max_steps is hit at t ~ 2 s with atol = 1e-8 or
    1e-10, whatever rtol, also with a full Newton iteration or Kvaerno3/4), while ``atol = 1e-6``
    succeeds with rtol down to 1e-10 (2.4e3 steps at rtol 1e-8). Those models therefore default to
    ``rtol, atol = 1e-8, 1e-6`` (their ``simulation_tolerances``). Tolerance proportionality is
    weak there: the tip error against the rtol = atol = 1e-7 solution is 1.9e-4, 2.5e-5, 6.7e-6 m
    at rtol = atol = 1e-3, 1e-4, 1e-5 (``tests/test_simulate.py``, temporal convergence).

    **Example:** a small swing of the pendulum at rest (``omega = 0``, ``Ix = mgl = 1``) is
    ``phi(t) ~ 0.1 cos(t)``; the explicit ``Tsit5`` suits this small non-stiff model:

    >>> import diffrax
    >>> import jax.numpy as jnp
    >>> import rotjax as rj
    >>> pendulum = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    >>> ts = jnp.linspace(0.0, jnp.pi, 3)
    >>> sol = rj.simulate(pendulum, ts, [0.1], [0.0], omega=0.0, solver=diffrax.Tsit5())
    >>> print(jnp.round(sol.q[:, 0], 3) + 0.0, sol.message)
    [ 0.1  0.  -0.1] success
    """
    check_model(model)
    check_rotation(rotation)
    n = model.n_dof
    q0 = as_state("q0", q0, model=model, size=n)
    qdot0 = as_state("qdot0", qdot0, model=model, size=n)
    dtype = jnp.result_type(q0, qdot0)
    q0, qdot0 = q0.astype(dtype), qdot0.astype(dtype)
    ts = _check_times(ts, dtype)
    if rotation == "prescribed":
        if omega0 is not None:
            raise ValueError("'omega0' is for rotation='free'; pass the prescribed rotation as 'omega'")
        omega_fn = as_profile(model, omega, first(ts))
        parts = [q0, qdot0]
    else:
        if omega is not None:
            raise ValueError(
                "'omega' is for rotation='prescribed'; for rotation='free' pass the initial rotation rate as 'omega0'"
            )
        omega_fn = None
        parts = [q0, qdot0, _rotation_state(model, omega0, dtype)]
    y0 = jnp.concatenate(parts + _rotation_angle(model, theta0, dtype))
    solver, stepsize_controller, dt0, adjoint = _strategies(
        model, dtype, solver, stepsize_controller, rtol, atol, dt0, max_steps, adjoint, divergence
    )
    field = Field(omega_fn, n=n, planar=not model.spatial, rotation=rotation)
    sol = _solve(field, model, solver, stepsize_controller, adjoint, divergence, ts, y0, dt0, max_steps)

    def details():
        if bool(sol.result == RESULTS.simulation_diverged):
            return div.details(sol, field, model, divergence)
        return _failure_details(sol, solver, max_steps, _start_note(field, model, ts[0], y0, q0, omega_fn))

    return raise_if_failed(sol.result, throw=throw, where="rotjax.simulate", token=sol, details=details,
                           error=SimulationError)


# diffrax's checks of ts as NaN, not host callbacks, so that the program can enter JAX's
# persistent cache (the times are checked below, and before compiling when concrete)
@filter_jit(checks_as_nan=True)
def _solve(field, model, solver, stepsize_controller, adjoint, guard, ts, y0, dt0, max_steps) -> Solution:
    j_ref = div.reference_inertia(field, model, ts[0], y0)
    event = div.event(guard, field, j_ref)
    raw = _diffeqsolve(field, model, solver, stepsize_controller, adjoint, event, ts, y0, dt0, max_steps)
    (_, t_end), (ys, y_end) = raw.ts, raw.ys
    t_end, y_end = t_end[0], y_end[0]
    ratio = div.inertia_at(field, model, t_end, y_end) / j_ref
    stats = dict(raw.stats, inertia_ratio=ratio)
    result = div.outcome(raw, event is not None)
    # the save times, checked here (concrete ones were checked before compiling; these are traced)
    times_ok = jnp.all(jnp.isfinite(ts)) & jnp.all(ts[1:] > ts[:-1])
    result = RESULTS.where(times_ok, result, RESULTS.simulation_bad_times)
    return assemble(model, field, ts, ys, t_end, y_end, result, stats)


def _diffeqsolve(field, model, solver, stepsize_controller, adjoint, event, ts, y0, dt0, max_steps):
    return diffrax.diffeqsolve(
        diffrax.ODETerm(field),
        solver,
        ts[0],
        ts[-1],
        dt0,
        y0,
        args=model,
        saveat=diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=ts), diffrax.SubSaveAt(t1=True)]),
        stepsize_controller=stepsize_controller,
        adjoint=adjoint,
        event=event,
        max_steps=max_steps,
        throw=False,
    )


@filter_jit
def _field_at(field, model, t, y):
    return field(t, y, model)


def _start_note(field, model, t0, y0, q0, omega_fn) -> str:
    """On failure: whether the equations of motion are finite at the initial state (a solver that
    meets a non-finite field there rejects every step until ``max_steps``)."""
    if np.isfinite(np.asarray(_field_at(field, model, t0, y0))).all():
        return ""
    note = mech.mass_matrix_note(model, q0, omega_fn(t0)) if omega_fn is not None else ""
    return f"The equations of motion are not finite at the initial state (t = {float(t0):.6g}).{note} "


def _failure_details(sol: Solution, solver, max_steps: int, start: str = "") -> str:
    ts = np.asarray(sol.ts)
    steps = int(np.asarray(sol.stats["num_steps"]))
    rejected = int(np.asarray(sol.stats.get("num_rejected_steps", 0)))
    hint = ""
    if steps and rejected > 0.25 * steps and not start:
        hint = (
            f" {rejected} of the steps were rejected: the tolerances may be tighter than the "
            "model's error estimate allows (stiff beams: atol >= 1e-7; see rotjax.simulate)."
        )
    return start + (
        f"(solver {type(solver).__name__.lstrip('_')}, {steps} steps, max_steps={max_steps}; reached t = "
        f"{float(np.asarray(sol.t_end)):.6g} of [{ts[0]:.6g}, {ts[-1]:.6g}]).{hint} Pass throw=False to get "
        "the partial solution and its status."
    )
