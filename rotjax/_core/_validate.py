"""The one set of argument validators of rotjax: states, rotation rates, models, the rotation
kind, the models' validity limits; with the field declarations and parameter checks of
:mod:`rotjax._core._fields` (re-exported here, so every check is imported from one place).

Checks run on concrete values only (a traced value is trusted; its shape and dtype are still
checked). Each failure is a ``ValueError`` that names the argument and the rule it broke.
"""

from __future__ import annotations

import sys
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from ._host import to_device
from ._fields import (  # noqa: F401  (the one validator set)
    _concrete,
    _is_traced,
    as_param,
    parameter,
    check_param,
    option,
    check_section,
    check_int,
    check_resolution,
    check_choice,
    check_type,
    check_fields,
    RULES,
)
from ._model import AbstractModel, Validity


# states, rotation rates, models


def check_state(name: str, value, *, size: int | None = None, ndim: int | None = 1) -> None:
    """Raise ``ValueError`` if a concrete state array is non-finite or has the wrong size."""
    if ndim is not None and jnp.ndim(value) != ndim:
        raise ValueError(f"{name!r} must be an array of {ndim} dimension(s), got shape {jnp.shape(value)}")
    if size is not None and jnp.shape(value)[-1] != size:
        raise ValueError(f"{name!r} must have {size} entries, got shape {jnp.shape(value)}")
    v = _concrete(value)
    if v is not None and not np.all(np.isfinite(v)):
        raise ValueError(f"{name!r} must be finite, got {v}")


def check_omega(model, omega, *, where: str | None = None, validity: bool = True) -> None:
    """Check that ``omega`` has the shape the model's kind of rotation needs, is finite and (with
    `validity`) is inside the model's validity limits (:func:`check_validity`; `where` names the
    entry point in that error)."""
    want = (3,) if model.spatial else ()
    if jnp.shape(omega) != want:
        kind = "a 3-vector of body angular velocity" if model.spatial else "a scalar rotation rate"
        raise ValueError(
            f"'omega' for {type(model).__name__} must be {kind} (shape {want}), "
            f"got shape {jnp.shape(omega)}"
        )
    v = _concrete(omega)
    if v is not None and not np.all(np.isfinite(v)):
        raise ValueError(f"'omega' must be finite, got {v}")
    if validity:
        check_validity(model, omega, where=where)


_LIBRARIES = ("rotjax", "equinox", "jax")  # frames a warning skips to reach the user's line


def _user_stacklevel() -> int:
    """The ``stacklevel`` (for a warning issued by the caller of this function) that points at the
    first frame outside rotjax (and the equinox/JAX wrappers it calls through): the user's line."""
    frame, level = sys._getframe(2), 2
    while frame is not None and frame.f_globals.get("__name__", "").split(".")[0] in _LIBRARIES:
        frame, level = frame.f_back, level + 1
    return level


def check_validity(model, omega, *, where: str | None = None) -> jax.Array:
    """The model's validity limits at rotation rate ``omega`` (:meth:`rotjax.AbstractModel.validity`):
    for a concrete ``omega`` outside them a ``ValueError`` (``where``: the entry point, then the
    model's reason), inside but with a caution its warning (pointing at the user's line);
    returns the ``ok`` flag as a boolean array (traced under ``jit``: fold it into the outcome,
    e.g. ``RESULTS.outside_model_validity``)."""
    if type(model).validity is AbstractModel.validity:  # no limits: nothing to evaluate
        return to_device(True)
    v = model.validity(omega)
    if not isinstance(v, Validity):
        raise TypeError(f"{type(model).__name__}.validity must return a rotjax.Validity, got {type(v).__name__}")
    ok = _concrete(v.ok)
    if ok is not None and not np.all(ok):
        reason = v.reason or f"outside the validity limits of {type(model).__name__}"
        raise ValueError(f"{where}: {reason}" if where else reason)
    caution = _concrete(v.caution)
    if caution is not None and np.any(caution):
        warnings.warn(v.caution_reason, v.caution_category, stacklevel=_user_stacklevel())
    return jnp.asarray(v.ok, dtype=bool)


ROTATIONS = ("prescribed", "free")


def check_model(model, name: str = "model") -> None:
    """Raise ``ValueError`` unless ``model`` is a rotjax model (an :class:`AbstractModel`)."""
    if not isinstance(model, AbstractModel):
        raise ValueError(f"{name!r} must be a rotjax model (AbstractModel), got {type(model).__name__}")


def check_rotation(rotation) -> None:
    """Raise ``ValueError`` unless ``rotation`` is ``'prescribed'`` or ``'free'``."""
    if rotation not in ROTATIONS:
        raise ValueError(f"'rotation' must be 'prescribed' or 'free', got {rotation!r}")


def model_dtype(model):
    """The floating dtype of ``model``'s parameters (their common result type; the default
    float dtype for a model without array parameters)."""
    leaves = [x for x in jax.tree_util.tree_leaves(model) if hasattr(x, "dtype")
              and jnp.issubdtype(x.dtype, jnp.inexact)]
    return jnp.result_type(*leaves) if leaves else jnp.result_type(float)


def as_state(name: str, value, *, model=None, size: int | None = None, ndim: int | None = 1):
    """The one rule for states (``q``, ``qdot``, guesses) at every entry point: an array, list or
    tuple of real numbers; integers become floats; the dtype is the common type of the state and
    of ``model``'s parameters (so a float32 state with a float64 model computes in float64, and
    float32 throughout needs a float32 model); complex, strings and objects are refused; the
    shape and finiteness are checked (:func:`check_state`). Returns the JAX array."""
    if isinstance(value, jax.core.Tracer):
        arr = value
    else:
        try:
            arr = np.asarray(value)
        except Exception as exc:  # ragged lists and the like
            raise ValueError(f"{name!r} must be an array of real numbers, got {value!r}") from exc
        if arr.dtype == object or not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
            raise ValueError(f"{name!r} must be an array of real numbers, got {value!r}")
        if np.issubdtype(arr.dtype, np.complexfloating):
            raise ValueError(f"{name!r} must be real, got the complex array {value!r}")
        if isinstance(value, jax.Array):
            arr = value  # stays on the device
    if jnp.issubdtype(arr.dtype, jnp.complexfloating):
        raise ValueError(f"{name!r} must be real, got dtype {arr.dtype}")
    dtype = jnp.result_type(float) if not jnp.issubdtype(arr.dtype, jnp.inexact) else arr.dtype
    if model is not None:
        dtype = jnp.promote_types(dtype, model_dtype(model))
    arr = arr.astype(dtype) if isinstance(arr, jax.core.Tracer) else to_device(arr, dtype)
    check_state(name, arr, size=size, ndim=ndim)
    return arr
