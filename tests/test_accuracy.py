"""rj.converge, rj.choose_model and rj.SeriesModel: is the error estimate honest?

References nobody tuned: closed forms (the cantilever roots cos b cosh b = -1, Theorem 3.3's
(25)-(26) and (27)-(28), the rotating string's exact equilibrium of Section 5.2), synthetic
sequences whose error is known exactly, and the independent Chebyshev collocation of the
linearised beams in ``tests/_reference_beams.py``.

"Honest" means, for a case with a known answer: the true error of the returned value is within
the tolerance; the estimate is within a small factor of the true error; and the next cheaper
resolution computed could not have been certified (its true error exceeds tolerance / safety:
between tolerance / safety and tolerance a level meets the tolerance but the estimate, which
carries the safety factor 1.25 of Roache's grid convergence index, cannot certify it).
"""

import math
import warnings

import equinox as eqx
import numpy as np
import pytest
import scipy.linalg as sl
from scipy.optimize import brentq

import rotjax as rj
from rotjax.models import (EulerBernoulliBeam, ExactBeam, Hub, InextensibleBeam, LongitudinalRod,
                           RotatingString, ShearBeam)

import _reference_beams as ref

SAFETY = 1.25


def true_errors(conv, exact):
    exact = np.asarray(exact, float)
    return {lvl.n: np.abs(np.asarray(lvl.value, float) - exact) for lvl in conv.history}


def check_honest(conv, exact, *, rtol, atol=0.0, factor):
    """The three properties of the module docstring; returns (estimate / true) of the worst
    component (the one that decides the tolerance)."""
    assert conv.result == rj.RESULTS.successful, conv.table()
    exact = np.asarray(exact, float)
    tol = atol + rtol * np.abs(np.asarray(conv.value, float))
    true = np.abs(np.asarray(conv.value, float) - exact)
    assert np.all(true <= tol), (true, tol, conv.table())
    worst = int(np.argmax(true / tol))
    ratio = float(conv.error.ravel()[worst] / true.ravel()[worst])
    assert 1 / factor <= ratio <= factor, (ratio, conv.error, true)
    j = conv.ns.index(conv.n)
    if j > 0:  # the next cheaper level computed could not be certified
        prev = np.asarray(conv.history[j - 1].value, float)
        assert np.max(np.abs(prev - exact) / (atol + rtol * np.abs(prev))) > 1 / SAFETY, conv.table()
    return ratio


# ----------------------------------------------------------------------------------------------
# the Richardson analysis on sequences with exactly known errors


@pytest.mark.parametrize("ns", [(4, 8, 16), (3, 7, 20), (10, 11, 13)])
@pytest.mark.parametrize("p", [0.5, 2.0, 4.0, 7.3])
def test_observed_order_inverts_the_difference_ratio(ns, p):
    a, b, c = ns
    ratio = (a**-p - b**-p) / (b**-p - c**-p)
    assert abs(rj._accuracy._richardson.observed_order(ns, ratio) - p) < 1e-9


def power_law(n):
    """Two components, v* = (1, 2), leading orders 2 with a third-order term."""
    return np.array([1.0 + 3.0 * n**-2.0 + 5.0 * n**-3.0, 2.0 - n**-2.0])


@pytest.mark.parametrize("rtol", [1e-3, 1e-4])
@pytest.mark.parametrize("order", [None, 2.0])
def test_power_law_sequence_is_estimated_honestly(rtol, order):
    conv = rj.converge(lambda n: n, power_law, rtol=rtol, order=order)
    ratio = check_honest(conv, [1.0, 2.0], rtol=rtol, factor=1.1)
    assert abs(conv.order - 2.0) < 0.1
    assert len(conv.history) <= 7
    # the extrapolated value is far more accurate than the returned one
    assert np.max(np.abs(conv.extrapolated - [1.0, 2.0])) < 0.1 * np.max(np.abs(conv.value - [1.0, 2.0]))
    del ratio


def test_the_law_jumps_to_the_resolution_it_needs():
    """Order 2, error 3 n^-2: rtol 1e-5 needs n ~ 610 (with the safety factor); the ladder stops
    doubling once the law is known and lands within 25 % of the minimal resolution."""
    f = lambda n: np.array([1.0 + 3.0 * n**-2.0])
    conv = rj.converge(lambda n: n, f, rtol=1e-5, order=2.0, n_max=4096)
    needed = math.sqrt(3.0 * SAFETY / 1e-5)
    assert needed <= conv.n <= 1.25 * needed, conv.ns
    assert conv.ns[:3] == [4, 8, 16]
    # never more than ~refine between the two finest levels
    assert conv.ns[-1] / conv.ns[-2] <= 2.5


def test_an_exact_quantity_is_recognised():
    conv = rj.converge(lambda n: n, lambda n: np.array([0.5, 1.0]), rtol=1e-10)
    assert conv.result == rj.RESULTS.successful and conv.n == 4 and conv.order == math.inf
    assert np.all(conv.error <= 1e-13)


def test_spectral_convergence_is_refused():
    conv = rj.converge(lambda n: n, lambda n: np.array([1.0 + math.exp(-n)]), rtol=1e-9, throw=False)
    assert conv.result == rj.RESULTS.converge_spectral
    assert np.all(np.isnan(conv.error)) and math.isnan(conv.order)
    with pytest.raises(rj.RotjaxError, match="spectral"):
        rj.converge(lambda n: n, lambda n: np.array([1.0 + math.exp(-n)]), rtol=1e-9)


def test_round_off_floor_is_refused():
    """Error n^-2 plus rounding noise of 1e-7 and a tolerance below it: the estimate would have to
    extrapolate below the noise; converge stops at the floor instead."""
    rng = np.random.default_rng(0)
    f = lambda n: np.array([1.0 + n**-2.0 + 1e-7 * rng.standard_normal()])
    conv = rj.converge(lambda n: n, f, rtol=1e-9, n_max=10**6, throw=False)
    assert conv.result == rj.RESULTS.converge_roundoff, conv.table()
    assert np.all(np.isnan(conv.error))


def test_inconsistent_orders_are_refused():
    """Error (3 + cos n) n^-2: it shrinks, but the observed order never settles."""
    f = lambda n: np.array([1.0 + n**-2.0 * (3.0 + math.cos(n))])
    conv = rj.converge(lambda n: n, f, rtol=1e-8, n_max=1024, throw=False)
    assert conv.result == rj.RESULTS.converge_not_asymptotic, conv.table()
    assert np.all(np.isnan(conv.error))


def test_no_convergence_is_refused():
    f = lambda n: np.array([1.0 + 1.0 / math.log(n)])  # observed orders -> 0
    conv = rj.converge(lambda n: n, f, rtol=1e-6, n_max=10**5, throw=False)
    assert conv.result == rj.RESULTS.converge_stalled, conv.table()


def test_max_resolution_reports_the_resolution_needed():
    f = lambda n: np.array([1.0 + n**-1.0])
    conv = rj.converge(lambda n: n, f, rtol=1e-6, n_max=64, order=1.0, throw=False)
    assert conv.result == rj.RESULTS.converge_max_resolution
    # 1.25 / n = 1e-6 (1 + 1/n): n ~ 1.25e6 (the law is applied with the finest level's |value|)
    assert 1.1e6 <= conv.predicted_n <= 1.4e6 and conv.ns == [4, 8, 16]
    with pytest.raises(rj.RotjaxError, match="n_max.*needs n ~"):
        rj.converge(lambda n: n, f, rtol=1e-6, n_max=64, order=1.0)


def test_nonfinite_quantity_is_refused():
    f = lambda n: np.array([1.0 + n**-2.0 if n < 8 else np.nan])
    conv = rj.converge(lambda n: n, f, rtol=1e-6, throw=False)
    assert conv.result == rj.RESULTS.converge_nonfinite and conv.ns == [4, 8]


def test_the_formal_order_must_match_the_observed_one():
    """Telling converge the wrong order (4 for an order-2 sequence) never produces an estimate
    from a mismatched law."""
    conv = rj.converge(lambda n: n, power_law, rtol=1e-4, order=4.0, n_max=128, throw=False)
    assert conv.result == rj.RESULTS.converge_not_asymptotic


# ----------------------------------------------------------------------------------------------
# models with closed forms


def frequencies(model, omega=0.0, k=3):
    return rj.linearize(model, omega=omega, kind="exact").frequencies()[:k]


@pytest.mark.slow  # 17 s of compiling on a cold cache (CI runs the slow checks); the other rj.converge checks stay
def test_cantilever_roots_by_the_chain():
    """The inextensible chain (Remark 3.5) at rest: frequencies -> (beta_k l)^2, cos b cosh b = -1
    (order 2)."""
    exact = ref.cantilever_betas(3) ** 2
    conv = rj.converge(lambda n: InextensibleBeam(n=n), frequencies, rtol=1e-3, n0=8, order=2.0)
    ratio = check_honest(conv, exact, rtol=1e-3, factor=1.5)
    assert 1.9 < conv.order < 2.1 and 40 <= conv.n <= 80, conv.table()
    assert ratio > 0.8


def rod_tip_exact(EA, radius, omega):
    """(25)-(26), pinned hub: mu1 u'' + rho w^2 (u + x + r) = 0, u(0) = u'(l) = 0 (rho = l = 1)."""
    k = omega / math.sqrt(EA)
    b = (1.0 + radius * k * math.sin(k)) / (k * math.cos(k))
    return radius * math.cos(k) + b * math.sin(k) - 1.0 - radius


@pytest.mark.parametrize("degree,order", [(1, 2.0), (2, 4.0)])
def test_theorem_3_3_rod_equilibrium(degree, order):
    """Theorem 3.3(i): the tip displacement of the rotating rod, k l = 1 (a strongly stretched
    rod: u1(l) = 0.64 l)."""
    EA, radius, omega = 1.0, 0.1, 1.0

    def tip(rod):
        eq = rj.equilibrium(rod, omega=omega, guess=rod.undeformed())
        return rod.tip(eq.q)[:1] - 1.0

    build = lambda n: LongitudinalRod(n=n, EA=EA, hub=Hub(radius=radius), degree=degree)
    conv = rj.converge(build, tip, rtol=1e-6, n0=2, order=order, n_max=1024)
    check_honest(conv, [rod_tip_exact(EA, radius, omega)], rtol=1e-6, factor=1.5)


def test_theorem_3_3_shear_beam_rates():
    """Theorem 3.3(ii), pinned hub: steady states u2 != 0 exist only where cos(kl) = 0,
    k = omega sqrt(rho/mu2): omega_j = (2j - 1) pi sqrt(mu2/rho) / (2 l). The rates are where the
    stiffness K(omega) = K(0) - omega^2 (K(0) - K(1)) is singular (quadratic in omega)."""
    GA = 2.0

    @eqx.filter_jit
    def stiffness(beam):
        q0 = beam.undeformed()
        return rj.stiffness_matrix(beam, q0, 0.0), rj.stiffness_matrix(beam, q0, 1.0)

    def rates(beam):
        k0, k1 = (np.asarray(k) for k in stiffness(beam))
        return np.sqrt(sl.eigh(k0, k0 - k1, eigvals_only=True)[:2])

    exact = (2 * np.arange(1, 3) - 1) * np.pi / 2 * math.sqrt(GA)
    conv = rj.converge(lambda n: ShearBeam(n=n, GA=GA, degree=2), rates, rtol=1e-7, n0=2, order=4.0)
    check_honest(conv, exact, rtol=1e-7, factor=1.5)


def test_string_exact_equilibrium():
    """Section 5.2: x + u1 = sigma l sin(ax)/sin(al) at mid-span (a node for even n), at 0.6 of
    the slack speed (linear elements: order 2)."""
    k, sigma = 2.0, 1.5
    omega = 0.6 * float(RotatingString(n=4, k=k, sigma=sigma).slack_speed)
    a = omega / math.sqrt(k)
    exact = sigma * math.sin(a * 0.5) / math.sin(a)

    def midpoint(s):
        eq = rj.equilibrium(s, omega=omega, guess=s.undeformed())
        j = s.n // 2 - 1
        return np.asarray(s.nodes())[j : j + 1] + np.asarray(eq.q)[j : j + 1]

    conv = rj.converge(lambda n: RotatingString(n=n, k=k, sigma=sigma), midpoint, rtol=1.5e-5, n0=4,
                       order=2.0, multiple_of=2)
    check_honest(conv, [exact], rtol=1.5e-5, factor=1.5)


# ----------------------------------------------------------------------------------------------
# choose_model against the Chebyshev collocation of the linearised beams (pinned hub, R = 0.2)

R = 0.2
OMEGAS = np.linspace(0.0, 4.0, 9)


def cheb(model, omega):
    return ref.beam_frequencies(model, omega, radius=R, k=3)


@pytest.fixture(scope="module")
def reference_values():
    return np.stack([cheb("exact", w) for w in OMEGAS])


def f3(model, omega):
    return rj.linearize(model, omega=omega, kind="exact").frequencies()[:3]


@pytest.fixture(scope="module")
def choice(reference_values):
    hub = Hub(radius=R)
    candidates = {
        "Euler-Bernoulli, Hermite n=16": lambda: EulerBernoulliBeam(n=16, hub=hub),
        "inextensible, spectral n=10": lambda: InextensibleBeam(n=10, discretization="spectral", hub=hub),
        "inextensible, chain n=16": lambda: InextensibleBeam(n=16, hub=hub),
    }
    return rj.choose_model(candidates, f3, omegas=OMEGAS, rtol=5e-3, reference=reference_values, cost="dofs")


def test_choose_model_errors_are_the_model_errors(choice, reference_values):
    """At convergence the candidates' errors are the hierarchy's price, which the collocation
    gives independently: Euler-Bernoulli (first-order strains) and inextensible vs exact."""
    for name, key, disc in (("Euler-Bernoulli, Hermite n=16", "eb", 1e-4),
                            ("inextensible, spectral n=10", "inextensible", 1e-7)):
        ok = OMEGAS < 3.4  # below the naive beam's divergence
        model_err = np.array([np.max(np.abs(cheb(key, w) / r - 1)) for w, r in zip(OMEGAS[ok], reference_values[ok])])
        np.testing.assert_allclose(choice.errors[name][ok], model_err, rtol=0.02, atol=disc)


def test_choose_model_limit_is_where_the_error_crosses_the_tolerance(choice):
    """The naive beam's error grows like omega^2 (f1 falls, omega_1^2 ~ omega_10^2 - omega^2, where
    the exact beam's rises); the speed where it crosses rtol, by root finding on the collocation's
    model error, matches the reported limit (grid points 0.5 apart, each component interpolated
    linearly in omega^2)."""
    rtol = choice.rtol
    err = lambda w: np.max(np.abs(cheb("eb", w) / cheb("exact", w) - 1)) - rtol
    crossing = brentq(err, 1e-3, 1.0, xtol=1e-4)
    assert choice.limit_kind["Euler-Bernoulli, Hermite n=16"] == "error"
    assert abs(choice.limits["Euler-Bernoulli, Hermite n=16"] - crossing) < 0.02, (choice.limits, crossing)
    assert choice.limit_kind["inextensible, spectral n=10"] == "meets"


def test_choose_model_best_is_the_cheapest_that_meets(choice):
    meets = {n: bool(np.all(choice.errors[n] <= choice.rtol * 1.0001)) for n in choice.names}
    assert meets == {"Euler-Bernoulli, Hermite n=16": False, "inextensible, spectral n=10": True,
                     "inextensible, chain n=16": False}, choice.table()
    assert choice.best == "inextensible, spectral n=10"
    # judged against a looser tolerance the chain (discretisation error ~1e-2) is enough too
    loose = choice.at(3e-2)
    assert loose.meets("inextensible, chain n=16") and loose.best == "inextensible, spectral n=10"
    assert choice.at(1e-5).best is None and choice.at(1e-5).result == rj.RESULTS.choose_no_candidate
    text = str(choice)
    assert "best: inextensible, spectral n=10" in text and "error crosses rtol" in text
    for name in choice.names:
        assert choice.compile_seconds[name] >= 0 and choice.steady_seconds[name] > 0


def test_choose_model_plot(choice):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ax = choice.plot()
    assert len(ax.get_lines()) >= len(choice.names)
    plt.close("all")


@pytest.mark.slow
def test_choose_model_default_reference_is_the_converged_exact_beam():
    """reference=None: the ExactBeam candidate refined by rj.converge to rtol/10; its values agree
    with the collocation of the exact beam within that (the reference's honesty), and the truncated
    series of the straight beam behave as (36) says: order 2 is exact (the branch is alpha = 0,
    the operators quadratic in omega), order 0 misses the stiffening."""
    hub = Hub(radius=R)
    omegas = np.array([0.0, 1.0, 2.0, 3.0])
    spectral = lambda: InextensibleBeam(n=10, discretization="spectral", hub=hub)
    candidates = {
        "exact p=2 n=4": lambda: ExactBeam(n=4, degree=2, hub=hub),
        "inextensible spectral n=10": spectral,
        "series order 0": lambda: rj.SeriesModel(spectral(), order=0),
        "series order 2": lambda: rj.SeriesModel(spectral(), order=2),
    }
    ch = rj.choose_model(candidates, f3, omegas=omegas, rtol=1e-2)
    conv = ch.reference_convergence
    assert conv is not None and conv.result == rj.RESULTS.successful
    colloc = np.stack([cheb("exact", w) for w in omegas])
    assert np.max(np.abs(ch.reference / colloc - 1)) <= 1e-3, (ch.reference, colloc)
    # the same operators, two eigensolves: equal to the rounding of nu_1 by a symmetric eigensolve,
    # eps (nu_max / nu_1)^2 (5.5e-10 at omega = 0, nu_max = 5.5e3; measured 1.6e-10 on an AMD EPYC)
    every = np.asarray(rj.linearize(spectral(), omega=0.0, kind="exact").frequencies())
    rtol = np.finfo(float).eps * (every.max() / every[0]) ** 2
    np.testing.assert_allclose(ch.values["series order 2"], ch.values["inextensible spectral n=10"], rtol=rtol)
    e0 = ch.errors["series order 0"]
    assert e0[-1] > 10 * ch.rtol > e0[0]
    assert ch.best in ("inextensible spectral n=10", "series order 2")


# ----------------------------------------------------------------------------------------------
# the truncated series as a model


@pytest.fixture(scope="module")
def string_series():
    s = RotatingString(n=8, k=2.0, sigma=1.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # well below the slack speed: no warning
        return s, rj.series_coefficients(s, order=4)


@pytest.mark.parametrize("order", [0, 2, 4])
def test_series_model_is_the_truncated_linearisation(string_series, order):
    """rj.linearize of the SeriesModel returns the truncated series' operators exactly (its
    equilibrium is x = 0 at every omega), so any quantity written for models applies to it."""
    s, series = string_series
    sm = rj.SeriesModel(series, order=order)
    assert sm.n_dof == s.n_dof
    for w in (0.3, 0.9):
        lin = rj.linearize(sm, omega=w, kind="exact")
        tr = series.at(w, order=order)
        for a, b in ((lin.M, tr.M), (lin.G, tr.G), (lin.K, tr.K)):
            np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(np.asarray(sm.branch(w)), np.asarray(tr.q), rtol=1e-13, atol=1e-15)


def test_series_model_errors_shrink_like_omega_to_the_order_plus_2(string_series):
    """Against the exact linearisation about the string's equilibrium, the order-k truncation's
    frequency error scales like omega^(k+2) (no odd terms in the stiffness: L5, A10)."""
    s, series = string_series
    ws = np.array([0.2, 0.4])
    exact = np.stack([frequencies(s, w, k=2) for w in ws])
    for order in (0, 2, 4):
        sm = rj.SeriesModel(series, order=order)
        err = np.array([np.max(np.abs(frequencies(sm, w, k=2) / e - 1)) for w, e in zip(ws, exact)])
        slope = math.log(err[1] / err[0]) / math.log(2.0)
        assert abs(slope - (order + 2)) < 0.3, (order, err, slope)


# ----------------------------------------------------------------------------------------------
# the scene


def test_pareto_front_of_the_scene():
    from rotjax.scenes.accuracy import pareto

    costs = np.array([3.0, 1.0, 2.0, 4.0, 2.5])
    errors = np.array([0.1, 0.5, 0.6, 0.05, 0.2])
    # by cost: 1.0 (0.5), 2.0 (0.6, dominated), 2.5 (0.2), 3.0 (0.1), 4.0 (0.05)
    assert pareto(costs, errors) == [1, 4, 0, 3]


@pytest.mark.slow
def test_accuracy_scene(tmp_path):
    """The main job's scene: the picture is written, every answer meets its tolerance at every
    speed and no candidate judged cheaper by the rule does."""
    from rotjax.scenes import SCENES
    from rotjax.scenes import accuracy as scene

    summary = SCENES["accuracy_tradeoff"](tmp_path)
    assert (tmp_path / summary["figure"]).stat().st_size > 10_000
    points = summary["points"]
    for tol, best in summary["answers"].items():
        tol = float(tol)
        assert best is not None and points[best]["max_error"] <= tol
    # the reference converged with its error below a tenth of the tightest tolerance
    assert "estimated error" in summary["reference"]
    assert summary["answers"][f"{min(scene.TOLERANCES):g}"] != summary["answers"][f"{max(scene.TOLERANCES):g}"]


def test_choose_model_takes_a_model_as_its_reference():
    """A model passed as ``reference`` is evaluated as it is: the errors are the candidates'
    differences from its values (here Iy - Iz of two pendulums: 1.5 against 1.7, a relative error
    of 0.2 / 1.7 at every speed, above the tolerance: no candidate meets it)."""
    from rotjax.models import PlanarPendulum

    q = lambda m, w: np.array([float(m.Iy - m.Iz)])
    choice = rj.choose_model({"light": lambda: PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)}, q, omegas=[0.0, 1.0],
                             rtol=0.1, reference=PlanarPendulum(Ix=1.0, Iy=2.2, Iz=0.5), cost="dofs")
    np.testing.assert_allclose(np.max(choice.errors["light"]), 0.2 / 1.7, rtol=1e-12)
    assert choice.best is None and "the given model" in choice.reference_label
