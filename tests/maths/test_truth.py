"""maths/truth: two- and three-valued truth of a formula from the truth of its comparisons."""
import pytest
import sympy

from stationkeep_cli.maths.truth import truth, truth3

x, y = sympy.symbols("x y")


def _at(values):
    """Atom truth at a point; None where a symbol has no value."""
    def atom(rel):
        if rel.free_symbols - set(values):
            return None
        return bool(rel.xreplace(values))
    return atom


def test_two_valued_truth_of_the_connectives():
    at = _at({x: 1, y: 0})
    assert truth(sympy.And(x > 0, y <= 0), at) is True
    assert truth(sympy.Implies(sympy.Eq(x, 1), y > 0), at) is False
    assert truth(sympy.Equivalent(x > 0, y > 0), at) is False


@pytest.mark.parametrize("formula, expected", [
    (sympy.And(x > 0, y > 0), None),                    # y undecided, x > 0 true
    (sympy.And(x < 0, y > 0), False),                   # a false conjunct decides
    (sympy.Or(x > 0, y > 0), True),                     # a true disjunct decides
    (sympy.Implies(sympy.Eq(x, 0), y > 0), True),       # false antecedent (read in place)
    (sympy.Implies(sympy.Eq(x, 1), y > 0), None),
    (sympy.Implies(y > 0, sympy.Eq(x, 1)), True),       # true consequent
    (sympy.Implies(sympy.Eq(x, 1), x < 0), False),
    (sympy.Not(y > 0), None),
    (sympy.Not(x > 0), False),
])
def test_three_valued_truth_decides_only_what_is_decided(formula, expected):
    assert truth3(formula, _at({x: 1})) is expected
