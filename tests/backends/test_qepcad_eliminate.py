"""Quantifier elimination with free variables (backends/qepcad.eliminate): exact sets of
parameter values; skipped without QEPCAD B."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.qepcad import QepcadBackend, eliminate, parse_solution

s, g, h, x = sympy.symbols("s g h x", real=True)
needs_qepcad = pytest.mark.skipif(not QepcadBackend().available(),
                                  reason="qepcad is not installed")


def test_parse_solution_reads_qepcad_formulas():
    f = parse_solution("v1 > 0 /\\ [ v1^2 - 2 < 0 \\/ ~ v1 = 1 ]", {"v1": s})
    assert f == sympy.And(s > 0, sympy.Or(s**2 - 2 < 0, sympy.Ne(s, 1)))
    assert parse_solution("TRUE", {}) is sympy.true
    with pytest.raises(ValueError):
        parse_solution("v1 = _root_1 v1^2 - 2", {"v1": s})


@needs_qepcad
def test_the_progress_rate_of_reach1():
    # on s < 2g & h > 0 (the unit circle), g >= 1/2 holds iff s >= 1: not for s < 1
    f = sympy.Implies(sympy.And(2 * g - s > 0, h > 0, sympy.Eq(g**2 + h**2, 1)),
                      g - sympy.Rational(1, 2) >= 0)
    status, got = eliminate(f, [s], sympy.And(s > 0, s < 2))
    assert status == "ok"
    assert sympy.And(got, s > 0, s < 2).subs(s, 1) is sympy.true
    assert sympy.And(got, s > 0, s < 2).subs(s, sympy.Rational(99, 100)) is sympy.false


@needs_qepcad
def test_an_irrational_boundary_and_a_closed_formula():
    # the target 2g >= s & 2h = s on the circle is non-empty iff s <= sqrt(2): g < 0 there
    # holds (vacuously) iff the target is empty
    f = sympy.Implies(sympy.And(2 * g >= s, sympy.Eq(2 * h, s), sympy.Eq(g**2 + h**2, 1)), g < 0)
    status, got = eliminate(f, [s], sympy.And(s > 0, s < 2))
    assert status == "ok"
    for v, holds in ((sympy.Rational(3, 2), True), (sympy.Rational(7, 5), False),
                     (sympy.sqrt(2), False)):
        assert bool(got.subs(s, v)) is holds
    assert eliminate(sympy.Implies(x > 0, x**2 > 0), [s]) == ("ok", sympy.true)
    assert eliminate(x**2 > 0, [s]) == ("ok", sympy.false)
