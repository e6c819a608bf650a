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
