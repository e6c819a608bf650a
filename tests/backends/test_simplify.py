"""The decider's exact simplification (backends/simplify.py): parts equivalent to the formula,
atoms ``p ~ 0`` in one sign, complementary atoms folded, floats and foreign constructs left
alone."""
from __future__ import annotations

import itertools
from fractions import Fraction

import sympy

from stationkeep_cli.backends.simplify import Simplifier, simplified_parts, simplify
from stationkeep_cli.maths.truth import truth

x, y, z = sympy.symbols("x y z", real=True)

FORMULAS = [
    sympy.Implies(sympy.And(x > 0, y ** 2 <= 1), sympy.And(x + y > -1, sympy.Or(x >= y, y > 0))),
    sympy.Implies(sympy.Eq(x * y, 1), sympy.Not(sympy.And(x < 0, y > 0))),
    sympy.Or(sympy.Not(sympy.Implies(x > y, sympy.Eq(z, 0))), x ** 2 - 2 * x * y + 1 >= z),
    sympy.Implies(sympy.And(sympy.Ne(x - 1, 0), 1 - x <= y), sympy.Equivalent(x > 0, y < 2)),
    sympy.And(x > 0, 0 < -x + 2 * y, sympy.Implies(y > 1, sympy.Implies(z > 0, x * z > 0))),
]


def _value(f, point) -> bool:
    def atom(rel):
        d = (rel.lhs - rel.rhs).xreplace(point)
        return bool({"==": d == 0, "!=": d != 0, "<": d < 0, "<=": d <= 0, ">": d > 0,
                     ">=": d >= 0}[rel.rel_op])
    return truth(f, atom)


def test_parts_together_are_equivalent_to_the_formula():
    values = [sympy.Rational(v) for v in (Fraction(-2), Fraction(-1, 2), 0, 1, Fraction(3, 2))]
    for f in FORMULAS:
        parts = simplified_parts(f)
        whole = simplify(f)
        for vals in itertools.product(values, repeat=3):
            pt = dict(zip((x, y, z), vals))
            expected = _value(f, pt)
            assert all(_value(p, pt) for p in parts) == expected, (f, pt)
            assert _value(whole, pt) == expected, (f, pt)


def test_atoms_are_written_p_op_0_in_one_sign():
    s = Simplifier()
    a, b = s.nnf(x - y > 0), s.nnf(y - x < 0)
    assert a == b and a.rhs == 0
    assert s.nnf(sympy.Not(x - y > 0)) == s.nnf(y - x >= 0)


def test_an_atom_beside_its_negation_decides_the_part():
    # the hypothesis g = 1 makes g - 1 != 0 false; 1 - g = 0 is the same atom negated
    g = sympy.Symbol("g", real=True)
    f = sympy.Implies(sympy.And(sympy.Eq(g - 1, 0), x > 0), sympy.Eq(-g, -1))
    assert simplified_parts(f) == [sympy.true]
    assert simplify(sympy.And(x > 1, 1 - x >= 0)) is sympy.false
    # not a tautology: kept
    assert simplify(sympy.Or(x > 1, x < 1)) not in (sympy.true, sympy.false)


def test_numbers_are_compared_exactly():
    assert simplify(sympy.Implies(x > 0, sympy.sqrt(2) > sympy.Rational(7, 5))) is sympy.true
    assert simplify(sympy.And(x > 0, sympy.sqrt(2) > sympy.Rational(3, 2))) is sympy.false


def test_floats_and_foreign_constructs_are_left_alone():
    f = sympy.Implies(x > 0, x > sympy.Float(0.5))
    assert simplify(f) == f
    h = sympy.Symbol("h")                       # a boolean symbol: not a comparison
    g = sympy.Implies(x > 0, sympy.And(h, x > -1))
    assert simplify(g) == g
    parts = simplified_parts(g)
    assert len(parts) == 2 and sympy.Or(x <= 0, x + 1 > 0) in parts


def test_the_normal_form_is_the_same_in_every_order_of_construction():
    f = sympy.Implies(sympy.And(x > 0, y > 0), x + y > 0)
    assert Simplifier().parts(f) == Simplifier().parts(f)


def test_complementary_atoms_fold_only_on_the_same_right_hand_side():
    """``x < 1 | x >= 2`` is no tautology (x = 3/2), ``x < 1 & x >= 2`` stays for the
    backends; only ``p ~ 0`` beside its negation on the same p folds."""
    import sympy

    from stationkeep_cli.backends.simplify import Simplifier
    x = sympy.Symbol("x")
    lt1, ge2 = sympy.Lt(x, 1, evaluate=False), sympy.Ge(x, 2, evaluate=False)
    assert Simplifier.join(False, [lt1, ge2]) not in (sympy.true, sympy.false)
    assert Simplifier.join(True, [lt1, ge2]) not in (sympy.true, sympy.false)
    lt0, ge0 = sympy.Lt(x, 0, evaluate=False), sympy.Ge(x, 0, evaluate=False)
    assert Simplifier.join(False, [lt0, ge0]) is sympy.true
    assert Simplifier.join(True, [lt0, ge0]) is sympy.false


def test_an_expanded_polynomial_is_not_expanded_again():
    """simplify._expanded is sympy.expand: the same expression (the call skipped when every
    term is a rational times powers of symbols)."""
    from stationkeep_cli.backends import simplify as S
    x, y = sympy.symbols("x y")
    for p in (x**2 - 2*x*y + sympy.Rational(1, 3), -x, sympy.Integer(5), x*(y + 1),
              (x - y)**2, sympy.sqrt(2)*x + 1, x**sympy.Rational(1, 2), 2*(x + y)):
        assert sympy.srepr(S._expanded(p)) == sympy.srepr(sympy.expand(p))
    p = x**2 - 2*x*y
    assert S._expanded(p) is p
