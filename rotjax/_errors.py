"""Errors raised at the boundary of rotjax's solvers.

Inside ``jax.jit`` a failed solve is data (an integer ``status`` field); outside, with
``throw=True``, it becomes a :class:`RotjaxError` whose message names what failed. Mistakes in
the arguments (wrong shapes, non-finite values, unknown options) are plain ``ValueError``.
"""

from __future__ import annotations


class RotjaxError(RuntimeError):
    """A numerical procedure failed (e.g. "Newton solve did not converge ...")."""
