r"""The compiled kernels of :func:`rotjax.continuation`.

* the **point kernel**: Newton's corrector on the pseudo-arclength system, the tangent, the
  bordered determinant and the stiffness eigenvalues of the corrected point, and the test
  functions of any detector that needs its own (:class:`Point`);
  (it also evaluates the Jacobian at a given point, ``frozen``, and the linearisation matrices
  and momentum of a kept point, ``linearize``: one compilation of the model's derivatives);
* the **family probe**: equilibria on the null plane of a degenerate point.

Each is compiled once per model *type* and static structure: parameter values, the range and
the axis are arguments, so a new model of the same type and size reuses the compiled programs.

The unknowns are **scaled**: ``v = (q, s)`` at prescribed rate, ``v = (q, omega, s)`` at
prescribed momentum, the parameter being ``origin + scale * s``. Arclength, tolerances and
steps are measured in ``v``: the state in its own units, the parameter in units of ``scale``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl
import numpy as np

from .._core import _mechanics as mech
from .._core import _traces
from .._core._compile import compiler_options, jit
from .._core._host import to_device
from .._core._model import AbstractModel
from .._linearization import _linearize as lin
from .._linearization._routh import free_linearization

class Problem(eqx.Module):
    """A continuation problem: ``model`` with its equilibrium equations in the scaled unknowns
    ``v`` (see the module docstring). ``kind`` is ``'omega'`` or ``'momentum'``; ``axis`` the
    unit 3-vector of ``omega`` for spatial models (``None`` for planar ones)."""

    model: AbstractModel
    axis: jax.Array | None
    origin: jax.Array
    scale: jax.Array
    kind: str = eqx.field(static=True)

    def parameter(self, v):
        """The continuation parameter (``omega`` or the momentum) at ``v``."""
        return self.origin + self.scale * v[-1]

    def unscaled(self, v):
        """``v`` with the parameter in its own units."""
        return v.at[-1].set(self.parameter(v))

    def state(self, v):
        """``(q, omega)`` at ``v``; ``omega`` is the scalar rate (along ``axis`` in space)."""
        if self.kind == "omega":
            return v[:-1], self.parameter(v)
        return v[:-2], v[-2]

    def rate(self, w):
        """The model's ``omega`` argument for the scalar rate ``w``."""
        return w if self.axis is None else w * self.axis

    def residual(self, v):
        """``F(v)``: the equilibrium equations (and ``dL/domega - M`` at fixed momentum)."""
        q, w = self.state(v)
        f = mech.equilibrium_residual(self.model, q, self.rate(w))
        if self.kind == "omega":
            return f
        m = mech.rest_momentum(self.model, q, w) - self.parameter(v)
        return jnp.concatenate([f, jnp.reshape(m, (1,))])

    def stiffness(self, jac):
        """The stiffness from the Jacobian ``F_v``: ``K = F_q`` at prescribed rate; at fixed
        momentum the Schur complement eliminating ``omega`` (the Hessian of the amended
        potential)."""
        n = jac.shape[0] if self.kind == "omega" else jac.shape[0] - 1
        k = jac[:n, :n]
        if self.kind == "momentum":
            k = k - jnp.outer(jac[:n, n], jac[n, :n]) / jac[n, n]
        return 0.5 * (k + k.T)

    def validity(self, v):
        """The model's verdict (:class:`rotjax.Validity`) on the rotation rate at ``v``."""
        return self.model.validity(self.rate(self.state(v)[1]))

    def linearization(self, v) -> lin.Linearization:
        """The linearisation about the point: the usual one at prescribed rate, the Routh-reduced
        one (:func:`rotjax.free_linearization`) at fixed momentum."""
        q, w = self.state(v)
        if self.kind == "omega":
            return lin.linearize(self.model, q, self.rate(w))
        return free_linearization(self.model, q, w)

    def momentum(self, v):
        """``dL/domega`` at the point (``nan`` for spatial models)."""
        q, w = self.state(v)
        if self.kind == "momentum":
            return self.parameter(v)
        if self.axis is not None:
            return jnp.array(jnp.nan, v.dtype)
        return mech.rest_momentum(self.model, q, w)


class PointData(eqx.Module):
    """What a detector's test function sees of a corrected point (inside the point kernel)."""

    problem: Problem
    u: jax.Array
    tangent: jax.Array
    jacobian: jax.Array
    stiffness: jax.Array


def _pytree(cls):
    """A frozen dataclass registered as a pytree: the host loop reads the fields of every point
    dozens of times, and a plain dataclass attribute costs a fraction of an ``eqx.Module``'s."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    return jax.tree_util.register_dataclass(cls, data_fields=names, meta_fields=[])


@_pytree
class Point:
    """A corrected point of a branch, in scaled unknowns (numpy leaves on the host).

    ``u`` ``(m,)`` the unknowns; ``tangent`` ``(m,)`` the unit tangent, oriented along the
    reference direction it was computed with; ``det`` the bordered determinant
    ``det [F_u; tangent^T]`` (its sign changes at simple branch points, not at folds);
    ``stiffness`` ``(n,)`` the eigenvalues of the stiffness, ascending; ``jacobian``
    ``(m - 1, m)`` ``F_u``; ``tests`` the values of the detectors' own test functions (by kind);
    ``converged`` and ``newton_steps`` the corrector's outcome; ``valid`` whether the rotation
    rate is inside the model's validity limits (:meth:`rotjax.AbstractModel.validity`);
    ``matrices`` the linearisation about the point (a :class:`Matrices`, when asked for;
    ``None`` otherwise).
    """

    u: Any
    tangent: Any
    det: Any
    stiffness: Any
    jacobian: Any
    tests: dict
    converged: Any
    newton_steps: Any
    valid: Any
    matrices: Any = None

    @property
    def parameter_slope(self) -> float:
        """The parameter component of the tangent (zero at a fold)."""
        return float(self.tangent[-1])


def _twice(y):
    return y, y


@_pytree
class Matrices:
    """The linearisation about a point (``M, C, G, K``, see :class:`rotjax.Linearization`) and its
    momentum ``dL/domega`` (``nan`` in space)."""

    M: Any
    C: Any
    G: Any
    K: Any
    momentum: Any


def _matrices(problem, v) -> Matrices:
    li = problem.linearization(v)
    return Matrices(li.M, li.C, li.G, li.K, problem.momentum(v))


def _corrected_point(problem, u_pred, normal, t_ref, frozen, linearize, detectors, rtol, atol,
                     max_steps) -> Point:
    """Newton on ``F(v) = 0, normal . (v - u_pred) = 0`` from ``u_pred`` (``frozen``: no step,
    the point is evaluated where it is); with ``linearize`` also the linearisation there (in the
    same compiled program: one compilation of the model's derivatives serves both; zeros
    otherwise). Converged when the Newton step is below ``atol + rtol |u|`` in every component
    of the unknowns in their own units (the parameter's relative to its value, not to the
    range): the test is on the step, not on ``|F|``, whose scale is the model's (it grows like
    ``omega^2``).

    One Jacobian and one LU factorisation per iteration, the last ones taken at the converged
    point; they also give the tangent (``[F_u; normal^T] t0 = e_m``: ``F_u t0 = 0``) and the
    bordered determinant (``det [F_u; r^T]`` is linear in ``r`` and ``t``-proportional, so
    ``det [F_u; t^T] = det [F_u; normal^T] / (normal . t)`` for the unit tangent ``t``)."""
    m = u_pred.shape[0]
    e = jnp.zeros((m,), u_pred.dtype).at[-1].set(1.0)
    unit = jnp.ones((m,), u_pred.dtype).at[-1].set(problem.scale)  # tolerances in the physical units

    def system(v):
        return jnp.concatenate([problem.residual(v), jnp.reshape(jnp.dot(normal, v - u_pred), (1,))])

    def body(carry):
        v, k, converged, _, _, _, _ = carry
        jac, g = jax.jacfwd(lambda x: _twice(system(x)), has_aux=True)(v)
        lu, piv = jsl.lu_factor(jac)
        sol = jsl.lu_solve((lu, piv), jnp.stack([g, e], axis=1))
        dv, t0 = sol[:, 0], sol[:, 1]
        det0 = jnp.prod(jnp.where(piv != jnp.arange(m), -1, 1).astype(lu.dtype)) * jnp.prod(jnp.diag(lu))
        small = jnp.all(jnp.abs(dv) * unit <= atol + rtol * jnp.abs(problem.unscaled(v - dv)))
        return (jnp.where(converged, v, v - dv), k + jnp.where(converged, 0, 1), converged | small,
                converged, jac[:-1], t0, det0)

    def cond(carry):
        v, k, _, evaluated = carry[:4]
        return ~evaluated & (k <= max_steps) & jnp.all(jnp.isfinite(v))

    zero = jnp.zeros((), u_pred.dtype)
    init = (u_pred, jnp.array(0), jnp.asarray(frozen), jnp.array(False), jnp.zeros((m - 1, m), u_pred.dtype),
            e, zero)
    v, steps, _, evaluated, jac, t0, det0 = jax.lax.while_loop(cond, body, init)
    t = t0 * jnp.sign(jnp.dot(t_ref, t0)) / jnp.linalg.norm(t0)
    det = det0 / jnp.dot(normal, t)
    stiff = jnp.linalg.eigvalsh(problem.stiffness(jac))
    data = PointData(problem, v, t, jac, stiff)
    tests = {}
    for d in detectors:
        value = d.test_function(data)
        if value is not None:
            tests[d.kind] = jnp.asarray(value)
    finite = jnp.all(jnp.isfinite(v)) & jnp.all(jnp.isfinite(t)) & jnp.isfinite(det) & jnp.all(jnp.isfinite(stiff))
    for x in tests.values():
        finite = finite & jnp.all(jnp.isfinite(x))
    n = stiff.shape[0]
    zero = jnp.zeros((n, n), v.dtype)
    matrices = jax.lax.cond(linearize, _matrices, lambda *_: Matrices(zero, zero, zero, zero, zero[0, 0]), problem, v)
    valid = jnp.all(jnp.asarray(problem.validity(v).ok, dtype=bool))
    return Point(v, t, det, stiff, jac, tests, evaluated & finite, steps, valid, matrices)


def _family_probe(problem, u0, thetas, amp):
    """Equilibria at amplitude ``amp`` in each direction ``theta`` of the null plane of ``F_x``
    (the parameter free) at the degenerate point ``u0``: an over-determined least-squares
    problem, consistent only if a continuous family of equilibria leaves ``u0``. Returns the
    points ``(k, m)`` and their residual norms ``(k,)``."""
    nx = u0.shape[0] - 1
    fx = jax.jacfwd(problem.residual)(u0)[:, :nx]
    null = jnp.linalg.svd(fx)[2][-2:].T

    def one(theta):
        d = jnp.cos(theta) * null[:, 0] + jnp.sin(theta) * null[:, 1]
        dp = -jnp.sin(theta) * null[:, 0] + jnp.cos(theta) * null[:, 1]

        def fn(u):
            dx = u[:nx] - u0[:nx]
            return jnp.concatenate([problem.residual(u), jnp.stack([jnp.dot(d, dx) - amp, jnp.dot(dp, dx)])])

        def gauss_newton(_, u):  # a fixed number of minimum-norm Gauss-Newton steps (cheap to compile)
            return u - jnp.linalg.lstsq(jax.jacfwd(fn)(u), fn(u))[0]

        u = jax.lax.fori_loop(0, 40, gauss_newton, u0.at[:nx].add(amp * d))
        return u, jnp.linalg.norm(fn(u))

    return jax.vmap(one)(thetas)


# --------------------------------------------------------------------------------------------
# One compilation per model type: the static part of the problem is the cache key.

_KERNELS: dict = {}  # key -> the jitted function (its output: one flat vector)
_LAYOUTS: dict = {}  # key -> how to unpack that vector (recorded while tracing)


def _flat(out):
    """``out`` (a pytree of arrays) as one flat vector (one device-to-host transfer per call), and
    its layout: the tree with each array's index in place of it, and the arrays' shapes, dtypes
    and sizes (plain data: it is kept with the program between processes, see _compiled)."""
    leaves, treedef = jax.tree_util.tree_flatten(out)
    shape = jax.tree_util.tree_unflatten(treedef, list(range(len(leaves))))
    specs = tuple((tuple(x.shape), np.dtype(x.dtype).str, int(np.prod(x.shape))) for x in leaves)
    dtype = jnp.result_type(*[x.dtype for x in leaves if jnp.issubdtype(x.dtype, jnp.inexact)])
    return jnp.concatenate([jnp.ravel(x).astype(dtype) for x in leaves]), (shape, specs)


def _packed(fn: Callable, layout: list) -> Callable:
    """``fn`` returning its outputs as one flat vector; their layout is recorded in ``layout``
    when traced."""

    def wrapped(*args):
        vec, layout[:] = _flat(fn(*args))
        return vec

    return wrapped


def _kernel(fn, skeleton, static, dyn, *args):
    """``fn`` on the problem ``skeleton + dyn``: the flat vector and its layout (a static output)."""
    return _flat(fn(eqx.combine(dyn, skeleton), *args, *static))


def _unpack(vec: np.ndarray, layout):
    shape, specs = layout
    leaves, i = [], 0
    for shp, dtype, size in specs:
        x = vec[i : i + size].reshape(shp)
        leaves.append(x if x.dtype == np.dtype(dtype) else x.astype(dtype))
        i += size
    return jax.tree_util.tree_map(lambda k: leaves[k], shape)


def _compiled(name: str, fn: Callable, problem: Problem, *static) -> Callable:
    """``fn(problem, *args, *static)`` compiled for the static structure of ``problem`` (its
    type, the model's non-array fields, the kind) and ``static``, returned as a function of
    ``args`` with numpy outputs; cached across calls (parameter values, the range and the axis
    are arguments, so a new model of the same type does not recompile)."""
    dyn, skeleton = eqx.partition(problem, eqx.is_array)
    leaves, treedef = jax.tree_util.tree_flatten(skeleton)
    key = (name, treedef, tuple(leaves), static)
    try:
        compiled = _KERNELS.get(key)
    except TypeError:  # unhashable static fields: no caching across calls
        key, compiled = None, None
    if compiled is None:
        layout: list = []
        compiled = jit(_packed(lambda dyn_, *args: fn(eqx.combine(dyn_, skeleton), *args, *static), layout))
        if key is not None:
            _KERNELS[key], _LAYOUTS[key] = compiled, layout
    else:
        layout = _LAYOUTS[key]

    dyn_arrays = [x for x in jax.tree_util.tree_leaves(dyn) if eqx.is_array(x)]
    programs: dict = {}

    def run(*args):
        # a program kept between processes (rotjax/_core/_traces.py) where the static part can be
        # described, found once per kind of arguments (the host loop calls this hundreds of
        # times); else the one traced here
        # Python scalars as (weakly typed) arrays, as jax.jit takes them: one program for both
        # values of a flag
        args = tuple(to_device(a) if type(a) in (bool, int, float) else a for a in args)
        leaves, treedef = jax.tree_util.tree_flatten(args)
        arrays = [x for x in leaves if eqx.is_array(x)]
        try:
            sig = (treedef, tuple(x for x in leaves if not eqx.is_array(x)),
                   tuple((x.shape, x.dtype, getattr(x, "weak_type", False)) for x in arrays))
            kept = programs.get(sig, programs)
        except TypeError:
            sig, kept = None, None
        if kept is programs:
            kept = programs[sig] = _traces.program(_kernel, (fn, skeleton, static, dyn) + args, {}, compiler_options())
        if kept is not None:
            vec, kept_layout = kept(dyn_arrays + arrays)
            return _unpack(np.asarray(vec), kept_layout)
        return _unpack(np.asarray(compiled(dyn, *args)), layout)

    return run


def point_kernel(problem: Problem, detectors: tuple, rtol: float, atol: float, max_steps: int) -> Callable:
    """``solve(u_pred, normal, t_ref, frozen, linearize) -> Point`` (numpy leaves)."""
    return _compiled("point", _corrected_point, problem, detectors, rtol, atol, max_steps)


def family_kernel(problem: Problem) -> Callable:
    """``probe(u0, thetas, amp) -> (points, residual norms)`` (numpy)."""
    return _compiled("family", _family_probe, problem)
