"""The builders' auxiliary questions (backends/queries.py) on one shared z3 context: true and
false instances, repeated (a question asked again gets the same answer)."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends import queries
from stationkeep_cli.backends.base import falsifies
from stationkeep_cli.obligation import Obligation, Provenance

x, y = sympy.symbols("x y", real=True)

pytestmark = pytest.mark.skipif(queries.z3 is None, reason="z3 is not installed")


def test_satisfiable_gives_an_exact_model_and_unsat_is_unsat():
    for _ in range(2):
        m = queries.satisfiable(sympy.And(sympy.Eq(x ** 2, 2), y > x), terms=(x + y,))
        assert m.status == "sat"
        ob = Obligation("q", sympy.Not(sympy.And(sympy.Eq(x ** 2, 2), y > x)), "",
                        Provenance("q"), "query")
        assert falsifies(ob, m.values) is True
        assert queries.unsat(sympy.And(x > 1, x < 0))
        assert not queries.unsat(sympy.And(x > 0, x < 1))


def test_infimum_and_validity():
    for _ in range(2):
        # values of q below m + delta for every delta > 0 (the bound below is checked apart)
        assert queries.is_infimum(x > 0, x, sympy.Integer(0))
        assert not queries.is_infimum(x > 0, x, sympy.Integer(-1))
        assert queries.valid(sympy.Implies(x > 1, x ** 2 > 1))
        assert not queries.valid(sympy.Implies(x > -1, x ** 2 > 1))


def test_each_decision_gets_a_fresh_z3_context():
    """z3's time depends on the context's history (nlsat's variable order): one premise took
    20 s after other decisions in the same context, 0.2 s in a fresh one.  Every decision
    therefore has a context of its own."""
    from stationkeep_cli.backends.z3backend import decision_context
    first, second = decision_context(), decision_context()
    assert first is not second
