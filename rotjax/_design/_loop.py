"""The compiled loop of :func:`rotjax.optimize`: its state, the problem as flat arrays, one
augmented-Lagrangian iteration (an inner optimiser step on the projected gradient, the outer
update of multipliers and penalty) and the ``lax.while_loop`` that runs them (the method is
described in :mod:`rotjax._design._optimize`)."""

from __future__ import annotations

import math
from collections.abc import Callable
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._results import RESULTS
from .._core._compile import filter_jit


class _State(eqx.Module):
    x: jax.Array  # the next iterate (not evaluated yet unless done)
    x_eval: jax.Array  # the iterate that value, violation, kkt, h and g belong to
    at_bound: jax.Array
    opt_state: object
    lam: jax.Array
    nu: jax.Array
    rho: jax.Array
    eps: jax.Array
    prev_v: jax.Array
    f0: jax.Array
    it: jax.Array
    inner: jax.Array
    evals: jax.Array
    value: jax.Array
    violation: jax.Array
    kkt: jax.Array
    h: jax.Array
    g: jax.Array
    done: jax.Array
    code: jax.Array  # 0 running/converged, then an index into _CODES
    hist: jax.Array  # (4, max_steps)


_CODES = (RESULTS.successful, RESULTS.design_max_steps, RESULTS.design_infeasible, RESULTS.design_unbounded,
          RESULTS.design_nonfinite)


class _Unravel(eqx.Module):
    """The flat vector back to the pytree of ``x0`` (static structure, so that a new call with the
    same functions and shapes reuses the compiled loop; ``ravel_pytree``'s closure would not)."""

    treedef: object = eqx.field(static=True)
    shapes: tuple = eqx.field(static=True)
    dtypes: tuple = eqx.field(static=True)

    def __call__(self, x):
        sizes = [int(np.prod(s)) for s in self.shapes]
        parts = jnp.split(x, np.cumsum(sizes)[:-1]) if len(sizes) > 1 else [x]
        leaves = [jnp.reshape(p, s).astype(d) for p, s, d in zip(parts, self.shapes, self.dtypes)]
        return jax.tree_util.tree_unflatten(self.treedef, leaves)


def _ravel(tree):
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    dtype = jnp.result_type(*leaves)
    flat = jnp.concatenate([jnp.reshape(a, (-1,)).astype(dtype) for a in leaves])
    return flat, _Unravel(treedef, tuple(jnp.shape(a) for a in leaves), tuple(jnp.result_type(a) for a in leaves))


class _Problem(eqx.Module):
    """The flattened problem: ``F(x) = (f, h, g)`` on the flat vector."""

    objective: Callable
    equality: Callable | None
    inequality: Callable | None
    unravel: _Unravel

    @filter_jit
    def __call__(self, x):
        # a jit boundary: the loop evaluates the problem in several places (its own vjp, the
        # inner optimiser's line search); behind one jit they share one trace of the user's code
        return self.evaluate(x)

    def evaluate(self, x):
        """``(f, h, g)`` at ``x``, the user's functions called as they are (outside the loop
        their rotjax calls raise on failure)."""
        tree = self.unravel(x)
        f = jnp.asarray(self.objective(tree))
        h = jnp.reshape(jnp.asarray(self.equality(tree)), (-1,)) if self.equality is not None else jnp.zeros(0, x.dtype)
        g = jnp.reshape(jnp.asarray(self.inequality(tree)), (-1,)) if self.inequality is not None else jnp.zeros(0, x.dtype)
        return f.astype(x.dtype), h.astype(x.dtype), g.astype(x.dtype)


def _lagrangian_value(f, h, g, lam, nu, rho):
    phr = jnp.sum(jnp.maximum(0.0, nu + rho * g) ** 2 - nu**2) / (2 * rho)
    return f + lam @ h + 0.5 * rho * (h @ h) + phr


def _clip_st(z, lo, hi):
    """The projection onto the box with the identity as its derivative (straight through)."""
    return z + jax.lax.stop_gradient(jnp.clip(z, lo, hi) - z)


def _mask(grad, x, lo, hi):
    """The gradient without the components that push ``x`` out of the box."""
    out = ((x <= lo) & (grad > 0)) | ((x >= hi) & (grad < 0))
    return jnp.where(out, 0.0, grad)


def _initial_penalty(f, h, g):
    """ALGENCAN's scaled initial penalty from the values at x0."""
    c2 = h @ h + jnp.sum(jnp.maximum(g, 0.0) ** 2)
    rho = jnp.clip(10 * jnp.maximum(1.0, jnp.abs(f)) / jnp.maximum(1.0, 0.5 * c2), 1e-8, 1e8)
    return jnp.where(jnp.isfinite(rho), rho, 10.0)


def _iteration(problem, opt, method, tol, lo, hi, s: _State) -> _State:
    import optax

    (f, h, g), pull = jax.vjp(problem, s.x)
    dtype = s.x.dtype
    s = eqx.tree_at(lambda t: t.rho, s, jnp.where(jnp.isnan(s.rho), _initial_penalty(f, h, g), s.rho).astype(dtype))
    lam_t = s.lam + s.rho * h
    nu_t = jnp.maximum(0.0, s.nu + s.rho * g)
    one = jnp.ones((), dtype)
    (grad,) = pull((one, lam_t, nu_t))
    stat = jnp.max(jnp.abs(s.x - jnp.clip(s.x - grad, lo, hi)), initial=0.0)
    comp = jnp.max(jnp.abs(jnp.minimum(-g, nu_t)), initial=0.0)
    viol = jnp.maximum(jnp.max(jnp.abs(h), initial=0.0), jnp.max(jnp.maximum(g, 0.0), initial=0.0))
    kkt = jnp.maximum(stat, comp)
    f0 = jnp.where(s.it == 0, f, s.f0)
    finite = jnp.isfinite(f) & jnp.all(jnp.isfinite(h)) & jnp.all(jnp.isfinite(g)) & jnp.all(jnp.isfinite(grad))
    unbounded = (f < -method.unbounded * jnp.maximum(1.0, jnp.abs(f0))) | (f == -jnp.inf)
    converged = finite & (kkt <= tol) & (viol <= tol)
    # the outer update: multipliers, penalty, inner tolerance
    inner_done = (stat <= s.eps) | (s.inner >= method.inner_steps)
    v = jnp.maximum(jnp.max(jnp.abs(h), initial=0.0), jnp.max(jnp.abs(jnp.minimum(-g, s.nu / s.rho)), initial=0.0))
    grow = v > method.decrease * s.prev_v
    rho_new = jnp.where(grow, s.rho * method.growth, s.rho)
    infeasible = inner_done & grow & (rho_new > method.rho_max) & (viol > tol)
    stop = converged | ~finite | unbounded | infeasible
    outer = inner_done & ~stop
    big = method.multiplier_max
    lam = jnp.where(outer, jnp.clip(lam_t, -big, big), s.lam)
    nu = jnp.where(outer, jnp.clip(nu_t, 0.0, big), s.nu)
    rho = jnp.where(outer, rho_new, s.rho)
    eps = jnp.where(outer, jnp.maximum(tol, 0.1 * s.eps), s.eps)
    prev_v = jnp.where(outer, v, s.prev_v)
    # the gradient and value of L_A for the step (new multipliers after an outer update)
    lam_s, nu_s = lam + rho * h, jnp.maximum(0.0, nu + rho * g)
    step_grad = jax.lax.cond(outer, lambda: pull((one, lam_s, nu_s))[0], lambda: grad)
    step_value = _lagrangian_value(f, h, g, lam, nu, rho)
    # the inner optimiser restarts after an outer update (a new L_A) and when the set of variables at
    # their bounds changed: then L-BFGS's memory only holds steps and gradient changes of the free
    # variables, and its direction stays in their subspace (the masked gradient is zero elsewhere)
    at_bound = (s.x <= lo) | (s.x >= hi)
    restart = outer | jnp.any(at_bound != s.at_bound)
    opt_state = jax.tree_util.tree_map(lambda a, b: jnp.where(restart, a, b), opt.init(s.x), s.opt_state)

    def value_fn(z):
        ff, hh, gg = problem(_clip_st(z, lo, hi))
        return _lagrangian_value(ff, hh, gg, lam, nu, rho)

    masked = _mask(step_grad, s.x, lo, hi)
    updates, new_opt_state = opt.update(masked, opt_state, s.x, value=step_value, grad=masked, value_fn=value_fn)
    x_new = jnp.clip(s.x + updates, lo, hi)
    ls = optax.tree_utils.tree_get(new_opt_state, "num_linesearch_steps")
    extra = jnp.asarray(0 if ls is None else ls, jnp.int32)
    code = jnp.where(converged, 0, jnp.where(~finite, 4, jnp.where(unbounded, 3, jnp.where(infeasible, 2, 0))))
    moved = ~stop
    hist = s.hist.at[:, s.it].set(jnp.stack([f, viol, kkt, s.rho]).astype(dtype))
    return _State(
        x=jnp.where(moved, x_new, s.x), x_eval=s.x, at_bound=at_bound, opt_state=new_opt_state,
        lam=jnp.where(stop, lam_t, lam), nu=jnp.where(stop, nu_t, nu), rho=rho, eps=eps, prev_v=prev_v, f0=f0, it=s.it + 1,
        inner=jnp.where(outer, 0, s.inner + 1), evals=s.evals + 1 + jnp.where(moved, extra, 0),
        value=f, violation=viol, kkt=kkt, h=h, g=g, done=stop, code=code.astype(jnp.int32), hist=hist,
    )


# a rotjax solve that fails in the user's functions (or in their derivatives) gives NaN here, not
# a host callback, so that this program can enter JAX's persistent cache; the loop stops with
# design_nonfinite and rj.optimize's boundary evaluates the problem again to name the failure
@filter_jit(checks_as_nan=True)
def _run(problem, opt, method, tol, lo, hi, max_steps, limit, s: _State) -> _State:
    """Iterate until done, ``max_steps`` or the iteration count ``limit`` (a traced bound: every
    chunk of a progress-reporting run reuses this one compiled loop)."""

    def cond(s):
        return ~s.done & (s.it < jnp.minimum(limit, max_steps))

    return jax.lax.while_loop(cond, lambda s: _iteration(problem, opt, method, tol, lo, hi, s), s)


def _strong(tree):
    """The same arrays without weak types (so that the loop's state keeps one signature)."""
    return jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype=a.dtype) if eqx.is_array(a) else a, tree)


def _initial(problem, opt, method, tol, x, lo, hi, max_steps):
    """The state before the first iteration (the problem is not evaluated: its first evaluation,
    inside the loop, also sets the initial penalty)."""
    f, h, g = jax.eval_shape(problem, x)
    dtype = x.dtype
    rho = jnp.nan if method.rho is None else method.rho  # nan: scaled at the first iteration
    eps = max(tol, math.sqrt(tol)) if method.inner_tol is None else method.inner_tol
    z = jnp.zeros((), dtype)
    return _strong(_State(
        x=x, x_eval=x, at_bound=(x <= lo) | (x >= hi), opt_state=opt.init(x), lam=jnp.zeros(h.shape, dtype),
        nu=jnp.zeros(g.shape, dtype), rho=jnp.asarray(rho, dtype), eps=jnp.asarray(eps, dtype), prev_v=jnp.asarray(jnp.inf, dtype), f0=z,
        it=jnp.zeros((), jnp.int32), inner=jnp.zeros((), jnp.int32), evals=jnp.zeros((), jnp.int32), value=z,
        violation=z, kkt=z, h=jnp.zeros(h.shape, dtype), g=jnp.zeros(g.shape, dtype), done=jnp.zeros((), bool),
        code=jnp.zeros((), jnp.int32),
        hist=jnp.full((4, max_steps), jnp.nan, dtype),
    ))


# ---------------------------------------------------------------------------------------------
# argument checks
