"""Evaluating the user's single-point function over a chunk: compiled once, ``jax.vmap`` over the
chunk's points, every point's outcome as data.

The user's ``fn`` maps one point (keyword arguments named like the axes, 0-d arrays) to a dict of
arrays. Entries that are outcomes (an :class:`rotjax.RESULTS` item, or an optimistix / diffrax
one, e.g. ``rj.equilibrium(..., throw=False).result``) are not stored as variables: they decide
the point's ``result`` (the first unsuccessful one, in the dict's order). A successful point
whose floating outputs hold a NaN or an inf is ``sweep_nonfinite``. At every failed point the
floating outputs are NaN. A chunk whose evaluation raises (e.g. an ``equinox`` runtime error of a
solver called with ``throw=True`` inside ``fn``) is evaluated again point by point, and the
points that raise are ``sweep_raised`` with their error messages kept.

Compiled chunk functions are cached per process: locally by ``fn`` (as ``jax.jit`` caches by
function), on a dask worker by a token (a hash of ``fn`` as cloudpickle sends it, and of the
batch layout), so that every worker compiles once and keeps its compiled function for all the
chunks it is sent, and for later sweeps of the same function.
"""

from __future__ import annotations

import collections
import re
import threading
import weakref

import jax
import jax.numpy as jnp
import numpy as np

from .._core._compile import jit
from .._core._results import RESULTS

_RESULT_DTYPE = np.int16


def _is_outcome(value) -> bool:
    return hasattr(value, "_enumeration") and hasattr(value, "_value")


def _as_outcome(name, value):
    if value._enumeration is RESULTS:
        return value
    try:
        return RESULTS.promote(value)
    except Exception as exc:
        raise ValueError(f"fn's output {name!r} is an outcome of an enumeration rotjax does not know "
                         f"({value._enumeration.__name__}); return an rj.RESULTS, optimistix or diffrax "
                         "result, or the outcome as an integer array") from exc


def point_function(fn, names):
    """``one(*scalars) -> (outputs, code)``: ``fn`` at one point, its outcome as an int16 code and
    its floating outputs NaN where the outcome is a failure."""

    def one(*xs):
        out = fn(**dict(zip(names, xs)))
        if not isinstance(out, dict):
            raise ValueError(f"fn must return a dict of arrays (one entry per output), got {type(out).__name__}")
        outcomes, data = [], {}
        for key, value in out.items():
            if not isinstance(key, str):
                raise ValueError(f"fn's output names must be strings, got {key!r}")
            if _is_outcome(value):
                outcomes.append(_as_outcome(key, value))
            else:
                data[key] = jnp.asarray(value)
        code = jnp.asarray(RESULTS.successful._value)
        for r in reversed(outcomes):  # the first unsuccessful outcome wins
            v = jnp.asarray(r._value)
            code = jnp.where(v != RESULTS.successful._value, v, code)
        floating = [x for x in data.values() if jnp.issubdtype(x.dtype, jnp.inexact)]
        finite = (jnp.all(jnp.stack([jnp.all(jnp.isfinite(x)) for x in floating])) if floating
                  else jnp.asarray(True))
        ok = code == RESULTS.successful._value
        code = jnp.where(ok & ~finite, RESULTS.sweep_nonfinite._value, code)
        ok = code == RESULTS.successful._value
        data = {k: jnp.where(ok, x, jnp.nan) if jnp.issubdtype(x.dtype, jnp.inexact) else x
                for k, x in data.items()}
        return data, code.astype(_RESULT_DTYPE)

    return one


def output_spec(fn, names, dtypes):
    """Shapes and dtypes of ``fn``'s stored outputs at one point (``jax.eval_shape``: traced, not
    compiled or run)."""
    args = [jax.ShapeDtypeStruct((), d) for d in dtypes]
    data, _ = jax.eval_shape(point_function(fn, names), *args)
    return {k: (tuple(v.shape), np.dtype(v.dtype)) for k, v in data.items()}


class ChunkFunction:
    """``fn`` compiled for a batch of ``batch`` points (``jax.jit(jax.vmap(...))`` with rotjax's
    compile options, lowered and compiled ahead of time), with a single-point fallback built only if a chunk raises."""

    def __init__(self, fn, names, dtypes, batch):
        self.names, self.dtypes, self.batch = tuple(names), tuple(np.dtype(d) for d in dtypes), int(batch)
        self._one = point_function(fn, self.names)
        args = [jax.ShapeDtypeStruct((self.batch,), d) for d in self.dtypes]
        self.compiled = jit(jax.vmap(self._one)).lower(*args).compile()
        self._single = None

    def __call__(self, points: dict[str, np.ndarray], spec):
        """Outputs (numpy, leading axis the ``n <= batch`` points), codes ``(n,)`` and a list of
        ``(point index, message)`` for points that raised."""
        n = len(next(iter(points.values())))
        cols = []
        for name, dtype in zip(self.names, self.dtypes):
            col = np.asarray(points[name], dtype=dtype)
            cols.append(np.concatenate([col, np.repeat(col[-1:], self.batch - n)]) if n < self.batch else col)
        try:
            data, code = self.compiled(*cols)
            data = {k: np.asarray(v)[:n] for k, v in data.items()}
            return data, np.asarray(code)[:n], []
        except Exception:  # a point raised: find which, point by point
            return self._point_by_point(cols, n, spec)

    def _point_by_point(self, cols, n, spec):
        if self._single is None:
            self._single = jit(self._one)
        data = {k: np.zeros((n, *shape), dtype) for k, (shape, dtype) in spec.items()}
        codes = np.empty(n, _RESULT_DTYPE)
        errors = []
        for i in range(n):
            try:
                d, c = self._single(*(col[i] for col in cols))
                for k in data:
                    data[k][i] = np.asarray(d[k])
                codes[i] = int(c)
            except Exception as exc:
                for k, (shape, dtype) in spec.items():
                    if np.issubdtype(dtype, np.inexact):
                        data[k][i] = np.nan
                codes[i] = RESULTS.sweep_raised._value
                errors.append((i, _short_message(exc)))
        return data, codes, errors


def result_attrs() -> dict:
    names = list(RESULTS._name_to_item)
    values = [int(RESULTS._name_to_item[n]._value) for n in names]
    return {"long_name": "outcome of the point (rj.RESULTS)", "flag_values": values,
            "flag_meanings": " ".join(names)}


def outcome_names() -> list[str]:
    return list(RESULTS._name_to_item)


def _short_message(exc) -> str:
    """The line of an error that says what went wrong (a callback's error, e.g. an equinox
    runtime error, is buried in XLA's traceback text)."""
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    named = [ln for ln in lines if re.match(r"^[\w.]*(Error|Exception)\w*: ", ln) and "CpuCallback error" not in ln]
    if named:
        kind, _, text = named[-1].partition(": ")
        return f"{kind.rsplit('.', 1)[-1].lstrip('_')}: {text}"
    return f"{type(exc).__name__}: {lines[0] if lines else ''}"


# --- caches --------------------------------------------------------------------------------------

_LOCAL: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_TOKENS: "collections.OrderedDict[str, ChunkFunction]" = collections.OrderedDict()
_LOCK = threading.Lock()
BUILDS = collections.Counter()  # compilations per token (read by the tests on each worker)


def local_chunk_function(fn, names, dtypes, batch) -> ChunkFunction:
    """The compiled chunk function of ``fn`` in this process (cached by ``fn``, like ``jax.jit``)."""
    key = (tuple(names), tuple(np.dtype(d).str for d in dtypes), int(batch))
    try:
        per_fn = _LOCAL.setdefault(fn, {})
    except TypeError:  # not weak-referenceable (e.g. a builtin): no cache
        return ChunkFunction(fn, names, dtypes, batch)
    if key not in per_fn:
        per_fn[key] = ChunkFunction(fn, names, dtypes, batch)
    return per_fn[key]


def token_chunk_function(token, fn, names, dtypes, batch, keep: int = 4) -> ChunkFunction:
    """The compiled chunk function of the sweep ``token`` in this (worker) process: built on the
    first chunk, kept for the others (the ``keep`` most recent sweeps are kept)."""
    with _LOCK:
        if token in _TOKENS:
            _TOKENS.move_to_end(token)
            return _TOKENS[token]
        cf = ChunkFunction(fn, names, dtypes, batch)
        BUILDS[token] += 1
        _TOKENS[token] = cf
        while len(_TOKENS) > keep:
            _TOKENS.popitem(last=False)
        return cf


def run_chunk(token, fn, names, dtypes, batch, spec, k, points):
    """A dask task: evaluate chunk ``k`` (its ``points``) on this worker. (The worker imports this
    module by name to unpickle the task, and with it the package's ``__init__``: float64 and the
    compilation cache are set before anything is traced.)"""
    cf = token_chunk_function(token, fn, names, dtypes, batch)
    data, codes, errors = cf(points, spec)
    return k, data, codes, errors
