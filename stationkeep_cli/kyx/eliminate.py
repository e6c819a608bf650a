"""``min``, ``max`` and ``abs`` in first-order formulas, eliminated by case splits (exact).

KeYmaera X's ``kyx.math`` functions ``min``, ``max`` and ``abs`` are piecewise polynomial: each
is one of its arguments (or its negation) on a polyhedral piece.  A comparison ``C(max(a, b))``
is replaced by the disjunction of its cases with their conditions::

    C(max(a, b))  <->  (a >= b & C(a)) | (a < b & C(b))
    C(min(a, b))  <->  (a <= b & C(a)) | (a > b & C(b))
    C(abs(a))     <->  (a >= 0 & C(a)) | (a < 0 & C(-a))

This is the quantifier-free form of introducing a fresh symbol ``m`` with its defining facts
(``m = max(a, b)`` as ``(a >= b & m = a) | (a < b & m = b)``): the facts define ``m``
uniquely, so ``\\exists m (facts & C(m))`` and ``\\forall m (facts -> C(m))`` are both
equivalent to ``C(max(a, b))`` -- the replacement is an equivalence, sound in any polarity
(antecedent, succedent, under negation, on either side of ``<->``), and the cases are
exhaustive and disjoint.  Nested applications are split one at a time (the arguments are
split again inside each case).  Terms of ODE right-hand sides are not this module's business:
a piecewise vector field is no polynomial ODE (the translation reports it unsupported).

A comparison with more than ``MAX_SPLITS`` applications is :class:`Unsupported` (``2**n``
cases).
"""
from __future__ import annotations

import sympy
from sympy.core.relational import Relational
from sympy.logic.boolalg import Boolean

from ..errors import Unsupported

__all__ = ["has_min_max_abs", "eliminate_min_max_abs", "term_cases", "MAX_SPLITS"]

MAX_SPLITS = 6
_PIECEWISE = (sympy.Max, sympy.Min, sympy.Abs)


def has_min_max_abs(e) -> bool:
    """Does the sympy object ``e`` contain ``Max``, ``Min`` or ``Abs``?"""
    return isinstance(e, sympy.Basic) and e.has(*_PIECEWISE)


def _first_application(e):
    """An application of min/max/abs in ``e`` whose arguments have none (innermost first)."""
    for sub in sympy.preorder_traversal(e):
        if isinstance(sub, _PIECEWISE) and not any(has_min_max_abs(a) for a in sub.args):
            return sub
    return None


def _cases(app) -> list:
    """(condition, value) pairs covering every point exactly once."""
    if isinstance(app, sympy.Abs):
        (a,) = app.args
        return [(sympy.Ge(a, 0, evaluate=False), a), (sympy.Lt(a, 0, evaluate=False), -a)]
    first, rest = app.args[0], app.func(*app.args[1:]) if len(app.args) > 2 else app.args[1]
    if isinstance(app, sympy.Max):
        return [(sympy.Ge(first, rest, evaluate=False), first),
                (sympy.Lt(first, rest, evaluate=False), rest)]
    return [(sympy.Le(first, rest, evaluate=False), first),
            (sympy.Gt(first, rest, evaluate=False), rest)]


def _split_comparison(c: Relational, budget: list) -> Boolean:
    app = _first_application(c)
    if app is None:
        return c
    budget[0] -= 1
    if budget[0] < 0:
        raise Unsupported(f"more than {MAX_SPLITS} applications of min/max/abs in one "
                          f"comparison")
    out = []
    for cond, value in _cases(app):
        case = c.func(c.lhs.xreplace({app: value}), c.rhs.xreplace({app: value}),
                      evaluate=False)
        out.append(sympy.And(_split_comparison(cond, budget), _split_comparison(case, budget)))
    return sympy.Or(*out)


def term_cases(e) -> list:
    """A term -> its cases ``[(condition, min/max/abs-free term)]``: the conditions are
    exhaustive and disjoint, and on each the term equals the case's term (for an assignment
    ``x := e``: the choice of ``?condition; x := term``, exact)."""
    app = _first_application(e)
    if app is None:
        return [(sympy.true, e)]
    out = []
    for cond, value in _cases(app):
        for inner, term in term_cases(e.xreplace({app: value})):
            out.append((sympy.And(cond, inner), term))
    if len(out) > 2 ** MAX_SPLITS:
        raise Unsupported(f"more than {MAX_SPLITS} applications of min/max/abs in one term")
    return out


def eliminate_min_max_abs(f):
    """``f`` (a sympy Boolean, or a term: then :class:`Unsupported` if it has min/max/abs)
    with every comparison that applies min/max/abs replaced by its case split (see the module
    docstring); ``f`` itself when there is none."""
    if not has_min_max_abs(f):
        return f
    if isinstance(f, Relational):
        return _split_comparison(f, [MAX_SPLITS])
    if isinstance(f, Boolean) and f.args:
        return f.func(*[eliminate_min_max_abs(a) for a in f.args])
    raise Unsupported("min/max/abs in a term outside a comparison")
