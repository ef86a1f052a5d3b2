"""The closed loop's right-hand side with what the compiled loop emits at the stored steps.

:func:`rhs_emit` of a network :class:`~fodesign.symbolic.network.Formulation` or a baseline's
is ``(t, y, y_delayed, z, p) -> (dy, e)``: ``rhs`` and, from the same graph (no second
evaluation of the law), ``e = [u of (9) (Q n); ||Ytil|| of (7), (13)]`` -- the norm only for
the proposed law (0 under ``leader_info: ideal``, where Ytil := 0), ``u`` alone for a baseline.
``e`` depends on ``t, y, p`` only. :mod:`fodesign.fde.compiled_build` compiles it; the C loop
writes ``e`` from its last evaluation of each stored step (``Solution.emitted``).
"""

from __future__ import annotations

import threading
import weakref

import casadi as ca

_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LOCK = threading.Lock()


def rhs_emit(form) -> ca.Function:
    """``(t, y, y_delayed, z, p) -> (dy, e)`` of ``form`` (built once per formulation)."""
    with _LOCK:
        hit = _CACHE.get(form)
    if hit is not None:
        return hit
    tt, y, yd, z, p, dy, u, ytil = form._symbols
    e = u if ytil is None else ca.vertcat(u, ca.norm_fro(ytil))
    fn = ca.Function(f"{form.rhs.name()}_emit", [tt, y, yd, z, p], [dy, e],
                     ["t", "y", "y_delayed", "z", "p"], ["dy", "e"])  # fmt: skip
    if form.rhs.is_a("SXFunction"):
        fn = fn.expand()
    with _LOCK:
        _CACHE[form] = fn
    return fn


def emitted_size(form) -> int:
    """Entries of ``e``: Q n inputs, plus one for ||Ytil|| (the proposed law's formulation)."""
    u, ytil = form._symbols[6:8]
    return int(u.numel()) + (0 if ytil is None else 1)
