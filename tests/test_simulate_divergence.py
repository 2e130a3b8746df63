"""rj.simulate of diverging models: the DivergenceGuard stops them, says what happened and when,
and keeps the solution computed until then.

References: the closed-form solution of a mass on a spring turning faster than its critical
speed (x'' = lambda^2 x + k r / alpha, written here by hand) and its moment of inertia
I + alpha x^2; the same solve without the guard (the guard must not change a single step before
it stops the run).
"""

from __future__ import annotations

import math
import time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax import AbstractModel

M = rj.models
SPIN = dict(length=10.0, EI=1.4e4, rhoA=1.2, EA=2.8e7, rhoI=6.0e-4)
OMEGA1_0 = 1.8751**2 * math.sqrt(SPIN["EI"] / SPIN["rhoA"]) / SPIN["length"] ** 2  # 3.80 rad/s


def crossing_time(target, os_=6.0, ts_=15.0):
    """Time at which the spin-up profile passes ``target`` (bisection on the increasing ramp)."""
    lo, hi = 0.0, ts_
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if os_ / ts_ * (mid - ts_ / (2 * math.pi) * math.sin(2 * math.pi * mid / ts_)) < target:
            lo = mid
        else:
            hi = mid
    return lo


T_CROSS = crossing_time(OMEGA1_0)  # 8.51 s


@pytest.mark.slow  # 27 s of compiling on a cold cache (CI runs the slow checks)
def test_issue_spinup_of_euler_bernoulli_beam_stops_with_a_message():
    """The issue's call: EulerBernoulliBeam(n=4), every default, ts = linspace(0, 20, 2001). It
    used to run for more than 15 minutes (the solver followed the exponential growth until its
    step size collapsed); now it stops shortly after omega(t) passes the first bending frequency of
    the non-rotating beam, with a message saying when, which quantity grew and at what speed, and
    the throw=False solution holds the run up to that time (NaN after). The wall time is printed
    (measured: docs/spinup-benchmark.md), not asserted."""
    beam = M.EulerBernoulliBeam(n=4, **SPIN)
    ts = jnp.linspace(0, 20, 2001)
    q0 = beam.undeformed()
    start = time.perf_counter()
    with pytest.raises(rj.SimulationError) as info:
        rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=rj.SpinUp(6.0, 15.0))
    print(f"\nissue call (compile + run) ended after {time.perf_counter() - start:.1f} s")
    text = str(info.value)
    for part in ("rotjax.simulate", "diverged", "at t = ", "moment of inertia", "omega = ", "unstable at this speed",
                 "throw=False"):
        assert part in text, (part, text)
    sol = rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=rj.SpinUp(6.0, 15.0), throw=False)
    assert sol.result == rj.RESULTS.simulation_diverged and not bool(sol.success)
    t_end = float(sol.t_end)
    assert T_CROSS < t_end < T_CROSS + 3.5
    assert f"at t = {t_end:.6g}" in text
    done = np.asarray(sol.ts) <= t_end
    assert np.all(np.isfinite(np.asarray(sol.q)[done])) and np.all(np.isnan(np.asarray(sol.q)[~done]))
    assert np.all(np.isnan(np.asarray(sol.energy)[~done])) and np.all(np.isnan(np.asarray(sol.omega)[~done]))
    tip = np.asarray(jax.vmap(beam.tip)(sol.q[done]))
    assert np.max(np.abs(tip[:, 1])) > 10.0  # beyond the beam length: unbounded, not a false alarm
    assert float(sol.stats["inertia_ratio"]) >= 1e4


def _eb_run(**kw):
    beam = M.EulerBernoulliBeam(n=1, **SPIN)
    q0 = beam.undeformed()
    ts = jnp.linspace(0.0, 14.0, 29)
    return rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=rj.SpinUp(6.0, 15.0), rtol=1e-6, atol=1e-6,
                       throw=False, **kw)


@pytest.mark.slow  # 25-45 s of compiling (CI runs the slow checks)
def test_guard_changes_no_step_before_it_stops():
    """The solution kept by the guard is the solution: the same solve without the guard, limited
    to the number of steps the guarded run took, reaches the same time with the same states."""
    guarded = _eb_run()
    assert guarded.result == rj.RESULTS.simulation_diverged
    steps = int(guarded.stats["num_steps"])
    free = _eb_run(divergence=None, max_steps=steps)
    assert free.result == rj.RESULTS.max_steps_reached
    assert abs(float(free.t_end) - float(guarded.t_end)) <= 1e-12 * float(guarded.t_end)
    done = np.asarray(guarded.ts) <= float(guarded.t_end)
    a, b = np.asarray(guarded.q)[done], np.asarray(free.q)[done]
    assert done.sum() >= 20 and np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))
    assert np.array_equal(np.isnan(np.asarray(guarded.q)), np.isnan(np.asarray(free.q)))


def test_stop_time_of_a_mass_beyond_its_critical_speed_matches_the_closed_form():
    """Radial spring disc at constant omega above sqrt(k/alpha), undamped: x'' = l^2 x + k r/alpha
    with l^2 = omega^2 - k/alpha, so x(t) = x_p + (x0 - x_p) cosh(l t) + (v0/l) sinh(l t),
    x_p = -k r/(alpha l^2). The guard stops the run in the step where I + alpha x^2 first exceeds
    1e4 times J_ref = I + alpha max(x0, r)^2; before that the solution is the closed form."""
    I, m, m1, k, r = 1.0, 2.0, 1.0, 3.0, 0.7
    alpha = m * m1 / (m + m1)
    w = 1.5 * math.sqrt(k / alpha)
    lam = math.sqrt(w**2 - k / alpha)
    x0, v0 = 1.0, 0.1
    xp = -k * r / (alpha * lam**2)
    x_exact = lambda t: xp + (x0 - xp) * np.cosh(lam * t) + v0 / lam * np.sinh(lam * t)
    j_ref = I + alpha * max(x0, r) ** 2
    grid = np.linspace(0.0, 10.0, 200_001)
    t_star = grid[np.argmax(I + alpha * x_exact(grid) ** 2 > 1e4 * j_ref)]
    disc = M.RadialSpringDisc(I=I, m=m, m1=m1, k=k, r=r)
    ts = jnp.linspace(0.0, 10.0, 201)
    sol = rj.simulate(disc, ts, jnp.array([x0]), jnp.array([v0]), omega=w, solver=diffrax.Tsit5(), rtol=1e-10,
                      atol=1e-12, throw=False)
    assert sol.result == rj.RESULTS.simulation_diverged
    t_end = float(sol.t_end)
    steps = int(sol.stats["num_accepted_steps"])
    assert t_star <= t_end < t_star + 5 * t_star / steps  # within a few (average) steps of the crossing
    ratio = float(sol.stats["inertia_ratio"])
    assert 1e4 <= ratio < 1e4 * math.exp(2 * lam * 5 * t_star / steps)
    done = np.asarray(ts) <= t_end
    x = np.asarray(sol.q[:, 0])
    assert np.max(np.abs(x[done] - x_exact(np.asarray(ts)[done])) / np.abs(x_exact(np.asarray(ts)[done]))) < 1e-7
    assert np.all(np.isnan(x[~done]))
    with pytest.raises(rj.SimulationError, match=r"diverged.*at t = .*moment of inertia.*1\.\d+e\+04 times"):
        rj.simulate(disc, ts, jnp.array([x0]), jnp.array([v0]), omega=w, solver=diffrax.Tsit5(), rtol=1e-10,
                    atol=1e-12)
    # a larger bound lets it run longer; None lets it run to the end (the growth is finite here)
    later = rj.simulate(disc, ts, jnp.array([x0]), jnp.array([v0]), omega=w, solver=diffrax.Tsit5(), rtol=1e-10,
                        atol=1e-12, throw=False, divergence=rj.DivergenceGuard(inertia_ratio=1e8))
    assert float(later.t_end) > t_end + 1.0
    off = rj.simulate(disc, ts, jnp.array([x0]), jnp.array([v0]), omega=w, solver=diffrax.Tsit5(), rtol=1e-10,
                      atol=1e-12, divergence=None)
    assert bool(off.success) and float(off.t_end) == 10.0 and float(jnp.max(off.q)) > 1e6


def test_spatial_model_guarded_by_the_trace_of_the_locked_inertia():
    """Example 2.1's body with a soft spring, prescribed spin about e3 faster than sqrt(k/m): the
    mass flies out along the body axis and the guard stops it (trace of the 3x3 locked inertia)."""
    body = M.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0)
    ts = jnp.linspace(0.0, 40.0, 41)
    sol = rj.simulate(body, ts, jnp.array([1.0]), jnp.array([0.0]), omega=jnp.array([0.0, 0.0, 2.0]),
                      solver=diffrax.Tsit5(), throw=False)
    assert sol.result == rj.RESULTS.simulation_diverged
    assert 0.0 < float(sol.t_end) < 40.0 and float(sol.stats["inertia_ratio"]) >= 1e4
    # bounded below the critical speed: no stop
    ok = rj.simulate(body, ts, jnp.array([1.0]), jnp.array([0.0]), omega=jnp.array([0.0, 0.0, 0.5]),
                     solver=diffrax.Tsit5())
    assert bool(ok.success) and float(ok.stats["inertia_ratio"]) < 10.0


class _Cliff(AbstractModel):
    """A particle pulled towards q = 1, where its potential a sqrt(1 - q) stops being real: the force
    is finite at every state it can reach with finite steps until one step jumps past q = 1."""

    a: jax.Array = eqx.field(converter=jnp.asarray)

    def lagrangian(self, q, qdot, omega):
        return 0.5 * qdot @ qdot + 0.5 * omega**2 - self.a * jnp.sqrt(1.0 - q[0])

    def undeformed(self):
        return jnp.zeros(1)


def test_non_finite_state_stops_a_fixed_step_run_at_once():
    """Explicit Euler with a fixed step jumps past the singularity: the state becomes NaN and the
    guard stops the run there (not 20000 steps later), outcome simulation_nonfinite."""
    kw = dict(omega=1.0, solver=diffrax.Euler(), stepsize_controller=diffrax.ConstantStepSize(), dt0=0.05,
              max_steps=20_000)
    ts = jnp.linspace(0.0, 1000.0, 3)
    sol = rj.simulate(_Cliff(1.0), ts, jnp.array([0.0]), jnp.array([0.0]), throw=False, **kw)
    assert sol.result == rj.RESULTS.simulation_nonfinite and not bool(sol.finite)
    assert int(sol.stats["num_steps"]) < 100 and float(sol.t_end) < 5.0
    with pytest.raises(rj.SimulationError, match="non-finite"):
        rj.simulate(_Cliff(1.0), ts, jnp.array([0.0]), jnp.array([0.0]), **kw)
    off = rj.simulate(_Cliff(1.0), ts, jnp.array([0.0]), jnp.array([0.0]), throw=False, divergence=None, **kw)
    assert off.result == rj.RESULTS.simulation_nonfinite and int(off.stats["num_steps"]) == 20_000


def test_guard_under_jit_and_vmap():
    """Batched over the rotation rate: each run stops on its own; the outcomes are data."""
    disc = M.RadialSpringDisc(I=1.0, m=2.0, m1=1.0, k=3.0, r=0.7)
    ts = jnp.linspace(0.0, 10.0, 21)
    run = lambda w: rj.simulate(disc, ts, jnp.array([1.0]), jnp.array([0.1]), omega=w, solver=diffrax.Tsit5(),
                                throw=False)
    sols = jax.jit(jax.vmap(run))(jnp.array([1.0, 3.0]))  # critical speed sqrt(k/alpha) = 2.12
    assert bool(sols.success[0]) and not bool(sols.success[1])
    assert bool((sols.result == rj.RESULTS.simulation_diverged)[1])
    assert float(sols.t_end[0]) == 10.0 and float(sols.t_end[1]) < 10.0
    with pytest.raises(Exception, match="diverged"):
        jax.block_until_ready(jax.jit(lambda w: rj.simulate(disc, ts, jnp.array([1.0]), jnp.array([0.1]), omega=w,
                                                            solver=diffrax.Tsit5()).q)(3.0))
