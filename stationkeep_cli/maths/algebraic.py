"""Real algebraic numbers as formulas: a root of its minimal polynomial, singled out by a sign
or a rational isolating interval.  Used for the spec's named constants (s = sqrt(2) becomes
``s^2 = 2 & s > 0``) and by the backends for irrational numbers written inline."""
from __future__ import annotations

import sympy
from sympy.logic.boolalg import Boolean

__all__ = ["defining_facts", "NotAlgebraic", "NOT_ALGEBRAIC"]

NOT_ALGEBRAIC = "is not an algebraic number"   # the words of every backend's "unsupported"


class NotAlgebraic(ValueError):
    pass


def defining_facts(value: sympy.Expr, sym: sympy.Symbol) -> Boolean:
    """Facts over ``sym`` that hold for exactly one real number, ``value``.

    Rational: ``sym = value``.  Irrational algebraic: ``m(sym) = 0`` for its minimal polynomial
    m (written leading term = rest, e.g. ``s^2 = 2``) and ``sym > 0`` / ``sym < 0`` when that
    singles the root out, otherwise ``lo < sym & sym < hi`` with a rational isolating interval.
    """
    if value.is_Rational:
        return sympy.Eq(sym, value, evaluate=False)
    if value.free_symbols or value.has(sympy.pi, sympy.E, sympy.cos, sympy.sin, sympy.exp):
        raise NotAlgebraic(f"{value} {NOT_ALGEBRAIC}")
    if value.is_real is False:
        raise NotAlgebraic(f"{value} is not real")
    x = sympy.Dummy("x")
    try:
        mp = sympy.minimal_polynomial(value, x, domain=sympy.QQ)
    except (NotImplementedError, ValueError, sympy.PolynomialError) as exc:
        raise NotAlgebraic(f"cannot find the minimal polynomial of {value}: {exc}") from None
    poly = sympy.Poly(mp, x)
    roots = [(sympy.Rational(lo), sympy.Rational(hi)) for (lo, hi), _m in poly.intervals()]
    chosen = None
    for lo, hi in roots:
        # an isolating interval of an irreducible polynomial of degree >= 2 has irrational
        # roots strictly inside and rational ends that are not roots: comparisons are exact
        if lo < hi and sympy.Gt(value, lo) == sympy.true and sympy.Lt(value, hi) == sympy.true:
            chosen = (lo, hi)
    if chosen is None:  # pragma: no cover - sympy's isolation is exact
        raise NotAlgebraic(f"cannot isolate the value {value}")
    lo, hi = chosen
    if lo >= 0 and sum(1 for (a, _b) in roots if a >= 0) == 1:
        pin = sympy.Gt(sym, 0, evaluate=False)
    elif hi <= 0 and sum(1 for (_a, b) in roots if b <= 0) == 1:
        pin = sympy.Lt(sym, 0, evaluate=False)
    else:
        pin = sympy.And(sympy.Lt(lo, sym, evaluate=False), sympy.Lt(sym, hi, evaluate=False))
    mp_sym = sympy.expand(mp.subs(x, sym))
    (deg,), lc = sympy.Poly(mp_sym, sym).LT()
    lead = lc * sym ** deg
    return sympy.And(sympy.Eq(lead, sympy.expand(lead - mp_sym), evaluate=False), pin)
