"""Options of the analysis entry points no other test exercised, each against a closed form
derived here.

``series_coefficients(direction=)``, RigidBodySpringMass: a mass m on a spring along the body x axis at position x adds m x^2 to the
inertia about y and z, so at prescribed body rate omega the effective potential is
V(x) = k (x - x0)^2 / 2 - m x^2 (omega_y^2 + omega_z^2) / 2 - omega . I_b omega / 2 and the stiffness
V'' = k - m (omega_y^2 + omega_z^2) does not depend on the equilibrium x. Along omega = s d the
series of K in s is therefore exactly k - m (d_y^2 + d_z^2) s^2 (orders 1, 3, 4 zero); no
gyroscopic term (one coordinate)."""

import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj

BODY = rj.models.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0, m=0.7)


@pytest.mark.parametrize("d", [(0.0, 1.0, 0.0), (0.6, 0.0, 0.8), (1.0, 0.0, 0.0)])
def test_series_along_a_direction_of_the_body_rate(d):
    series = rj.series_coefficients(BODY, order=4, direction=jnp.array(d))
    want = [0.8, 0.0, -0.7 * (d[1] ** 2 + d[2] ** 2), 0.0, 0.0]
    np.testing.assert_allclose(np.asarray(series.K).ravel(), want, atol=1e-12)
    np.testing.assert_allclose(np.asarray(series.G).ravel(), 0.0, atol=1e-12)


def test_spatial_series_needs_a_direction():
    with pytest.raises(ValueError, match="'direction' \\(a 3-vector\\) is required"):
        rj.series_coefficients(BODY, order=2)


def test_choose_model_reference_options_verbose_and_repeat(capsys):
    """choose_model's reference options reach rj.converge: a family whose quantity is
    1.5 + 1/n^2 exactly (Iy - Iz of a pendulum), refined from reference_options' n0 = 8 until the
    estimated error meets reference_rtol = 1e-4; the reference's true error meets it and the level
    before does not. ``repeat`` evaluates each candidate's speeds that many times (counted),
    ``verbose`` prints one line per candidate."""
    from rotjax.models import PlanarPendulum

    family = lambda n: PlanarPendulum(Ix=1.0, Iy=2.0 + 1.0 / n**2, Iz=0.5)
    calls = []

    def quantity(model, w):
        calls.append(float(model.Iy))
        return np.array([float(model.Iy - model.Iz)])

    choice = rj.choose_model({"coarse": lambda: family(4), "fine": lambda: family(64)}, quantity,
                             omegas=[0.0, 1.0], rtol=1e-3, reference=family, reference_rtol=1e-4,
                             reference_options={"n0": 8, "n_max": 256}, cost="dofs", verbose=True, repeat=2)
    conv = choice.reference_convergence
    levels = [level.n for level in conv.history]
    assert levels[0] == 8
    true_error = lambda n: (1.0 / n**2) / 1.5
    assert true_error(conv.n) <= 1e-4 < true_error(levels[-2])
    np.testing.assert_allclose(np.max(choice.errors["coarse"]), abs(1 / 16 - 1 / conv.n**2) / (1.5 + 1 / conv.n**2),
                               rtol=1e-10)
    assert choice.best == "fine"
    # the coarse candidate (n = 4, no level of the reference's refinement): two speeds, twice
    assert sum(np.isclose(c, 2.0 + 1 / 16, rtol=0, atol=1e-15) for c in calls) == 2 * 2
    out = capsys.readouterr().out
    assert "[choose_model] coarse:" in out and "[choose_model] fine:" in out


def test_spectrum_krein_tol():
    """A gyroscopically stabilised pair (M = I, G = 5 J, K = diag(-1, -2)): the characteristic
    polynomial lambda^4 + 22 lambda^2 + 2 has lambda^2 = (-22 +- sqrt(476)) / 2 < 0, so both modes
    are on the imaginary axis, the slow one with negative Krein signature. With the default
    ``krein_tol`` they are placed on the axis (real part exactly 0, signatures -1, +1); with
    ``krein_tol = 2`` (above any normalised signature, which is at most 1) none is, and the
    eigenvalues are the eigensolver's, real parts at round-off."""
    J = np.array([[0.0, 1.0], [-1.0, 0.0]])
    lin = rj.Linearization(jnp.eye(2), jnp.zeros((2, 2)), jnp.asarray(5.0 * J), jnp.diag(jnp.array([-1.0, -2.0])),
                           jnp.zeros(2), jnp.asarray(0.0))
    nu = np.sqrt((22.0 - np.array([1.0, -1.0]) * np.sqrt(476.0)) / 2.0)  # 0.302, 4.681
    on = rj.spectrum(lin)
    np.testing.assert_allclose(np.asarray(on.eigenvalues), 1j * nu, rtol=1e-12)
    assert np.all(np.asarray(on.eigenvalues).real == 0) and np.asarray(on.on_axis).all()
    assert list(np.asarray(on.krein)) == [-1, 1]
    off = rj.spectrum(lin, krein_tol=2.0)
    assert not np.asarray(off.on_axis).any() and list(np.asarray(off.krein)) == [0, 0]
    np.testing.assert_allclose(np.asarray(off.eigenvalues), 1j * nu, rtol=1e-12, atol=1e-14)


def test_spectrum_zero_tol():
    """A singular K coupled gyroscopically, written in a rotated basis (Q orthogonal), so that the
    eigensolver sees no exact zero: M = I, G = Q (1.3 J (+) 0) Q^T, K = Q diag(0, 2, 5) Q^T. Then
    det(lambda^2 M + lambda G + K) = lambda^2 (lambda^2 + 2 + 1.69) (lambda^2 + 5): a double zero
    eigenvalue (a Jordan block of the state matrix, so round-off moves it by ~sqrt(eps)) and the
    frequencies sqrt(3.69), sqrt(5). With the default ``zero_tol`` the structural zero is exactly 0;
    with ``zero_tol = 0`` the eigensolver's nonzero round-off stays; with ``zero_tol = 0.9``, i.e.
    0.9 * sqrt(5) = 2.01 relative to the spectral scale, the frequency 1.92 is zeroed as well and
    sqrt(5) is kept."""
    Q, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))
    J = np.zeros((3, 3))
    J[0, 1], J[1, 0] = 1.3, -1.3
    K = Q @ np.diag([0.0, 2.0, 5.0]) @ Q.T
    lin = rj.Linearization(jnp.eye(3), jnp.zeros((3, 3)), jnp.asarray(Q @ J @ Q.T), jnp.asarray((K + K.T) / 2),
                           jnp.zeros(3), jnp.asarray(0.0))
    nu = np.array([0.0, np.sqrt(3.69), np.sqrt(5.0)])
    default = np.asarray(rj.spectrum(lin).eigenvalues)
    assert default[0] == 0
    np.testing.assert_allclose(default[1:], 1j * nu[1:], rtol=1e-12)
    raw = np.asarray(rj.spectrum(lin, zero_tol=0.0).eigenvalues)
    assert 0 < abs(raw[0]) < 1e-6  # round-off of a double root: ~sqrt(eps) * scale, above eps * scale
    np.testing.assert_allclose(raw[1:], 1j * nu[1:], rtol=1e-12)
    wide = np.asarray(rj.spectrum(lin, zero_tol=0.9).eigenvalues)
    assert wide[0] == 0 and wide[1] == 0
    np.testing.assert_allclose(wide[2], 1j * nu[2], rtol=1e-12)


def test_pseudo_arclength_min_step_ends_a_branch():
    """``min_step``: a step that would have to be shorter ends the branch. On the bead's bent
    branch (``cos theta = g / (omega^2 R)``) fixed steps (min_step = step = max_step) with a tight
    max_angle are refused where the branch turns, so it stops inside the range with the outcome
    ``continuation_step_failed``; the default min_step lets the step shrink and the branch reaches
    the end of the range. Every point found lies on the closed form."""
    g, r = 9.81, 0.5
    bead = rj.models.BeadOnHoop(R=r, g=g, c=0.1)
    ends = {}
    for label, stepper in (("fixed", rj.PseudoArclength(step=0.05, max_step=0.05, min_step=0.05, max_angle=0.05)),
                           ("default", rj.PseudoArclength(step=0.05, max_step=0.05, max_angle=0.05))):
        d = rj.continuation(bead, jnp.zeros(1), omega=(0.0, 8.0), max_points=2000, stepper=stepper, throw=False)
        side = [b for b in d.branches if np.max(np.abs(b.q)) > 0.1][0]
        assert np.allclose(np.cos(side.q[:, 0]), g / (r * side.omega**2), rtol=1e-9)
        ends[label] = (d.result, float(np.max(side.omega)))
    assert ends["fixed"][0] == rj.RESULTS.continuation_step_failed and ends["fixed"][1] < 7.9
    assert ends["default"][0] == rj.RESULTS.successful and ends["default"][1] == pytest.approx(8.0)
