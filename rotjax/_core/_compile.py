r"""rotjax's compiled programs and the XLA options they are compiled with.

Every compiled entry point of rotjax is an :func:`equinox.filter_jit` made by :func:`filter_jit`
here, so that all of them are compiled with the same XLA options, :func:`compiler_options`.

On the CPU, XLA compiles elementwise fusions with one of two code generators: the newer "fusion
emitters" (the default of jaxlib 0.10) and the older elemental emitters
(``xla_cpu_use_fusion_emitters=False``). rotjax's programs are second derivatives of Lagrangians:
hundreds of small fusions whose compilation, not their run time, is what a user waits for.
Measured on the 2-core machine of docs/performance.md, same programs, in one process:

- compile time with the older emitters 10-50 % shorter (the Hessian of an ExactBeam Lagrangian,
  a mass matrix, a vector field and its Jacobian, a batch of 200 PlanarChain(64) Hessians);
- run time the same within the machine's noise (0.84-1.10x), and each of those programs' results
  bitwise equal. Where rounding feeds back, the results can differ in the last bits and that
  difference grow to the size of a solver's tolerance: the spin-up of docs/spinup-benchmark.md
  (adaptive steps) ends with a tip deflection 2.2e-11 m apart (1e-6 of it) with the two emitters;
  an optimiser's KKT residual of 2e-7 changes in its fifth digit.
- ``rotjax scenes`` from an empty cache 277 s -> 214 s, with every number of its summary equal to
  the solvers' tolerances.

So rotjax compiles its own programs with the older emitters where the installed jaxlib offers
them. This is a per-program compile option: it does not change how the user's own ``jax.jit``
programs are compiled, and under a user's outer ``jax.jit`` the outer program's options apply.

Whether the jaxlib offers the option is found once, by compiling a two-operation probe with it
(about 20 ms, at rotjax's first compilation, not at import): XLA refuses an unknown option with
an error, and then rotjax compiles with XLA's defaults. ``ROTJAX_XLA_OPTIONS=default`` (or
``off``) makes rotjax use XLA's defaults throughout.
"""

from __future__ import annotations

import contextlib
import functools
import os
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import numpy as np

from . import _deferred, _traces

#: The options rotjax compiles its programs with where the jaxlib accepts them (module docstring).
QUICK_COMPILE: dict[str, Any] = {"xla_cpu_use_fusion_emitters": False}

_OFF = ("default", "off", "0", "false", "no", "none")


@functools.cache
def compiler_options() -> dict[str, Any] | None:
    """The XLA compile options of rotjax's programs: :data:`QUICK_COMPILE` if the installed jaxlib
    accepts them and ``ROTJAX_XLA_OPTIONS`` does not turn them off, else ``None`` (XLA's defaults).
    Decided once per process."""
    if os.environ.get("ROTJAX_XLA_OPTIONS", "").strip().lower() in _OFF:
        return None
    try:
        jax.jit(lambda x: 2.0 * x + 1.0, compiler_options=QUICK_COMPILE).lower(np.zeros(2)).compile()
    except Exception:  # noqa: BLE001 - an option this jaxlib does not know: XLA's defaults
        return None
    return dict(QUICK_COMPILE)


class _Jit:
    """:func:`equinox.filter_jit` of ``fun`` in two versions, both built at their first use: with
    :func:`compiler_options` for top-level calls (so that the probe runs when the first program
    compiles, after the user has chosen JAX's platform, not at import), and without them inside
    another trace, where JAX refuses compile options (the outer program's options apply there)."""

    def __init__(self, fun: Callable, kwargs: dict[str, Any], checks_as_nan: bool = False):
        functools.update_wrapper(self, fun)
        self._fun = fun
        self._kwargs = kwargs
        self._top = None
        self._nested = None
        self._checks_as_nan = checks_as_nan

    def _mode(self):
        return _deferred.checks_as_nan() if self._checks_as_nan else contextlib.nullcontext()

    def _jitted(self, top: bool) -> Callable:
        if top:
            if self._top is None:
                self._top = eqx.filter_jit(self._fun, compiler_options=compiler_options(), **self._kwargs)
            return self._top
        if self._nested is None:
            self._nested = eqx.filter_jit(self._fun, **self._kwargs)
        return self._nested

    def __call__(self, *args, **kwargs):
        with self._mode():  # tracing, lowering and compiling
            if compiler_options() is None or _traced((args, kwargs)):
                return self._jitted(False)(*args, **kwargs)
            try:
                if self._kwargs:  # donation and the like: not kept between processes
                    return self._jitted(True)(*args, **kwargs)
                return _traces.call(self._fun, args, kwargs, compiler_options(),
                                    lambda: self._jitted(True)(*args, **kwargs))
            except ValueError as error:  # called inside a trace with concrete arguments only
                if not str(error).startswith("`compiler_options` can only be passed to top-level"):
                    raise
            return self._jitted(False)(*args, **kwargs)

    def lower(self, *args, **kwargs):
        with self._mode():
            return self._jitted(True).lower(*args, **kwargs)

    def __get__(self, instance, owner=None):
        return self if instance is None else functools.partial(self, instance)


def _traced(tree) -> bool:
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree_util.tree_leaves(tree))


def filter_jit(fun: Callable | None = None, *, checks_as_nan: bool = False, **kwargs) -> Callable:
    """:func:`equinox.filter_jit` with rotjax's :func:`compiler_options` (also as a decorator
    with keyword arguments, ``@filter_jit(donate=...)``). ``checks_as_nan``: a program that
    reports failures itself, traced, lowered and compiled with runtime checks as NaN
    (:func:`rotjax._core._deferred.checks_as_nan`: no host callback, so JAX can cache it)."""
    if fun is None:
        return functools.partial(filter_jit, checks_as_nan=checks_as_nan, **kwargs)
    return _Jit(fun, kwargs, checks_as_nan)


def jit(fun: Callable, **kwargs) -> Callable:
    """:func:`jax.jit` with rotjax's :func:`compiler_options` (for programs lowered and compiled
    ahead of time, like the sweeps' chunk functions)."""
    return jax.jit(fun, compiler_options=compiler_options(), **kwargs)
