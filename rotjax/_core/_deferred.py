"""Runtime checks as data inside rotjax's own compiled programs, so that they can be cached.

A runtime check under ``jax.jit`` (``equinox.error_if``, which rotjax's :func:`raise_if_failed`
uses for a traced outcome, and which diffrax uses on its save times) is a host callback in the
compiled program. JAX does not write a program with a host callback to its persistent
compilation cache (the callback is a pointer into this process), so every process compiled
rotjax's largest programs again (measured: ``rj.simulate``'s solve, 2-10 s, and
``rj.optimize``'s loop, 7-24 s, were never in the cache; docs/performance.md).

:func:`checks_as_nan` is the way out for the programs rotjax owns. While it is active (it is
entered inside a traced function body, so it only covers what is traced there):

- a failed outcome of a rotjax entry point called in that body (e.g. ``rj.natural_frequencies``
  inside ``rj.optimize``'s objective) makes its returned arrays NaN instead of raising;
- equinox's ``error_if`` in third-party code traced there (diffrax's checks of the save times,
  lineax's check of an implicit derivative's linear solve) does the same (equinox's documented
  ``EQX_ON_ERROR=nan`` behaviour, for this trace only, behind a jit of its own).

JAX caches traces under a function's identity and its arguments, not under this mode, so a
trace made in one mode must not serve the other: rotjax's own jitted functions keep one version
per mode (``rotjax/_core/_compile.py``), and the solvers that optimistix jits get a function of
their own and a named linear solver in this mode (:func:`keyed`, :func:`implicit_adjoint`).

The owner of the program must then turn those NaNs into an outcome and raise at its own
boundary with the reason: ``rj.simulate`` checks its save times itself and reports a non-finite
state as ``simulation_nonfinite``; ``rj.optimize`` stops with ``design_nonfinite`` and, at its
boundary, evaluates the problem at the last iterate outside the compiled loop to name the
failure. A user's own ``jax.jit`` around rotjax is not affected: there the checks raise.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools

import jax
import jax.numpy as jnp

_ACTIVE = contextvars.ContextVar("rotjax_checks_as_nan", default=False)


def active() -> bool:
    """Whether a traced failure should become NaN (inside :func:`checks_as_nan`)."""
    return _ACTIVE.get()


def _equinox_errors():
    """equinox's error module, if it routes every traced ``error_if`` through the jitted
    ``branched_error_if_impl_jit`` (which :func:`checks_as_nan` swaps for a NaN version of its
    own); else None (then third-party checks stay host callbacks: slower to start, never wrong;
    ``tests/test_deferred.py`` notices)."""
    try:
        from equinox import _errors
    except ImportError:  # pragma: no cover - a future equinox
        return None
    ok = callable(getattr(_errors, "branched_error_if_impl_jit", None)) and callable(
        getattr(_errors, "branched_error_if_impl", None))
    return _errors if ok else None


@functools.cache
def _nan_checks():
    """equinox's traced check with ``on_error='nan'`` (``EQX_ON_ERROR=nan``'s behaviour) for a
    check that did not choose, behind a jit of its own: equinox's jit keys its cache on
    ``on_error='default'``, so sharing it would hand a trace of this mode to code where checks
    must raise, or the reverse."""
    import equinox as eqx

    errors = _equinox_errors()

    def impl(x, pred, index, msgs, *, on_error="default"):
        return errors.branched_error_if_impl(x, pred, index, msgs, on_error="nan" if on_error == "default" else on_error)

    return eqx.filter_jit(impl)


@contextlib.contextmanager
def checks_as_nan():
    """Trace the enclosed code with runtime checks as NaN (see the module's docstring)."""
    token = _ACTIVE.set(True)
    errors = _equinox_errors()
    before = errors.branched_error_if_impl_jit if errors is not None else None
    if errors is not None:
        errors.branched_error_if_impl_jit = _nan_checks()
    try:
        yield
    finally:
        if errors is not None:
            errors.branched_error_if_impl_jit = before
        _ACTIVE.reset(token)


_KEYED: dict = {}


def keyed(fn):
    """``fn`` outside :func:`checks_as_nan`; inside it, a wrapper of its own (one per ``fn``).
    Pass a solver's function through this where the solver is jitted by its library
    (``optimistix.root_find``): JAX caches the solver's trace, and with it the derivative rule's
    trace (lineax's check of the implicit linear solve), under the function's identity, so
    without this a trace made where checks raise would be reused where they must be NaN, or
    the reverse (a user's ``jax.grad`` getting NaN where it should raise)."""
    if not active():
        return fn
    wrapper = _KEYED.get(fn)
    if wrapper is None:
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            return fn(*args, **kwargs)

        _KEYED[fn] = wrapper
    return wrapper


def implicit_adjoint():
    """optimistix's implicit adjoint; inside :func:`checks_as_nan` with its linear solver named
    (``lineax.LU()``, the one ``AutoLinearSolver(well_posed=None)`` picks for the square Jacobian
    of a root find, so the same numbers): lineax checks the implicit linear solve with an
    ``error_if`` traced when its primitive is evaluated, and JAX caches that trace under the
    primitive's parameters, of which the solver is one; the default solver's trace stays the
    one of a check that raises."""
    import lineax as lx
    import optimistix as optx

    return optx.ImplicitAdjoint(linear_solver=lx.LU()) if active() else optx.ImplicitAdjoint()


def poison(token, failed):
    """``token`` with its floating arrays NaN where ``failed`` (a traced boolean, any batch
    shape reduced to one flag per call)."""
    bad = jnp.any(failed)

    def one(a):
        if isinstance(a, jax.Array) and jnp.issubdtype(a.dtype, jnp.inexact):
            return jnp.where(bad, jnp.full_like(a, jnp.nan), a)
        return a

    return jax.tree_util.tree_map(one, token)
