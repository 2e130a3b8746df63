r"""A constrained optimiser on optax: an augmented-Lagrangian outer loop around any optax gradient
transformation (L-BFGS by default), bounds by projection, the whole loop compiled.

**Problem.** Minimise :math:`f(x)` over a pytree :math:`x` subject to :math:`h(x) = 0`
(``equality``, ``m`` values), :math:`g(x) \le 0` (``inequality``, ``p`` values) and
:math:`l \le x \le u` (``lower``, ``upper``).

**Method** (Powell--Hestenes--Rockafellar augmented Lagrangian, as in ALGENCAN, Birgin &
Martinez 2014). With multipliers :math:`\lambda, \nu \ge 0` and penalty :math:`\rho`,

.. math:: L_A(x) = f + \lambda\cdot h + \tfrac\rho2|h|^2
          + \tfrac1{2\rho}\sum_i\big(\max(0, \nu_i + \rho g_i)^2 - \nu_i^2\big),

whose gradient is :math:`\nabla f + J_h^T\tilde\lambda + J_g^T\tilde\nu` with the first-order
multiplier estimates :math:`\tilde\lambda = \lambda + \rho h`, :math:`\tilde\nu = \max(0, \nu +
\rho g)`. The inner optimiser takes steps on :math:`L_A` from the gradient with the components
that push out of the box removed, each step followed by the projection onto the box (the line
search of L-BFGS evaluates projected points). When the projected gradient of :math:`L_A` falls
below the inner tolerance :math:`\varepsilon_k` (or after ``inner_steps`` steps) the multipliers
become the estimates, :math:`\rho` grows by ``growth`` unless the violation fell by the factor
``decrease``, :math:`\varepsilon_{k+1} = \max(\text{tol}, \varepsilon_k/10)` and the inner
optimiser restarts.

**First-order optimality** (every iteration, with the estimates): stationarity
:math:`\|x - P(x - \nabla_x\mathcal L)\|_\infty` (:math:`P` the projection onto the box, so bound
multipliers are implied), complementarity :math:`\max_i|\min(-g_i, \tilde\nu_i)|`; ``kkt`` is
the larger of the two and ``violation`` :math:`\max(\|h\|_\infty, \max_i g_i^+)`. The run has
converged when both are at most ``tol`` (absolute: scale the objective and constraints to order
one).

**Cost.** Each iteration is one forward and one reverse pass of the objective and constraints
(:func:`jax.vjp`; an outer update adds one reverse pass) plus the inner optimiser's own
evaluations (L-BFGS's zoom line search: usually one value and gradient).

**Compiled.** The iterations run in one ``jax.lax.while_loop``. With ``progress=True`` the loop
is run in chunks (one compiled call per chunk of iterations, never one per iteration) and a tqdm
bar shows value, violation and kkt between chunks. No host callbacks are used.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._results import AbstractResult, RESULTS, is_successful, raise_if_failed
from .._core._deferred import checks_as_nan
from .._core._validate import _concrete
from ._loop import _CODES, _Problem, _State, _initial, _ravel, _run

if TYPE_CHECKING:  # imported where used, so that ``import rotjax`` does not load it
    import optax


class AugmentedLagrangian(eqx.Module):
    """The outer loop of :func:`rotjax.optimize` (see its module for the method).

    **Arguments:**

    - ``rho``: initial penalty; ``None`` (default) scales it to the problem at ``x0``,
      :math:`\\rho_0 = \\min(10^8, \\max(10^{-8}, 10\\max(1, |f|)/\\max(1, \\tfrac12|c|^2)))`
      (ALGENCAN's rule, :math:`c` the constraint values).
    - ``growth``: factor by which the penalty grows when the violation did not fall enough.
    - ``decrease``: the violation must fall by this factor per outer iteration to keep the penalty.
    - ``rho_max``: when the penalty would exceed it with the violation above ``tol`` the run stops
      as infeasible.
    - ``inner_steps``: the most inner iterations per outer iteration.
    - ``inner_tol``: the first inner tolerance (default ``max(tol, sqrt(tol))``).
    - ``multiplier_max``: the safeguarded multipliers that define the augmented Lagrangian are
      kept in ``[-multiplier_max, multiplier_max]`` (ALGENCAN's safeguard: a larger true
      multiplier is then reached by a larger penalty); the reported ``multipliers`` are the
      first-order estimates at the optimum, not clipped.
    - ``unbounded``: the run stops as unbounded when the objective falls below
      ``-unbounded * max(1, |f(x0)|)``.
    """

    rho: float | None = None
    growth: float = 10.0
    decrease: float = 0.5
    rho_max: float = 1e12
    inner_steps: int = 200
    inner_tol: float | None = None
    multiplier_max: float = 1e12
    unbounded: float = 1e6

    def __check_init__(self):
        for name in ("growth", "rho_max", "multiplier_max", "unbounded"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 1):
                raise ValueError(f"AugmentedLagrangian: {name!r} must be a finite number > 1, got {v!r}")
        if not (isinstance(self.decrease, (int, float)) and 0 < self.decrease < 1):
            raise ValueError(f"AugmentedLagrangian: 'decrease' must be in (0, 1), got {self.decrease!r}")
        for name in ("rho", "inner_tol"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"AugmentedLagrangian: {name!r} must be a positive number or None, got {v!r}")
        if not isinstance(self.inner_steps, int) or isinstance(self.inner_steps, bool) or self.inner_steps < 1:
            raise ValueError(f"AugmentedLagrangian: 'inner_steps' must be a positive integer, got {self.inner_steps!r}")


class DesignResult(AbstractResult):
    """The result of :func:`rotjax.optimize`.

    **Fields:**

    - ``x``: the optimum (a pytree like ``x0``); if the loop stopped without converging, the last
      iterate it evaluated, so that every field below belongs to this ``x``.
    - ``value``: the objective there.
    - ``constraints``: ``{'equality': (m,), 'inequality': (p,)}``, the constraint values ``h(x)``
      and ``g(x)`` there (feasible: ``h = 0``, ``g <= 0``; empty arrays for a constraint not given).
    - ``violation``: the largest constraint violation (``max(|h|, g+)``).
    - ``kkt``: the first-order optimality residual (stationarity of the Lagrangian projected on
      the box, and complementarity).
    - ``multipliers``: ``{'equality': (m,), 'inequality': (p,)}``, the Lagrange multipliers
      (``inequality`` >= 0).
    - ``history``: ``{'value', 'violation', 'kkt', 'rho'}``, each ``(max_steps,)``, one entry per
      iteration (``NaN`` after the last).
    - ``result``: the outcome (a :class:`rotjax.RESULTS` item).
    - ``num_steps``: iterations.
    - ``num_evaluations``: evaluations of the objective and constraints (each with its gradient).
    - ``rho``: the final penalty.
    """

    x: object
    value: jax.Array
    constraints: dict
    violation: jax.Array
    kkt: jax.Array
    multipliers: dict
    history: dict
    result: RESULTS
    num_steps: jax.Array
    num_evaluations: jax.Array
    rho: jax.Array


@functools.lru_cache(maxsize=None)
def _default_optimizer():
    """``optax.lbfgs()``, one instance (its functions are static arguments of the compiled loop:
    a new instance per call would compile the loop again)."""
    import optax

    return optax.lbfgs()


@functools.lru_cache(maxsize=64)
def _with_extra_args(tx):
    import optax

    return optax.with_extra_args_support(tx)


def _is_traced(tree):
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(tree))


def _flat_bound(name, bound, x0, dtype, fill):
    if bound is None:
        return jnp.full(_ravel(x0)[0].shape, fill, dtype)
    if isinstance(bound, (int, float, np.number)) or (eqx.is_array(bound) and jnp.ndim(bound) == 0):
        return jnp.full(_ravel(x0)[0].shape, jnp.asarray(bound, dtype), dtype)
    try:
        leaves = jax.tree_util.tree_map(lambda b, x: jnp.broadcast_to(jnp.asarray(b, dtype), jnp.shape(x)), bound, x0)
    except Exception as exc:  # structure or shape mismatch
        raise ValueError(f"{name!r} must be a scalar or a pytree like 'x0' (leaves broadcastable to its leaves): "
                         f"{exc}") from None
    return _ravel(leaves)[0].astype(dtype)


def _check_output(name, fn, x0, *, scalar):
    if fn is None:
        return 0
    if not callable(fn):
        raise ValueError(f"{name!r} must be a function of x, got {type(fn).__name__}")
    try:
        with checks_as_nan():  # traced as the compiled loop will trace it: one trace serves both
            out = jax.eval_shape(fn, x0)
    except Exception as exc:
        raise ValueError(f"{name!r} could not be evaluated on x0 (it must be a JAX-traceable function of x): "
                         f"{type(exc).__name__}: {exc}") from exc
    if not hasattr(out, "shape") or not hasattr(out, "dtype"):
        raise ValueError(f"{name!r} must return {'a scalar' if scalar else 'an array'}, got {type(out).__name__}")
    if not jnp.issubdtype(out.dtype, jnp.floating):
        raise ValueError(f"{name!r} must return real floating-point values, got dtype {out.dtype}")
    if scalar:
        if out.shape != ():
            raise ValueError(f"{name!r} must return a scalar, got shape {out.shape}")
        return 1
    if len(out.shape) > 1:
        raise ValueError(f"{name!r} must return a 1-D array of constraint values (shape (m,)) or a scalar, got "
                         f"shape {out.shape}")
    return int(np.prod(out.shape))


def optimize(
    objective: Callable,
    x0: Any,
    *,
    equality: Callable | None = None,
    inequality: Callable | None = None,
    lower: Any = None,
    upper: Any = None,
    optimizer: optax.GradientTransformation | None = None,
    method: AugmentedLagrangian | None = None,
    max_steps: int = 500,
    tol: float = 1e-6,
    progress: bool = True,
    chunk: int | None = None,
    throw: bool = True,
) -> DesignResult:
    r"""Minimise ``objective(x)`` subject to ``equality(x) == 0``, ``inequality(x) <= 0`` and
    ``lower <= x <= upper`` (see :mod:`rotjax._design._optimize` for the method).

    **Arguments:**

    - ``objective``: JAX-traceable function of ``x`` returning a real scalar.
    - ``x0``: starting point, any pytree of floating arrays (projected onto the bounds).
    - ``equality``, ``inequality``: functions of ``x`` returning a 1-D array (or a scalar) of
      constraint values.
    - ``lower``, ``upper``: bounds, scalars or pytrees like ``x0`` (``-inf``/``inf`` allowed);
      ``lower <= upper`` is required.
    - ``optimizer``: the inner optimiser, any ``optax.GradientTransformation`` (default
      ``optax.lbfgs()``); it receives ``value``, ``grad`` and ``value_fn`` (the augmented
      Lagrangian at projected points), as optax's line searches need.
    - ``method``: the outer loop's options, :class:`AugmentedLagrangian`.
    - ``max_steps``: total iterations; ``tol``: the absolute tolerance on ``kkt`` and
      ``violation``.
    - ``progress``: show a tqdm bar (the compiled loop runs in chunks of ``chunk`` iterations,
      default ``max(1, max_steps // 50)``); ignored under ``jit``/``vmap``.
    - ``throw``: raise :class:`~rotjax.RotjaxError` when the run does not converge (under ``jit``:
      an equinox runtime error); ``False`` returns the result with ``.result`` set. A rotjax
      solve that fails inside the functions (or their gradients) during the run gives NaN there
      (the compiled loop holds no host callback, so JAX's persistent cache keeps it): the run
      stops with ``RESULTS.design_nonfinite``, and the error names the failed solve, found by
      evaluating the functions again at that iterate.

    **Returns:** a :class:`DesignResult` (``.x``, ``.value``, ``.violation``, ``.multipliers``,
    ``.kkt``, ``.history``, ``.result``).

    Bad arguments (bounds with ``lower > upper``, non-finite ``x0``, an objective that is not a
    scalar, constraints that are not 1-D) raise ``ValueError`` before anything is compiled; an
    objective that is not finite at ``x0`` raises ``ValueError`` after the first evaluation.
    Infeasible and unbounded problems end with ``RESULTS.design_infeasible`` /
    ``RESULTS.design_unbounded``. ``jit``- and ``vmap``-compatible (differentiating through the
    loop is not supported).

    **Example:** the point of the line ``x + y = 1`` in the quadrant ``x, y >= 0`` nearest the
    origin is ``(1/2, 1/2)``, with the multiplier ``-1`` (``grad f = -lambda grad h``):

    >>> import jax.numpy as jnp
    >>> import rotjax as rj
    >>> res = rj.optimize(lambda x: jnp.sum(x**2), jnp.array([2.0, 0.0]),
    ...                   equality=lambda x: x[0] + x[1] - 1.0, lower=0.0, progress=False)
    >>> print(jnp.round(res.x, 6), f"{float(res.value):.6f}", res.message)
    [0.5 0.5] 0.500000 converged
    >>> print(f"{float(res.multipliers['equality'][0]):.4f}")
    -1.0000
    """
    import optax

    if not callable(objective):
        raise ValueError(f"'objective' must be a function of x, got {type(objective).__name__}")
    leaves = jax.tree_util.tree_leaves(x0)
    if not leaves:
        raise ValueError("'x0' must contain at least one array")
    for leaf in leaves:
        if not hasattr(leaf, "dtype"):
            leaf = np.asarray(leaf)
        if not (jnp.issubdtype(leaf.dtype, jnp.floating) or jnp.issubdtype(leaf.dtype, jnp.integer)):
            raise ValueError(f"'x0' must contain real numbers, got dtype {leaf.dtype}")
    x0 = jax.tree_util.tree_map(lambda a: jnp.asarray(a) if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating)
                                else jnp.asarray(a, jnp.result_type(float)), x0)
    flat0, unravel = _ravel(x0)
    dtype = flat0.dtype
    v = _concrete(flat0)
    if v is not None and not np.all(np.isfinite(v)):
        raise ValueError(f"'x0' must be finite, got {x0}")
    _check_output("objective", objective, x0, scalar=True)
    _check_output("equality", equality, x0, scalar=False)
    _check_output("inequality", inequality, x0, scalar=False)
    lo = _flat_bound("lower", lower, x0, dtype, -jnp.inf)
    hi = _flat_bound("upper", upper, x0, dtype, jnp.inf)
    lo_c, hi_c = _concrete(lo), _concrete(hi)
    if lo_c is not None and hi_c is not None:
        if np.any(np.isnan(lo_c)) or np.any(np.isnan(hi_c)):
            raise ValueError("'lower' and 'upper' must not contain NaN")
        bad = np.nonzero(lo_c > hi_c)[0]
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"infeasible bounds: 'lower' > 'upper' at {bad.size} entr{'y' if bad.size == 1 else 'ies'} "
                             f"of the flattened x (first: index {i}, lower {lo_c[i]:g} > upper {hi_c[i]:g})")
    if optimizer is None:
        optimizer = _default_optimizer()
    if not isinstance(optimizer, optax.GradientTransformation):
        raise ValueError(f"'optimizer' must be an optax.GradientTransformation, got {type(optimizer).__name__}")
    opt = _with_extra_args(optimizer)
    method = AugmentedLagrangian() if method is None else method
    if not isinstance(method, AugmentedLagrangian):
        raise ValueError(f"'method' must be a rotjax.AugmentedLagrangian, got {type(method).__name__}")
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps < 1:
        raise ValueError(f"'max_steps' must be a positive integer, got {max_steps!r}")
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"'tol' must be a positive number, got {tol!r}")
    if chunk is not None and (not isinstance(chunk, int) or isinstance(chunk, bool) or chunk < 1):
        raise ValueError(f"'chunk' must be a positive integer, got {chunk!r}")
    tol = float(tol)
    problem = _Problem(objective, equality, inequality, unravel)
    x = jnp.clip(flat0, lo, hi)
    with checks_as_nan():
        state = _initial(problem, opt, method, tol, x, lo, hi, max_steps)
    tol = jnp.asarray(tol, state.x.dtype)  # data in the loop: another tol reuses the compiled one
    if progress and not _is_traced((x, lo, hi)):
        state = _with_progress(problem, opt, method, tol, lo, hi, max_steps, chunk, state)
    else:
        state = _run(problem, opt, method, tol, lo, hi, max_steps, jnp.asarray(max_steps, jnp.int32), state)
    return _finish(state, unravel, throw, max_steps, _is_traced(state.x), problem)


def _with_progress(problem, opt, method, tol, lo, hi, max_steps, chunk, state):
    from tqdm.auto import tqdm

    chunk = max(1, max_steps // 50) if chunk is None else chunk
    with tqdm(total=max_steps, desc="rotjax.optimize", leave=False) as bar:
        done_steps = 0
        while True:
            limit = jnp.asarray(min(done_steps + chunk, max_steps), jnp.int32)
            state = _run(problem, opt, method, tol, lo, hi, max_steps, limit, state)
            if _is_traced(state.it):  # the functions close over traced values (an outer jit or vmap)
                return _run(problem, opt, method, tol, lo, hi, max_steps, jnp.asarray(max_steps, jnp.int32), state)
            it = int(state.it)
            bar.update(it - done_steps)
            done_steps = it
            bar.set_postfix(value=f"{float(state.value):.6g}", violation=f"{float(state.violation):.2e}",
                            kkt=f"{float(state.kkt):.2e}", refresh=False)
            if bool(state.done) or it >= max_steps:
                break
    return state


def _diagnose(problem, x) -> str:
    """Why the problem is not finite at ``x`` (the iterate at which the loop stopped): inside the
    compiled loop a failed rotjax solve gives NaN, so the problem is evaluated again here, outside
    it, where that solve raises with its reason."""
    try:
        values = problem.evaluate(x)
    except Exception as exc:  # noqa: BLE001 - the reason is the point: it is reported, not handled
        return f" Evaluated at that iterate outside the compiled loop, the problem raises {type(exc).__name__}: {exc}"
    names = [n for n, v in zip(("the objective", "the equality constraints", "the inequality constraints"), values)
             if not np.all(np.isfinite(np.asarray(v)))]
    if names:
        return f" At that iterate {' and '.join(names)} {'is' if len(names) == 1 else 'are'} not finite."
    return " At that iterate the values are finite; their gradient is not."


def _finish(state: _State, unravel, throw, max_steps, traced, problem) -> DesignResult:
    codes = jnp.where(state.done, state.code, 1)
    result = RESULTS.where(codes == 0, _CODES[0],
                           RESULTS.where(codes == 1, _CODES[1],
                                         RESULTS.where(codes == 2, _CODES[2],
                                                       RESULTS.where(codes == 3, _CODES[3], _CODES[4]))))
    hist = {name: state.hist[i] for i, name in enumerate(("value", "violation", "kkt", "rho"))}
    out = DesignResult(
        x=unravel(state.x_eval), value=state.value, constraints={"equality": state.h, "inequality": state.g},
        violation=state.violation, kkt=state.kkt,
        multipliers={"equality": state.lam, "inequality": state.nu}, history=hist, result=result,
        num_steps=state.it, num_evaluations=state.evals, rho=state.rho,
    )
    nonfinite = throw and not traced and bool(result == RESULTS.design_nonfinite)
    if nonfinite and int(state.it) == 1 and not bool(np.isfinite(float(state.value))):
        raise ValueError(f"the objective is not finite at x0 (objective(x0) = {float(state.value)}); rotjax.optimize "
                         "needs a finite objective and finite constraints at the starting point."
                         + _diagnose(problem, state.x_eval))

    def details():
        if jnp.ndim(out.value) > 0:
            return ""
        return (f"after {int(out.num_steps)} of max_steps={max_steps} iterations: value {float(out.value):.6g}, "
                f"violation {float(out.violation):.3e}, kkt {float(out.kkt):.3e}, penalty {float(out.rho):.3e}."
                + (_diagnose(problem, state.x_eval) if nonfinite else "") + " Pass throw=False to get the last iterate "
                "and its history.")

    value = raise_if_failed(result, throw=throw, where="rotjax.optimize", token=out.value, details=details)
    return eqx.tree_at(lambda o: o.value, out, value) if value is not out.value else out

