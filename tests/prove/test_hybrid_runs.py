"""prove/hybrid_runs.py and the safety claims of specs with transitions (issue 13): true claims
proved, false ones refuted by a jumping run certified exactly, a run that is wrong not
certified."""
from __future__ import annotations

import dataclasses

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.backends.z3backend import Z3Backend
from stationkeep_cli.obligation import Obligation, Provenance
from stationkeep_cli.prove.claims import ClaimVerdict
from stationkeep_cli.prove.hybrid_runs import HybridMode, jumping_run
from stationkeep_cli.prove.spec_claims import model_plan
from stationkeep_cli.resources import data_dir
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

from cases import HYBRID_CASES
from spectext import run, write

Z3 = Z3Backend()


@pytest.fixture(autouse=True)
def patient_searches(monkeypatch):
    """The run searches have wall-clock budgets (evidence only); a loaded machine must not turn
    a false claim into 'not proved' here: the budgets are wide, the work bounded by counts."""
    from stationkeep_cli.prove import spec_claims
    monkeypatch.setattr(spec_claims, "RUN_SEARCH_SECONDS", 120.0)
    monkeypatch.setattr(spec_claims, "JUMP_SEARCH_SECONDS", 120.0)
    monkeypatch.setattr(spec_claims, "REFUTATION_SECONDS", 60.0)


def _modes(model):
    C = model.coherence
    return {m.name: HybridMode(m.name, m.field, sympy.And(m.domain, C), m.transitions)
            for m in model.modes.values()}


def _search(model, prop):
    gens = tuple(model.state) + tuple(model.constants)
    start = sympy.And(model.constant_facts, model.coherence, prop.init)
    return jumping_run(_modes(model), gens, start, model.initial_modes, prop.post)


def _valid(formula) -> Verdict:
    ob = Obligation("test/run", formula, "a run condition", Provenance("test"), "refutation")
    return Z3.check(ob, 20).verdict


@pytest.mark.parametrize("case", HYBRID_CASES, ids=lambda c: c.name)
def test_hybrid_claims(run_plan, case):
    model = build_model(load_spec_text(case.text, f"{case.name}.yaml"))
    claim = {c.id: c for c in run_plan(model_plan(model))}[case.claim]
    assert claim.verdict.value == case.verdict, (claim.verdict, claim.reason)
    if case.verdict == "false":
        # a real initial state of the claim: init and the constants' assumptions hold there
        prop = model.safety[case.claim.split("/")[1]]
        values = {model.symbols[k]: v for k, v in claim.counterexample.items()}
        assert sympy.And(model.constant_facts, prop.init).xreplace(values) is sympy.true


@pytest.mark.slow
def test_the_ball_that_gains_energy_is_refuted_by_a_run_that_jumps(run_plan):
    case = next(c for c in HYBRID_CASES if c.name == "bouncing-ball-gains")
    model = build_model(load_spec_text(case.text, "ball.yaml"))
    claim = run_plan(model_plan(model))[0]
    assert claim.verdict is ClaimVerdict.FALSE and "jumping run" in claim.method
    assert "jumps fall -> fall at t = " in claim.reason and "certified exactly" in claim.reason
    used = {a.obligation.id for a in claim.used}
    assert {"safety/below_start/refute/jumps", "safety/below_start/refute/run"} <= used


def test_the_runs_conditions_are_exact_and_a_wrong_run_is_not_certified():
    case = next(c for c in HYBRID_CASES if c.name == "bouncing-ball-gains")
    model = build_model(load_spec_text(case.text, "ball.yaml"))
    prop = model.safety["below_start"]
    found = _search(model, prop)
    assert found is not None
    jr, solved = found
    assert jr.jump_count >= 1 and jr.segments[0].root is not None  # an algebraic jump time
    assert all(_valid(f) is Verdict.PROVED for _, f in jr.conditions(solved, prop.post))
    # the same run, stopped at once after the bounce: h = 0 <= H there, the post holds
    last = jr.segments[-1]
    jr.segments[-1] = dataclasses.replace(last, duration=sympy.Integer(0), approx=0.0)
    verdicts = {n: _valid(f) for n, f in jr.conditions(solved, prop.post)}
    assert verdicts["run"] is not Verdict.PROVED


@pytest.mark.slow
def test_no_run_of_the_true_ball_is_certified():
    case = next(c for c in HYBRID_CASES if c.name == "bouncing-ball")
    model = build_model(load_spec_text(case.text, "ball.yaml"))
    prop = model.safety["below_start"]
    found = _search(model, prop)
    if found is not None:       # a float artefact at the apex at most: never certified
        jr, solved = found
        assert any(_valid(f) is not Verdict.PROVED for _, f in jr.conditions(solved, prop.post))


COUNTER = """\
name: counter
variables:
  x: {}
  n: {discrete: true}
dynamics:
  x: 1
modes:
  tick:
    domain: x <= 1
    transitions:
      - {to: tick, guard: x = 1, reset: {x: 0, n: n + 1}}
initial_mode: tick
safety:
  few:
    init: x = 0 & n = 0
    invariant: 0 <= x & x <= 1 & n <= 2
    post: n <= 2
"""


def test_a_run_with_several_jumps_at_rational_times(run_plan):
    model = build_model(load_spec_text(COUNTER, "counter.yaml"))
    claim = run_plan(model_plan(model))[0]
    assert claim.verdict is ClaimVerdict.FALSE, claim.reason
    assert "a run with 3 jump(s)" in claim.reason and "at t = 3" in claim.reason


TWO_WAYS = """\
name: two_ways
variables:
  x: {}
  y: {discrete: true}
dynamics:
  x: 1
modes:
  a:
    domain: x <= 1
    transitions:
      - {to: b, guard: x >= 1/2, reset: {y: 1}}
      - {to: b, guard: x = 1, reset: {y: 5}}
  b:
    domain: "false"
initial_mode: a
safety:
  p:
    init: x = 0 & y = 0
    invariant: y <= 1
    post: y <= 3
"""


def test_the_search_tries_later_jumps_and_a_loop_that_ends_after_a_jump(run_plan):
    # the earliest jump (y := 1) leads nowhere; the later one (y := 5 at x = 1) violates the
    # post at once, and b's domain (false) lets no flow follow: the loop ends there
    model = build_model(load_spec_text(TWO_WAYS, "two.yaml"))
    claim = run_plan(model_plan(model))[0]
    assert claim.verdict is ClaimVerdict.FALSE, claim.reason
    assert "jumps a -> b at t = 1;" in claim.reason and "0 after the last jump" in claim.reason
    # with y := 3 instead the claim is true (and proved: y <= 3 after either jump)
    text = TWO_WAYS.replace("reset: {y: 5}", "reset: {y: 3}").replace(
        "invariant: y <= 1", "invariant: y <= 3")
    model = build_model(load_spec_text(text, "two.yaml"))
    assert run_plan(model_plan(model))[0].verdict is ClaimVerdict.PROVED


@pytest.mark.slow
def test_check_proves_the_models_and_refutes_the_gain(tmp_path):
    # models/bouncing_ball.yaml: the README's example shows its whole report (tests/test_readme.py)
    for name in ("sampled_controller.yaml",):
        res = run("check", "--no-cache", "--backend", "z3", "-j", "1",
                  str(data_dir("models").joinpath(name)))
        assert res.exit_code == 0, res.output
        assert "1/1 claim proved" in res.output and "jump " in res.output
    case = next(c for c in HYBRID_CASES if c.name == "bouncing-ball-gains")
    res = run("check", "--no-cache", "--backend", "z3", "-j", "1",
              str(write(tmp_path, case.text, "ball.yaml")))
    assert res.exit_code == 1 and "FALSE" in res.output, res.output
