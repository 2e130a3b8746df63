"""Runtime checks as data inside rotjax's own compiled programs, so that they can be cached.

A runtime check under ``jax.jit`` (``equinox.error_if``, which rotjax's :func:`raise_if_failed`
uses for a traced outcome, and which diffrax uses on its save times) is a host callback in the
compiled program. JAX does not write a program with a host callback to its persistent
compilation cache (the callback is a pointer into this process), so every process compiled
rotjax's largest programs again (measured: ``rj.simulate``'s solve, 2-10 s, and
``rj.optimize``'s loop, 7-24 s, were never in the cache; docs/performance.md).

:func:`checks_as_nan` is the way out for the programs rotjax owns. While it is active (rotjax
enters it around the whole call of such a program: ``filter_jit(checks_as_nan=True)`` in
``rotjax/_core/_compile.py``, so tracing, lowering and compiling all happen in it):

- a failed outcome of a rotjax entry point called in that body (e.g. ``rj.natural_frequencies``
  inside ``rj.optimize``'s objective) makes its returned arrays NaN instead of raising;
- equinox's ``error_if`` in third-party code traced there (diffrax's checks of the save times,
  lineax's check of an implicit derivative's linear solve) does the same (equinox's documented
  ``EQX_ON_ERROR=nan`` behaviour, in this mode only).

A trace made in one mode must not serve the other (a user's ``jax.jit`` helper traced inside
``rj.optimize`` and called by the user afterwards must still raise). The mode is a JAX user
context (``jax.make_user_context``), which is part of the key of JAX's tracing, lowering and
compilation caches, and thread-local: every jitted function, the user's, rotjax's and the
libraries', is traced apart in each mode.

The owner of the program must then turn those NaNs into an outcome and raise at its own
boundary with the reason: ``rj.simulate`` checks its save times itself and reports a non-finite
state as ``simulation_nonfinite``; ``rj.optimize`` stops with ``design_nonfinite`` and, at its
boundary, evaluates the problem at the last iterate outside the compiled loop to name the
failure. A user's own ``jax.jit`` around rotjax is not affected: there the checks raise.
"""

from __future__ import annotations

import contextlib
import functools

import jax
import jax.numpy as jnp

# the mode, in the key of JAX's caches (thread-local); None where this JAX has no user contexts
_MODE = jax.make_user_context(False) if hasattr(jax, "make_user_context") else None


def active() -> bool:
    """Whether a traced failure should become NaN (inside :func:`checks_as_nan`)."""
    return bool(_MODE.value) if _MODE is not None else False


def _equinox_errors():
    """equinox's error module, if it routes every traced ``error_if`` through the jitted
    ``branched_error_if_impl_jit`` (which :func:`checks_as_nan` wraps); else None (then
    third-party checks stay host callbacks: slower to start, never wrong;
    ``tests/test_deferred.py`` notices)."""
    try:
        from equinox import _errors
    except ImportError:  # pragma: no cover - a future equinox
        return None
    ok = callable(getattr(_errors, "branched_error_if_impl_jit", None)) and callable(
        getattr(_errors, "branched_error_if_impl", None))
    return _errors if ok else None


_ORIGINAL = {}


def _checks(x, pred, index, msgs, *, on_error="default"):
    """equinox's jitted check, with ``on_error='nan'`` (``EQX_ON_ERROR=nan``'s behaviour) for a
    check that did not choose, where this thread is in the mode; as it was elsewhere."""
    if on_error == "default" and active():
        on_error = "nan"
    return _ORIGINAL["jit"](x, pred, index, msgs, on_error=on_error)


@functools.cache
def _install() -> bool:
    """Route equinox's traced checks through :func:`_checks` (once per process)."""
    errors = _equinox_errors()
    if errors is None or _MODE is None:
        return False
    _ORIGINAL["jit"] = errors.branched_error_if_impl_jit
    errors.branched_error_if_impl_jit = _checks
    return True


@contextlib.contextmanager
def checks_as_nan():
    """Trace, lower and compile the enclosed code with runtime checks as NaN (see the module's
    docstring). Without JAX's user contexts this does nothing: the checks stay callbacks."""
    if _MODE is None or not _install():
        yield
        return
    with _MODE(True):
        yield


def poison(token, failed):
    """``token`` with its floating arrays NaN where ``failed`` (a traced boolean, any batch
    shape reduced to one flag per call)."""
    bad = jnp.any(failed)

    def one(a):
        if isinstance(a, jax.Array) and jnp.issubdtype(a.dtype, jnp.inexact):
            return jnp.where(bad, jnp.full_like(a, jnp.nan), a)
        return a

    return jax.tree_util.tree_map(one, token)
