"""The exact re-check of counterexamples (backends/base.py ``falsifies``): rational states,
states with one irrational value (decided in its number field), several, and undecidable
ones (None, never a refutation)."""
from __future__ import annotations

import sympy

from stationkeep_cli.backends.base import falsifies
from stationkeep_cli.obligation import Obligation, Provenance

s, t, x, y = sympy.symbols("s t x y", real=True)


def _ob(formula) -> Obligation:
    return Obligation(id="t", formula=formula, description="", provenance=Provenance("t"),
                      kind="implication")


def test_rational_states():
    ob = _ob(sympy.Implies(x > 0, x * y < 1))
    assert falsifies(ob, {"x": sympy.Rational(1, 2), "y": sympy.Integer(2)}) is True
    assert falsifies(ob, {"x": sympy.Rational(1, 2), "y": sympy.Rational(199, 100)}) is False
    assert falsifies(ob, {"x": sympy.Integer(1)}) is None          # y has no value


def test_rational_states_of_polynomials_with_powers_and_rational_coefficients():
    f = sympy.Implies(x ** 2 <= 2 * y, sympy.Rational(1, 3) * (x - y) ** 3 + x * y >= -1)
    ob = _ob(f)
    assert falsifies(ob, {"x": sympy.Integer(0), "y": sympy.Integer(1)}) is False    # -1/3 >= -1
    assert falsifies(ob, {"x": sympy.Integer(1), "y": sympy.Integer(4)}) is True     # -5 >= -1
    assert falsifies(ob, {"x": sympy.Integer(-3), "y": sympy.Integer(4)}) is False   # x^2 > 2y
    edge = _ob(sympy.Implies(x ** 2 <= 2 * y, sympy.Rational(1, 3) * (x - y) ** 3 + x * y > -5))
    assert falsifies(edge, {"x": sympy.Integer(1), "y": sympy.Integer(4)}) is True   # -5 > -5
    assert falsifies(edge, {"x": sympy.Integer(2), "y": sympy.Integer(5)}) is False  # -9+10 = 1


def test_a_division_by_zero_at_the_state_is_not_a_refutation():
    ob = _ob(sympy.Implies(x >= 0, 1 / x > 0))
    assert falsifies(ob, {"x": sympy.Integer(2)}) is False
    assert falsifies(ob, {"x": sympy.Integer(0)}) is not True


def test_one_irrational_value_shared_by_several_symbols():
    r2 = sympy.sqrt(2)
    ob = _ob(sympy.Implies(sympy.Eq(s ** 2, 2), s * t < 2))
    assert falsifies(ob, {"s": r2, "t": r2}) is True              # s*t = 2 exactly
    assert falsifies(ob, {"s": r2, "t": r2 - sympy.Rational(1, 10 ** 12)}) is False
    assert falsifies(ob, {"s": r2, "t": -r2}) is False             # two values: generic path
    # a root of an irreducible cubic (~1.3247)
    a = sympy.CRootOf(x ** 3 - x - 1, 0)
    cubic = _ob(sympy.Implies(sympy.Eq(y ** 3 - y - 1, 0), y > sympy.Rational(4, 3)))
    assert falsifies(cubic, {"y": a}) is True
    close = _ob(sympy.Implies(sympy.Eq(y ** 3 - y - 1, 0), y > sympy.Rational(13, 10)))
    assert falsifies(close, {"y": a}) is False
    # the hypothesis is false at a rational point beside the root
    assert falsifies(close, {"y": sympy.Rational(4, 3)}) is False


def test_several_irrational_values_and_inline_constants():
    ob = _ob(sympy.Implies(sympy.And(sympy.Eq(s ** 2, 2), sympy.Eq(t ** 2, 3)),
                           sympy.Ne(s * t + sympy.sqrt(6), 0)))
    assert falsifies(ob, {"s": sympy.sqrt(2), "t": -sympy.sqrt(3)}) is True
    assert falsifies(ob, {"s": sympy.sqrt(2), "t": sympy.sqrt(3)}) is False
    inline = _ob(sympy.Implies(sympy.Eq(s ** 2, 2), s < sympy.sqrt(2)))
    assert falsifies(inline, {"s": sympy.sqrt(2)}) is True
    assert falsifies(_ob(sympy.Implies(x > 0, x < sympy.pi)), {"x": sympy.sqrt(10)}) is None


def test_signs_of_sums_of_square_roots_are_exact():
    from stationkeep_cli.backends.base import exact_sign
    r = sympy.sqrt
    assert exact_sign(r(2) / 2 - 3 * r(6) + sympy.Rational(7, 1)) == 1
    assert exact_sign(r(2) + r(3) - r(10)) == -1             # 3.146... < 3.162...
    # a nested radical equal to zero is not taken for a sum of independent square roots
    assert exact_sign(r(2) + r(3) - r(5 + 2 * r(6))) == 0
    assert exact_sign(r(8) - 2 * r(2)) == 0
    # a large radicand is left to the minimal polynomial (not factored here)
    big = 10 ** 14 + 1
    assert exact_sign(r(big) - 10 ** 7) == 1
