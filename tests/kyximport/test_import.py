"""skverify import / check-kyx: KeYmaera X entries -> specs -> verdicts (kyximport/)."""
from __future__ import annotations

import json
import multiprocessing
import os
import time
from fractions import Fraction
from pathlib import Path

import pytest
import sympy

from stationkeep_cli.errors import Unsupported
from stationkeep_cli.kyx import ast as A
from stationkeep_cli.kyx.parser import parse_formula, parse_term
from stationkeep_cli.kyximport import runner
from stationkeep_cli.kyximport.check import check_imported, roundtrip_problems
from stationkeep_cli.kyximport.convert import Imported, Skipped, convert_archive, tactic_invariants
from stationkeep_cli.kyx.to_sympy import definitions_table, formula_to_sympy, term_to_sympy
from stationkeep_cli.maths.lie import lie_derivative
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.spec.loader import load_spec_text

import spectext
from spectext import run


def write(tmp_path, text, name="a.kyx"):
    return spectext.write(tmp_path, text, name)

x, y = sympy.symbols("x y", real=True)

ARCHIVE = r"""
ArchiveEntry "Proved: rotation keeps the circle"
ProgramVariables Real x, y; End.
Problem x^2 + y^2 = 1 -> [{x' = -y, y' = x}@invariant(x^2 + y^2 = 1)] x^2 + y^2 = 1 End.
End.

ArchiveEntry "False: the start already violates post"
ProgramVariables Real x; End.
Problem x >= 0 -> [{x' = 1}] x >= 1 End.
End.

ArchiveEntry "False: the flow leaves at once"
ProgramVariables Real x, y; End.
Problem x >= 0 & y = 1 -> [{x' = -y, y' = 0}] x >= 0 End.
End.

ArchiveEntry "Not proved: the annotation is not inductive"
ProgramVariables Real x, y; End.
Problem x >= 0 & y >= 0 & x^2 + y^2 <= 1 -> [{x' = y, y' = -x}@invariant(x >= 0)] x >= -10 End.
End.

ArchiveEntry "Unsupported: non-polynomial"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = x^x}] x > 0 End.
End.

ArchiveEntry "Unsupported: liveness"
ProgramVariables Real x; End.
Problem x >= 0 -> <{x := x + 1; {x' = 1}}*> x >= 1 End.
End.
"""

LOOP = r"""
ArchiveEntry "Loop of guarded ODEs"
Definitions Real s; End.
ProgramVariables Real x, y; End.
Problem
  s > 0 & s^2 = 2 & x^2 + y^2 <= 1
  -> [ { {x' = -y, y' = x & x <= 0} ++ {?x >= 0; {x' = -x, y' = -y & x >= 0}} }* ] (x^2 + y^2 <= 1)
End.
Tactic "Proof"
  implyR(1); loop("x^2 + y^2 <= 1", 1); <(QE, QE, choiceb(1); andR(1); <( dI(1), dI(1) ))
End.
End.

ArchiveEntry "Parameters and a guess: accelerating car"
Definitions Real A; End.
ProgramVariables Real x, v; End.
Problem v >= 0 & A > 0 -> [{x' = v, v' = A}] v >= 0 End.
End.

ArchiveEntry "Darboux (needs LZZ, no invariant given)"
ProgramVariables Real x, y; End.
Problem x > 0 -> [{x' = x*y, y' = 1}] x > 0 End.
End.

ArchiveEntry "Chain of cuts from the tactic"
ProgramVariables Real x, y, z; End.
Problem x >= 0 & y >= 0 & z >= 0 -> [{x' = y, y' = z, z' = z^2}] x >= 0 End.
Tactic "cuts"
  implyR(1); dC("z >= 0", 1); <(dC("y >= 0", 1); <(dI(1), dI(1)), dI(1))
End.
End.
"""




def by_entry(outcomes):
    return {o.entry: o for o in outcomes}


@pytest.fixture(scope="module")
def archive_outcomes():
    items = convert_archive(ARCHIVE, "a.kyx")
    # without the invariant generator: these tests are about the hints and guesses (the
    # generator has its own, tests/kyximport/test_generated.py)
    outcomes, interrupted = check_imported(items, jobs=2, timeout=10, generate=False)
    assert not interrupted
    return items, by_entry(outcomes)


# -------------------------------------------------------------------------------- to_sympy

def test_to_sympy_is_exact_and_expands_definitions():
    defs = definitions_table([
        A.FuncDecl("Real", "sq", params=(A.Param("Real", "x"),), body=parse_term("x^2")),
        A.FuncDecl("Bool", "safe", params=(A.Param("Real", "x"),), body=parse_formula("sq(x) <= c()")),
        A.FuncDecl("Real", "two", body=parse_term("2")),
    ])
    syms = {}
    f = formula_to_sympy(parse_formula("safe(y + 0.1) & two() * y >= 1/3"), syms, definitions=defs)
    y_, c_ = syms["y"], syms["c"]
    assert f == sympy.And(sympy.Le((y_ + sympy.Rational(1, 10)) ** 2, c_),
                          sympy.Ge(2 * y_, sympy.Rational(1, 3)))
    assert term_to_sympy(parse_term("0.25 * x"), syms) == syms["x"] / 4


@pytest.mark.parametrize("text, reason", [
    ("abs(x) >= 0", "non-polynomial function abs"),
    ("x^x > 0", "non-numeric exponent"),
    ("x / y > 0", "division by the non-constant term"),
    ("x^(1/2) > 0", "non-integer exponent"),
    ("[{x' = 1}] x > 0", "box modality"),
    ("\\forall x x^2 >= 0", "quantifier"),
    ("f(x) > 0", "uninterpreted function f"),
])
def test_to_sympy_unsupported_reasons(text, reason):
    with pytest.raises(Unsupported, match=reason):
        formula_to_sympy(parse_formula(text), {})


def test_to_sympy_differential_symbols_are_unsupported():
    with pytest.raises(Unsupported, match="differential"):
        term_to_sympy(A.DiffVar("x"), {})


# --------------------------------------------------------------------------------- convert

def test_convert_shapes_and_reasons():
    items = convert_archive(ARCHIVE, "a.kyx")
    kinds = {it.entry: type(it).__name__ for it in items}
    assert kinds["Proved: rotation keeps the circle"] == "Imported"
    skipped = {it.entry: it.reason for it in items if isinstance(it, Skipped)}
    assert "not polynomial" in skipped["Unsupported: non-polynomial"]
    assert "diamond" in skipped["Unsupported: liveness"]


def test_spec_yaml_loads_and_says_the_same():
    for it in convert_archive(ARCHIVE + LOOP, "a.kyx"):
        if isinstance(it, Imported):
            assert roundtrip_problems(it) == [], it.entry
            model = build_model(load_spec_text(it.spec_yaml(), "x.yaml"))
            assert model.name == it.spec_name


def test_loop_modes_guards_parameters_and_tactic_invariants():
    items = {it.entry: it for it in convert_archive(LOOP, "l.kyx")}
    loop = items["Loop of guarded ODEs"]
    assert loop.loop and [m.name for m in loop.modes] == ["ode1", "ode2"]
    assert loop.modes[1].guards == (sympy.Ge(x, 0),)
    assert [p.name for p in loop.params] == ["s"]
    assert loop.candidates[0].source == "loop(...) in the tactic"
    assert loop.candidates[0].invariant == sympy.Le(x ** 2 + y ** 2, 1)
    data = loop.spec_data()
    assert data["dynamics"]["s"] == "0" and "x_rhs" in data["dynamics"].values()
    assert "s > 0" in data["coherence"]
    car = items["Parameters and a guess: accelerating car"]
    assert not car.given_candidates and car.candidates[0].source.startswith("the postcondition")
    cuts = items["Chain of cuts from the tactic"]
    assert [str(p) for p in cuts.candidates[0].parts] == ["z >= 0", "y >= 0", "x >= 0"]


def test_tactic_invariant_extraction_skips_locators():
    text = 'loop("x>=1", \'R=="[{x:=x+1;}*]x>=1"); dC("a=1", 1); diffInvariant("b>0", 1)'
    assert tactic_invariants(text) == [("loop", "x>=1"), ("dC", "a=1"), ("diffInvariant", "b>0")]


def test_names_are_sanitised_for_the_spec():
    text = ('ArchiveEntry "Odd: names!"\nProgramVariables Real pi, x_1; End.\n'
            'Problem pi >= 0 & x_1 = 0 -> [{x_1\' = pi}] x_1 >= 0 End.\nEnd.\n')
    (it,) = convert_archive(text, "n.kyx")
    assert isinstance(it, Imported), it
    assert it.spec_name == "odd_names"
    names = {s.name for s in it.symbols}
    assert "pi" not in names and "x_1" in names
    assert roundtrip_problems(it) == []


# -------------------------------------------------------------------------------- verdicts

def test_proved_with_the_given_invariant(archive_outcomes):
    _, out = archive_outcomes
    o = out["Proved: rotation keeps the circle"]
    assert o.verdict == "proved", o.reason
    assert o.methods == {"flow": "dI"} and "@invariant" in o.invariant_source


def _value(text):
    return sympy.Rational(Fraction(text)) if "/" in text or text.lstrip("-").isdigit() else None


def test_false_problem_shown_by_a_state_of_the_precondition(archive_outcomes):
    _, out = archive_outcomes
    o = out["False: the start already violates post"]
    assert o.verdict == "false", o.reason
    v = _value(o.counterexample["x"])
    assert v >= 0 and not v >= 1          # satisfies pre, violates post: the run of length 0
    assert o.time == "0"


def test_false_problem_shown_by_a_real_run(archive_outcomes):
    _, out = archive_outcomes
    o = out["False: the flow leaves at once"]
    assert o.verdict == "false", o.reason
    assert "real counterexample run" in o.reason
    vx, vy = _value(o.counterexample["x"]), _value(o.counterexample["y"])
    assert vx >= 0 and vy == 1            # pre holds at the start ...
    # ... and x(t) = vx - t < 0 for small t > 0: vx = 0 (x' = -1 < 0)
    assert vx == 0 and lie_derivative(x, {x: -y, y: sympy.Integer(0)}).subs(y, vy) < 0
    if o.time[:1].isdigit():              # a certified run: x(t) = -t < 0 at that time
        assert sympy.Rational(o.time) > 0


def test_the_issue_example_is_false_with_its_run(tmp_path):
    # issue 10: x = 0 -> [{x' = 1}] x <= 1 was "unsupported", exit 0
    text = ('ArchiveEntry "issue"\nProgramVariables Real x; End.\n'
            "Problem x = 0 -> [{x' = 1}] x <= 1 End.\nEnd.\n")
    path = write(tmp_path, text)
    r = run("check-kyx", str(path), "-j", "1")
    assert r.exit_code == 1
    assert "FALSE" in r.output and "initial state: x=0" in r.output and "t = 2" in r.output
    assert "0 proved, 1 false, 0 not proved, 0 unknown, 0 unsupported" in r.output
    # the same outcome as JSON (the entry cache answers: decided once)
    r = run("check-kyx", str(path), "-j", "1", "--json")
    (o,) = json.loads(r.stdout)["entries"]
    assert r.exit_code == 1 and o["verdict"] == "false", o["reason"]
    assert o["counterexample"] == {"x": "0"} and o["time"] == "2"


def test_a_run_that_must_leave_the_domain_is_no_counterexample():
    text = ('ArchiveEntry "domain"\nProgramVariables Real x; End.\n'
            "Problem x = 0 -> [{x' = 1 & x <= 1}] x <= 1 End.\nEnd.\n")
    (o,), _ = check_imported(convert_archive(text, "d.kyx"), jobs=1, timeout=10)
    assert o.verdict == "proved", o.reason


def test_violated_in_simulation_is_not_proved_never_false(tmp_path):
    # x' = x^2 from x = 1 blows up at t = 1: no closed form, the simulation sees x > 2
    text = ('ArchiveEntry "blow-up"\nProgramVariables Real x; End.\n'
            "Problem x = 1 -> [{x' = x^2}] x <= 2 End.\nEnd.\n"
            'ArchiveEntry "true one"\nProgramVariables Real x; End.\n'
            "Problem x = 1 -> [{x' = x^2}] x >= 1 End.\nEnd.\n")
    # a generous limit: the simulation must not be cut short on a loaded machine
    runs, path = tmp_path / "runs", write(tmp_path, text)
    r = run("check-kyx", str(path), "-j", "2", "--timeout", "30", "--save-runs", str(runs))
    assert r.exit_code == 1 and "not proved" in r.output and "FALSE" not in r.output
    assert "violated in simulation" in r.output
    data = json.loads((runs / "blow_up.json").read_text())
    assert data["verdict"] == "not_proved" and data["trajectory"]
    assert (runs / "blow_up.csv").read_text().startswith("t,x\n0")
    # the same outcomes as JSON (the entry cache answers: decided once), the run kept with them
    r = run("check-kyx", str(path), "-j", "2", "--timeout", "30", "--json")
    out = {e["entry"]: e for e in json.loads(r.stdout)["entries"]}
    o = out["blow-up"]
    assert o["verdict"] == "not_proved", o["reason"]
    assert "violated in simulation" in o["reason"] and o["time"] is None
    assert o["trajectory"] and o["trajectory"][0][0] == 0 and o["trajectory"][-1][1]["x"] > 1.9
    assert out["true one"]["verdict"] == "proved"


def test_not_inductive_annotation_is_not_proved_with_premise_and_state(archive_outcomes):
    _, out = archive_outcomes
    o = out["Not proved: the annotation is not inductive"]
    assert o.verdict == "not_proved", o.reason
    assert o.premise == "flow/step" and "not invariant (LZZ, exact)" in o.reason
    vx, vy = _value(o.counterexample["x"]), _value(o.counterexample["y"])
    assert vx == 0 and vy < 0             # on the boundary x = 0 and x' = y < 0: it leaves


def test_unsupported_entries_keep_their_reason(archive_outcomes):
    _, out = archive_outcomes
    assert out["Unsupported: non-polynomial"].verdict == "unsupported"
    assert "diamond" in out["Unsupported: liveness"].reason


def test_loop_guesses_and_lzz():
    outcomes, _ = check_imported(convert_archive(LOOP, "l.kyx"), jobs=2, timeout=10)
    out = by_entry(outcomes)
    assert {e: o.verdict for e, o in out.items()} == {e: "proved" for e in out}, \
        {e: o.reason for e, o in out.items()}
    assert out["Loop of guarded ODEs"].methods == {"ode1": "dI", "ode2": "dI"}
    # x > 0 under x' = x*y: not a differential invariant; Darboux with cofactor y (the shared
    # proof search, prove/invariance.py)
    assert out["Darboux (needs LZZ, no invariant given)"].methods == {"flow": "dbx"}
    assert "guess" in out["Parameters and a guess: accelerating car"].invariant_source
    assert out["Chain of cuts from the tactic"].methods == {"flow": "dC(dI, dI, dI)"}


def test_sequence_of_odes_is_checked_as_a_loop():
    text = ('ArchiveEntry "cascade"\nProgramVariables Real x; End.\n'
            "Problem x > 0 -> [{x' = 5}; {x' = 2}; {x' = x}] x > 0 End.\nEnd.\n"
            'ArchiveEntry "false cascade"\nProgramVariables Real x; End.\n'
            "Problem x > 0 -> [{x' = 1 & x < 3}; ?x > 2; {x' = -1}] x > 5 End.\nEnd.\n")
    items = convert_archive(text, "s.kyx")
    assert items[0].sequence and [m.name for m in items[0].modes] == ["ode1", "ode2", "ode3"]
    out = by_entry(check_imported(items, jobs=2, timeout=10)[0])
    assert out["cascade"].verdict == "proved", out["cascade"].reason
    bad = out["false cascade"]
    assert bad.verdict == "false", bad.reason
    v = _value(bad.counterexample["x"])
    assert 2 < v < 3 and not v > 5       # passes both domains and the test, violates post


def test_domain_matters_for_refutation():
    # outside the domain there is no run: pre & !post there is not a counterexample
    text = ('ArchiveEntry "domain"\nProgramVariables Real x; End.\n'
            'Problem x >= -1 -> [{x\' = 1 & x >= 0}] x >= 0 End.\nEnd.\n')
    (o,), _ = check_imported(convert_archive(text, "d.kyx"), jobs=1, timeout=10)
    assert o.verdict == "proved", o.reason


# -------------------------------------------------------------------------------- runner

needs_fork = pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(),
                                reason="monkeypatching workers needs the fork start method")


def _sleep_plan(seconds, limit):
    value = yield [runner.Task("time:sleep", (seconds,), limit,
                               on_timeout=lambda lim: ("timeout", lim))]
    return value[0]


def test_runner_kills_a_stuck_task_and_finishes_the_others(monkeypatch):
    monkeypatch.setattr(runner, "GRACE_S", 0.2)     # the kill is the point, not the 2 s grace
    start = time.monotonic()
    out = runner.run_plans({"slow": _sleep_plan(60, 0.3), "fast": _sleep_plan(0, 5)}, jobs=2)
    assert out["slow"][0] == ("timeout", 0.3) and out["fast"][0] is None
    assert time.monotonic() - start < 0.3 + runner.GRACE_S + 5


def test_runner_interrupt_returns_the_finished_plans():
    def quick():
        return "done"
        yield  # pragma: no cover

    def interrupted():
        yield [runner.Task("time:sleep", (0.1,), 5)]
        raise KeyboardInterrupt

    with pytest.raises(runner.Interrupted) as info:
        runner.run_plans({"a": quick(), "b": interrupted()}, jobs=1)
    assert info.value.outcomes["a"][0] == "done" and "b" not in info.value.outcomes


@needs_fork
def test_a_stuck_solver_yields_unknown(monkeypatch, tmp_path):
    from stationkeep_cli.kyximport import tasks

    def stuck(*args):
        time.sleep(120)

    # the entry's init and post are true by their form (answered in the parent): its
    # invariance search is the task that gets stuck
    monkeypatch.setattr(tasks, "check", stuck)
    monkeypatch.setattr(tasks, "invariance", stuck)
    monkeypatch.setattr(runner, "GRACE_S", 0.2)
    path = write(tmp_path, ARCHIVE.split("ArchiveEntry")[0] + "ArchiveEntry" + ARCHIVE.split("ArchiveEntry")[1])
    start = time.monotonic()
    r = run("check-kyx", str(path), "--timeout", "0.2", "-j", "2")
    assert time.monotonic() - start < 20
    assert r.exit_code == 1, r.output          # unknown is not proved: it fails
    assert "unknown" in r.output and "time limit exceeded" in r.output


# ----------------------------------------------------------------------------------- CLI

def test_table_and_summary(archive_outcomes):
    from stationkeep_cli.kyximport.check import ArchiveReport
    from stationkeep_cli.commands.kyx import render_table
    _, out = archive_outcomes
    text = render_table(ArchiveReport("a.kyx", list(out.values()), 1.0), jobs=2)
    assert "a.kyx: 1 proved, 2 false, 1 not proved, 0 unknown, 2 unsupported (6 entries" in text
    assert "FALSE" in text and "initial state: x=" in text and "time: t = 0" in text
    assert "state: x=0, y=" in text                      # the unknown entry's state


def test_check_kyx_exit_codes_and_json(tmp_path):
    false = ARCHIVE.split("ArchiveEntry")[2]               # "False: the start ..."
    r = run("check-kyx", str(write(tmp_path, "ArchiveEntry" + false, "f.kyx")), "-j", "2")
    assert r.exit_code == 1, r.output          # some entry is false
    assert "0 proved, 1 false, 0 not proved, 0 unknown, 0 unsupported" in r.output
    r = run("check-kyx", str(write(tmp_path, LOOP, "l.kyx")), "-j", "1", "--json")
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    assert data["summary"]["proved"] == 4 and data["jobs"] == 1
    assert {e["verdict"] for e in data["entries"]} == {"proved"}
    assert {"entry", "verdict", "seconds", "backend", "reason", "counterexample", "time",
            "trajectory", "unknown_cpu_seconds"} <= set(data["entries"][0])
    assert set(data["summary"]) == {"proved", "false", "not_proved", "unknown", "unsupported",
                                    "error"}


def test_check_kyx_strict_and_bad_input(tmp_path):
    text = ARCHIVE.split("ArchiveEntry \"False")[0]          # one entry, proved
    path = write(tmp_path, text + '\nArchiveEntry "u"\nProgramVariables Real x; End.\n'
                 'Problem x >= 0 -> <x := 1;> x >= 0 End.\nEnd.\n')
    assert run("check-kyx", str(path), "-j", "2").exit_code == 0
    assert run("check-kyx", str(path), "-j", "2", "--strict").exit_code == 1
    r = run("check-kyx", str(tmp_path / "missing.kyx"))
    assert r.exit_code == 2 and "no such file" in r.output
    # no entry can be located: bad input, one line (issue 11, item 5)
    for text in ("", "\n\n", "Problem true End."):
        r = run("check-kyx", str(write(tmp_path, text, "bad.kyx")))
        assert r.exit_code == 2, r.output
        assert r.output.count("\n") == 1 and "bad.kyx:1:1: error:" in r.output, r.output
        r = run("import", str(write(tmp_path, text, "bad.kyx")), "-o", str(tmp_path / "o"))
        assert r.exit_code == 2 and "bad.kyx:1:1: error:" in r.output, r.output
    # an entry that does not parse next to one that does: listed as ERROR, exit 1
    r = run("check-kyx", str(write(tmp_path, text[:0] + 'ArchiveEntry "a" Problem x >= End. End.\n'
                                   + ARCHIVE.split("ArchiveEntry \"False")[0], "mixed.kyx")))
    assert r.exit_code == 1 and "ERROR" in r.output, r.output
    # nothing in the supported shape: nothing was checked, so it fails
    r = run("check-kyx", str(write(tmp_path, 'ArchiveEntry "u"\nProgramVariables Real x; End.\n'
                                   'Problem x >= 0 -> <x := 1;> x >= 0 End.\nEnd.\n', "u.kyx")))
    assert r.exit_code == 1 and "0 proved" in r.output and "1 unsupported" in r.output


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_import_writes_specs_that_check(tmp_path):
    path = write(tmp_path, ARCHIVE + LOOP)
    out = tmp_path / "specs"
    r = run("import", str(path), "-o", str(out), "-j", "2")
    assert r.exit_code == 0, r.output
    files = sorted(p.name for p in out.glob("*.yaml"))
    assert "proved_rotation_keeps_the_circle.yaml" in files
    assert "loop_of_guarded_odes.yaml" in files
    assert "skipped" in r.output and "Unsupported: liveness: " in r.output
    assert "the problem is false" in r.output            # a guess entry that is refuted
    assert not list(out.glob(".*.tmp"))
    # the imported spec proves locally with skverify check
    r = run("check", str(out / "loop_of_guarded_odes.yaml"))
    assert r.exit_code == 0, r.output
    r = run("check", str(out / "proved_rotation_keeps_the_circle.yaml"))
    assert r.exit_code == 0, r.output


def test_backends_that_fork_their_own_child_work_in_the_workers(tmp_path):
    from stationkeep_cli.backends import available_backends
    if "cvc5" not in available_backends():
        pytest.skip("cvc5 is not installed")
    # an entry whose invariance needs a solver: dI's step -2x^2 - 2y^2 <= 0 (the rotation's
    # step is 0 = 0, true by its form, and its dW premise fails at a seed state)
    one = ('ArchiveEntry "Proved: decay stays in the disc"\n'
           "ProgramVariables Real x, y; End.\n"
           "Problem x^2 + y^2 <= 1 -> [{x' = -x, y' = -y}@invariant(x^2 + y^2 <= 1)] "
           "x^2 + y^2 <= 1 End.\nEnd.\n")
    r = run("check-kyx", str(write(tmp_path, one)), "--backend", "cvc5", "-j", "1")
    assert r.exit_code == 0 and "1 proved" in r.output and "cvc5" in r.output, r.output


def test_help_documents_the_exit_status():
    r = run("check-kyx", "--help")
    assert "Exit status" in r.output and "130" in r.output


def test_ctrl_c_prints_the_partial_table(monkeypatch, tmp_path):
    from stationkeep_cli.kyximport import check

    def interrupted(plans, jobs, **kw):
        raise runner.Interrupted({})

    monkeypatch.setattr(check, "run_plans", interrupted)
    r = run("check-kyx", str(write(tmp_path, ARCHIVE)), "-j", "1")
    assert r.exit_code == 130
    assert "interrupted" in r.output and "unsupported" in r.output


# -------------------------------------------------------------------------------- corpus

def _corpus() -> Path:
    env = os.environ.get("SKVERIFY_KYX_CORPUS")
    return Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "kyx" / "corpus"


def test_corpus_archive_lics_exp():
    path = _corpus() / "modern" / "lics-exp.kyx"
    if not path.exists():
        pytest.skip(f"KeYmaera X corpus not found at {path} (set SKVERIFY_KYX_CORPUS)")
    r = run("check-kyx", str(path), "-j", "2", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert data["summary"]["proved"] == len(data["entries"]) == 4


def test_import_of_an_invariant_that_is_not_a_differential_invariant(tmp_path):
    # x > 0 is invariant for x' = x*y (Darboux), but not a differential invariant: the spec
    # has no method key and skverify check finds the same proof (method auto)
    path = write(tmp_path, 'ArchiveEntry "Darboux positivity"\nProgramVariables Real x, y; End.\n'
                 "Problem x > 0 -> [{x' = x*y, y' = 1}] x > 0 End.\nEnd.\n")
    out = tmp_path / "specs"
    r = run("import", str(path), "-o", str(out), "-j", "1")
    assert r.exit_code == 0, r.output
    (spec,) = out.glob("*.yaml")
    assert "method:" not in spec.read_text()
    r = run("check", str(spec))
    assert r.exit_code == 0, r.output


def test_runner_sends_single_obligations_to_a_decider():
    """run_plans(decider=...): tasks.check tasks are decided by the decider in one batch, the
    other tasks still run in the workers; on_task sees every finished task."""
    from stationkeep_cli.backends.base import Result, Verdict
    from stationkeep_cli.obligation import Obligation, Provenance

    class FakeDecider:
        def __init__(self):
            self.batches = []

        def decide(self, obs):
            self.batches.append([o.id for o in obs])
            return [Result(o.id, "fake", Verdict.PROVED, None, "", 0.0) for o in obs]

    def ob(i):
        return Obligation(id=f"o{i}", formula=sympy.true, description="", kind="implication",
                          provenance=Provenance("kyx"))

    def plan(i):
        values = yield [runner.Task(runner.DECIDE_FN, (ob(i), "z3", 1.0), 1.0),
                        runner.Task("time:sleep", (0,), 5)]
        return [getattr(v, "verdict", v) for v in values]

    seen = []
    fake = FakeDecider()
    out = runner.run_plans({"a": plan(1), "b": plan(2)}, jobs=1, decider=fake,
                           on_task=lambda key, task, value, s, c: seen.append((key, task.fn)))
    assert out["a"][0] == [Verdict.PROVED, None] and out["b"][0] == [Verdict.PROVED, None]
    assert sorted(sum(fake.batches, [])) == ["o1", "o2"] and len(fake.batches) == 1
    assert sorted(seen) == sorted([("a", runner.DECIDE_FN), ("a", "time:sleep"),
                                   ("b", runner.DECIDE_FN), ("b", "time:sleep")])


def test_corpus_damped_oscillator_imported_then_checked(tmp_path):
    """issue 10: import of lics-damposc.kyx then skverify check on the spec it writes was
    '3/4, 1 refuted'; the specs now carry no method key and check proves them (auto)."""
    path = _corpus() / "modern" / "lics-damposc.kyx"
    if not path.exists():
        pytest.skip(f"KeYmaera X corpus not found at {path} (set SKVERIFY_KYX_CORPUS)")
    out = tmp_path / "specs"
    r = run("import", str(path), "-o", str(out), "-j", "2")
    assert r.exit_code == 0, r.output
    specs = sorted(out.glob("*.yaml"))
    assert len(specs) == 2
    for spec in specs:
        assert "method:" not in spec.read_text()
        r = run("check", str(spec), "--no-cache")
        assert r.exit_code == 0, r.output


def test_a_killed_task_leaves_no_process_behind(tmp_path, monkeypatch):
    """A task past its limit is killed with everything it started, even a process in a session
    of its own (as QEPCAD B's Singular helpers are; issue 11, item 7)."""
    monkeypatch.setattr(runner, "GRACE_S", 0.2)     # the kill is the point, not the 2 s grace
    pidfile = tmp_path / "pid"
    script = f"setsid sleep 97 & echo $! > {pidfile}; sleep 60"
    out = runner.run_plans({"a": _sleep_plan_cmd(script, 1.0)}, jobs=1)
    assert out["a"][0] == "timeout"
    pid = int(pidfile.read_text())
    for _ in range(50):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        with open(f"/proc/{pid}/stat") as fh:      # a zombie waiting for init counts as gone
            if fh.read().rsplit(")", 1)[1].split()[0] == "Z":
                break
        time.sleep(0.1)
    else:
        pytest.fail(f"process {pid} survived its task")


def _sleep_plan_cmd(script, limit):
    value = yield [runner.Task("subprocess:run", (["sh", "-c", script],), limit,
                               on_timeout=lambda lim: "timeout")]
    return value[0]


@pytest.mark.slow
def test_backend_auto_races_through_a_decider_in_the_workers(tmp_path, monkeypatch):
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "cache"))
    text = ('ArchiveEntry "issue"\nProgramVariables Real x; End.\n'
            "Problem x = 0 -> [{x' = 1}] x <= 1 End.\nEnd.\n"
            'ArchiveEntry "darboux"\nProgramVariables Real x, y; End.\n'
            "Problem x > 0 -> [{x' = x*y, y' = 1}] x > 0 End.\nEnd.\n")
    r = run("check-kyx", str(write(tmp_path, text)), "--backend", "auto", "-j", "2", "--json")
    assert r.exit_code == 1, r.output
    data = json.loads(r.stdout)
    v = {e["entry"]: e for e in data["entries"]}
    assert v["issue"]["verdict"] == "false" and v["issue"]["time"] == "2"
    assert v["darboux"]["verdict"] == "proved" and v["darboux"]["methods"] == {"flow": "dbx"}
    assert all(b in ("z3", "cvc5", "qepcad") for e in data["entries"]
               for b in e["backend"].split("+") if e["backend"] != "-")


def test_a_directory_or_missing_archive_is_one_line_exit_2(tmp_path):
    from click.testing import CliRunner

    from stationkeep_cli.cli import cli
    (tmp_path / "d.kyx").mkdir()
    for cmd in ("check-kyx", "import"):
        for target, why in ((tmp_path / "d.kyx", "is a directory"), (tmp_path / "no.kyx", "no such file")):
            r = CliRunner().invoke(cli, [cmd, str(target)])
            assert r.exit_code == 2, (cmd, r.output)
            assert r.stderr.strip() == f"{target}: error: {why}" + (
                ", expected a .kyx archive" if why == "is a directory" else "")


def test_counts_read_as_english(tmp_path):
    r = run("check-kyx", str(write(tmp_path, "ArchiveEntry \"one\"\nProgramVariables Real x; End.\n"
                                             "Problem x = 0 -> [{x' = 1}] x <= 1 End.\nEnd.\n")),
            "-j", "1")
    assert "(1 entry," in r.output and "1 entries" not in r.output


def test_import_skips_an_entry_whose_abstraction_over_approximates(tmp_path):
    """exp(k) kept only as z > 0: a spec of the abstraction is a different problem (states the
    entry never reaches), so `skverify check` on it could refute a true entry: import writes
    none and says why; the exact entry beside it is written."""
    path = write(tmp_path, r"""
ArchiveEntry "exp growth"
Definitions import kyx.math.exp; Real k; End.
ProgramVariables Real x; End.
Problem x = 1 -> [{x' = exp(k)*x}@invariant(x > 0)] x > 0 End.
End.

ArchiveEntry "plain growth"
ProgramVariables Real x; End.
Problem x = 1 -> [{x' = x}@invariant(x > 0)] x > 0 End.
End.
""")
    out = tmp_path / "specs"
    r = run("import", str(path), "-o", str(out), "--timeout", "5", "-j", "1")
    assert "exp growth: the polynomial abstraction" in r.output, r.output
    assert "over-approximates the entry" in r.output
    written = sorted(p.name for p in out.glob("*.yaml"))
    assert len(written) == 1 and "plain" in written[0], written
