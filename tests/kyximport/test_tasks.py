"""What the workers run (kyximport/tasks.py): an invariance search reuses the states that
falsified its earlier premises (exactly re-checked, never a proof), and its verdicts are those
of the rules."""
from __future__ import annotations

import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.kyximport.tasks import invariance, refuted_by
from stationkeep_cli.obligation import Obligation, Provenance
from stationkeep_cli.prove.invariance import ODE

x, y = sympy.symbols("x y", real=True)


def _ob(formula) -> Obligation:
    return Obligation(id="t/ob", formula=formula, description="d", provenance=Provenance("t"),
                      kind="implication")


def test_a_known_state_refutes_only_a_premise_it_falsifies_exactly():
    state = {"x": sympy.Integer(-1)}
    r = refuted_by(_ob(sympy.Implies(y >= 0, x >= 0)), [state])
    assert r is not None and r.verdict is Verdict.REFUTED
    assert r.counterexample == {"x": -1, "y": 0}            # y, not in the state: 0
    assert refuted_by(_ob(sympy.Implies(y >= 0, x ** 2 >= 0)), [state]) is None   # true
    assert refuted_by(_ob(sympy.Implies(y > 0, x >= 0)), [state]) is None  # y = 0: holds
    assert refuted_by(_ob(x >= 0), []) is None


def test_symbols_no_hypothesis_mentions_take_other_values():
    state = {"x": sympy.Integer(0), "y": sympy.Integer(0)}
    r = refuted_by(_ob(sympy.Implies(y >= 0, x >= -1)), [state])    # holds at x = 0
    assert r is not None and r.counterexample["y"] == 0
    assert not r.counterexample["x"] >= -1
    # x in the hypothesis: not varied (the state might leave the hypothesis)
    assert refuted_by(_ob(sympy.Implies(sympy.And(y >= 0, x >= 0), x >= -1)), [state]) is None


def test_no_variant_where_a_hypothesis_fails_and_nested_hypotheses():
    z = sympy.Symbol("z", real=True)
    state = {"x": sympy.Integer(0), "y": sympy.Integer(-1)}
    assert refuted_by(_ob(sympy.Implies(y >= 0, x >= -1)), [state]) is None   # y < 0
    nested = _ob(sympy.Implies(y <= 0, sympy.Implies(z >= 0, x >= -1)))
    r = refuted_by(nested, [state])                      # z = 0 (not in the state), x varied
    assert r is not None and r.counterexample["z"] == 0 and not r.counterexample["x"] >= -1
    assert refuted_by(nested, [{**state, "z": sympy.Integer(-1)}]) is None     # z < 0


def test_the_search_in_a_worker_proves_true_and_not_false_invariants():
    prov = Provenance("t")
    true_ode = ODE(field={x: -x, y: -y}, gens=(x, y))
    out = invariance(true_ode, sympy.And(x ** 2 + y ** 2 <= 1, x >= 0), "t/a", prov, "z3",
                     5.0, 20.0)
    assert out["proved"]
    false_ode = ODE(field={x: y, y: -x}, gens=(x, y))      # rotation: x >= 0 is left
    out = invariance(false_ode, sympy.And(x ** 2 + y ** 2 <= 1, x >= 0), "t/b", prov, "z3",
                     5.0, 20.0)
    assert not out["proved"] and out["left_at"] is not None


def test_true_by_form_after_expansion_only_where_asked_and_small():
    from stationkeep_cli.kyximport.tasks import exactly_true, trivially_true
    p = (x + y) ** 2
    same = sympy.Eq(sympy.expand(2 * x * p), 2 * x * p, evaluate=False)   # dbx: remainder 0
    assert not trivially_true(same) and trivially_true(same, expand=True)
    assert exactly_true(_ob(sympy.Implies(x > 0, same)), expand=True) is not None
    assert not trivially_true(sympy.Le(x ** 2, 2 * x, evaluate=False), expand=True)  # false
    assert trivially_true(sympy.Le(x ** 2 - 1, x ** 2, evaluate=False), expand=True)
    assert trivially_true(sympy.Eq(x * (x + 1), x ** 2 + x, evaluate=False), expand=True)
    # a high degree is not expanded here (left to the solver, under its time limit)
    big = sympy.Eq((x + y) ** 40, sympy.expand((x + y) ** 40), evaluate=False)
    assert not trivially_true(big, expand=True)


def test_a_premise_valid_by_exact_simplification_needs_no_solver():
    from stationkeep_cli.kyximport.tasks import check
    same = _ob(sympy.Implies(sympy.Gt(x - 1, 0, evaluate=False),
                             sympy.Lt(1 - x, 0, evaluate=False)))
    r = check(same, "z3", 5.0)
    assert r.verdict is Verdict.PROVED and r.backend == "exact"
    other = _ob(sympy.Implies(sympy.Gt(x - 1, 0, evaluate=False),
                              sympy.Lt(2 - x, 0, evaluate=False)))      # false at x = 3/2
    r = check(other, "z3", 5.0)
    assert r.verdict is Verdict.REFUTED and r.backend == "z3"


def test_z3_first_then_the_boxes_then_the_rest_of_z3(monkeypatch):
    """z3's short first attempt answers what it can; the interval boxes get the rest before
    z3's strategies (both never prove a false premise)."""
    from stationkeep_cli.backends import z3backend
    from stationkeep_cli.kyximport import tasks
    box = _ob(sympy.Implies((x >= 0) & (x <= 1) & (y >= 0) & (y <= 1), x * y - x - y <= 1))
    bad = _ob(sympy.Implies((x >= 0) & (x <= 1) & (y >= 0) & (y <= 1),
                            x * y <= sympy.Rational(1, 2)))
    r = tasks.check(box, "z3", 5.0)
    assert r.verdict is Verdict.PROVED and r.backend == "z3"
    r = tasks.check(bad, "z3", 5.0)
    assert r.verdict is Verdict.REFUTED and r.counterexample is not None
    # when the first attempt does not answer, the boxes prove the bounded premise
    monkeypatch.setattr(z3backend, "_quick_attempt", lambda ob, budget: None)
    tasks._DECIDED.clear()
    r = tasks.check(box, "z3", 5.0)
    assert r.verdict is Verdict.PROVED and r.backend == "intervals"
    tasks._DECIDED.clear()
    r = tasks.check(bad, "z3", 5.0)
    assert r.verdict is Verdict.REFUTED and r.backend == "z3"


def test_exact_simplification_after_z3s_first_attempt(monkeypatch):
    """With z3 (the default), exact simplification decides what z3's first attempt leaves;
    with another backend it comes before the backend, as before."""
    from stationkeep_cli.backends import z3backend
    from stationkeep_cli.kyximport import tasks
    valid = _ob(sympy.Implies((x > 0) & (y > 0), (y > 0) | (x < 0)))
    assert tasks.exactly_true(valid, expand=True) is None
    r = tasks.check(valid, "z3", 5.0)
    assert r.verdict is Verdict.PROVED and r.backend == "z3"
    monkeypatch.setattr(z3backend, "_quick_attempt", lambda ob, budget: None)
    tasks._DECIDED.clear()
    r = tasks.check(valid, "z3", 5.0)
    assert r.verdict is Verdict.PROVED and r.reason == "valid by exact simplification"
    tasks._DECIDED.clear()
    bad = _ob(sympy.Implies((x > 0) & (y > 0), (y > 1) | (x < 0)))
    assert tasks.check(bad, "z3", 5.0).verdict is Verdict.REFUTED


def test_a_bad_z3_model_does_not_hide_an_exact_proof(monkeypatch):
    """A model from z3's first attempt that does not falsify the premise (a solver bug) is an
    error only when no exact method proves the premise (as when those came first)."""
    from stationkeep_cli.backends import z3backend
    from stationkeep_cli.backends.base import Raw
    from stationkeep_cli.kyximport import tasks
    def bogus(ob, budget):
        return Raw("counterexample", "z3 model", {"x": sympy.Integer(1), "y": sympy.Integer(1)})
    monkeypatch.setattr(z3backend, "_quick_attempt", bogus)
    tasks._DECIDED.clear()
    valid = _ob(sympy.Implies((x > 0) & (y > 0), (y > 0) | (x < 0)))
    assert tasks.check(valid, "z3", 5.0).verdict is Verdict.PROVED
    tasks._DECIDED.clear()
    true_for_z3 = _ob(sympy.Implies(x * y > 1, x ** 2 * y ** 2 > 1))   # no exact method
    r = tasks.check(true_for_z3, "z3", 5.0)
    assert r.verdict is Verdict.ERROR


def test_an_exact_only_run_search_needs_a_closed_form():
    from stationkeep_cli.kyximport.tasks import violating_run
    prov = Provenance("kyx", lemma="e", premise="refute-run", mode="flow")
    args = ("e/run/flow", prov)
    # x' = 30 - x from 20 (linear): above 21 before it leaves x <= 22 -- certified exactly
    r = violating_run(*args, {x: 30 - x}, (x,), sympy.Eq(x, 20), x <= 22, x <= 21, {}, "z3",
                      5.0, simulate=False)
    assert r is not None and r.certified and 21 < 30 - 10 * sympy.exp(-sympy.Rational(r.time))
    # x' = x^2 has no closed form: nothing is searched (a simulation would see x reach 2)
    assert violating_run(*args, {x: x ** 2}, (x,), sympy.Eq(x, 1), sympy.true, x <= 2, {},
                         "z3", 5.0, simulate=False) is None
    r = violating_run(*args, {x: x ** 2}, (x,), sympy.Eq(x, 1), sympy.true, x <= 2, {}, "z3",
                      5.0)
    assert r is not None and not r.certified
