"""Time simulation (rj.simulate) against independent references.

References: the paper's equations written by hand here (with the typos of docs/paper-notes.md
corrected) and integrated by diffrax with a different solver at tighter tolerances; closed forms
(rotation angle of the spin-up profile, precession rate of Example 2.1 with I2 = I3); conservation
laws; the dissipation identity integrated by Simpson's rule; central finite differences.

Compile time dominates: every test of one model shares one compiled solve (same model structure,
solver, number of save times; parameters, tolerances and time spans are traced values).
"""

from __future__ import annotations

import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax import AbstractModel

models = rj.models


# --------------------------------------------------------------------------------------------
# Independent references, written by hand.


def example_2_1_rhs(p):
    """Example 2.1, equations (10) with the corrections of docs/paper-notes.md (m kept)."""
    I1, I2, I3, k, x0, c, m = p

    def f(t, y, args):
        x, xd, w1, w2, w3 = y
        i2, i3 = I2 + m * x**2, I3 + m * x**2
        # d/dt (I(x) w) = I(x) w x w, with dI/dt = diag(0, 2 m x xd, 2 m x xd)
        w1d = (i2 - i3) * w2 * w3 / I1
        w2d = ((i3 - I1) * w3 * w1 - 2 * m * x * xd * w2) / i2
        w3d = ((I1 - i2) * w1 * w2 - 2 * m * x * xd * w3) / i3
        xdd = (m * x * (w2**2 + w3**2) - k * (x - x0) - c * xd) / m
        return jnp.stack([xd, xdd, w1d, w2d, w3d])

    return f


def reference_solve(f, ts, y0):
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(f), diffrax.Dopri8(), ts[0], ts[-1], None, y0,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=1e-13, atol=1e-13), max_steps=200_000,
    )
    return np.asarray(sol.ys)


def spinup(os_, ts_):
    """The spin-up profile omega(t) = (Os/Ts)(t - (Ts/2pi) sin(2pi t/Ts)) for t < Ts, then Os."""

    def omega(t):
        ramp = os_ / ts_ * (t - ts_ / (2 * jnp.pi) * jnp.sin(2 * jnp.pi * t / ts_))
        return jnp.where(t < ts_, ramp, os_)

    return omega


def spinup_angle(t, os_, ts_):
    """Closed-form integral of :func:`spinup`."""
    t = np.asarray(t)
    tt = np.minimum(t, ts_)
    ramp = os_ / ts_ * (tt**2 / 2 + (ts_ / (2 * np.pi)) ** 2 * (np.cos(2 * np.pi * tt / ts_) - 1))
    return ramp + os_ * np.maximum(t - ts_, 0.0)


def simpson_cumulative(y, h):
    """Cumulative composite Simpson integral at the even nodes 0, 2, 4, ... of equally spaced y."""
    pieces = h / 3 * (y[0:-2:2] + 4 * y[1:-1:2] + y[2::2])
    return np.concatenate([[0.0], np.cumsum(pieces)])


class FreeMassBody(AbstractModel):
    r"""Test model for Theorem 2.2: a rigid body (principal moments ``inertia``) turning freely
    about its fixed centre of mass, carrying a point mass ``m`` on an isotropic damped spring at
    body position ``r0 + q`` (``q`` in R^3: no internal constraint, unlike Example 2.1).
    :math:`L = \tfrac12\omega^T I\omega + \tfrac12 m|\dot q + \omega\times(r_0 + q)|^2 - \tfrac12 k|q|^2`."""

    spatial = True
    inertia: jax.Array
    r0: jax.Array
    m: jax.Array
    k: jax.Array
    c: jax.Array

    def lagrangian(self, q, qdot, omega):
        v = qdot + jnp.cross(omega, self.r0 + q)
        return 0.5 * omega @ (self.inertia * omega) + 0.5 * self.m * v @ v - 0.5 * self.k * q @ q

    def dissipation(self, q, qdot):
        return 0.5 * self.c * qdot @ qdot

    def undeformed(self):
        return jnp.zeros(3, dtype=self.inertia.dtype)

    def inertia_tensor(self, q):
        r = self.r0 + q
        return jnp.diag(self.inertia) + self.m * (r @ r * jnp.eye(3) - jnp.outer(r, r))


def parallel_residual(inertia, omega):
    """|I w x w| / (|I w| |w|): zero iff w is an eigenvector of I."""
    iw = inertia @ omega
    return float(jnp.linalg.norm(jnp.cross(iw, omega)) / (jnp.linalg.norm(iw) * jnp.linalg.norm(omega)))


# --------------------------------------------------------------------------------------------
# Example 2.1 with the default solver: one compiled solve (2001 save times) for all these tests.

N_EX = 2001
N_LONG = 16001
X0 = jnp.array([1.0])
XD0 = jnp.array([0.0])
W0 = jnp.array([1.0, 0.3, 0.2])


def body(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0, c=0.2, m=1.0):
    return models.RigidBodySpringMass(I1=I1, I2=I2, I3=I3, k=k, x0=x0, c=c, m=m)


def run_example(b, t1, omega0_=W0, **kw):
    ts = jnp.linspace(0.0, t1, N_EX)
    return rj.simulate(b, ts, X0, XD0, rotation="free", omega0=omega0_, **kw)


def test_example_2_1_matches_hand_written_equations():
    """Damped, I2 != I3, m != 1: the autodiff equations integrated by the default solver (Kvaerno5)
    agree with hand-written (10) integrated by Dopri8 at rtol 1e-13."""
    b = body(m=1.3)
    sol = run_example(b, 20.0, rtol=1e-11, atol=1e-12)
    assert sol.success and sol.rotation == "free"
    assert sol.q.shape == (N_EX, 1) and sol.omega.shape == (N_EX, 3) and sol.theta is None
    ref = reference_solve(example_2_1_rhs((4.0, 2.0, 1.5, 0.8, 1.0, 0.2, 1.3)), sol.ts, jnp.array([1.0, 0.0, 1.0, 0.3, 0.2]))
    ours = np.concatenate([sol.q, sol.qdot, sol.omega], axis=1)
    assert np.max(np.abs(ours - ref)) < 1e-8
    # omega_dot reported from the equations of motion matches the hand-written right-hand side
    rhs = jax.vmap(lambda y: example_2_1_rhs((4.0, 2.0, 1.5, 0.8, 1.0, 0.2, 1.3))(0.0, y, None))(jnp.asarray(ours))
    assert np.max(np.abs(sol.omega_dot - rhs[:, 2:])) < 1e-10


def test_example_2_1_undamped_conserves_energy_and_momentum_norm():
    """c = 0: total energy and |I(x) omega| conserved. Default Kvaerno5, rtol 1e-8, atol 1e-10:
    relative drift < 2e-7 over 100 time units (measured ~1e-8); tightening to 1e-11/1e-13 shrinks it
    below 1e-9."""
    drifts = {}
    for rtol, atol in [(1e-8, 1e-10), (1e-11, 1e-13)]:
        sol = run_example(body(c=0.0), 100.0, rtol=rtol, atol=atol)
        e = np.asarray(sol.energy)
        mnorm = np.linalg.norm(np.asarray(sol.momentum), axis=1)
        drifts[rtol] = (np.max(np.abs(e - e[0])) / abs(e[0]), np.max(np.abs(mnorm - mnorm[0])) / mnorm[0])
    assert max(drifts[1e-8]) < 2e-7
    assert max(drifts[1e-11]) < 1e-9
    assert max(drifts[1e-11]) < max(drifts[1e-8])


def test_example_2_1_dissipation_identity():
    """E(t) - E(0) = -int_0^t c xdot^2 (paper: dE/dt = -c xdot^2), integral by Simpson's rule."""
    b = body(c=0.3)
    sol = run_example(b, 20.0, rtol=1e-11, atol=1e-12)
    e = np.asarray(sol.energy)
    h = float(sol.ts[1] - sol.ts[0])
    dissipated = simpson_cumulative(0.3 * np.asarray(sol.qdot[:, 0]) ** 2, h)
    change = e[::2] - e[0]
    assert abs(change[-1]) > 1e-3  # the identity is not trivially satisfied
    assert np.max(np.abs(change + dissipated)) < 1e-8 * abs(e[0])


def test_example_2_1_precession_when_I2_equals_I3():
    """I2 = I3, c > 0: omega1 stays constant, x -> x_inf with k (x - x0) = x a^2, and (omega2, omega3)
    -> a (cos b(t - t0), sin b(t - t0)) at constant amplitude a, with
    b = (I1 - I2 - x^2) / (I2 + x^2) omega1 (derived from (10) with the denominators I2 + x^2)."""
    I1, I2, k, x0 = 4.0, 2.0, 0.8, 1.0
    sol = run_example(body(I1=I1, I2=I2, I3=I2, k=k, x0=x0, c=0.2), 200.0)
    w = np.asarray(sol.omega)
    x = np.asarray(sol.q[:, 0])
    t = np.asarray(sol.ts)
    assert np.ptp(w[:, 0]) < 1e-12
    late = t > 150.0
    a = np.hypot(w[late, 1], w[late, 2])
    assert np.ptp(a) / a.mean() < 1e-7  # constant amplitude ...
    assert a.mean() > 0.1  # ... and not decaying to a pure rotation
    x_inf = x[late].mean()
    assert np.ptp(x[late]) < 1e-7
    assert abs(k * (x_inf - x0) - x_inf * a.mean() ** 2) < 1e-8
    phase = np.unwrap(np.arctan2(w[late, 2], w[late, 1]))
    b_fit, _ = np.polyfit(t[late], phase, 1)
    b = (I1 - I2 - x_inf**2) / (I2 + x_inf**2) * w[0, 0]
    assert abs(b_fit - b) < 1e-8 * abs(b)
    # the paper's printed denominators I2 (1 + x^2) give a different rate: the test can tell
    b_printed = (I1 - I2 - x_inf**2) / (I2 * (1 + x_inf**2)) * w[0, 0]
    assert abs(b_fit - b_printed) > 1e-2 * abs(b)


def test_example_2_1_tends_to_steady_rotation_algebraically():
    """I2 != I3, c > 0: omega -> omega_inf along the principal axis of I(x_inf) with the largest
    moment (here e1, I1 = 4 > I2 + x0^2 = 3). The approach is algebraic: the spring is forced only
    by omega2^2 + omega3^2, quadratic in the nutation amplitude eps, so dE/dt ~ -eps^4 while
    E - E_inf ~ eps^2, giving E - E_inf ~ 1/t and eps ~ t^(-1/2). Measured with Tsit5 (the model is
    not stiff) over t in [0, 8000]: the fitted exponents are -1 and -1/2."""
    I1 = 4.0
    b = body(I1=I1, I2=2.0, I3=1.5, k=0.8, c=0.2)
    ts = jnp.linspace(0.0, 8000.0, N_LONG)
    sol = rj.simulate(b, ts, X0, XD0, rotation="free", omega0=W0, solver=diffrax.Tsit5(), max_steps=200_000)
    t = np.asarray(sol.ts)
    w = np.asarray(sol.omega)
    inertia = jax.vmap(b.inertia)(sol.q)
    iw = np.einsum("nij,nj->ni", inertia, w)
    resid = np.linalg.norm(np.cross(iw, w), axis=1) / (np.linalg.norm(iw, axis=1) * np.linalg.norm(w, axis=1))
    m_norm = np.linalg.norm(np.asarray(sol.momentum[0]))
    e_excess = np.asarray(sol.energy) - m_norm**2 / (2 * I1)  # E_inf: rotation about e1 at x = x0
    assert np.all(e_excess[1:] > 0)
    windows = resid[1:].reshape(16, 1000).max(axis=1)[1:]  # window maxima over nutation periods
    t_win = t[1:].reshape(16, 1000).mean(axis=1)[1:]
    assert np.all(np.diff(windows) < 0)
    late = t >= 4000.0
    slope_e = np.polyfit(np.log(t[late]), np.log(e_excess[late]), 1)[0]
    slope_r = np.polyfit(np.log(t_win[t_win > 4000]), np.log(windows[t_win > 4000]), 1)[0]
    assert abs(slope_e + 1.0) < 0.1
    assert abs(slope_r + 0.5) < 0.1
    assert windows[-1] < 0.03 and windows[-1] < windows[0] / 2
    # the rotation axis tends to e1 and omega_dot -> 0, both with envelopes ~ t^(-1/2)
    tilt = (np.linalg.norm(w[:, 1:], axis=1) / np.linalg.norm(w, axis=1))[1:].reshape(16, 1000).max(axis=1)[1:]
    wdot = np.linalg.norm(np.asarray(sol.omega_dot), axis=1)[1:].reshape(16, 1000).max(axis=1)[1:]
    for env in (tilt, wdot):
        assert np.all(np.diff(env) < 0)
        assert abs(np.polyfit(np.log(t_win[t_win > 4000]), np.log(env[t_win > 4000]), 1)[0] + 0.5) < 0.1
    assert tilt[-1] < 0.05 and wdot[-1] < 0.025


# --------------------------------------------------------------------------------------------
# Theorem 2.2: no internal constraint -> the final omega is an eigenvector of the final inertia.


@pytest.mark.parametrize("moments", [(4.0, 2.0, 1.5), (4.0, 2.0, 2.0)], ids=["I2>I3", "I2=I3"])
def test_theorem_2_2_unconstrained_body_tends_to_principal_rotation(moments):
    """A point mass on an isotropic damped spring (3 dof, generic rest position): omega -> constant,
    an eigenvector of I(q_inf), even with I2 = I3 where Example 2.1 (mass constrained to a line)
    precesses instead. Angular momentum norm conserved throughout."""
    b = FreeMassBody(jnp.array(moments), jnp.array([0.3, 0.8, 0.4]), jnp.array(1.0), jnp.array(2.0), jnp.array(1.0))
    ts = jnp.linspace(0.0, 400.0, 401)
    sol = rj.simulate(b, ts, jnp.zeros(3), jnp.zeros(3), rotation="free", omega0=W0, solver=diffrax.Tsit5(), rtol=1e-10, atol=1e-12)
    w_inf = sol.omega[-1]
    assert parallel_residual(b.inertia_tensor(sol.q[-1]), w_inf) < 1e-7
    assert float(jnp.linalg.norm(sol.omega_dot[-1])) < 1e-7
    assert float(jnp.max(jnp.abs(sol.omega[-20:] - w_inf))) < 1e-6
    assert float(jnp.linalg.norm(sol.qdot[-1])) < 1e-7
    # it is not trivially so at the start
    assert parallel_residual(b.inertia_tensor(sol.q[0]), sol.omega[0]) > 0.05
    m = np.linalg.norm(np.asarray(sol.momentum), axis=1)
    assert np.ptp(m) / m[0] < 1e-8


# --------------------------------------------------------------------------------------------
# Prescribed rotation.


def test_prescribed_spinup_matches_hand_equations_and_angle():
    """Transverse spring disc driven by the spin-up profile: omega_dot enters the equations
    (alpha (y'' + omega_dot r) - alpha omega^2 y + k y + c y' = 0, by hand); theta is the closed-form
    integral of omega(t)."""
    disc = models.TransverseSpringDisc(I=1.0, m=2.0, m1=1.0, k=3.0, r=0.7, c=0.1)
    alpha = 2.0 / 3.0
    os_, ts_ = 1.5, 5.0
    om = spinup(os_, ts_)

    def f(t, y, args):
        w, wd = jax.jvp(om, (t,), (1.0,))
        return jnp.stack([y[1], w**2 * y[0] - wd * 0.7 - (3.0 * y[0] + 0.1 * y[1]) / alpha])

    ts = jnp.linspace(0.0, 12.0, 241)
    sol = rj.simulate(disc, ts, jnp.array([0.05]), jnp.array([0.0]), omega=om, rtol=1e-11, atol=1e-12, theta0=0.25,
                      solver=diffrax.Tsit5())
    ref = reference_solve(f, ts, jnp.array([0.05, 0.0]))
    assert np.max(np.abs(np.concatenate([sol.q, sol.qdot], axis=1) - ref)) < 1e-8
    assert np.max(np.abs(np.asarray(sol.theta) - 0.25 - spinup_angle(ts, os_, ts_))) < 1e-9
    assert np.allclose(sol.omega, jax.vmap(om)(ts)) and sol.omega_dot.shape == (241,)
    wdot_exact = np.where(ts < ts_, os_ / ts_ * (1 - np.cos(2 * np.pi * np.asarray(ts) / ts_)), 0.0)
    assert np.max(np.abs(np.asarray(sol.omega_dot) - wdot_exact)) < 1e-12


def test_spinup_profile_against_closed_forms():
    """rj.SpinUp equals the profile written by hand above; its angle is the closed-form integral;
    omega_dot (autodiff) is (Os/Ts)(1 - cos(2 pi t/Ts)), continuous (zero) at both ends of the ramp;
    bad parameters are named."""
    os_, ts_ = 6.0, 15.0
    prof = rj.SpinUp(os_, ts_)
    t = jnp.linspace(0.0, 25.0, 1001)
    assert np.max(np.abs(jax.vmap(prof)(t) - jax.vmap(spinup(os_, ts_))(t))) < 1e-14
    assert np.max(np.abs(jax.vmap(prof.angle)(t) - spinup_angle(t, os_, ts_))) < 1e-12
    assert np.max(np.abs(jax.vmap(jax.grad(prof.angle))(t) - jax.vmap(prof)(t))) < 1e-12
    wdot = jax.vmap(jax.grad(prof))(t)
    assert np.max(np.abs(wdot - np.where(t < ts_, os_ / ts_ * (1 - np.cos(2 * np.pi * t / ts_)), 0.0))) < 1e-13
    assert abs(float(jax.grad(prof)(ts_ - 1e-9))) < 1e-8 and abs(float(jax.grad(prof)(0.0))) < 1e-14
    for bad, name in [(dict(omega_s=6.0, t_s=0.0), "t_s"), (dict(omega_s=np.nan, t_s=1.0), "omega_s")]:
        with pytest.raises(ValueError, match=name):
            rj.SpinUp(**bad)


@pytest.mark.slow  # 21 s of compiling on a cold cache (CI runs the slow checks)
def test_spinup_rate_is_traced_and_differentiable():
    """The profile's parameters are traced: d(y at the end of the ramp)/d(Os) of the driven disc by
    forward and reverse mode matches central differences (h = 1e-5: measured 3e-10 relative, the
    O(h^2) sequence 3.7e-6, 3.7e-8, 3e-10 for h = 1e-3, 1e-4, 1e-5)."""
    disc = models.TransverseSpringDisc(I=1.0, m=2.0, m1=1.0, k=3.0, r=0.7, c=0.1)
    ts = jnp.linspace(0.0, 5.0, 3)

    def final_y(os_, adjoint=diffrax.RecursiveCheckpointAdjoint()):
        sol = rj.simulate(disc, ts, jnp.array([0.05]), jnp.array([0.0]), omega=rj.SpinUp(os_, 5.0), rtol=1e-11,
                          atol=1e-12, solver=diffrax.Tsit5(), adjoint=adjoint)
        return sol.q[-1, 0]

    g = float(jax.jacfwd(lambda o: final_y(o, diffrax.ForwardMode()))(1.5))
    g_rev = float(jax.grad(final_y)(1.5))
    fd = float((final_y(1.5 + 1e-5) - final_y(1.5 - 1e-5)) / 2e-5)
    assert abs(fd) > 1e-2 and abs(g - fd) < 1e-8 * abs(fd) and abs(g_rev - g) < 1e-10 * abs(g)


@pytest.mark.parametrize(
    "model, q0, qd0, omega",
    [
        (models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05), [0.4, -0.3], [0.2, 0.5], 1.7),
        pytest.param(
            models.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0), [1.1], [0.3], [0.3, 0.6, 0.2],
            marks=pytest.mark.slow,
        ),
    ],
    ids=["universal_joint_pendulum", "rigid_body_spring_mass"],
)
def test_prescribed_constant_omega_conserves_jacobi_integral(model, q0, qd0, omega):
    """Undamped, constant omega: the Jacobi integral is conserved (Tsit5, rtol 1e-8, atol 1e-10:
    relative drift < 1e-6 over 50 time units; the default solver is checked on Example 2.1 and the
    beams)."""
    ts = jnp.linspace(0.0, 50.0, 501)
    sol = rj.simulate(model, ts, jnp.array(q0), jnp.array(qd0), omega=jnp.array(omega), solver=diffrax.Tsit5())
    e = np.asarray(sol.energy)
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-6
    assert np.ptp(np.asarray(sol.q[:, 0])) > 0.1  # it moves


def test_free_planar_disc_conserves_momentum_and_settles():
    """Radial spring disc, free planar rotation: undamped, energy and dL/domega conserved; damped, it
    settles to a relative equilibrium (29)-(30): (k - alpha omega^2) x = k r with the same momentum."""
    I, m, m1, k, r = 1.0, 2.0, 1.0, 3.0, 0.7
    alpha = m * m1 / (m + m1)
    ts = jnp.linspace(0.0, 200.0, 401)
    out = {}
    for c in (0.0, 0.5):
        disc = models.RadialSpringDisc(I=I, m=m, m1=m1, k=k, r=r, c=c)
        out[c] = rj.simulate(disc, ts, jnp.array([1.0]), jnp.array([0.2]), rotation="free", omega0=1.2, solver=diffrax.Tsit5())
    sol = out[0.0]
    e, p = np.asarray(sol.energy), np.asarray(sol.momentum)
    assert np.ptp(e) / e[0] < 1e-7 and np.ptp(p) / p[0] < 1e-7
    assert sol.theta.shape == (401,) and float(sol.theta[-1]) > 100.0
    # theta is the integral of omega (trapezoid on the saved omega: a loose, independent check)
    h = float(ts[1] - ts[0])
    trap = np.concatenate([[0.0], np.cumsum(h / 2 * (np.asarray(sol.omega)[1:] + np.asarray(sol.omega)[:-1]))])
    assert np.max(np.abs(np.asarray(sol.theta) - trap)) < 1e-2
    damped = out[0.5]
    x, w = float(damped.q[-1, 0]), float(damped.omega[-1])
    assert abs((k - alpha * w**2) * x - k * r) < 1e-7
    assert abs(float(damped.momentum[-1]) - p[0]) < 1e-7 * p[0]  # same M: the damping is internal
    assert abs((I + alpha * x**2) * w - p[0]) < 1e-7 * p[0]


# --------------------------------------------------------------------------------------------
# Gradients, vmap, jit, float32.


def _final_state(params, adjoint=None):
    k, c, w1 = params
    b = models.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=k, x0=1.0, c=c)
    kw = {} if adjoint is None else dict(adjoint=adjoint)
    sol = run_example(b, 5.0, omega0_=jnp.stack([w1, 0.3, 0.2]), rtol=1e-12, atol=1e-13, **kw)
    return jnp.concatenate([sol.q[-1], sol.omega[-1]])


def _central_differences(f, p, h=1e-5):
    return np.stack([(f(p + h * e) - f(p - h * e)) / (2 * h) for e in jnp.eye(p.shape[0])], axis=1)


_P = jnp.array([0.8, 0.2, 1.0])


def test_gradient_forward_mode_matches_central_differences():
    """d(final x, omega)/d(k, c, omega0_1) by forward mode (diffrax.ForwardMode, default Kvaerno5)
    vs central finite differences of the same solve (relative agreement < 1e-6)."""
    jac = jax.jit(jax.jacfwd(lambda p: _final_state(p, diffrax.ForwardMode())))(_P)
    fd = _central_differences(_final_state, _P)
    assert np.max(np.abs(fd)) > 1e-2
    assert np.max(np.abs(jac - fd)) < 1e-6 * np.max(np.abs(fd))


@pytest.mark.slow
def test_gradient_reverse_mode_matches_central_differences():
    """The same by reverse mode (RecursiveCheckpointAdjoint, the default adjoint)."""
    jac = jax.jit(jax.jacrev(_final_state))(_P)
    fd = _central_differences(_final_state, _P)
    assert np.max(np.abs(jac - fd)) < 1e-6 * np.max(np.abs(fd))


_DISC = dict(I=1.0, m=2.0, m1=1.0, r=0.7, c=0.2)
_TS_DISC = jnp.linspace(0.0, 10.0, 21)


def _disc_run(k, max_steps=4096, throw=False, solver=diffrax.Tsit5()):
    disc = models.RadialSpringDisc(k=k, **_DISC)
    return rj.simulate(disc, _TS_DISC, jnp.array([1.0]), jnp.array([0.1]), rotation="free", omega0=1.2,
                       solver=solver, max_steps=max_steps, throw=throw)


def test_vmap_jit_and_status_as_data():
    """Under jit + vmap over a parameter the runs match the unbatched ones; with throw=False a run
    that hits max_steps is reported in the status (under jit too), not raised."""
    ks = jnp.array([2.0, 3.0, 5.0])
    batched = jax.jit(jax.vmap(_disc_run))(ks)
    assert batched.q.shape == (3, 21, 1) and batched.theta.shape == (3, 21) and bool(jnp.all(batched.success))
    single = _disc_run(ks[1])
    assert np.max(np.abs(batched.q[1] - single.q)) < 1e-12
    failed = jax.jit(lambda k: _disc_run(k, max_steps=3))(ks[0])
    assert not bool(failed.success) and bool(failed.result == rj.RESULTS.max_steps_reached)


def test_failure_raises_clear_error():
    """throw=True: SimulationError (a RotjaxError) naming the cause, outside jit; under jit a
    runtime error carrying the outcome's message; a non-finite state counts as a failure."""
    sol = _disc_run(3.0, max_steps=3)
    assert not bool(sol.success) and "maximum number of solver steps" in sol.message
    with pytest.raises(rj.SimulationError, match="maximum number of solver steps.*max_steps=3"):
        _disc_run(3.0, max_steps=3, throw=True)
    assert issubclass(rj.SimulationError, rj.RotjaxError)
    with pytest.raises(Exception, match="maximum number of solver steps"):  # the outcome's message
        jax.jit(lambda k: _disc_run(k, max_steps=3, throw=True).q)(3.0)
    # a fixed-step explicit Euler that blows up: never a silent NaN (the divergence guard, which
    # would stop it earlier, is off here; tests/test_simulate_divergence.py tests it)
    kw = dict(solver=diffrax.Euler(), stepsize_controller=diffrax.ConstantStepSize(), dt0=0.9, max_steps=20_000,
              divergence=None)
    disc = models.RadialSpringDisc(k=3.0, **_DISC)
    args = (disc, jnp.linspace(0.0, 9000.0, 3), jnp.array([1.0]), jnp.array([0.1]))
    sol = rj.simulate(*args, rotation="free", omega0=1.2, throw=False, **kw)
    assert not bool(sol.finite) and not bool(sol.success) and "non-finite" in sol.message
    with pytest.raises(rj.SimulationError, match="non-finite"):
        rj.simulate(*args, rotation="free", omega0=1.2, **kw)


def test_float32_accuracy_measured():
    """Float32 state and parameters: the run stays float32; with the float32 default tolerances
    (1e-5, 1e-7) the energy drift over 20 time units is < 1e-4 relative and omega agrees with
    float64 to < 1e-3."""
    f32 = jnp.float32
    b32 = models.RigidBodySpringMass(I1=f32(4.0), I2=f32(2.0), I3=f32(1.5), k=f32(0.8), x0=f32(1.0), c=f32(0.0))
    ts = jnp.linspace(0.0, 20.0, N_LONG, dtype=f32)
    kw = dict(rotation="free", solver=diffrax.Tsit5(), max_steps=200_000)
    sol = rj.simulate(b32, ts, X0.astype(f32), XD0.astype(f32), omega0=W0.astype(f32), **kw)
    assert sol.q.dtype == jnp.float32 and sol.energy.dtype == jnp.float32 and sol.ts.dtype == jnp.float32
    e = np.asarray(sol.energy, dtype=np.float64)
    assert np.ptp(e) / e[0] < 1e-4
    ref = rj.simulate(body(c=0.0), ts.astype(jnp.float64), X0, XD0, omega0=W0, rtol=1e-10, atol=1e-12, **kw)
    assert np.max(np.abs(np.asarray(sol.omega, np.float64) - np.asarray(ref.omega))) < 1e-3


# --------------------------------------------------------------------------------------------
# Input validation: ValueErrors naming the parameter.

_pend = models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05)
_ts = jnp.linspace(0.0, 1.0, 5)
_q = jnp.zeros(2)


def _bad_omega_function(t):
    return math.sin(t)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(ts=jnp.zeros((2, 2))), "'ts'"),
        (dict(ts=jnp.array([0.0])), "'ts'"),
        (dict(ts=jnp.array([0.0, 1.0, 0.5])), "'ts' must be strictly increasing"),
        (dict(ts=jnp.array([0.0, jnp.nan])), "'ts' must be finite"),
        (dict(q0=jnp.array([0.0, jnp.nan])), "'q0' must be finite"),
        (dict(qdot0=jnp.zeros(3)), "'qdot0' must have 2 entries"),
        (dict(omega=None), "'omega'.*required"),
        (dict(omega=jnp.zeros(3)), "'omega'.*scalar"),
        (dict(omega=jnp.nan), "'omega' must be finite"),
        (dict(omega=lambda t: jnp.zeros(2) * t), "'omega'.*must return a scalar"),
        (dict(omega=_bad_omega_function), "'omega' must be a JAX-traceable function"),
        (dict(omega=lambda t: jnp.nan * t), "'omega' must be finite"),
        (dict(omega0=1.0), "'omega0' is for rotation='free'"),
        (dict(rotation="fixed"), "'rotation'"),
        (dict(rotation="free", omega=None), "'omega0'.*required"),
        (dict(rotation="free"), "'omega' is for rotation='prescribed'"),
        (dict(rtol=-1.0), "'rtol'"),
        (dict(atol=jnp.inf), "'atol'"),
        (dict(stepsize_controller=diffrax.PIDController(rtol=1e-6, atol=1e-8), rtol=1e-3), "'rtol'/'atol'"),
        (dict(stepsize_controller=diffrax.ConstantStepSize()), "'dt0' is required"),
        (dict(stepsize_controller="pid"), "'stepsize_controller'"),
        (dict(solver="kvaerno5"), "'solver'"),
        (dict(max_steps=0), "'max_steps'"),
        (dict(dt0=-0.1), "'dt0'"),
        (dict(theta0=jnp.zeros(2)), "'theta0'"),
        (dict(adjoint="backsolve"), "'adjoint'"),
    ],
)
def test_input_validation(kwargs, match):
    kw = dict(ts=_ts, q0=_q, qdot0=_q, omega=1.0)
    kw.update(kwargs)
    ts, q0, qd0 = kw.pop("ts"), kw.pop("q0"), kw.pop("qdot0")
    with pytest.raises(ValueError, match=match):
        rj.simulate(_pend, ts, q0, qd0, **kw)


def test_input_validation_spatial_and_model():
    b = body()
    with pytest.raises(ValueError, match="'omega0'.*3-vector"):
        rj.simulate(b, _ts, X0, XD0, rotation="free", omega0=1.0)
    with pytest.raises(ValueError, match="'omega0' must be finite"):
        rj.simulate(b, _ts, X0, XD0, rotation="free", omega0=jnp.array([1.0, jnp.nan, 0.0]))
    with pytest.raises(ValueError, match="'theta0' applies to planar models"):
        rj.simulate(b, _ts, X0, XD0, rotation="free", omega0=W0, theta0=0.0)
    with pytest.raises(ValueError, match="'omega'.*3-vector"):
        rj.simulate(b, _ts, X0, XD0, omega=1.0)
    with pytest.raises(ValueError, match="'model'"):
        rj.simulate(object(), _ts, X0, XD0, omega=1.0)


# --------------------------------------------------------------------------------------------
# Beams: Theorem 2.2 on a damped free body-beam, the spin-up maneuver.


def test_theorem_2_2_damped_free_body_beam():
    """Floating hub with an offset centre of mass (c2 != 0, so the beam bends at equilibrium),
    inextensible beam with Kelvin-Voigt damping, free planar rotation: omega -> constant, qdot -> 0,
    the final state is the relative equilibrium at the (conserved) angular momentum, found
    independently by Newton (rj.equilibrium). In the plane, the rotation axis e3 is a principal axis
    of any planar mass distribution (I13 = I23 = 0), so (iii) of the theorem holds trivially and
    (i)-(ii) are what is tested; the spatial case is the FreeMassBody test above."""
    hub = models.Hub(mass=2.0, inertia=0.5, c=(-0.5, 0.3))
    beam = models.InextensibleBeam(n=4, length=1.0, EI=1.0, rhoA=1.0, rhoI=1e-3, hub=hub, damping=0.05)
    ts = jnp.linspace(0.0, 60.0, 121)
    sol = rj.simulate(beam, ts, jnp.array([0.3, 0.2, 0.0, -0.2]), jnp.zeros(4), rotation="free", omega0=1.0,
                      solver=diffrax.Tsit5(), rtol=1e-10, atol=1e-12)
    p = np.asarray(sol.momentum)
    assert np.ptp(p) / abs(p[0]) < 1e-9
    e = np.asarray(sol.energy)
    assert np.all(np.diff(e) <= 1e-12) and e[0] - e[-1] > 0.1
    assert float(jnp.max(jnp.abs(sol.qdot[-1]))) < 1e-10 and abs(float(sol.omega_dot[-1])) < 1e-10
    assert float(jnp.ptp(sol.omega[-30:])) < 1e-10
    eq = rj.equilibrium(beam, momentum=sol.momentum[0], guess=sol.q[-1])
    assert float(jnp.max(jnp.abs(sol.q[-1] - eq.q))) < 1e-9
    assert abs(float(sol.omega[-1] - eq.omega)) < 1e-9
    assert float(jnp.max(jnp.abs(eq.q))) > 1e-2  # bent: a non-trivial steady shape


SPIN = dict(length=10.0, EI=1.4e4, rhoA=1.2)
SPIN_EA, SPIN_GA, SPIN_RHOI = 2.8e7, 1.0e7, 6.0e-4
OMEGA1_0 = 1.8751**2 * math.sqrt(SPIN["EI"] / SPIN["rhoA"]) / SPIN["length"] ** 2  # 3.80 rad/s


def _crossing_time(target, os_=6.0, ts_=15.0):
    """Root of (Os/Ts)(t - (Ts/2pi) sin(2pi t/Ts)) = target on [0, Ts] by bisection (increasing)."""
    lo, hi = 0.0, ts_
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if os_ / ts_ * (mid - ts_ / (2 * math.pi) * math.sin(2 * math.pi * mid / ts_)) < target:
            lo = mid
        else:
            hi = mid
    return lo


T_CROSS = _crossing_time(OMEGA1_0)  # 8.51 s: omega(t) of the spin-up passes OMEGA1_0


def spin_beam(kind, n, **kw):
    if kind == "exact":
        return models.ExactBeam(n=n, EA=SPIN_EA, GA=SPIN_GA, rhoI=SPIN_RHOI, **SPIN, **kw)
    if kind == "noshear":
        return models.NoShearBeam(n=n, EA=SPIN_EA, rhoI=SPIN_RHOI, **SPIN, **kw)
    if kind == "chain":
        return models.InextensibleBeam(n=n, rhoI=SPIN_RHOI, **SPIN, **kw)
    if kind == "eb":
        return models.EulerBernoulliBeam(n=n, EA=SPIN_EA, rhoI=SPIN_RHOI, **SPIN, **kw)
    raise ValueError(kind)


SPINUP = rj.SpinUp(6.0, 15.0)  # a module: its parameters are traced, the compiled solve is shared


def spin_run(beam, ts, **kw):
    q0 = beam.undeformed()
    kw.setdefault("rtol", 1e-6)
    kw.setdefault("atol", 1e-6)
    sol = rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=SPINUP, **kw)
    return sol, np.asarray(jax.vmap(beam.tip)(sol.q))


@pytest.mark.slow  # 25-45 s of compiling (CI runs the slow checks)
def test_spinup_small_exact_bounded_euler_bernoulli_diverges():
    """The spin-up at modest resolution, default solver (Kvaerno5; for the exact beam the call with
    all defaults, rtol 1e-8 and atol 1e-6, else rtol = atol = 1e-6): the exact beam (u1, u2, alpha; 2 elements) and the inextensible chain (8 links) stay bounded
    (peak tip deflection ~0.54 m, back near 0 after the spin-up) and agree; the Euler-Bernoulli
    beam's tip deflection exceeds the beam's length shortly after omega(t) passes the first
    bending frequency of the non-rotating beam (3.80 rad/s at t = 8.5 s). Undamped and at
    constant omega after Ts = 15 s, the exact beam conserves its Jacobi integral."""
    ts = jnp.linspace(0.0, 24.0, 49)
    t = np.asarray(ts)
    beam = spin_beam("exact", 2)
    q0 = beam.undeformed()
    exact = rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=SPINUP)  # the defaults: rtol 1e-8, atol 1e-6
    tip_exact = np.asarray(jax.vmap(beam.tip)(exact.q))
    chain, tip_chain = spin_run(spin_beam("chain", 8), ts)
    for sol, tip in ((exact, tip_exact), (chain, tip_chain)):
        assert bool(sol.success)
        assert 0.5 < np.max(np.abs(tip[:, 1])) < 0.6
        assert np.max(np.abs(tip[t >= 18, 1])) < 0.02
        assert np.max(np.abs(tip[:, 0] - 10.0)) < 0.05  # the tip stays near x = l (no collapse)
    assert np.max(np.abs(tip_exact[:, 1] - tip_chain[:, 1])) < 0.03
    # the defaults agree with rtol = atol = 1e-6 (the floor of the velocity error estimate sits
    # near 5e-8: an atol of 1e-8 cannot be met, and the failure says so)
    _, tip_loose = spin_run(beam, ts)
    assert np.max(np.abs(tip_loose[:, 1] - tip_exact[:, 1])) < 1e-4
    with pytest.raises(rj.SimulationError, match="rejected: the tolerances may be tighter"):
        spin_run(beam, ts[:9], rtol=1e-8, atol=1e-10, max_steps=2000)
    e = np.asarray(exact.energy)[t >= 15.0]
    assert np.ptp(e) / np.abs(e).max() < 1e-5
    # Euler-Bernoulli (1 cubic element suffices for the first bending mode): softer from the start
    # (no centrifugal stiffening), unbounded once omega(t) passes omega_1 of the non-rotating beam
    ts_eb = jnp.linspace(0.0, 11.0, 23)
    eb, tip_eb = spin_run(spin_beam("eb", 1), ts_eb, throw=False)  # the divergence guard stops it
    y_eb, t_eb = tip_eb[:, 1], np.asarray(ts_eb)
    y_ex = np.interp(t_eb, t, tip_exact[:, 1])
    early = t_eb <= 4.0
    assert np.max(np.abs(y_eb[early] - y_ex[early])) < 0.1 * np.max(np.abs(y_ex[early]))
    assert abs(y_eb[t_eb == 6.0][0]) > 1.2 * abs(y_ex[t_eb == 6.0][0])
    assert np.max(np.abs(y_eb[t_eb <= T_CROSS])) < 5.0  # large (3.5 m at t = 8.5 s) but not yet unbounded
    finite = np.isfinite(y_eb)
    assert np.max(np.abs(y_eb[finite])) > 10.0  # beyond the beam length: unbounded
    t_blow = t_eb[finite & (np.abs(y_eb) > 10.0)][0]
    assert T_CROSS < t_blow < T_CROSS + 2.5


_SPIN_CACHE = {}


def spin_tip(kind, n, t1=20.0, **kw):
    """Tip deflection of the spin-up every 0.5 s on [0, t1] (cached across the slow tests)."""
    key = (kind, n, t1, tuple(sorted(kw.items())))
    if key not in _SPIN_CACHE:
        kw.setdefault("rtol", 1e-7)
        kw.setdefault("atol", 1e-7)
        sol, tip = spin_run(spin_beam(kind, n), jnp.linspace(0.0, t1, int(2 * t1) + 1), max_steps=200_000, **kw)
        assert bool(sol.success), sol.message
        _SPIN_CACHE[key] = tip[:, 1]
    return _SPIN_CACHE[key]


def fitted_order(errors, ratio=2.0):
    """Least-squares slope of log(error) against log(h) for h halving at each step."""
    h = ratio ** -np.arange(len(errors))
    return float(np.polyfit(np.log(h), np.log(errors), 1)[0])


@pytest.mark.slow
@pytest.mark.parametrize("kind, ns, order", [("exact", (2, 4, 8, 16), 2.0), ("chain", (8, 16, 32, 64), 2.0)])
def test_spinup_spatial_convergence(kind, ns, order):
    """Tip deflection under spatial refinement (tolerance 1e-7, far below the differences):
    successive differences max_t |y_n - y_2n| shrink at the fitted order of the discretisation
    (linear elements with reduced integration, and the chain of Remark 3.5: both second order)."""
    tips = [spin_tip(kind, n) for n in ns]
    diffs = [np.max(np.abs(a - b)) for a, b in zip(tips[:-1], tips[1:])]
    assert np.all(np.diff(diffs) < 0)
    p = fitted_order(diffs)
    assert abs(p - order) < 0.4, (diffs, p)


@pytest.mark.slow
def test_spinup_exact_models_agree_at_resolution():
    """Converged resolutions of three geometrically exact models (shear and extension, extension
    only, neither) agree to 0.3 % of the peak tip deflection over the whole run, and stay bounded."""
    exact, noshear, chain = spin_tip("exact", 16), spin_tip("noshear", 4), spin_tip("chain", 64)
    peak = np.max(np.abs(chain))
    assert 0.5 < peak < 0.6
    for other in (exact, noshear):
        assert np.max(np.abs(other - chain)) < 3e-3 * peak


@pytest.mark.slow
def test_spinup_temporal_convergence():
    """Temporal refinement. (a) Fixed step, Kvaerno5 with a full Newton iteration (tolerance 1e-10),
    chain of 16 links: successive differences of the tip deflection fall at the fitted order of the
    method (5; measured differences 1.1e-3, 5.6e-5, 1.5e-6: orders 4.3, 5.3). (b) Adaptive default
    solver on the exact beam (stiff): the tip error against the tolerance-1e-7 solution decreases
    with the tolerance (fitted slope > 0.6; measured 0.73)."""
    ts = jnp.linspace(0.0, 20.0, 41)
    beam = spin_beam("chain", 16)
    tips = []
    for dt in (0.4, 0.2, 0.1, 0.05):
        sol, tip = spin_run(beam, ts, stepsize_controller=diffrax.ConstantStepSize(), dt0=dt, rtol=1e-10, atol=1e-10,
                            max_steps=10_000)
        tips.append(tip[:, 1])
    diffs = [np.max(np.abs(a - b)) for a, b in zip(tips[:-1], tips[1:])]
    assert fitted_order(diffs[:2]) > 4.0, diffs
    exact = spin_beam("exact", 4)
    # 1e-7 is the tightest tolerance this stiff beam allows (below ~5e-8 the step size collapses;
    # see rj.simulate), so it is the reference
    ref = spin_run(exact, ts, rtol=1e-7, atol=1e-7, max_steps=100_000)[1][:, 1]
    tols = (1e-3, 1e-4, 1e-5)
    errs = [np.max(np.abs(spin_run(exact, ts, rtol=tol, atol=tol, max_steps=100_000)[1][:, 1] - ref))
            for tol in tols]
    # measured: 1.9e-4, 2.5e-5, 6.7e-6 (slope 0.73): tolerance proportionality is weak on this
    # stiff beam, and the reference's own error is not negligible at 1e-5
    assert np.all(np.diff(errs) < 0)
    assert errs[0] < 1e-3 and errs[-1] < 2e-5
    slope = np.polyfit(np.log(tols), np.log(errs), 1)[0]
    assert slope > 0.6, errs


@pytest.mark.slow
def test_spinup_gradient_wrt_EI():
    """d(tip deflection at t = 10 s)/dEI through the spin-up (forward mode, default Kvaerno5) vs
    central finite differences (relative step 1e-4), inextensible chain of 8 links."""
    ts = jnp.linspace(0.0, 10.0, 3)

    def tip_y(ei, adjoint=None):
        beam = models.InextensibleBeam(n=8, length=10.0, EI=ei, rhoA=1.2, rhoI=SPIN_RHOI)
        q0 = beam.undeformed()
        kw = {} if adjoint is None else dict(adjoint=adjoint)
        sol = rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=SPINUP, rtol=1e-11, atol=1e-11, **kw)
        return beam.tip(sol.q[-1])[1]

    ei = 1.4e4
    grad = float(jax.jit(jax.jacfwd(lambda e: tip_y(e, diffrax.ForwardMode())))(ei))
    h = 1e-4 * ei
    fd = float((tip_y(ei + h) - tip_y(ei - h)) / (2 * h))
    assert abs(fd) > 1e-6
    assert abs(grad - fd) < 1e-5 * abs(fd)
