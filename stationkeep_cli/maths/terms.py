"""The terms of a polynomial with rational coefficients as ``{exponents: Fraction}``: read off
its sympy tree when it is already expanded (sums of rational multiples of products of powers of
the symbols -- no ``Poly`` built: the deciders read every atom's terms), else by ``Poly``."""
from __future__ import annotations

from fractions import Fraction

import sympy

__all__ = ["quick_terms", "rational_terms"]


def quick_terms(p, index: dict) -> dict | None:
    """``{exponents: Fraction}`` of ``p`` over the symbols of ``index`` (symbol -> position),
    equal monomials merged and zero coefficients dropped, in the order of their first terms;
    None when ``p`` has another shape (a power of a sum, a function, an irrational number, a
    symbol not in ``index``)."""
    out: dict = {}
    zero = [0] * len(index)
    for term in sympy.Add.make_args(p):
        c, rest = term.as_coeff_Mul()
        if not c.is_Rational:
            return None
        e = list(zero)
        for factor in sympy.Mul.make_args(rest):
            if factor is sympy.S.One:
                continue
            base, k = factor.as_base_exp()
            i = index.get(base)
            if i is None or not k.is_Integer or k < 1:
                return None
            e[i] += int(k)
        m = tuple(e)
        out[m] = out.get(m, 0) + (Fraction(int(c.p), int(c.q)) if c.q != 1 else int(c.p))
    return {m: Fraction(c) for m, c in out.items() if c}


def rational_terms(p, syms) -> dict | None:
    """``{exponents: Fraction}`` of ``p`` over ``syms``: :func:`quick_terms`, else by ``Poly``;
    None when ``p`` is not a polynomial in ``syms`` with rational coefficients."""
    quick = quick_terms(p, {s: i for i, s in enumerate(syms)})
    if quick is not None:
        return quick
    try:
        poly = sympy.Poly(p, *syms)
    except (sympy.PolynomialError, sympy.GeneratorsNeeded, ValueError, TypeError):
        return None
    if poly.domain not in (sympy.ZZ, sympy.QQ):
        return None
    return {m: Fraction(int(c.p), int(c.q)) for m, c in poly.terms() if c}
