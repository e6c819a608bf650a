"""maths/terms: the terms read off an expanded polynomial are Poly's, and other shapes are
left to Poly (or refused)."""
from __future__ import annotations

from fractions import Fraction

import sympy

from stationkeep_cli.maths.terms import quick_terms, rational_terms

x, y = sympy.symbols("x y", real=True)


def test_expanded_terms_are_polys_terms_merged_without_zeros():
    p = sympy.expand(x ** 3 * y / 7 - 2 * x * y + 5 + 2 * x * y - sympy.Rational(3, 2) * y ** 2)
    got = quick_terms(p, {x: 0, y: 1})
    want = {m: Fraction(int(c.p), int(c.q)) for m, c in sympy.Poly(p, x, y).terms()}
    assert got == want and (1, 1) not in got


def test_other_shapes_go_to_poly_or_are_refused():
    assert quick_terms((x + 1) ** 2, {x: 0}) is None
    assert rational_terms((x + 1) ** 2, [x]) == {(2,): 1, (1,): 2, (0,): 1}
    assert rational_terms(sympy.sqrt(2) * x, [x]) is None      # not rational coefficients
    assert rational_terms(x * y, [x]) is None                   # y is not one of the symbols
    assert rational_terms(sympy.cos(x), [x]) is None
