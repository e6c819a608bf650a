"""The runner's memory of decided obligations (kyximport/runner.py): an obligation whose formula
a worker proved or refuted before is answered again at once -- with its own id, the same
verdict, and for a refutation the same counterexample."""
from __future__ import annotations

import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.kyximport.runner import DECIDE_FN, Task, run_plans
from stationkeep_cli.obligation import Obligation, Provenance

x = sympy.Symbol("x", real=True)


def _ob(oid: str, formula) -> Obligation:
    return Obligation(id=oid, formula=formula, description="d", provenance=Provenance("t"),
                      kind="implication")


def _plan(oid: str, formula):
    (r,) = yield [Task(DECIDE_FN, (_ob(oid, formula), "z3", 5.0), 5.0)]
    return r


def test_a_formula_decided_before_is_answered_from_memory():
    # (x^2 >= 0 would be built as True: a formula true by its form, answered in the parent)
    true_f, false_f = sympy.Ge(x ** 2 + 1, 2 * x, evaluate=False), sympy.Gt(x, 0)
    plans = {"a": _plan("a", true_f), "b": _plan("b", true_f),
             "c": _plan("c", false_f), "d": _plan("d", false_f)}
    out = {k: v[0] for k, v in run_plans(plans, jobs=1).items()}
    assert out["a"].verdict is Verdict.PROVED and out["b"].verdict is Verdict.PROVED
    assert out["c"].verdict is Verdict.REFUTED and out["d"].verdict is Verdict.REFUTED
    assert [out[k].obligation_id for k in "abcd"] == list("abcd")
    assert not out["a"].cached and out["b"].cached and out["d"].cached
    assert out["d"].counterexample == out["c"].counterexample
    assert sympy.Gt(x, 0).subs(x, out["d"].counterexample["x"]) is sympy.false


def test_a_formula_true_by_its_form_is_answered_without_a_worker():
    seen = []
    plans = {"a": _plan("a", sympy.Implies(x > 0, x > 0)), "b": _plan("b", sympy.Gt(x, 0))}
    out = run_plans(plans, jobs=1, on_task=lambda key, task, value, s, cpu: seen.append(
        (key, s)))
    assert out["a"][0].verdict is Verdict.PROVED and out["a"][0].backend == "exact"
    assert out["b"][0].verdict is Verdict.REFUTED                 # false: decided by z3
    assert dict(seen)["a"] == 0.0


def test_a_queued_obligation_is_looked_up_again_only_when_new_answers_came():
    from stationkeep_cli.backends.base import Result
    from stationkeep_cli.kyximport.runner import _Plans, _answer_known, _known_key
    f, g = sympy.Gt(x, 0), sympy.Gt(x, 1)
    book = _Plans({"a": _plan("a", f), "b": _plan("b", g)}, None, None, None)
    book.start()
    known: dict = {}
    _answer_known(book, known)
    assert len(book.queue) == 2 and all(q[2].known_seen == 0 for q in book.queue)
    tg = [q[2] for q in book.queue if q[0] == "b"][0]
    known[_known_key(tg)] = Result("old", "z3", Verdict.REFUTED, {"x": sympy.Integer(0)}, "r")
    _answer_known(book, known)
    assert [q[0] for q in book.queue] == ["a"] and book.queue[0][2].known_seen == 1
    assert book.outcomes["b"][0].verdict is Verdict.REFUTED
    assert book.outcomes["b"][0].obligation_id == "b" and book.outcomes["b"][0].cached


def _search(prefix: str, inv):
    from stationkeep_cli.kyximport.runner import SEARCH_FN
    from stationkeep_cli.prove.invariance import ODE
    ode = ODE(field={x: -x})
    (out,) = yield [Task(SEARCH_FN, (ode, inv, prefix, Provenance("t"), "z3", 5.0, 20.0, "auto"),
                         30.0)]
    return out


def test_a_finished_invariance_search_is_answered_again_under_its_new_prefix():
    plans = {"a": _search("A/m", x >= 0), "b": _search("B/m", x >= 0),
             "c": _search("C/m", x >= 1), "d": _search("D/m", x >= 1)}
    seen = []
    out = {k: v[0] for k, v in run_plans(plans, jobs=1, on_task=lambda key, task, value, s, c:
                                         seen.append((key, c))).items()}
    assert out["a"]["proved"] and out["b"]["proved"] and out["a"]["rule"] == out["b"]["rule"]
    assert not out["c"]["proved"] and not out["d"]["proved"]     # x >= 1 is left towards 0
    ids = {k: [f[1] for f in out[k]["failures"] if f[1]] for k in "cd"}
    assert ids["c"] and all(i.startswith("C/m/") for i in ids["c"])
    assert ids["d"] == ["D/m/" + i[len("C/m/"):] for i in ids["c"]]
    assert out["d"]["left_at"] is None or out["d"]["left_at"][0].startswith("D/m/")
    assert dict(seen)["b"] == 0.0 and dict(seen)["d"] == 0.0     # no worker ran them
