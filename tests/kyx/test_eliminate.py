"""min/max/abs eliminated by case splits (kyx/eliminate.py): an equivalence, checked exactly."""
from __future__ import annotations

import itertools

import pytest
import sympy

from stationkeep_cli.errors import Unsupported
from stationkeep_cli.kyx.eliminate import eliminate_min_max_abs, has_min_max_abs
from stationkeep_cli.kyx.parser import parse_formula
from stationkeep_cli.kyx.to_sympy import formula_to_sympy

x, y = sympy.symbols("x y", real=True)
POINTS = [sympy.Rational(n, 2) for n in range(-6, 7)]


def translated(text: str):
    table = {"x": x, "y": y}
    return formula_to_sympy(parse_formula(text), table, piecewise=True)


@pytest.mark.parametrize("text", [
    "max(x, y) <= 1",
    "min(x, 2*y) > x - 1",
    "abs(x - y) + abs(y) < 2",
    "max(min(x, 1), -1) = x | !(abs(x) >= y)",
    "(max(x, y) >= 0 -> min(x, y) <= 0) <-> abs(x*y) = x*y",
])
def test_the_split_is_equivalent_at_every_point(text):
    f = translated(text)
    g = eliminate_min_max_abs(f)
    assert has_min_max_abs(f) and not has_min_max_abs(g)
    for a, b in itertools.product(POINTS, POINTS):
        assert bool(f.subs({x: a, y: b})) == bool(g.subs({x: a, y: b})), (a, b)


def test_a_formula_without_them_is_returned_as_it_is():
    f = translated("x + y <= 1 & x >= 0")
    assert eliminate_min_max_abs(f) is f


def test_too_many_applications_in_one_comparison_are_unsupported():
    f = translated(" + ".join(f"abs(x - {i})" for i in range(8)) + " <= 100")
    with pytest.raises(Unsupported):
        eliminate_min_max_abs(f)


def test_without_piecewise_they_stay_unsupported():
    with pytest.raises(Unsupported, match="non-polynomial function max"):
        formula_to_sympy(parse_formula("max(x, y) <= 1"), {})
