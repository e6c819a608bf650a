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
