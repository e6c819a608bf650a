"""dL terms and formulas to sympy: division by a term of known sign multiplied out (kept per
comparison and signs), of unknown sign unsupported -- every time."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.errors import Unsupported
from stationkeep_cli.kyx.to_sympy import clear_denominators

x, b = sympy.symbols("x b", real=True)


def test_a_division_is_cleared_by_the_sign_of_its_divisor_each_time():
    f = sympy.And(x / b <= 1, x >= 0)
    for _ in range(2):
        assert clear_denominators(f, {b: 1}) == sympy.And(sympy.Le(x - b, 0, evaluate=False),
                                                          x >= 0)
        assert clear_denominators(f, {b: -1}) == sympy.And(sympy.Le(b - x, 0, evaluate=False),
                                                           x >= 0)
        with pytest.raises(Unsupported):
            clear_denominators(f, {})


def test_a_kept_conjunction_is_sympys():
    from stationkeep_cli.kyx.to_sympy import lattice
    args = (x > 0, b < x, sympy.Eq(x, b))
    for _ in range(2):
        assert lattice(sympy.And, args) == sympy.And(*args)
        assert lattice(sympy.Or, args) == sympy.Or(*args)
    assert lattice(sympy.And, (x > 0, sympy.true)) == (x > 0)
    assert lattice(sympy.And, (x > 0, x <= 0)) is sympy.false


@pytest.mark.parametrize("text", ["x/abs(0) >= 0", "0/abs(0) != 1", "x = 1/min(0, 1)",
                                  "x*abs(0)^(-1) < 0", "x/max(-1, 0) = 5",
                                  "x/(abs(1) - 1) > 0"])
def test_a_number_divisor_that_is_zero_is_division_by_zero_also_through_abs_min_max(text):
    # abs/min/max of numbers stay unevaluated (piecewise=True): 1/abs(0) is not a division by
    # a non-zero constant -- it must not reach a formula as zoo or nan (0/0)
    from stationkeep_cli.kyx.parser import parse_formula
    from stationkeep_cli.kyx.to_sympy import formula_to_sympy
    for polynomial in (True, False):
        with pytest.raises(Unsupported, match="division by zero"):
            formula_to_sympy(parse_formula(text), {}, polynomial=polynomial, divisors=[],
                             piecewise=True)


def test_a_number_divisor_through_abs_that_is_not_zero_is_kept():
    from stationkeep_cli.kyx.parser import parse_formula
    from stationkeep_cli.kyx.to_sympy import formula_to_sympy
    table: dict = {}
    f = formula_to_sympy(parse_formula("x/abs(-2) <= 1"), table, piecewise=True)
    (y,) = f.free_symbols
    assert not f.has(sympy.zoo, sympy.nan)
    assert f.subs(y, 2).doit() is sympy.true and f.subs(y, 3).doit() is sympy.false
