"""rotjax's XLA compile options (``rotjax/_core/_compile.py``): the probe agrees with XLA, an
option XLA does not know falls back to its defaults, ``ROTJAX_XLA_OPTIONS`` turns them off,
top-level programs carry them and nested ones do not, and they change no number.

The speed they buy is measured in ``scripts/`` and docs/performance.md, not here."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax._core import _compile
from rotjax.models import EulerBernoulliBeam, ExactBeam, Hub, PlanarChain


def _xla_accepts(options):
    """Independently of the probe: compile another program with ``options``."""
    try:
        jax.jit(lambda x: jnp.cos(x) * 3.0, compiler_options=options).lower(np.ones(3)).compile()
    except Exception:  # noqa: BLE001
        return False
    return True


def _options_of(lowered):
    # the compile options a lowered program will be compiled with (JAX keeps them privately;
    # if JAX moves them, this check fails loudly rather than passing)
    return dict(lowered.lowered._lowering._compiler_options_kvs)


@pytest.fixture
def fresh_decision():
    _compile.compiler_options.cache_clear()
    yield
    _compile.compiler_options.cache_clear()


def test_the_probe_agrees_with_xla():
    expected = dict(_compile.QUICK_COMPILE) if _xla_accepts(_compile.QUICK_COMPILE) else None
    assert _compile.compiler_options() == expected


def test_an_option_xla_does_not_know_falls_back_to_its_defaults(monkeypatch, fresh_decision):
    bogus = {"xla_no_such_option_in_any_jaxlib": True}
    assert not _xla_accepts(bogus)
    monkeypatch.setattr(_compile, "QUICK_COMPILE", bogus)
    assert _compile.compiler_options() is None
    f = _compile.filter_jit(lambda x: 2.0 * x)  # and a rotjax program still compiles and runs
    np.testing.assert_array_equal(f(jnp.arange(3.0)), [0.0, 2.0, 4.0])
    assert _options_of(f.lower(jnp.arange(3.0))) == {}


@pytest.mark.parametrize("value", ["default", "off", " OFF "])
def test_the_environment_turns_them_off(monkeypatch, fresh_decision, value):
    monkeypatch.setenv("ROTJAX_XLA_OPTIONS", value)
    assert _compile.compiler_options() is None


def test_top_level_programs_carry_the_options_and_nested_ones_do_not():
    if _compile.compiler_options() is None:
        pytest.skip("this jaxlib has no such option: XLA's defaults throughout")
    calls = []
    f = _compile.filter_jit(lambda x: calls.append(1) or jnp.sin(x) * 2.0)
    x = jnp.linspace(0.0, 1.0, 4)
    assert _options_of(f.lower(x)) == _compile.QUICK_COMPILE
    want = np.sin(np.linspace(0.0, 1.0, 4)) * 2.0
    np.testing.assert_allclose(f(x), want, rtol=1e-15)
    # inside a user's jit (traced arguments), and inside one with concrete arguments only (JAX
    # refuses compile options on any nested jit; the outer program's apply)
    np.testing.assert_allclose(jax.jit(lambda y: f(y) + 1.0)(x), want + 1.0, rtol=1e-15)
    np.testing.assert_allclose(jax.jit(lambda: f(jnp.linspace(0.0, 1.0, 4)))(), want, rtol=1e-15)
    np.testing.assert_allclose(jax.vmap(f)(x), want, rtol=1e-15)
    np.testing.assert_allclose(jax.grad(lambda y: f(y).sum())(x), 2.0 * np.cos(np.asarray(x)), rtol=1e-15)
    # a public entry point's program (the eager operators run one compiled program)
    from rotjax._linearization._operators import about_jit

    m = PlanarChain(3)
    lowered = about_jit.lower(m, m.undeformed(), jnp.asarray(1.0), "prescribed", "undeformed")
    assert _options_of(lowered) == _compile.QUICK_COMPILE


MODELS = {
    "chain": lambda: PlanarChain(8),
    "exact-beam": lambda: ExactBeam(n=4, degree=2, EA=1e4, GA=1e4, rhoI=1e-3, hub=Hub(radius=0.2)),
    "euler-bernoulli": lambda: EulerBernoulliBeam(n=4, EA=1e4, hub=Hub(radius=0.2)),
}


@pytest.mark.parametrize("name", list(MODELS))
def test_both_emitters_give_the_same_operators(name):
    # XLA's two CPU code generators, chosen explicitly per program (the default selection's
    # XLA_FLAGS pick one for every program; these override it both ways)
    newer, older = {"xla_cpu_use_fusion_emitters": True}, {"xla_cpu_use_fusion_emitters": False}
    if not (_xla_accepts(newer) and _xla_accepts(older)):
        pytest.skip("this jaxlib has one CPU code generator")
    model = MODELS[name]()
    q = model.undeformed() + 0.01 * jnp.sin(jnp.arange(model.n_dof, dtype=jnp.float64))

    def operators(q, omega):
        return (rj.mass_matrix(model, q, omega), rj.gyroscopic_matrix(model, q, omega),
                rj.stiffness_matrix(model, q, omega), rj.acceleration(model, q, 0.1 * q, omega))

    a = jax.jit(operators, compiler_options=newer)(q, 1.3)
    b = jax.jit(operators, compiler_options=older)(q, 1.3)
    for x, y in zip(a, b):
        x, y = np.asarray(x), np.asarray(y)
        assert np.all(np.isfinite(x))
        # measured: bitwise equal; allowed: a few roundings of the largest entry
        assert np.max(np.abs(x - y)) <= 8 * np.finfo(np.float64).eps * np.max(np.abs(x))
