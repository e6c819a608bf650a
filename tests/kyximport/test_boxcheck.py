"""check-kyx on dL's box fragment (convert.BoxProblem, kyximport/boxcheck.py): assignments,
tests, choices, loops with resets, nested boxes, quantifiers, divisions by a parameter of known
sign; false entries come with a real counterexample, wrong invariants are not proved."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
import sympy

from stationkeep_cli.kyximport.check import check_archive, check_imported
from stationkeep_cli.kyximport.convert import BoxProblem, Skipped, convert_archive

ARCHIVE = r"""
ArchiveEntry "assign"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x + 1;] x >= 1 End.
End.

ArchiveEntry "false: assign"
ProgramVariables Real x; End.
Problem x >= 0 -> [x := x - 1;] x >= 0 End.
End.

ArchiveEntry "nested boxes and any value"
ProgramVariables Real x, y; End.
Problem x >= 0 -> [x := x + 1;][x := *; ?x >= 1; ++ y := x + 1;] x >= 1 End.
End.

ArchiveEntry "forall"
ProgramVariables Real x, y; End.
Problem \forall x (x >= 0 -> [y := x^2;] y >= 0) End.
End.

ArchiveEntry "loop induction through an assignment"
Definitions Real A; End.
ProgramVariables Real x, v, a; End.
Problem v >= 0 & A > 0 -> [{ {a := A; ++ a := 0;} {x' = v, v' = a & v >= 0} }*@invariant(v >= 0)] v >= 0 End.
End.

ArchiveEntry "division by a positive parameter"
Definitions Real B; End.
ProgramVariables Real x, v; End.
Problem v >= 0 & B > 0 & x + v^2/(2*B) <= 10 -> [{x' = v, v' = -B & v >= 0}] x <= 10 End.
End.

ArchiveEntry "wrong invariant"
ProgramVariables Real x, y, z, k; End.
Problem x^2 + y^2 <= 1 & z = 0 -> [{ k := 1; {x' = -k*y, y' = k*x, z' = x^2 + y^2 - 1} }*@invariant(z = 5)] z <= 0 End.
End.

ArchiveEntry "false: wrong invariant"
ProgramVariables Real x, v, a; End.
Problem v >= 0 & x >= 0 -> [{ a := -1; {x' = v, v' = a} }*@invariant(x >= 0)] x >= 0 End.
End.

ArchiveEntry "false: a reset that gains energy"
Definitions Real c; End.
ProgramVariables Real x, v; End.
Problem x = 0 & v = -1 & 0 <= c & c <= 2 -> [{ v := -c*v; }*] v^2 <= 1 End.
End.

ArchiveEntry "false: a run of positive duration"
ProgramVariables Real x, v, a, t; End.
Problem x = 0 & v = 0 -> [{ a := 1; t := 0; {x' = v, v' = a, t' = 1 & t <= 2} }*] x <= 1 End.
End.

ArchiveEntry "unsupported: equivalence of modal formulas"
ProgramVariables Real x; End.
Problem x >= 0 <-> [x := x;] x >= 0 End.
End.
"""


@pytest.fixture(scope="module")
def outcomes():
    items = convert_archive(ARCHIVE, "b.kyx")
    outs, interrupted = check_imported(items, jobs=2, timeout=10)
    assert not interrupted
    return items, {o.entry: o for o in outs}


def test_conversion_reads_the_box_fragment(outcomes):
    items, _ = outcomes
    kinds = {it.entry: type(it).__name__ for it in items}
    assert kinds["assign"] == "BoxProblem" and kinds["forall"] == "BoxProblem"
    skipped = {it.entry: it.reason for it in items if isinstance(it, Skipped)}
    assert "equivalence" in skipped["unsupported: equivalence of modal formulas"]
    div = next(it for it in items if it.entry == "division by a positive parameter")
    assert isinstance(div, BoxProblem)
    # x + v^2/(2*B) <= 10 under B > 0 is multiplied out exactly
    assert all(sympy.denom(sympy.together(a.lhs - a.rhs)) == 1
               for a in div.precondition.atoms(sympy.core.relational.Relational))


def test_a_sign_is_not_assumed_of_a_symbol_a_program_constant_changes():
    # B > 0 holds before ctrl only: ctrl sets B := -1, so x/B > 0 may not become x > 0
    # (it was proved: the changed symbols were read from the problem before ctrl was expanded)
    text = """ArchiveEntry "false: ctrl changes B"
Definitions HP ctrl ::= { B := -1; x := 1; }; End.
ProgramVariables Real x; Real B; End.
Problem B > 0 -> [ctrl;] x/B > 0 End.
End."""
    (item,) = convert_archive(text, "c.kyx")
    assert isinstance(item, Skipped) and "division by B" in item.reason


def test_a_division_sympy_cancels_still_needs_a_known_sign():
    # x/x is 1 to sympy before its denominator is seen; x = 0 -> ... x/x > 0 was proved
    text = """ArchiveEntry "false: x/x at x = 0"
ProgramVariables Real x; End.
Problem x = 0 -> [x := x + 1; x := x - 1;] x/x > 0 End.
End."""
    (item,) = convert_archive(text, "c.kyx")
    assert isinstance(item, Skipped) and "division by x" in item.reason


@pytest.mark.parametrize("problem", ["x = 0 & f() = 1 -> [x := 5;] f() = 1",
                                     "x = 0 -> [{x' = -1}] f() + 1 >= 1"])
def test_a_definition_that_reads_a_changed_variable_is_refused(problem):
    # f() = x + 1 names a value; expanded under [x := 5] it would read the new x (the first
    # entry came out false, the second was read as x >= 0 under x' = -1)
    text = f"""ArchiveEntry "f reads x"
Definitions Real f() = x + 1; End.
ProgramVariables Real x; End.
Problem {problem} End.
End."""
    (item,) = convert_archive(text, "c.kyx")
    assert isinstance(item, Skipped) and "definition f reads x" in item.reason


def test_a_definition_over_constants_is_still_expanded():
    text = """ArchiveEntry "f over A"
Definitions Real A; Real f() = A + 1; End.
ProgramVariables Real x; End.
Problem A = 0 & x = 0 -> [x := 5;] f() = 1 End.
End."""
    (item,) = convert_archive(text, "c.kyx")
    assert not isinstance(item, Skipped), item.reason


@pytest.mark.parametrize("entry", ["assign", "nested boxes and any value", "forall",
                                   "loop induction through an assignment",
                                   "division by a positive parameter"])
def test_true_entries_are_proved(outcomes, entry):
    _, out = outcomes
    assert out[entry].verdict == "proved", out[entry].reason


def test_false_entries_come_with_a_real_counterexample(outcomes):
    _, out = outcomes
    o = out["false: assign"]
    assert o.verdict == "false" and o.counterexample is not None
    x0 = sympy.Rational(o.counterexample["x"])
    assert 0 <= x0 < 1
    o = out["false: a reset that gains energy"]
    assert o.verdict == "false"
    c0 = sympy.Rational(o.counterexample["c"])
    assert 1 < c0 <= 2                     # one bounce with c > 1: v^2 = c^2 > 1
    # x(t) = t^2/2 > 1 for t > sqrt(2), within t <= 2: certified exactly (prove/runs.py)
    o = out["false: a run of positive duration"]
    assert o.verdict == "false", o.reason
    tau = sympy.Rational(o.time)
    assert tau > sympy.sqrt(2) and tau <= 2 and o.counterexample["a"] == "1"


def test_a_wrong_invariant_is_not_proved_and_not_false(outcomes):
    # true (x^2 + y^2 <= 1 & z <= 0 is invariant), but neither z = 5 nor a guess is inductive
    _, out = outcomes
    assert out["wrong invariant"].verdict in ("not_proved", "unknown")
    # false, shown by a run of positive duration (decelerating from v = 0), never proved
    o = out["false: wrong invariant"]
    assert o.verdict == "false" and o.time is not None and sympy.Rational(o.time) > 0


def _corpus() -> Path:
    env = os.environ.get("SKVERIFY_KYX_CORPUS")
    return Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "kyx" / "corpus"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["lics-bouncing-ball.kyx", "bouncing-ball-tout.kyx",
                                  "bouncing-ball-notac.kyx"])
def test_corpus_bouncing_balls_are_proved(name):
    path = _corpus() / "modern" / name
    if not path.exists():
        pytest.skip(f"KeYmaera X corpus not found at {path} (set SKVERIFY_KYX_CORPUS)")
    report = check_archive(path, jobs=2, timeout=10)
    assert [o.verdict for o in report.outcomes] == ["proved"], report.outcomes[0].reason


BALL = r"""
ArchiveEntry "Bouncing ball"
Definitions Real H; Real g; Real c; End.
ProgramVariables Real x, v; End.
Problem
  x >= 0 & x = H & v = 0 & g > 0 & 1 >= c & c >= 0
  -> [{ {x' = v, v' = -g & x >= 0} {?x = 0; v := -c*v; ++ ?x != 0;} }*@invariant(2*g*x <= 2*g*H - v^2 & x >= 0)]
     (x >= 0 & x <= H)
End.
End.
"""


@pytest.mark.slow
def test_import_writes_a_spec_with_transitions_that_check_proves(tmp_path):
    from spectext import run, write
    path = write(tmp_path, BALL, "ball.kyx")
    r = run("import", str(path), "-o", str(tmp_path / "out"), "-j", "2")
    assert r.exit_code == 0, r.output
    spec = tmp_path / "out" / "bouncing_ball.yaml"
    text = spec.read_text()
    assert "transitions:" in text and "v: -c*v" in text
    r = run("check", str(spec))
    assert r.exit_code == 0 and "PROVED" in r.output, r.output


def test_a_box_entry_asks_nothing_after_its_budget():
    # the entry's wall budget (check.py gives ENTRY_BUDGET x timeout): once it is spent, no
    # premise is asked -- a true entry ends unknown, a false one is not reported false from
    # nothing (the CPSWeek16 Tutorial Example 4 entry ran 380 s of CPU with no such bound)
    from stationkeep_cli.kyximport.boxcheck import plan_box_entry
    from stationkeep_cli.kyximport.runner import run_plans
    text = r"""
ArchiveEntry "loop"
Definitions Real A; End.
ProgramVariables Real x, v, a; End.
Problem v >= 0 & A > 0 -> [{ {a := A; ++ a := 0;} {x' = v, v' = a & v >= 0} }*@invariant(v >= 0)] v >= 0 End.
End.
"""
    (box,) = [i for i in convert_archive(text, "b.kyx") if isinstance(i, BoxProblem)]
    spent = run_plans({0: plan_box_entry(box, timeout=5, budget_s=0.0)}, jobs=1)[0][0]
    assert spent["verdict"] == "unknown", spent
    fresh = run_plans({0: plan_box_entry(box, timeout=5, budget_s=30.0)}, jobs=1)[0][0]
    assert fresh["verdict"] == "proved", fresh
