"""Campbell diagrams (mode tracking through crossings and veering, kinds, continuation along a
branch) and the comparison helper, against closed forms written by hand here."""

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np
import pytest

import rotjax as rj
from rotjax.models import RigidBodySpringMass, UniversalJointPendulum

from _linearize_models import MasslessSpring, OffsetPendulum, TwoOscillators

matplotlib.use("Agg")

WS = jnp.linspace(0.0, 1.9, 77)  # one grid for the small models: shared compilations


def two_oscillator_frequencies(k1, k2, a1, a2, eps, w):
    """Eigenvalues of [[k1 - a1 w^2, eps], [eps, k2 - a2 w^2]] (unit masses): nu^2."""
    p, q = k1 - a1 * w**2, k2 - a2 * w**2
    mean, half = (p + q) / 2, np.sqrt(((p - q) / 2) ** 2 + eps**2)
    return np.sqrt(mean - half), np.sqrt(mean + half)


def test_tracking_through_a_crossing():
    """Uncoupled: nu_x = 1, nu_y = sqrt(2 - w^2/2) cross at w^2 = 2. Tracked by shape, column 0
    stays the x mode (1 throughout), column 1 the y mode; sorting would swap them."""
    model = TwoOscillators(k1=1.0, k2=2.0, a1=0.0, a2=0.5, eps=0.0)
    cd = rj.campbell(model, WS, n_modes=2, kind="undeformed")
    w = np.asarray(WS)
    np.testing.assert_allclose(cd.frequencies[:, 0], 1.0, rtol=1e-12)
    np.testing.assert_allclose(cd.frequencies[:, 1], np.sqrt(2 - 0.5 * w**2), rtol=1e-12)
    assert np.any(w**2 > 2.0) and np.any(w**2 < 2.0)
    np.testing.assert_allclose(np.abs(cd.modes[:, 0, 0]), 1.0, atol=1e-12)  # the x mode
    sorted_ = rj.campbell(model, WS, n_modes=2, kind="undeformed", track=False)
    after = w**2 > 2.05
    np.testing.assert_allclose(sorted_.frequencies[after, 0], np.sqrt(2 - 0.5 * w[after] ** 2), rtol=1e-12)
    assert np.all(cd.stability == 0)


def test_tracking_through_veering():
    """Weakly coupled (eps = 0.05): the frequencies do not cross (veering), the tracked branches
    follow the closed form continuously, and the shapes exchange (x-like to y-like)."""
    model = TwoOscillators(k1=1.0, k2=2.0, a1=0.0, a2=0.5, eps=0.05)
    cd = rj.campbell(model, WS, n_modes=2, kind="undeformed")
    lo, hi = two_oscillator_frequencies(1.0, 2.0, 0.0, 0.5, 0.05, np.asarray(WS))
    np.testing.assert_allclose(cd.frequencies[:, 0], lo, rtol=1e-12)
    np.testing.assert_allclose(cd.frequencies[:, 1], hi, rtol=1e-12)
    m0 = np.abs(np.asarray(cd.modes[:, :, 0]))
    assert m0[0, 0] > 0.99 and m0[-1, 1] > 0.9  # starts as x, ends as y


def test_assignment_is_scipys():
    """rj.track_modes' assignment (row minima when they are unique and in distinct columns, else
    SciPy's Hungarian algorithm) equals scipy.optimize.linear_sum_assignment on 400 random costs:
    square and rectangular, near-permutations (the shortcut), ties and crossed minima (SciPy)."""
    from scipy.optimize import linear_sum_assignment

    from rotjax._linearization._tracking import assign

    rng = np.random.default_rng(7)
    shortcut = 0
    for trial in range(400):
        k = int(rng.integers(1, 9))
        m = k + int(rng.integers(0, 3))
        cost = rng.random((k, m))
        if trial % 4 == 0:  # a near-permutation: the shortcut
            cost[np.arange(k), rng.permutation(m)[:k]] -= 2.0
        elif trial % 4 == 1:  # ties
            cost = np.round(cost * 2) / 2
        srt = np.sort(cost, axis=1)
        plain = np.unique(np.argmin(cost, axis=1)).size == k and (m == 1 or np.all(srt[:, 0] < srt[:, 1]))
        rows, cols = assign(cost)
        ref_rows, ref_cols = linear_sum_assignment(cost)
        np.testing.assert_array_equal(rows, ref_rows)
        assert cost[rows, cols].sum() == pytest.approx(cost[ref_rows, ref_cols].sum(), abs=1e-12)
        if len(set(np.round(cost.ravel(), 12))) == cost.size:  # no ties: the optimum is unique
            np.testing.assert_array_equal(cols, ref_cols)
        shortcut += plain
    assert 100 <= shortcut < 400  # both paths were taken


def _crossing_spectra(m, N, seed, complex_modes):
    """``m`` fixed orthonormal shapes whose frequencies ``a_j + b_j s`` cross many times over ``N``
    steps, listed at each step by ascending frequency (as a spectrum kernel sorts them), with
    random phases when ``complex_modes``. The truth: mode ``j`` of step 0 sits wherever its shape
    went, ``perm[i, j] = position of the shape at step i``."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(m, m)))
    s = np.linspace(0.0, 1.0, N)
    f = 10.0 + 3.0 * rng.random(m)[None, :] + 4.0 * rng.normal(size=m)[None, :] * s[:, None]
    order = np.argsort(f, axis=1)
    modes = Q[:, order].transpose(1, 0, 2)
    if complex_modes:
        modes = modes * np.exp(2j * np.pi * rng.random((N, 1, m)))
    lam = 1j * np.take_along_axis(f, order, axis=1)
    truth = np.argsort(order, axis=1)  # position of shape j at step i
    return modes, lam, truth[:, order[0]]


def _tracked_step_by_step(modes, lam, k, weight=0.05):
    """The assignment written plainly: every step's (k, m) cost, SciPy's Hungarian algorithm."""
    from scipy.optimize import linear_sum_assignment

    from rotjax._linearization._tracking import assignment_cost

    N = lam.shape[0]
    perm = np.zeros((N, k), dtype=int)
    perm[0] = np.arange(k)
    scale = np.max(np.abs(lam))
    for i in range(1, N):
        lp = lam[i - 1, perm[i - 1]]
        pred = lp if i == 1 else 2 * lp - lam[i - 2, perm[i - 2]]
        cost = assignment_cost(modes[i - 1][:, perm[i - 1]], pred, modes[i], lam[i], weight=weight, scale=scale)
        rows, cols = linear_sum_assignment(cost)
        perm[i, rows] = cols
    return perm


@pytest.mark.parametrize("complex_modes", [False, True])
def test_track_modes_follows_shapes_through_many_crossings(complex_modes):
    """Shapes fixed, frequencies crossing (dozens of reorderings): rj.track_modes' batched checks
    and step-by-step fallback give the true positions, for all modes and for the first k only,
    and equal the plain step-by-step assignment; a shape rotating slowly into another (veering)
    is followed as the plain assignment follows it."""
    modes, lam, truth = _crossing_spectra(10, 200, 4, complex_modes)
    assert (np.diff(truth, axis=0) != 0).any(axis=1).sum() > 16  # more reordering steps than batched checks
    np.testing.assert_array_equal(rj.track_modes(modes, lam), truth)
    np.testing.assert_array_equal(rj.track_modes(modes, lam, n_modes=3), truth[:, :3])
    np.testing.assert_array_equal(rj.track_modes(modes, lam, n_modes=3), _tracked_step_by_step(modes, lam, 3))
    # veering: modes 0 and 1 (of the ordering at each step) exchange their shapes continuously
    th = np.linspace(0.0, np.pi / 2, 200)
    c, s_ = np.cos(th), np.sin(th)
    rot = np.tile(np.eye(10), (200, 1, 1))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1] = c, -s_, s_, c
    veer = modes @ rot
    for k in (None, 2, 4):
        np.testing.assert_array_equal(rj.track_modes(veer, lam, n_modes=k),
                                      _tracked_step_by_step(veer, lam, 10 if k is None else k))
    with pytest.raises(ValueError, match="n_modes"):
        rj.track_modes(modes, lam, n_modes=11)
    with pytest.raises(ValueError, match="n_modes"):
        rj.track_modes(modes, lam, n_modes=2.5)


def test_uj_pendulum_campbell_trivial_branch():
    """Exact kind along the branch from q = 0 (trivial: q stays 0, also past the pitchforks):
    frequencies are the roots of (51) without damping, lambda^2 = (-b +- sqrt(b^2 - 4c))/2,
    written by hand; stability codes per regime (Prop. 6.1 / Remark 6.2)."""
    Ix, Iy, Iz = 1.0, 0.9, 0.15
    ws = jnp.linspace(0.0, 3.0, WS.shape[0])
    cd = rj.campbell(UniversalJointPendulum(Ix, Iy, Iz), ws, n_modes=2, kind="exact")
    np.testing.assert_allclose(cd.q, 0.0, atol=1e-12)
    a1, a2, g1, g2 = (Iy - Iz) / Ix, (Ix - Iz) / Iy, 1 / Ix, 1 / Iy
    w = np.asarray(ws)
    b = g1 + g2 + (1 + a1 * a2) * w**2
    c = (g1 - a1 * w**2) * (g2 - a2 * w**2)
    mu = np.stack([(-b - np.sqrt(b * b - 4 * c)) / 2, (-b + np.sqrt(b * b - 4 * c)) / 2], 1)  # lambda^2
    ref_f = np.sort(np.sqrt(np.maximum(-mu, 0)), axis=1)
    np.testing.assert_allclose(np.sort(cd.frequencies, axis=1), ref_f, rtol=1e-10, atol=1e-12)
    ref_g = np.sqrt(np.maximum(mu, 0)).max(1)
    np.testing.assert_allclose(np.max(cd.growth_rates, axis=1), ref_g, rtol=1e-10, atol=1e-12)
    w2 = w**2
    code = np.asarray(cd.stability)
    assert np.all(code[w2 < 1 / (Ix - Iz) - 1e-3] == 0)
    assert np.all(code[(w2 > 1 / (Ix - Iz) + 1e-3) & (w2 < 1 / (Iy - Iz) - 1e-3)] == 1)
    assert np.all(code[w2 > 1 / (Iy - Iz) + 1e-3] == 2)
    assert cd.labels[0] == "stable"


def test_uj_pendulum_campbell_deformed_branch():
    """Exact kind with one guess per omega on the stable branch phi1 = 0, cos phi2 = c =
    1/((Ix - Iz) omega^2): frequencies from the hand-derived matrices there (see
    test_linearize): Ix Iy lambda^4 + (Ix K22 + Iy K11 + G12^2) lambda^2 + K11 K22 = 0."""
    Ix, Iy, Iz = 1.0, 0.9, 0.15
    ws = jnp.linspace(1.15, 2.5, WS.shape[0])
    w = np.asarray(ws)
    cc = 1 / ((Ix - Iz) * w**2)
    assert np.all(cc < 1)
    guesses = jnp.stack([jnp.zeros_like(ws), 0.9 * jnp.arccos(jnp.asarray(cc))], 1)
    cd = rj.campbell(UniversalJointPendulum(Ix, Iy, Iz), ws, n_modes=2, kind="exact", guess=guesses)
    np.testing.assert_allclose(cd.q[:, 1], np.arccos(cc), rtol=1e-9)
    K11, K22 = cc * (Ix - Iy) / (Ix - Iz), (Ix - Iz) * w**2 * (1 - cc**2)
    G12 = (Ix + Iy - Iz) * cc * w
    b, c = (Ix * K22 + Iy * K11 + G12**2) / (Ix * Iy), K11 * K22 / (Ix * Iy)
    ref = np.sort(np.sqrt(np.stack([(b - np.sqrt(b * b - 4 * c)) / 2, (b + np.sqrt(b * b - 4 * c)) / 2], 1)), 1)
    np.testing.assert_allclose(np.sort(cd.frequencies, 1), ref, rtol=1e-9)
    assert np.all(cd.stability == 0)
    # continuation from one guess follows the same branch
    cont = rj.campbell(UniversalJointPendulum(Ix, Iy, Iz), ws, n_modes=2, kind="exact", guess=guesses[0])
    np.testing.assert_allclose(cont.q, cd.q, atol=1e-9)


def test_kinds_and_batching_agree_with_pointwise():
    """Every kind's Campbell frequencies equal the per-point spectra of rj.linearize (the batched,
    compiled path against the one-at-a-time one); series order 0 is the omega = 0 spectrum."""
    model = OffsetPendulum(a=0.5, g=1.0)
    for kind in ("exact", "undeformed", "series"):
        cd = rj.campbell(model, WS, n_modes=1, kind=kind, order=6)  # order 6: test_linearize's series
        for i in (0, 30, 60):
            lin = rj.linearize(model, omega=WS[i], kind=kind, order=6)
            np.testing.assert_allclose(cd.eigenvalues[i, 0], lin.spectrum().eigenvalues[0], rtol=1e-12, atol=1e-14)
    zero = rj.campbell(model, WS, n_modes=1, kind="series", order=0)
    np.testing.assert_allclose(zero.frequencies, 1.0, rtol=1e-14)


def test_spatial_and_singular_mass():
    """Spatial model (omegas (N, 3)) along the body y axis: by hand nu^2 = (k - m w^2)/m; a
    massless node (singular M): nu^2 = k1 + k2 k3/(k2 + k3) - w^2 and only one physical mode."""
    body = RigidBodySpringMass(I1=3.0, I2=2.0, I3=1.5, k=4.0, x0=1.0)
    ws = jnp.linspace(0.0, 1.5, 7)
    om = jnp.stack([jnp.zeros_like(ws), ws, jnp.zeros_like(ws)], 1)
    cd = rj.campbell(body, om, n_modes=1, kind="exact")
    np.testing.assert_allclose(cd.frequencies[:, 0], np.sqrt(4.0 - np.asarray(ws) ** 2), rtol=1e-12)
    np.testing.assert_allclose(cd.q[:, 0], 4.0 / (4.0 - np.asarray(ws) ** 2), rtol=1e-10)
    np.testing.assert_allclose(cd.rate, ws)
    sp = rj.campbell(MasslessSpring(1.0, 2.0, 3.0), WS, n_modes=1, kind="undeformed")
    np.testing.assert_allclose(np.asarray(sp.eigenvalues[:, 0]) ** 2, np.asarray(WS) ** 2 - 2.2, rtol=1e-12, atol=1e-14)
    assert np.all(np.isinf(np.asarray(rj.linearize(MasslessSpring(), jnp.zeros(2), 0.3).eigenvalues()).imag[[0, -1]]))


def test_compare_linearizations():
    """OffsetPendulum (branch deformed at every omega != 0): exact vs undeformed vs series of
    order 0, 2, 4. Errors of the series decrease with the order inside the radius of
    convergence; order 0 is the omega = 0 frequency; the table prints."""
    model = OffsetPendulum(a=0.5, g=1.0)
    ws = jnp.linspace(0.0, 0.6, WS.shape[0])
    cmp = rj.compare_linearizations(model, ws, orders=(0, 2, 4, 6), n_modes=1)
    assert cmp.kinds == ("exact", "undeformed", "series_0", "series_2", "series_4", "series_6")
    e0, e2, e4, e6 = (cmp.rel_error[f"series_{n}"][1:, 0] for n in (0, 2, 4, 6))
    assert np.all(e2 < e0) and np.all(e4 < e2) and np.all(e6[e4 > 1e-13] < e4[e4 > 1e-13])
    # here the leaning of the branch (phi ~ a omega^2 / g) enters K at order omega^4 only:
    # undeformed = series_2 to O(omega^4), series_4 is better
    np.testing.assert_allclose(cmp.rel_error["undeformed"][:, 0], cmp.rel_error["series_2"][:, 0], rtol=1e-9, atol=1e-15)
    assert np.all(cmp.rel_error["undeformed"][1:, 0] > cmp.rel_error["series_4"][1:, 0])
    np.testing.assert_allclose(cmp.frequencies["series_0"][:, 0], 1.0, rtol=1e-14)
    np.testing.assert_allclose(cmp.rel_error["series_4"][0], 0.0, atol=1e-14)
    # error of the order-n series ~ omega^(n+2): slope over small omega
    w = np.asarray(ws)
    for n, e in ((0, e0), (2, e2)):
        sl = np.polyfit(np.log(w[1:20]), np.log(e[:19]), 1)[0]
        assert abs(sl - (n + 2)) < 0.2, (n, sl)
    text = cmp.table(every=8)
    assert "series_2" in text and "mode 1" in text
    d = cmp.as_dict()
    assert set(d) >= {"omegas", "frequencies", "rel_error", "max_rel_error"}


def test_plot():
    import matplotlib.pyplot as plt

    cd = rj.campbell(TwoOscillators(eps=0.05), WS, n_modes=2, kind="undeformed")
    ax = cd.plot(nP=(1, 2))
    assert len(ax.lines) >= 4
    ax2 = cd.plot(growth=True)
    assert ax2.get_ylabel() == "growth rate [1/s]"
    plt.close("all")


def test_bad_input():
    model = TwoOscillators()
    with pytest.raises(ValueError, match="kind"):
        rj.campbell(model, WS, kind="naive")
    with pytest.raises(ValueError, match="n_modes"):
        rj.campbell(model, WS, n_modes=0, kind="undeformed")
    assert rj.campbell(model, WS[:3], n_modes=4, kind="undeformed").frequencies.shape == (3, 2)  # clamped
    with pytest.raises(ValueError, match="omegas"):
        rj.campbell(model, jnp.ones((3, 3)), kind="undeformed")
    with pytest.raises(ValueError, match="guess"):
        rj.campbell(model, WS, guess=jnp.zeros((2, 2)))
    with pytest.raises(rj.RotjaxError, match="did not converge"):
        rj.campbell(OffsetPendulum(a=0.5), jnp.array([0.5, 5.0, 9.0]), kind="exact", guess=jnp.array([3.0]), max_steps=2)


def test_validity_is_checked_at_every_rate_not_the_first():
    """A caution raised only by a later rate of the batch still reaches the user (once), and a rate
    outside the limits anywhere in the batch is refused, naming it."""
    import warnings

    from rotjax.models import RotatingString, StringSpeedWarning

    s = RotatingString(n=4)
    ws, wc = float(s.slack_speed), float(s.critical_speed)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rj.campbell(s, [0.0, 0.5 * ws, 0.5 * (ws + wc)], n_modes=2)
    assert [c.category for c in caught] == [StringSpeedWarning]
    with pytest.raises(ValueError, match=r"omegas\[1\]"):
        rj.campbell(s, [0.0, 1.2 * wc, 0.5 * ws], n_modes=2)
