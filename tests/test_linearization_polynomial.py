"""Campbell diagrams about a fixed point from three Hessians (rotjax._linearization._polynomial):
the operators about a fixed point are a quadratic polynomial in the rate for every model of the
zoo, the interpolated batch equals one Hessian per rate to round-off, and a model that is not
quadratic in the rate (or spatial rates off one ray) gets one Hessian per rate, with the closed
form."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import rotjax as rj
from rotjax._core._validate import as_param
from rotjax._linearization._operators import undeformed_state
from rotjax._linearization._operators import Linearization
from rotjax._linearization._polynomial import _node_operators, quadratic_about
from rotjax._linearization._targets import _batch_about

from test_simulate_zoo import ZOO  # the zoo's small instances (one registry)


def _rates(model, w, n=9):
    s = jnp.linspace(0.0, 1.5, n)
    return s[:, None] * jnp.asarray(w)[None, :] if model.spatial else s * w


def _relative_errors(a, b):
    pairs = zip((a.M, a.C, a.G, a.K), (b.M, b.C, b.G, b.K))
    return [float(np.max(np.abs(np.float64(x) - np.float64(y)))) / max(float(np.max(np.abs(y))), 1e-300)
            for x, y in pairs]


def test_every_zoo_model_is_quadratic_in_the_rate():
    """Undeformed linearisation of every zoo model, prescribed rotation (and free rotation for a
    disc, a chain and a beam): the polynomial path is taken, keeps the rates as given, and equals
    one Hessian per rate (the operators of rj.linearize, here at four rates that are not nodes,
    through the path's own compiled program: nothing more to compile) to 1e-14 of each matrix
    (measured: 2.2e-16 at most)."""
    free_too = ("RadialSpringDisc", "PlanarChain", "InextensibleBeam(chain)")
    for name, (factory, w, _) in ZOO.items():
        model = factory()
        q0 = undeformed_state(model)
        ws = _rates(model, w)
        for rotation in ("prescribed", "free") if name in free_too else ("prescribed",):
            fast = quadratic_about(model, q0, ws, rotation, "undeformed")
            assert fast is not None, (name, rotation)
            np.testing.assert_array_equal(fast.omega, ws)
            assert fast.kind == "undeformed" and fast.rotation == rotation
            pick = np.array([1, 3, 5, 8])  # rates 0.1875 w ... 1.5 w; the nodes are -h, 0, h, h/sqrt(3)
            s = jnp.linspace(0.0, 1.5, ws.shape[0])[pick]
            direction = None if not model.spatial else jnp.asarray(w) / jnp.linalg.norm(jnp.asarray(w))
            scale = 1.0 if not model.spatial else float(jnp.linalg.norm(jnp.asarray(w)))
            x = s * (w if not model.spatial else scale)
            M, C, G, K = _node_operators(model, q0, x, direction, rotation, "undeformed")
            ref = Linearization(M, C, G, K, q0, x, kind="undeformed", rotation=rotation)
            got = jax.tree_util.tree_map(lambda a: a[pick], fast)
            errs = _relative_errors(got, ref)
            assert max(errs) < 1e-14, (name, rotation, errs)


class QuarticPendulum(rj.AbstractModel):
    r"""A pendulum in the rotating plane with a rate-dependent potential (test only):
    :math:`L = \tfrac12\dot\phi^2 + \tfrac12\omega^2\sin^2\phi + g\cos\phi - \tfrac12\epsilon\omega^4\phi^2`.
    About ``phi = 0``: :math:`K = g - \omega^2 + \epsilon\omega^4`, frequency :math:`\sqrt K`."""

    g: jax.Array = eqx.field(converter=as_param, default=1.0)
    eps: jax.Array = eqx.field(converter=as_param, default=0.0)

    def lagrangian(self, q, qdot, omega):
        phi = q[0]
        return (0.5 * qdot[0] ** 2 + 0.5 * omega**2 * jnp.sin(phi) ** 2 + self.g * jnp.cos(phi)
                - 0.5 * self.eps * omega**4 * phi**2)

    def undeformed(self):
        return jnp.zeros(1, dtype=jnp.result_type(self.g))


def test_a_rate_dependent_potential_gets_one_hessian_per_rate():
    """The check at h / sqrt(3) sees an omega^4 term of relative size 7e-7 (eps = 1e-6, h = 0.9) and
    falls back; both paths give the closed form sqrt(g - omega^2 + eps omega^4) to 1e-13."""
    ws = jnp.linspace(0.0, 0.9, 11)
    w = np.asarray(ws)
    for eps, polynomial in ((0.0, True), (1e-6, False)):
        model = QuarticPendulum(g=1.0, eps=eps)
        got = quadratic_about(model, undeformed_state(model), ws, "prescribed", "undeformed")
        assert (got is not None) == polynomial, eps
        cd = rj.campbell(model, ws, n_modes=1, kind="undeformed")
        np.testing.assert_allclose(cd.frequencies[:, 0], np.sqrt(1.0 - w**2 + eps * w**4), rtol=1e-13, atol=0)


def test_spatial_rates_off_a_ray_get_one_hessian_per_rate():
    """RigidBodySpringMass: rates along one ray use the polynomial (the rates kept as given); rates
    that change direction do not; the Campbell diagram is the same either way to 1e-13."""
    model = rj.models.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0)
    q0 = undeformed_state(model)
    s = jnp.linspace(0.1, 1.0, 7)
    on_ray = s[:, None] * jnp.array([1.0, 0.3, 0.2])
    off_ray = on_ray.at[:, 1].set(0.3 * s**2)
    assert quadratic_about(model, q0, on_ray, "prescribed", "undeformed") is not None
    assert quadratic_about(model, q0, off_ray, "prescribed", "undeformed") is None
    for ws in (on_ray, off_ray):
        cd = rj.campbell(model, ws, n_modes=1, kind="undeformed", track=False)
        ref = _batch_about(model, jnp.broadcast_to(q0, (7, 1)), ws, "prescribed", "undeformed")
        np.testing.assert_allclose(cd.eigenvalues[:, 0] ** 2, -ref.K[:, 0, 0] / ref.M[:, 0, 0], rtol=1e-13)


def test_float32():
    """float32: the polynomial path (tolerance 16 n eps_32) is taken for the planar pendulum about
    its hanging point and for PlanarChain(8) about its undeformed shape, and agrees with the
    per-rate Hessians to 4 eps_32 of each matrix (measured: 0 and 1.4 eps_32)."""
    f32 = lambda v: jnp.asarray(v, jnp.float32)
    ws = jnp.linspace(0.0, 2.0, 9, dtype=jnp.float32)
    pendulum = rj.models.PlanarPendulum(Ix=f32(1.0), Iy=f32(2.0), Iz=f32(0.5))
    chain = rj.models.PlanarChain(8, l=f32(1 / 8), m=f32(1 / 8), k=f32(1 / 8), g=f32(1.0))
    for model, q, kind in ((pendulum, jnp.zeros(1, jnp.float32), "point"),
                           (chain, undeformed_state(chain), "undeformed")):
        fast = quadratic_about(model, q, ws, "prescribed", kind)
        assert fast is not None and fast.K.dtype == jnp.float32
        ref = _batch_about(model, jnp.broadcast_to(q, (9, model.n_dof)), ws, "prescribed", kind)
        assert max(_relative_errors(fast, ref)) <= 4 * float(jnp.finfo(jnp.float32).eps)
