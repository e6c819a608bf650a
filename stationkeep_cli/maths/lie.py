"""Lie derivatives along polynomial vector fields."""
from __future__ import annotations

from typing import Mapping

import sympy

__all__ = ["lie_derivative", "higher_lie_derivatives", "unevaluated_lattice"]


_DERIVED: dict = {}        # (expr, field items) -> its Lie derivative, in this process
DERIVED_MAX = 4096


def lie_derivative(expr: sympy.Expr, field: Mapping[sympy.Symbol, sympy.Expr]) -> sympy.Expr:
    """<grad expr, f>, expanded.  Symbols without an entry in ``field`` are constants.

    Kept per process (sympy terms are immutable): an invariance search asks for the same
    derivative for dI, dbx and the barrier and again in each pass and each time limit (about
    two thirds of the calls in check-kyx's basic and essential benchmarks)."""
    try:
        key = (expr, tuple(field.items()))
        out = _DERIVED.get(key)
    except TypeError:                  # an unhashable field value: not kept
        key = out = None
    if out is None:
        out = _polynomial_lie(expr, field)
        if out is None:
            out = sympy.expand(sum((sympy.diff(expr, x) * fx for x, fx in field.items()),
                                   sympy.Integer(0)))
        if key is not None:
            if len(_DERIVED) >= DERIVED_MAX:
                _DERIVED.clear()
            _DERIVED[key] = out
    return out


def _polynomial_lie(expr, field):
    """The Lie derivative by sympy's polynomial arithmetic (4x faster than differentiating
    and expanding the expression: the same expanded sum) when ``expr`` and the field are
    polynomials with rational coefficients; None otherwise."""
    try:
        values = [sympy.sympify(fx, strict=True) for fx in field.values()]
        gens = sorted(set().union(expr.free_symbols, *[v.free_symbols for v in values])
                      | set(field), key=lambda s: (s.name, str(s.assumptions0)))
        if not gens:
            return None
        quick = _ring_lie(expr, field, values, gens)
        if quick is not None:
            return quick
        p = sympy.Poly(expr, *gens)
        if not (p.domain.is_ZZ or p.domain.is_QQ):
            return None
        total = sympy.Poly(0, *gens, domain=p.domain)
        for x, fx in zip(field, values):
            q = sympy.Poly(fx, *gens)
            if not (q.domain.is_ZZ or q.domain.is_QQ):
                return None
            total = total + p.diff(x) * q
        return total.as_expr()
    except (sympy.PolynomialError, sympy.SympifyError, TypeError, ValueError):
        return None


def _ring_lie(expr, field, values, gens):
    """The same sum in QQ[gens] (sympy's low-level ring: no ``Poly`` and its options per
    term); None when an expression is not a polynomial there with exact rational
    coefficients (then ``Poly`` decides, as before: floats are not rational here)."""
    from sympy.polys.domains import QQ
    from sympy.polys.polyerrors import CoercionFailed
    from sympy.polys.orderings import lex
    from sympy.polys.rings import PolyRing
    if expr.has(sympy.Float) or any(v.has(sympy.Float) for v in values):
        return None
    try:
        ring = PolyRing(gens, QQ, lex)
        p = ring.from_expr(expr)
        total = ring.zero
        for x, fx in zip(field, values):
            total += p.diff(ring.gens[gens.index(x)]) * ring.from_expr(fx)
    except (ValueError, CoercionFailed):
        return None
    return total.as_expr()


def higher_lie_derivatives(expr: sympy.Expr, field: Mapping[sympy.Symbol, sympy.Expr], n: int) -> list:
    """[L^0 expr, L^1 expr, ..., L^n expr]."""
    out = [sympy.expand(expr)]
    for _ in range(n):
        out.append(lie_derivative(out[-1], field))
    return out


def unevaluated_lattice(cls, args):
    """``cls(*args)`` for ``cls`` And or Or, built as sympy's constructor builds its result
    (the arguments and their set) but without its evaluation, which canonicalises and sorts
    every argument on each call.  ``args``: flat, distinct, neither true nor false; their order
    is kept (the same object as sympy's only when they come in sympy's order)."""
    from sympy.core.basic import Basic
    obj = Basic.__new__(cls, *args)
    obj._argset = frozenset(args)
    return obj


def atoms_nnf(formula):
    """Negation normal form with every comparison written ``p ~ 0`` (p expanded) and no
    implications/equivalences.  ``!`` is pushed onto comparisons and flips them.

    Kept per process (a pure function of the formula; the reachability build normalises the
    same staging sets, targets and domains again and again)."""
    try:
        out = _NNF.get(formula)
    except TypeError:                  # not hashable: not kept
        return _normalise(_to_nnf(formula))
    if out is None:
        out = _normalise(_to_nnf(formula))
        if len(_NNF) >= DERIVED_MAX:
            _NNF.clear()
        _NNF[formula] = out
    return out


_NNF: dict = {}            # formula -> atoms_nnf(formula), in this process


def _to_nnf(formula):
    from sympy.logic.boolalg import to_nnf
    return to_nnf(formula, simplify=False)


_FLIP = {"<": sympy.Ge, "<=": sympy.Gt, ">": sympy.Le, ">=": sympy.Lt, "==": sympy.Ne, "!=": sympy.Eq}
_KEEP = {"<": sympy.Lt, "<=": sympy.Le, ">": sympy.Gt, ">=": sympy.Ge, "==": sympy.Eq, "!=": sympy.Ne}


def _normalise(f):
    if f in (sympy.true, sympy.false):
        return f
    if isinstance(f, sympy.And):
        return sympy.And(*[_normalise(a) for a in f.args])
    if isinstance(f, sympy.Or):
        return sympy.Or(*[_normalise(a) for a in f.args])
    if isinstance(f, sympy.Not):
        rel = f.args[0]
        return _FLIP[rel.rel_op](sympy.expand(rel.lhs - rel.rhs), 0, evaluate=False)
    if isinstance(f, sympy.core.relational.Relational):
        return _KEEP[f.rel_op](sympy.expand(f.lhs - f.rhs), 0, evaluate=False)
    raise ValueError(f"not a first-order formula over comparisons: {f}")


def differential_formula(formula, field: Mapping[sympy.Symbol, sympy.Expr]):
    """KeYmaera X's differential (F)' with the field substituted: the DI premise's body.

    Comparisons p ~ 0 give p' ~' 0 with  (<, <=) -> <=,  (>, >=) -> >=,  (=, !=) -> = ;
    conjunctions and disjunctions both become conjunctions (dL's (A | B)' = A' & B').
    """
    f = atoms_nnf(formula)
    return _diff(f, field)


def _diff(f, field):
    if f in (sympy.true, sympy.false):
        return sympy.true
    if isinstance(f, (sympy.And, sympy.Or)):
        return sympy.And(*[_diff(a, field) for a in f.args])
    p = f.lhs
    dp = lie_derivative(p, field)
    op = f.rel_op
    if op in ("<", "<="):
        return sympy.Le(dp, 0, evaluate=False)
    if op in (">", ">="):
        return sympy.Ge(dp, 0, evaluate=False)
    return sympy.Eq(dp, 0, evaluate=False)
