"""The one way to declare a model's fields, and the checks of parameters, integers and choices.

A model declares each physical parameter with :func:`parameter` (an array field: its converter
:func:`as_param` and its rule, checked once for every model by
:meth:`rotjax.AbstractModel.__check_init__` through :func:`check_fields`) and each discrete setting
(resolution, element order, a choice of discretisation) with :func:`option` (a static field)::

    class Spring(rj.AbstractModel):
        k: jax.Array = rj.parameter("positive", doc="stiffness [N/m]")
        m: jax.Array = rj.parameter("positive", default=1.0)

Checks run on concrete values only: under jit/vmap/grad the fields are tracers and cannot be
inspected, so a traced value is trusted (it was checked when it was built concretely, or its
values come from an optimiser the user controls); its shape and dtype are still checked. Each
failure is a ``ValueError`` that names the parameter and the rule it broke, raised when the
model is built, before anything is compiled.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._host import to_device

RULES = ("finite", "positive", "nonnegative")
_KEY = "rotjax"  # key of the field metadata


def _concrete(x):
    """``x`` as a NumPy array if it is concrete, ``None`` if it is traced."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x)
    except Exception:  # pragma: no cover - exotic array types
        return None


def _is_traced(x) -> bool:
    return isinstance(x, jax.core.Tracer)


# ----------------------------------------------------------------------------------------------
# parameters (array fields)


def as_param(x):
    """Converter of parameter fields: numbers, lists and arrays of real numbers become a JAX array
    of floating dtype (integers become the default float, float64; float32 stays float32).

    Anything else (``None``, strings, objects) is returned unchanged so that the field's check
    (:func:`check_fields`, which knows the field's name) refuses it by name; complex and boolean
    arrays are kept for the same reason.
    """
    if x is None or isinstance(x, (str, bytes)):
        return x
    if _is_traced(x):
        return x if jnp.issubdtype(x.dtype, jnp.inexact) else x.astype(jnp.result_type(float))
    dtype = getattr(x, "dtype", None)
    if dtype is None:
        try:
            dtype = np.asarray(x).dtype
        except Exception:  # ragged lists and the like
            return x
    if dtype == object or dtype == np.bool_ or not np.issubdtype(dtype, np.number):
        return x
    return to_device(x, None if np.issubdtype(dtype, np.inexact) else jnp.result_type(float))


@dataclasses.dataclass(frozen=True)
class _Param:
    rule: str
    shape: tuple | None
    per: str | Callable | None
    above: float | None
    at_least: float | None
    why: str
    optional: bool
    doc: str


def parameter(
    rule: str = "finite",
    *,
    shape: tuple | None = (),
    per: str | Callable[[Any], str] | None = None,
    above: float | None = None,
    at_least: float | None = None,
    why: str = "",
    doc: str = "",
    default: Any = dataclasses.MISSING,
    **field_kwargs,
) -> Any:
    """Declare a physical parameter of a model: an array field with a rule.

    **Arguments:**

    - `rule`: ``"finite"`` (default), ``"positive"`` (> 0) or ``"nonnegative"`` (>= 0); every rule
      includes finiteness.
    - `shape`: the required shape. ``()`` (default): a scalar. A tuple whose entries are integers
      or names of integer attributes (or properties) of the model, resolved when it is checked:
      ``("n",)`` is one value per element of a model with ``n`` elements, ``("n", 3)`` three per
      element. ``None``: any shape.
    - `per`: what the leading axis of `shape` counts: a word (``"element"``, ``"link"``: the error
      message says "one value per element"), a phrase used as is (``"values at the n + 1 LGL
      nodes"``) or a callable ``model -> phrase``. The leading axis is then optional:
      ``shape[1:]`` (a scalar for ``("n",)``) is accepted as well and stored as given (the model
      broadcasts it where it is used).
    - `above`, `at_least`: an extra strict / inclusive lower bound, with `why` (a short reason
      for the error message), e.g. ``parameter(above=1.0, why="the supports stretch the string")``.
    - `doc`: a short description with units, used in error messages.
    - `default`: the default value; ``None`` makes the parameter optional (``None`` allowed).
    - `field_kwargs`: passed on to :func:`equinox.field` (e.g. ``kw_only=True``).

    **Returns:**

    An :func:`equinox.field` with converter :func:`as_param` whose rule
    :meth:`rotjax.AbstractModel.__check_init__` checks when the model is built.
    """
    if rule not in RULES:
        raise ValueError(f"'rule' must be one of {RULES}, got {rule!r}")
    spec = _Param(rule, None if shape is None else tuple(shape), per, above, at_least, why,
                  default is None, doc)
    metadata = dict(field_kwargs.pop("metadata", {}) or {})
    metadata[_KEY] = spec
    return eqx.field(converter=as_param, default=default, metadata=metadata, **field_kwargs)


def _describe(name: str, doc: str = "") -> str:
    return f"parameter {name!r}" + (f" ({doc})" if doc else "")


def _show(v: np.ndarray, bad: np.ndarray | None = None) -> str:
    if v.size <= 8:
        return np.array2string(v, threshold=8) if v.ndim else f"{v.item()!r}"
    if bad is not None and np.any(bad):
        idx = np.argwhere(bad)[0]
        return f"{int(np.sum(bad))} of {v.size} entries, e.g. {v[tuple(idx)].item()!r} at index {tuple(int(i) for i in idx)}"
    return f"an array of shape {v.shape}"


def _numeric(label: str, value, optional: bool = False):
    """Refuse non-numbers, complex and booleans by name; return the concrete NumPy array (or
    ``None`` for a traced value or an allowed ``None``)."""
    if value is None:
        if optional:
            return None
        raise ValueError(f"{label} must be a real number or an array of real numbers, got None")
    dtype = getattr(value, "dtype", None)
    if _is_traced(value):
        if jnp.issubdtype(dtype, jnp.complexfloating):
            raise ValueError(f"{label} must be real, got a traced array of dtype {dtype}")
        return None
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{label} must be a real number or an array of real numbers, got {value!r} (str)")
    try:
        v = np.asarray(value)
    except Exception:
        v = None
    if v is None or v.dtype == object or not (np.issubdtype(v.dtype, np.number) or v.dtype == np.bool_):
        raise ValueError(f"{label} must be a real number or an array of real numbers, "
                         f"got {value!r} ({type(value).__name__})")
    if np.issubdtype(v.dtype, np.complexfloating):
        raise ValueError(f"{label} must be real, got the complex value {_show(v)}")
    if v.dtype == np.bool_:
        raise ValueError(f"{label} must be a real number, got the boolean {_show(v)}")
    return v


def _phrase(per: str, lead: str) -> str:
    return per if " " in per else f"{lead} {per}"


def check_param(
    name: str,
    value,
    *,
    rule: str = "finite",
    shape: tuple | None = None,
    per: str | None = None,
    above: float | None = None,
    at_least: float | None = None,
    why: str = "",
    doc: str = "",
    optional: bool = False,
) -> None:
    """Raise ``ValueError`` naming ``name`` if ``value`` breaks a parameter rule (the worker of
    :func:`check_fields`; call it directly only for parameters that are not fields).

    **Arguments:** as :func:`parameter`, with `shape` already resolved to integers (``None``: any
    shape) and `optional` allowing ``None``.
    """
    label = _describe(name, doc)
    v = _numeric(label, value, optional)
    if value is None:
        return
    if shape is not None:
        want = tuple(shape)
        got = tuple(jnp.shape(value))
        allowed = (want, want[1:]) if (per and want) else (want,)
        if got not in allowed:
            if len(allowed) == 1:
                rule_text = "be a scalar" if want == () else f"have shape {want}"
            elif want[1:] == ():
                rule_text = f"be a scalar or have shape {want} ({_phrase(per, 'one value per')})"
            else:
                rule_text = f"have shape {want[1:]} or {want} ({_phrase(per, 'one row per')})"
            raise ValueError(f"{label} must {rule_text}, got shape {got}")
    if v is None:
        return
    bad = ~np.isfinite(v)
    if np.any(bad):
        raise ValueError(f"{label} must be finite, got {_show(v, bad)}")
    checks = []
    if rule == "positive":
        checks.append((v <= 0, "be positive (> 0)"))
    elif rule == "nonnegative":
        checks.append((v < 0, "be non-negative (>= 0)"))
    elif rule != "finite":
        raise ValueError(f"'rule' must be one of {RULES}, got {rule!r}")
    reason = f" ({why})" if why else ""
    if above is not None:
        checks.append((v <= above, f"be > {above:g}{reason}"))
    if at_least is not None:
        checks.append((v < at_least, f"be >= {at_least:g}{reason}"))
    for bad, text in checks:
        if np.any(bad):
            raise ValueError(f"{label} must {text}, got {_show(v, bad)}")


# ----------------------------------------------------------------------------------------------
# options (static fields: resolutions, orders, choices)


@dataclasses.dataclass(frozen=True)
class _Option:
    minimum: int | None
    maximum: int | None
    choices: tuple | None
    what: str


def _as_option(x):
    return int(x) if isinstance(x, np.integer) else x


def option(
    default: Any = dataclasses.MISSING,
    *,
    minimum: int | None = None,
    maximum: int | None = None,
    choices: Sequence | None = None,
    what: str = "",
    **field_kwargs,
) -> Any:
    """Declare a discrete setting of a model (a static field: changing it recompiles).

    **Arguments:**

    - `default`: the default value.
    - `minimum`, `maximum`: an integer option in ``minimum..maximum`` (bool, float and ``None``
      are refused).
    - `choices`: instead, the allowed values (e.g. ``("chain", "spectral")``).
    - `what`: a short description for error messages (e.g. ``"number of elements"``).
    - `field_kwargs`: passed on to :func:`equinox.field`.

    **Returns:**

    A static :func:`equinox.field` checked by :func:`check_fields` when the model is built.
    """
    spec = _Option(minimum, maximum, None if choices is None else tuple(choices), what)
    metadata = dict(field_kwargs.pop("metadata", {}) or {})
    metadata[_KEY] = spec
    return eqx.field(static=True, converter=_as_option, default=default, metadata=metadata, **field_kwargs)


def check_section(name: str, value, shape: tuple[int, ...], *, rule: str = "positive",
                  what: str = "one value per element, root to tip") -> None:
    """A section property that is not a field: a scalar or an array of shape ``shape`` (``what``
    says what its entries stand for), every entry obeying ``rule`` (:func:`check_param`)."""
    check_param(name, value, rule=rule, shape=tuple(shape), per=what)


def check_int(name: str, value, *, minimum: int | None = 1, maximum: int | None = None, what: str = "") -> int:
    """``int(value)`` if ``value`` is an integer in ``minimum..maximum``; otherwise a
    ``ValueError`` naming ``name`` (and ``what`` it counts). Booleans, floats (even ``2.0``) and
    ``None`` are refused."""
    label = f"{name!r}" + (f" ({what})" if what else "")
    if minimum is not None and maximum is not None:
        rule = f"an integer in {minimum}..{maximum}"
    elif minimum is not None:
        rule = f"an integer >= {minimum}"
    elif maximum is not None:
        rule = f"an integer <= {maximum}"
    else:
        rule = "an integer"
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{label} must be {rule}, got {value!r}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ValueError(f"{label} must be {rule}, got {value!r}")
    return int(value)


def check_resolution(n, name: str = "n", minimum: int = 1) -> int:
    """A resolution (number of elements, links, polynomial degree): :func:`check_int`."""
    return check_int(name, n, minimum=minimum, what="resolution")


def check_choice(name: str, value, choices: Sequence):
    """``value`` if it is one of ``choices``; otherwise a ``ValueError`` listing them."""
    try:
        ok = value in tuple(choices)
    except Exception:  # unhashable or incomparable values
        ok = False
    if not ok:
        raise ValueError(f"{name!r} must be one of {tuple(choices)}, got {value!r}")
    return value


def check_type(name: str, value, cls: type, *, what: str | None = None):
    """``value`` if it is an instance of ``cls``; otherwise a ``ValueError`` naming ``name`` and
    the expected type (``what``, default the class's name)."""
    if not isinstance(value, cls):
        raise ValueError(f"{name!r} must be a {what or cls.__name__}, got {type(value).__name__}")
    return value


def _resolve(module, shape):
    if shape is None:
        return None
    out = []
    for s in shape:
        if isinstance(s, str):
            v = getattr(module, s)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise TypeError(f"shape entry {s!r} of {type(module).__name__} must name an integer, got {v!r}")
            out.append(int(v))
        else:
            out.append(int(s))
    return tuple(out)


def check_fields(module) -> None:
    """Check every field declared with :func:`option` and :func:`parameter` (options first, since
    shapes may refer to them). :meth:`rotjax.AbstractModel.__check_init__` calls it; a plain
    :class:`equinox.Module` (e.g. a hub) calls it from its own ``__check_init__``."""
    fields = [f for f in dataclasses.fields(module) if _KEY in f.metadata]
    for f in fields:
        spec = f.metadata[_KEY]
        if isinstance(spec, _Option):
            value = getattr(module, f.name)
            if spec.choices is not None:
                check_choice(f.name, value, spec.choices)
            else:
                check_int(f.name, value, minimum=spec.minimum, maximum=spec.maximum, what=spec.what)
    for f in fields:
        spec = f.metadata[_KEY]
        if isinstance(spec, _Param):
            per = spec.per(module) if callable(spec.per) else spec.per
            check_param(f.name, getattr(module, f.name), rule=spec.rule, shape=_resolve(module, spec.shape),
                        per=per, above=spec.above, at_least=spec.at_least, why=spec.why,
                        doc=spec.doc, optional=spec.optional)


# ----------------------------------------------------------------------------------------------
