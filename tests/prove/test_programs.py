"""dL's box fragment (prove/programs.py): each weakest-precondition rule on a true and a false
instance, nested boxes, ``x := *``, loop induction through an assignment, ODEs by invariant and
by solution, and the refutation by the discrete steps alone (a real counterexample)."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.prove.programs import (Assign, AssignAny, Box, Candidate, Choice,
                                            Connective, Evolve, Forall, Loop, Seq,
                                            bound_variables, discrete_wp, drive_program,
                                            proof_plan, refutation_plan)
from stationkeep_cli.prove.programs import Test as Check

from .conftest import InProcessZ3

x, y, v, g, c, h, H, t = sympy.symbols("x y v g c h H t", real=True)
x_1 = sympy.Symbol("x__1", real=True)     # the dL name x__1 (x_ with index 1)


def guesses(req):
    """The candidates of check-kyx without hints: annotations, the goal after the node."""
    out = [Candidate("@invariant", j) for j in getattr(req.node, "invariants", ())]
    if req.kind == "ode" and req.node.cuts:
        out.append(Candidate("cuts", sympy.And(*req.node.cuts, *([req.goal] if req.goal is not None else []))))
    if req.kind == "ode" and req.loop_invariants:
        out.append(Candidate("loop", req.loop_invariants[0]))
    if req.goal is not None:
        out.append(Candidate("goal", req.goal, False))
    return out


def proved(problem) -> bool:
    return drive_program(proof_plan(problem, name="t", candidates=guesses), InProcessZ3()).proved


def refuted(problem):
    return drive_program(refutation_plan(problem, name="t"), InProcessZ3())


def imp(a, b):
    return Connective("->", (a, b))


# (name, problem, true?) -- each rule of the module docstring, true and false
RULES = [
    ("assign", imp(x >= 0, Box(Assign(x, x + 1), x >= 1)), True),
    ("assign false", imp(x >= 0, Box(Assign(x, x - 1), x >= 0)), False),
    ("test", Box(Check(x >= 2), x >= 1), True),
    ("test false", Box(Check(x >= 0), x >= 1), False),
    ("seq", imp(x >= 0, Box(Seq((Assign(y, x), Assign(x, x + y))), x >= y)), True),
    ("seq false", imp(x >= 0, Box(Seq((Assign(y, x + 1), Assign(x, x + 1))), x > y)), False),
    ("choice", imp(x >= 0, Box(Choice((Assign(x, x + 1), Assign(x, 2 * x))), x >= 0)), True),
    ("choice false", imp(x >= 0, Box(Choice((Assign(x, x + 1), Assign(x, x - 1))), x >= 0)),
     False),
    ("nondeterministic", Box(Seq((AssignAny(x), Check(x >= 1))), x >= 1), True),
    ("nondeterministic false", imp(x >= 1, Box(AssignAny(x), x >= 1)), False),
    ("forall", Forall(x, imp(x >= 0, Box(Assign(y, x * x), y >= 0))), True),
    ("forall false", Forall(x, Box(Assign(y, x), y >= 0)), False),
    # the substitution must not capture: [y := x][x := y + 1] x > y  is  x + 1 > x
    ("no capture", Box(Seq((Assign(y, x), Assign(x, y + 1))), x > y), True),
    ("no capture false", Box(Seq((Assign(y, x), Assign(x, y - 1))), x > y), False),
    # a fresh symbol is not a program variable's (the dL name x__1 is x_ with index 1)
    ("fresh name taken false", imp(sympy.Eq(x_1, 0), Box(AssignAny(x), sympy.Eq(x, 0))),
     False),
    ("fresh name taken forall false", imp(sympy.Eq(x_1, 0), Forall(x, sympy.Eq(x, 0))), False),
]


@pytest.mark.parametrize("name,problem,true", RULES, ids=[r[0] for r in RULES])
def test_each_rule_proves_true_and_refutes_false(name, problem, true):
    assert proved(problem) is true
    r = refuted(problem)
    if true:
        assert r is None
    else:
        assert r is not None and r.result.verdict is Verdict.REFUTED


def test_nested_boxes_and_a_false_one_with_its_counterexample():
    # x >= 0 -> [x := x + 1][x := x + 1 ++ y := x + 1] x >= 1  (Assignment 2 of the corpus)
    nested = imp(x >= 0, Box(Assign(x, x + 1),
                             Box(Choice((Assign(x, x + 1), Assign(y, x + 1))), x >= 1)))
    assert proved(nested) and refuted(nested) is None
    wrong = imp(x >= 0, Box(Assign(x, x + 1), Box(Assign(x, x - 2), x >= 0)))
    assert not proved(wrong)
    r = refuted(wrong)
    assert r is not None
    cex = {k: sympy.Rational(str(val)) for k, val in r.result.counterexample.items()}
    assert 0 <= cex["x"] < 1          # any x in [0, 1) is a real counterexample


def test_loop_induction_with_an_assignment_and_a_wrong_invariant():
    body = Assign(x, x + 1)
    good = imp(x >= 0, Box(Loop(body, (x >= 0,)), x >= 0))
    assert proved(good)
    # x >= 0 is true but x = 0 is not inductive: not proved, and not refuted either
    wrong = imp(x >= 0, Box(Loop(body, (sympy.Eq(x, 0),)), x >= 0))
    assert drive_program(proof_plan(wrong, name="t", candidates=lambda req: [
        Candidate("@invariant", sympy.Eq(x, 0))]), InProcessZ3()).proved is False
    assert refuted(wrong) is None
    # a false loop: one iteration of x := x - 1 leaves x >= 0
    down = imp(x >= 0, Box(Loop(Assign(x, x - 1), (x >= 0,)), x >= 0))
    assert not proved(down) and refuted(down) is not None


def test_the_deeper_refutation_repeats_loops_up_to_unroll_times():
    from stationkeep_cli.prove.programs import UNROLL

    def deep(problem):
        return drive_program(refutation_plan(problem, name="t", runs=True), InProcessZ3())

    def counting(bound):   # x = 0 -> [{x := x + 1 ++ ?x >= 1}*] x <= bound
        body = Choice((Assign(x, x + 1), Check(x >= 1)))
        return imp(sympy.Eq(x, 0), Box(Loop(body, ()), x <= bound))

    # false after 6 repetitions: the shallow search (at most once) misses it, the deeper finds
    # the run with the body repeated exactly 6 times, from the real initial state x = 0
    assert refuted(counting(5)) is None
    r = deep(counting(5))
    assert r is not None and {str(k): v for k, v in r.result.counterexample.items()} == {"x": 0}
    assert r.where.startswith("repeat6.") and r.where.count("run1") == 6
    # a true loop claim is not refuted; the claim with the bound UNROLL is false only after
    # UNROLL + 1 repetitions, beyond the search: not refuted, and not proved either
    assert deep(imp(sympy.Eq(x, 0), Box(Loop(Assign(x, x - 1), ()), x <= 0))) is None
    assert deep(counting(UNROLL)) is None
    assert not proved(counting(UNROLL))


def test_odes_by_invariant_and_by_solution():
    # x >= 0 -> [x := x + 1][{x' = 2}] x >= 1  (Assignment 4): solution or the goal as invariant
    ode = imp(x >= 0, Box(Assign(x, x + 1), Box(Evolve(((x, sympy.Integer(2)),)), x >= 1)))
    assert proved(ode)
    fall = Evolve(((x, sympy.Integer(-1)),))
    assert not proved(imp(x >= 0, Box(fall, x >= 0)))
    # after the ODE a test and an assignment: the goal [?x >= 5; y := x] y >= 5 is first-order
    then = Box(Seq((Evolve(((x, v), (v, sympy.Integer(1)))), Check(x >= 5), Assign(y, x))), y >= 5)
    assert proved(then)


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_bouncing_ball_loop_with_reset():
    ball = Evolve(((h, v), (v, -g)), h >= 0)
    bounce = Choice((Seq((Check(sympy.Eq(h, 0)), Assign(v, -c * v))), Check(sympy.Ne(h, 0))))
    inv = sympy.And(2 * g * h <= 2 * g * H - v ** 2, h >= 0)
    pre = sympy.And(h >= 0, sympy.Eq(h, H), sympy.Eq(v, 0), g > 0, c >= 0, c <= 1)
    problem = imp(pre, Box(Loop(Seq((ball, bounce)), (inv,)), sympy.And(h >= 0, h <= H)))
    assert proved(problem) and refuted(problem) is None
    # with c up to 2 the invariant is not inductive (the bounce gains energy): not proved
    pre2 = sympy.And(h >= 0, sympy.Eq(h, H), sympy.Eq(v, 0), g > 0, c >= 0, c <= 2)
    assert not proved(imp(pre2, Box(Loop(Seq((ball, bounce)), (inv,)), sympy.And(h >= 0, h <= H))))


def test_refutation_by_a_certified_run_after_assignments():
    # x = 0 & v = 0 -> [a := 1; {x' = v, v' = a & v <= 2}] x <= 1: false, but only after time
    fall = Evolve(((x, v), (v, y)), v <= 2)
    problem = imp(sympy.And(sympy.Eq(x, 0), sympy.Eq(v, 0)),
                  Box(Seq((Assign(y, sympy.Integer(1)), fall)), x <= 1))
    assert refuted(problem) is None                       # no zero-length counterexample
    r = drive_program(refutation_plan(problem, name="t", runs=True), InProcessZ3())
    assert r is not None and r.run.certified and r.run.time > sympy.sqrt(2)
    assert not proved(problem)
    # the true variant (x <= 2 holds up to v = 2, t = 2) is not refuted
    ok = imp(sympy.And(sympy.Eq(x, 0), sympy.Eq(v, 0)),
             Box(Seq((Assign(y, sympy.Integer(1)), fall)), x <= 2))
    assert drive_program(refutation_plan(ok, name="t", runs=True), InProcessZ3()) is None


def test_discrete_wp_and_bound_variables():
    prog = Seq((Assign(x, x + 1), Choice((Check(x >= 1), Assign(y, x)))))
    wp = discrete_wp([prog], y >= 0)
    assert sympy.simplify(wp.subs({x: 0, y: 0})) == sympy.true
    assert sympy.simplify(wp.subs({x: -5, y: -1})) == sympy.false
    assert discrete_wp([AssignAny(x)], x >= 0) is None
    assert bound_variables(Seq((prog, Evolve(((v, g),))))) == {x, y, v}


def test_substitution_keeps_comparisons_unevaluated_and_folds_numbers():
    from stationkeep_cli.prove.programs import substituted
    a = sympy.Symbol("a___1", real=True)
    f = sympy.And(sympy.Ge(x, 0, evaluate=False), sympy.Lt(y, 1, evaluate=False))
    # x -> a**2: sympy would decide a**2 >= 0 over a real a; here it stays a comparison
    g = substituted(f, {x: a ** 2})
    assert g.args == (sympy.Ge(a ** 2, 0, evaluate=False), sympy.Lt(y, 1, evaluate=False))
    # numbers on both sides are folded, both ways
    assert substituted(f, {x: sympy.Integer(2), y: sympy.Integer(0)}) is sympy.true
    assert substituted(f, {x: sympy.Integer(-2)}) is sympy.false
    assert substituted(f, {}) is f and substituted(f, {v: a}) is f


def test_a_path_condition_is_the_conjunction_of_its_facts_in_order():
    from stationkeep_cli.prove.programs import conjunction
    a, b, c = x > 0, sympy.Le(y, 1, evaluate=False), sympy.Eq(v, 2, evaluate=False)
    f = conjunction((a, sympy.And(b, c), sympy.true, a))
    assert f.args == (a, *sympy.And(b, c).args)          # in order, flat, no repeats
    assert sympy.And(f, a) == sympy.And(a, b, c)          # sympy's And sorts it again
    assert f.subs({x: 1, y: 0, v: 2}) is sympy.true and f.subs({x: 1, y: 2, v: 2}) is sympy.false
    assert conjunction((a, sympy.false)) is sympy.false
    assert conjunction(()) is sympy.true and conjunction((sympy.true, b)) is b


def test_the_deeper_refutation_stops_with_its_question_budget(monkeypatch):
    # a loop of an ODE and a 4-way choice unrolled UNROLL = 8 times has 4^8 paths: once the
    # question budget is used up no more are walked (each walked 8 repetitions of symbolic
    # execution in check-kyx's main process, with no deadline: 68 s for this claim)
    from stationkeep_cli.prove import programs as P
    steps = []
    walk = P._Refuter.discrete_step

    def counted(self, *args):
        steps.append(1)
        assert len(steps) <= 20 * P.MAX_QUESTIONS, "the refuter walks paths past its budget"
        return walk(self, *args)

    monkeypatch.setattr(P._Refuter, "discrete_step", counted)
    w = sympy.Symbol("w", real=True)
    branches = tuple(Seq((Check(x > k), Assign(w, 2 * w + k))) for k in range(3))
    body = Seq((Evolve(((x, y), (y, -w ** 2 * x))), Choice(branches + (Check(sympy.true),))))
    inv = w ** 2 * x ** 2 + y ** 2 <= c
    plan = refutation_plan(imp(sympy.And(w >= 0, inv), Box(Loop(body), inv)), name="t",
                           runs=True)
    answers, batch = None, next(plan)
    from stationkeep_cli.backends.base import Result
    try:
        while True:        # every path's question: no counterexample there
            answers = [Result(q.id, "z3", Verdict.PROVED, None, "") if hasattr(q, "formula")
                       else None for q in batch]
            batch = plan.send(answers)
    except StopIteration as end:
        assert end.value is None


def test_the_refuter_stops_after_max_unknown_time_limits():
    # every question hits its time limit (--timeout each, asked one at a time): the deeper
    # refutation stops after MAX_UNKNOWN of them, not after the 400 questions of its budget
    from stationkeep_cli.backends.base import Result
    from stationkeep_cli.prove.programs import MAX_UNKNOWN
    body = Choice(tuple(Seq((Check(x > k), Assign(x, 2 * x + k))) for k in range(3)))
    plan = refutation_plan(imp(x >= 0, Box(Loop(body), x >= -1)), name="t", runs=True)
    asked, batch = 0, next(plan)
    try:
        while True:
            asked += len(batch)
            batch = plan.send([Result(q.id, "z3", Verdict.UNKNOWN, None, "time limit")
                               if hasattr(q, "formula") else None for q in batch])
    except StopIteration as end:
        assert end.value is None
    assert asked <= MAX_UNKNOWN
