"""The z3 backend's two strategies: the nlsat tactic first, z3's QF_NRA strategy as the
fall-back when nlsat answers unknown with time left (issue 10 §5)."""
from __future__ import annotations

import sympy
import z3

from stationkeep_cli.backends import z3backend
from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.backends.z3backend import STRATEGIES, Z3Backend, nlsat_solver
from stationkeep_cli.obligation import Obligation, Provenance

x, y, z = sympy.symbols("x y z", real=True)
Z3 = Z3Backend()


def _ob(f, name="t") -> Obligation:
    return Obligation(id=f"z3/{name}", formula=f, description="", provenance=Provenance("test"),
                      kind="implication")


TRUE = _ob(sympy.Implies(sympy.Eq(x ** 2, 2), x ** 4 - 4 >= 0), "true")
FALSE = _ob(sympy.Implies(sympy.Eq(x ** 2, 2), x > 0), "false")   # fails at x = -sqrt(2) only
# true (the unit ball lies in the 16-ball) but beyond nlsat within a fraction of a second
HARD = _ob(sympy.Implies(x ** 2 + y ** 2 + z ** 2 <= 1, x ** 16 + y ** 16 + z ** 16 <= 1), "hard")


def _giving_up(ctx):
    """A solver that answers unknown at once (z3's ``fail`` tactic)."""
    return z3.Tactic("fail", ctx).solver()


def test_nlsat_decides_a_true_and_a_false_claim():
    proved, refuted = Z3.check(TRUE, 10.0), Z3.check(FALSE, 10.0)
    assert proved.verdict is Verdict.PROVED and "nlsat" in proved.reason
    assert "after" not in proved.reason                  # no fall-back was needed
    assert refuted.verdict is Verdict.REFUTED            # re-checked exactly by Backend.check
    assert sympy.simplify(refuted.counterexample["x"] + sympy.sqrt(2)) == 0


def test_fall_back_keeps_both_answers_when_nlsat_gives_up(monkeypatch):
    monkeypatch.setattr(z3backend, "STRATEGIES", (("fail", _giving_up, 5.0),) + STRATEGIES[1:])
    proved, refuted = Z3.check(TRUE, 10.0), Z3.check(FALSE, 10.0)
    assert proved.verdict is Verdict.PROVED
    assert "QF_NRA" in proved.reason and "after fail" in proved.reason
    assert refuted.verdict is Verdict.REFUTED and "QF_NRA" in refuted.reason
    assert sympy.simplify(refuted.counterexample["x"] + sympy.sqrt(2)) == 0


def test_every_strategy_giving_up_is_unknown(monkeypatch):
    monkeypatch.setattr(z3backend, "STRATEGIES", (("fail", _giving_up, None),))
    r = Z3.check(FALSE, 10.0)
    assert r.verdict is Verdict.UNKNOWN and r.counterexample is None and "fail" in r.reason


def test_a_time_out_within_nlsat_share_starts_no_fall_back():
    r = Z3.check(HARD, 0.3)
    assert r.verdict in (Verdict.PROVED, Verdict.UNKNOWN)   # true: never refuted
    if r.verdict is Verdict.UNKNOWN:
        assert r.reason == "z3: nlsat: timeout"          # the time limit was nlsat's alone


def test_the_fall_back_gets_the_rest_of_the_time(monkeypatch):
    monkeypatch.setattr(z3backend, "STRATEGIES",
                        (("nlsat", nlsat_solver, 0.1),) + STRATEGIES[1:])
    r = Z3.check(HARD, 0.4)
    assert r.verdict in (Verdict.PROVED, Verdict.UNKNOWN)   # true: never refuted
    if r.verdict is Verdict.UNKNOWN:
        assert r.reason == "z3: nlsat: timeout; QF_NRA: timeout"


def test_the_quick_attempt_reuses_one_context_per_thread():
    import threading
    first, second = z3backend.shared_context(), z3backend.shared_context()
    assert first is second
    other = []
    t = threading.Thread(target=lambda: other.append(z3backend.shared_context()))
    t.start()
    t.join()
    assert other[0] is not first                # z3 contexts are not shared between threads


def test_what_the_quick_attempt_leaves_is_decided_afresh(monkeypatch):
    """The quick attempt gives up (``fail``): the decision starts again in a fresh context
    with the strategies, and both answers stay right."""
    calls = []

    def quick(ob, budget):
        calls.append(ob.id)
        return None
    monkeypatch.setattr(z3backend, "_quick_attempt", quick)
    proved, refuted = Z3.check(TRUE, 10.0), Z3.check(FALSE, 10.0)
    assert calls == ["z3/true", "z3/false"]
    assert proved.verdict is Verdict.PROVED and refuted.verdict is Verdict.REFUTED
    assert sympy.simplify(refuted.counterexample["x"] + sympy.sqrt(2)) == 0


def test_a_hard_claim_is_not_refuted_by_the_quick_attempt():
    r = z3backend._quick_attempt(HARD, 0.05)
    assert r is None or r.kind == "proved"
    assert Z3.check(HARD, 0.2).verdict in (Verdict.PROVED, Verdict.UNKNOWN)


def test_stages_quick_and_full_answer_as_all_does():
    import pytest
    for stages in ("quick", "full", "all"):
        b = Z3Backend(stages)
        assert b.check(TRUE, 10).verdict is Verdict.PROVED
        r = b.check(FALSE, 10)
        assert r.verdict is Verdict.REFUTED and r.counterexample is not None
    with pytest.raises(ValueError):
        Z3Backend("some")


def test_quick_stage_alone_is_unknown_when_its_attempt_does_not_answer(monkeypatch):
    monkeypatch.setattr(z3backend, "STRATEGIES", (("fail", _giving_up, None),) + STRATEGIES[1:])
    r = Z3Backend("quick").check(TRUE, 10)
    assert r.verdict is Verdict.UNKNOWN
    assert Z3Backend("full").check(TRUE, 10).verdict is Verdict.PROVED
