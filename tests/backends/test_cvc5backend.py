"""The cvc5 backend imports cvc5's bindings only when it is used (a z3-only run never pays
their import); used, it decides as before (true and false instances)."""
from __future__ import annotations

import subprocess
import sys

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.backends.cvc5backend import Cvc5Backend
from stationkeep_cli.obligation import Obligation, Provenance

x = sympy.Symbol("x", real=True)


def test_the_bindings_are_imported_on_first_use_only():
    code = ("import sys; import stationkeep_cli.backends.registry as r; "
            "print('cvc5' in sys.modules); r.REGISTRY['cvc5']().available(); "
            "print('cvc5' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[0] == "False"
    if Cvc5Backend().available():
        assert out[1] == "True"


def test_used_it_proves_true_and_refutes_false():
    if not Cvc5Backend().available():
        pytest.skip("cvc5 not installed")

    def ob(f):
        return Obligation(id="c/t", formula=f, description="", provenance=Provenance("t"),
                          kind="implication")
    assert Cvc5Backend().check(ob(sympy.Ge(x ** 2, 0, evaluate=False)), 5).verdict \
        is Verdict.PROVED
    r = Cvc5Backend().check(ob(sympy.Implies(x > 1, x > 2)), 5)
    assert r.verdict is Verdict.REFUTED and r.counterexample is not None
