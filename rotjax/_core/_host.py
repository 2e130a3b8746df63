r"""Host-side helpers: NumPy linear algebra on one BLAS thread, host data onto the device without
compiling.

rotjax's entry points interleave compiled XLA kernels with small NumPy computations on the host
(route planning, mode tracking, continuation bookkeeping). NumPy's OpenBLAS runs a 64 x 64
``eigh`` or matrix product on every core and then keeps its worker threads spinning for a while
(``OPENBLAS_THREAD_TIMEOUT``); on a 2-core machine those spinning threads take the cores from the
XLA kernel that follows. Measured on ``rj.campbell(PlanarChain(64), 200 rates)``: the spectrum
kernel ran 45 ms (40 %) slower after the planner's one ``eigh`` of the mass matrix, and the whole
call 0.40 s instead of 0.27 s (``scripts/bench_campbell.py``, docs/performance.md).

:func:`one_blas_thread` limits the BLAS libraries loaded in the process to one thread for the
duration of a call (:mod:`threadpoolctl`, about 40 microseconds per call) and restores the
user's setting afterwards. The host computations it covers are small: one thread is as fast for
them, and XLA keeps the cores.

:func:`to_device` is ``jnp.asarray`` for host data without a compilation. In JAX 0.10,
``jnp.asarray`` of a NumPy array or a Python number binds ``lax.stage``, a dtype conversion
binds ``convert_element_type``, and outside a trace each compiles a small XLA program for every
new shape and dtype. That is 10-80 ms each, too quick for the persistent cache to keep, so every
process pays it again. ``rj.campbell`` compiled nine of them per call (0.15-0.3 s of a warm
first call). The conversion is done in NumPy instead, and ``jax.device_put`` gives the same
array (dtype, weak type, placement).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

import jax
import jax.numpy as jnp
import numpy as np

F = TypeVar("F", bound=Callable)

_NUMBERS = (bool, int, float, complex)


def to_device(x, dtype=None) -> jax.Array:
    """``jnp.asarray(x, dtype)``, the same array, without compiling for host data (NumPy arrays
    and scalars, Python numbers and lists of them). JAX arrays and tracers go to ``jnp.asarray``."""
    if isinstance(x, (jax.Array, jax.core.Tracer)):
        same = dtype is None or (x.dtype == jnp.dtype(dtype) and not getattr(x, "weak_type", False))
        return x if same else jnp.asarray(x, dtype)
    if dtype is None and type(x) in _NUMBERS:
        return jax.device_put(x)  # weakly typed, as jnp.asarray makes it
    a = np.asarray(x) if dtype is None else np.asarray(x, dtype=jnp.dtype(dtype))
    if a.dtype == object or isinstance(a, np.ma.MaskedArray):
        return jnp.asarray(x, dtype)  # JAX's own error or handling
    return jax.device_put(a)

_controller = None


def _blas_controller():
    global _controller
    if _controller is None:
        import scipy.linalg.cython_lapack  # noqa: F401 - the LAPACK of XLA's CPU kernels (jaxlib calls SciPy's)
        from threadpoolctl import ThreadpoolController

        _controller = ThreadpoolController()  # NumPy's BLAS and SciPy's, loaded now
    return _controller


def one_blas_thread(fn: F) -> F:
    """Run ``fn`` with the host BLAS (NumPy's OpenBLAS) limited to one thread (module docstring);
    nested calls and exceptions restore the setting they found."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with _blas_controller().limit(limits=1, user_api="blas"):
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def first(x) -> jax.Array:
    """``x[0]``, without compiling an indexing program when ``x`` is concrete."""
    return x[0] if isinstance(x, jax.core.Tracer) else to_device(np.asarray(x)[0])


__all__ = ["first", "one_blas_thread", "to_device"]
