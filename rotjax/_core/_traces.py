r"""rotjax's traced programs kept between processes (``jax.export``), beside JAX's persistent
compilation cache.

**Why.** JAX's persistent cache keys on the lowered program, so a second process still traces and
lowers every program before it can look the compiled one up. For rotjax's programs (second
derivatives of Lagrangians inside Newton solves, implicit integrators) tracing and lowering are
most of a warm first call: 1.8 s of the 1.9 s of a first exact ``rj.linearize`` of a
``NoShearBeam(n=64)`` with the compiled program in the cache (docs/performance.md).

**What.** A top-level call of one of rotjax's compiled entry points (:mod:`rotjax._core._compile`)
exports its program (:func:`jax.export.export`: the traced and lowered StableHLO) once, and writes
it to ``<cache>/rotjax-traces``. A later process calling the same entry point with arguments of
the same structure reads it and compiles it (from JAX's cache) without tracing anything. The
results are bitwise those of the traced program (``tests/test_traces.py``).

**When a program is reused.** Only when everything it was traced from is the same. Its key is a
SHA-256 of:

- the source of every file of the rotjax package, and the versions of Python, NumPy, JAX, jaxlib,
  equinox, optimistix, lineax and diffrax: the code that is traced;
- the entry point: a module-level function of rotjax, by module and qualified name;
- the structure of its arguments: every pytree node's type and auxiliary data, every non-array
  leaf and the values of static fields, and each array's shape, dtype and weak type. Only types
  defined in rotjax, equinox, optimistix, lineax, diffrax, JAX, NumPy and Python's builtins are
  described, and only functions defined at module level in them. An argument holding anything
  else (a model class of the user's, a lambda, a user's objective) is never cached: its code is
  not in the key;
- JAX's configuration (``jax.config.values``), the XLA options of rotjax's programs, the thread's
  mode for runtime checks (:mod:`rotjax._core._deferred`), and the environment variables that
  JAX, XLA and equinox read (``JAX_*``, ``XLA_*``, ``EQX_*``).

What the key cannot see: code changed while a process runs (a monkeypatched rotjax function or
model method), and a dependency installed from a working copy whose version number did not move.
Work like that with ``ROTJAX_TRACE_CACHE=off``. Kept programs are never deleted; a new version
writes new ones beside them (delete the folder to reclaim the space).

A program that cannot be exported (it holds a host callback, whose address lives in one process:
a runtime check under ``jit``) is traced the usual way, and its key is remembered as such, on disk
too. Calls inside a trace (``jit``, ``vmap``, ``grad`` of the user's) never use this cache.

``ROTJAX_TRACE_CACHE=off`` turns it off; it is on wherever rotjax turned on JAX's persistent cache
(``ROTJAX_CACHE_DIR``, see :mod:`rotjax`). The test suite turns it off (``tests/conftest.py``)
except in ``tests/test_traces.py``, so that the other tests trace what they test.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import os
import sys
import threading
import types

import equinox as eqx
import jax
import numpy as np

from . import _deferred

_OFF = ("", "0", "off", "false", "no", "none")
_TRUSTED = ("rotjax", "equinox", "optimistix", "lineax", "diffrax", "jax", "jaxlib", "numpy", "builtins")
_PACKAGES = ("jax", "jaxlib", "equinox", "optimistix", "lineax", "diffrax", "numpy")
_ENV = ("JAX_", "XLA_", "EQX_")
_UNCACHEABLE = object()

_directory: str | None = None
_memory: dict = {}
_lock = threading.Lock()


def set_directory(compilation_cache_dir: str) -> None:
    """Keep traced programs beside the compilation cache rotjax turned on (``rotjax/__init__``)."""
    global _directory
    _directory = os.path.join(compilation_cache_dir, "rotjax-traces")


def directory() -> str | None:
    """Where traced programs are kept, or ``None`` (off)."""
    if os.environ.get("ROTJAX_TRACE_CACHE", "on").strip().lower() in _OFF:
        return None
    return _directory


@functools.cache
def _serialisable() -> bool:
    try:
        import flatbuffers  # noqa: F401  (jax.export's serialisation)
    except ImportError:
        return False
    return True


def tree_digest(root: str) -> str:
    """SHA-256 of every file below ``root`` (relative paths and contents; no ``__pycache__``)."""
    h = hashlib.sha256()
    for base, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            path = os.path.join(base, name)
            h.update(os.path.relpath(path, root).encode())
            with open(path, "rb") as f:
                h.update(hashlib.sha256(f.read()).digest())
    return h.hexdigest()


@functools.cache
def _code() -> str:
    """The traced code: rotjax's files and the versions of what it calls."""
    import importlib.metadata

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    versions = []
    for name in _PACKAGES:
        try:
            versions.append(f"{name}={importlib.metadata.version(name)}")
        except importlib.metadata.PackageNotFoundError:
            versions.append(f"{name}=?")
    return f"{sys.version}|{'|'.join(versions)}|{tree_digest(root)}"


def _trusted(t) -> bool:
    module = getattr(t, "__module__", None) or ""
    return module.split(".")[0] in _TRUSTED and "<" not in getattr(t, "__qualname__", "<")


def _importable(fn) -> bool:
    """Whether ``fn`` is what its module holds under its qualified name (so its module and name
    identify its code: no closure made at run time)."""
    obj = sys.modules.get(fn.__module__)
    for part in fn.__qualname__.split("."):
        obj = getattr(obj, part, None)
    return obj is fn


def _stable(x, out: list) -> bool:
    """Append a description of ``x`` that is the same in every process exactly when ``x`` is
    (module docstring); ``False`` if ``x`` cannot be described so."""
    t = type(x)
    if x is None or t in (bool, int, float, complex, str, bytes):
        out.append(f"{t.__name__}:{x!r}")
        return True
    if t in (tuple, list):
        out.append(f"{t.__name__}[")
        ok = all(_stable(v, out) for v in x)
        out.append("]")
        return ok
    if t is dict:
        out.append("dict{")
        ok = all(_stable(k, out) and _stable(x[k], out) for k in sorted(x, key=repr))
        out.append("}")
        return ok
    if isinstance(x, np.dtype):
        out.append(f"dtype:{x.str}")
        return True
    if isinstance(x, (np.ndarray, np.generic)) or (isinstance(x, jax.Array) and not isinstance(x, jax.core.Tracer)):
        a = np.ascontiguousarray(np.asarray(x))
        out.append(f"const:{a.dtype.str}{a.shape}:{hashlib.sha256(a.tobytes()).hexdigest()}")
        return True
    if isinstance(x, type):
        out.append(f"type:{x.__module__}.{x.__qualname__}")
        return _trusted(x)
    if not _trusted(t):
        return False
    if isinstance(x, enum.Enum):
        out.append(f"enum:{t.__module__}.{t.__qualname__}.{x.name}")
        return True
    if isinstance(x, (types.FunctionType, types.BuiltinFunctionType)):
        out.append(f"fn:{x.__module__}.{x.__qualname__}")
        return _trusted(x) and _importable(x)
    if isinstance(x, functools.partial):
        out.append("partial(")
        ok = _stable(x.func, out) and _stable(x.args, out) and _stable(dict(x.keywords), out)
        out.append(")")
        return ok
    if dataclasses.is_dataclass(x):  # equinox Modules among them
        out.append(f"{t.__module__}.{t.__qualname__}(")
        ok = all(_stable(f.name, out) and _stable(getattr(x, f.name, None), out) for f in dataclasses.fields(x))
        out.append(")")
        return ok
    text = repr(x)  # a sentinel such as equinox's `Missing`
    out.append(f"obj:{t.__module__}.{t.__qualname__}:{text}")
    return "0x" not in text and not vars(x) if hasattr(x, "__dict__") else "0x" not in text


def _node(td, out: list) -> bool:
    if td.num_nodes == 1 and td.num_leaves == 1:
        out.append("*")
        return True
    data = td.node_data()
    if data is None:
        out.append("None")
        return True
    typ, aux = data
    out.append(f"<{typ.__module__}.{typ.__qualname__}:")
    if not (_trusted(typ) and _stable(aux, out)):
        return False
    ok = all(_node(c, out) for c in td.children())
    out.append(">")
    return ok


@functools.cache
def _process() -> str:
    """What is fixed for the process: the variables JAX, XLA and equinox read when they start."""
    env = repr(sorted((k, v) for k, v in os.environ.items() if k.startswith(_ENV)))
    return f"{env}|{jax.default_backend()}"


def _environment() -> str:
    config = repr(sorted((k, repr(v)) for k, v in jax.config.values.items() if "cache" not in k and "log" not in k))
    return f"{config}|{_process()}|{_deferred.active()}"


try:  # JAX's own key of its tracing cache: the configuration a trace depends on, in 0.3 us
    from jax._src.config import trace_context as _trace_context
except ImportError:  # pragma: no cover - another JAX: the whole configuration, in 30 us
    def _trace_context():
        return tuple(jax.config.values.values())


def key(fun, args: tuple, kwargs: dict, options) -> str | None:
    """The key of ``fun(*args, **kwargs)``'s program (module docstring), or ``None`` if some part
    of it cannot be described."""
    if not isinstance(fun, types.FunctionType) or not _trusted(fun) or fun.__closure__ is not None:
        return None  # (rotjax's entry points are wrapped by filter_jit: the module holds the wrapper)
    leaves, treedef = jax.tree_util.tree_flatten((args, kwargs))
    out = [_code(), f"{fun.__module__}.{fun.__qualname__}", repr(options), _environment()]
    if not _node(treedef, out):
        return None
    for leaf in leaves:
        if eqx.is_array(leaf):
            weak = bool(getattr(leaf, "weak_type", False))
            out.append(f"array:{np.dtype(leaf.dtype).str}{tuple(leaf.shape)}{'w' if weak else ''}")
        elif not _stable(leaf, out):
            return None
    return hashlib.sha256("\x1f".join(out).encode()).hexdigest()


class _Slot:
    """The place of the ``i``-th array in an output's skeleton."""

    __slots__ = ("i",)

    def __init__(self, i: int):
        self.i = i

    def __reduce__(self):
        return (_Slot, (self.i,))


class _Program:
    """A kept program: the jitted call of the exported one, and the output rebuilt around its
    arrays (the output's other leaves are constants of the trace)."""

    def __init__(self, call, skeleton):
        self.call = call
        self.leaves, self.treedef = jax.tree_util.tree_flatten(skeleton, is_leaf=lambda s: isinstance(s, _Slot))
        self.slots = [(k, s.i) for k, s in enumerate(self.leaves) if isinstance(s, _Slot)]

    def __call__(self, arrays):
        flat = self.call(*arrays)
        out = list(self.leaves)
        for k, i in self.slots:
            out[k] = flat[i]
        return jax.tree_util.tree_unflatten(self.treedef, out)


def _export(fun, args, kwargs, arrays):
    leaves, treedef = jax.tree_util.tree_flatten((args, kwargs))
    dynamic = [eqx.is_array(leaf) for leaf in leaves]
    box = {}

    def flat(*xs):
        it = iter(xs)
        a, k = jax.tree_util.tree_unflatten(treedef, [next(it) if d else leaf for d, leaf in zip(dynamic, leaves)])
        out_leaves, out_def = jax.tree_util.tree_flatten(fun(*a, **k))
        slots = iter(range(len(out_leaves)))
        box["skeleton"] = jax.tree_util.tree_unflatten(
            out_def, [_Slot(next(slots)) if eqx.is_array(leaf) else leaf for leaf in out_leaves])
        return tuple(leaf for leaf in out_leaves if eqx.is_array(leaf))

    exported = jax.export.export(jax.jit(flat), platforms=[jax.default_backend()])(*arrays)
    return exported, box["skeleton"]


def _jitted(exported, options):
    return jax.jit(exported.call, compiler_options=options)


def _read(path, options):
    import pickle

    try:
        with open(path, "rb") as f:
            blob, skeleton = pickle.load(f)
        return _Program(_jitted(jax.export.deserialize(bytearray(blob)), options), skeleton)
    except Exception:  # noqa: BLE001 - unreadable, truncated, from another version: trace again
        return None


def _write(path, payload) -> None:
    import pickle
    import tempfile

    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(path), suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one
    except Exception:  # noqa: BLE001 - read-only or full disk: the cache is an optimisation only
        pass


def call(fun, args: tuple, kwargs: dict, options, traced_call):
    """``fun(*args, **kwargs)`` from a kept program when there is one, else exported and kept, else
    (``traced_call()``) traced the usual way."""
    run = kept(fun, args, kwargs, options)
    return traced_call() if run is None else run()


def kept(fun, args: tuple, kwargs: dict, options):
    """``fun(*args, **kwargs)`` as a kept program bound to the arrays of the arguments (a function
    of no arguments: read from disk or exported and written the first time), or ``None``: the
    cache is off, or the call cannot be kept (module docstring)."""
    found = program(fun, args, kwargs, options)
    if found is None:
        return None
    arrays = [leaf for leaf in jax.tree_util.tree_leaves((args, kwargs)) if eqx.is_array(leaf)]
    return functools.partial(found, arrays)


def program(fun, args: tuple, kwargs: dict, options):
    """The kept program of ``fun(*args, **kwargs)``, a function of the list of the arguments'
    arrays (in the order of ``jax.tree_util.tree_leaves((args, kwargs))``), or ``None``."""
    where = directory()
    if where is None or not _serialisable():
        return None
    leaves, treedef = jax.tree_util.tree_flatten((args, kwargs))
    arrays = [leaf for leaf in leaves if eqx.is_array(leaf)]
    try:
        memo = (fun, treedef, tuple(leaf for leaf in leaves if not eqx.is_array(leaf)),
                tuple((np.dtype(a.dtype).str, tuple(a.shape), bool(getattr(a, "weak_type", False))) for a in arrays),
                repr(options), _trace_context(), _deferred.active())
        found = _memory.get(memo)
    except TypeError:  # something unhashable: not cacheable
        return None
    if found is None:
        found = _load_or_export(fun, args, kwargs, arrays, options, where)
        with _lock:
            _memory[memo] = found
    return None if found is _UNCACHEABLE else found


def _load_or_export(fun, args, kwargs, arrays, options, where):
    k = key(fun, args, kwargs, options)
    if k is None:
        return _UNCACHEABLE
    path = os.path.join(where, k[:2], k)
    if os.path.exists(path + ".none"):
        return _UNCACHEABLE
    program = _read(path, options) if os.path.exists(path) else None
    if program is not None:
        return program
    import pickle

    try:
        exported, skeleton = _export(fun, args, kwargs, arrays)
        blob = exported.serialize()
        pickle.dumps(skeleton)
    except Exception:  # noqa: BLE001 - a host callback, an unpicklable output, a user's error:
        _write(path + ".none", b"")  # the usual trace raises the user's errors again
        return _UNCACHEABLE
    _write(path, (blob, skeleton))
    return _Program(_jitted(exported, options), skeleton)


__all__ = ["call", "directory", "kept", "key", "program", "set_directory", "tree_digest"]
