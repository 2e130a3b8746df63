r"""Host-side NumPy linear algebra on one BLAS thread.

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
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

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


__all__ = ["one_blas_thread"]
