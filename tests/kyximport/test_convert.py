"""kyximport/convert.py: the parameter facts of an entry -- the precondition's conjuncts over
constants, and the signs that a conjunct over the state gives a constant by its form."""
from __future__ import annotations

import sympy

from stationkeep_cli.kyximport.check import check_imported
from stationkeep_cli.kyximport.convert import _sign_facts, convert_archive

x, y, c = sympy.symbols("x y c", real=True)
S = {x, y}


def test_a_constant_bounded_below_by_an_even_form_is_non_negative():
    assert _sign_facts(sympy.Eq(c, x ** 2), S) == [c >= 0]
    assert _sign_facts(x ** 2 <= c, S) == [c >= 0]                    # either way round
    assert _sign_facts(c >= (x - y) ** 2 + sympy.Rational(1, 2), S) == [c > 0]
    assert _sign_facts(c > y ** 4, S) == [c > 0]
    assert _sign_facts(sympy.Eq(c, 3 * (x + 1) ** 4 * (x - y) ** 2), S) == [c >= 0]
    assert _sign_facts(sympy.Eq(c, -(x - y) ** 2), S) == [c <= 0]
    assert _sign_facts(c < -x ** 2, S) == [c < 0]


def test_no_sign_where_the_form_does_not_give_one():
    for f in (sympy.Eq(c, x ** 2 - 1), c >= (x - y) ** 3, c <= x ** 2, c >= x,
              sympy.Ne(c, x ** 2), sympy.Eq(c, x ** 2 * y), c >= x ** 2 - 2 * x * y):
        assert _sign_facts(f, S) == [], f
    assert _sign_facts(sympy.Eq(x, y ** 2), S) == []      # both sides change: no constant
    assert _sign_facts(sympy.Eq(c, x ** 2), {x, c}) == []  # c changes too


ENTRIES = r"""
ArchiveEntry "dbx with a constant that a square bounds"
ProgramVariables Real x, y, z; End.
Problem x + z >= 0 & y = x^2 -> [{x' = x^2, z' = z*x + y}] x + z >= 0 End.
End.

ArchiveEntry "the same with y possibly negative (false)"
ProgramVariables Real x, y, z; End.
Problem x + z >= 0 & y = x^2 - 1 -> [{x' = x^2, z' = z*x + y}] x + z >= 0 End.
End.
"""


def test_the_derived_fact_proves_the_guess_and_a_false_variant_is_not_proved():
    items = convert_archive(ENTRIES, "t.kyx")
    assert (sympy.Symbol("y", real=True) >= 0) in sympy.And.make_args(items[0].facts)
    out, interrupted = check_imported(items, jobs=1, timeout=5.0)
    assert not interrupted
    assert out[0].verdict == "proved" and "postcondition" in out[0].invariant_source
    # from x = 0, z = 0, y = -1: z' = -1 < 0 at once
    assert out[1].verdict == "false"
