"""Lie derivatives, kept per process: the same term under another field is derived again."""
from __future__ import annotations

import sympy

from stationkeep_cli.maths.lie import lie_derivative

x, y = sympy.symbols("x y", real=True)


def test_a_kept_derivative_belongs_to_its_field():
    p = x ** 2 + y ** 2
    assert lie_derivative(p, {x: y, y: -x}) == 0
    assert lie_derivative(p, {x: y, y: -x}) == 0               # kept
    assert sympy.expand(lie_derivative(p, {x: x, y: y}) - 2 * p) == 0
    assert lie_derivative(p, {x: -y, y: x}) == 0
    assert lie_derivative(p, {x: y}) == 2 * x * y              # y constant


def test_polynomial_and_other_fields_give_the_expanded_derivative():
    p = (x - 1) ** 3 * (y + 2) ** 2 + sympy.Rational(1, 3) * x * y
    f = {x: y * (1 - x), y: -x + sympy.Rational(2, 5) * y ** 2}
    by_hand = sympy.expand(sympy.diff(p, x) * f[x] + sympy.diff(p, y) * f[y])
    assert lie_derivative(p, f) == by_hand                       # the same expanded sum
    r2 = sympy.sqrt(2)
    assert lie_derivative(x ** 2, {x: r2 * x}) == 2 * r2 * x ** 2  # irrational: by expansion
    assert sympy.simplify(lie_derivative(x / y, {x: 1, y: 1}) - (1 / y - x / y ** 2)) == 0
