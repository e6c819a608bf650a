"""prove/invgen.py and prove/invariant_candidates.py: invariants generated and proved (issue 14).

True problems must be closed by a proved invariant, false ones never (the cases are in
tests/cases.py: GENERATION_CASES); a wrong rounded certificate must be discarded."""
from __future__ import annotations

import pytest
import sympy

from cases import CTX, GENERATION_CASES, SYMBOLS
from stationkeep_cli.maths.lie import lie_derivative
from stationkeep_cli.prove.invariance import ODE
from stationkeep_cli.prove.invariant_candidates import (Guess, Problem, init_bound_levels,
                                                        level_guesses, rounded_polynomial)
from stationkeep_cli.prove.lyapunov_candidates import lyapunov_quadratic
from stationkeep_cli.prove.invgen import STAGES, generation_plan, spec_problem
from stationkeep_cli.spec.formula import parse_formula

x, y = SYMBOLS["x"], SYMBOLS["y"]
ROTATION = {x: -y, y: x}


def problem(field, init, post, domain="true") -> Problem:
    f = parse_formula
    return Problem((ODE(field, f(domain, CTX)),), f(init, CTX), f(post, CTX),
                   post_domain=f(domain, CTX), state=tuple(field))


EXACT_STAGES = tuple(s for s in STAGES if s != "sos")    # the sos stage has its own test
# over ~3 s each (the LZZ passes of the candidates that are not invariant)
SLOW = {"stable-linear-lyapunov", "rotation-leaves-strip", "damped-irrational", "blowup",
        "rotation-first-integral",
        "rotation-boundary", "double-well-passes",
        # false products: every stage runs to its end (the equilibria stage too), 6-7 s each
        "product-and-false", "product-or-false"}


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.slow) if c.name in SLOW
                                  else c for c in GENERATION_CASES],
                         ids=[c.name for c in GENERATION_CASES])
def test_generation_case(run_plan, case):
    field, domain, init, post = case.parsed()
    P = Problem((ODE(field, domain),), init, post, post_domain=domain, state=tuple(field))
    out = run_plan(generation_plan(P, degree=2, stages=EXACT_STAGES))
    if not case.valid:
        assert not out.closed, f"closed the false {case.name} with {out.invariant}"
        return
    assert out.closed == case.found, (case.name, out.reason, out.invariant)
    if out.closed:
        assert out.conjuncts and all(c.proofs for c in out.conjuncts)
        if case.expect:
            assert parse_formula(case.expect, CTX) in out.parts, out.parts
        if case.stage:      # the later stages (sos among them) never run: the same with all
            assert out.parts == (parse_formula(case.expect, CTX),), out.parts
            assert [c.stage for c in out.conjuncts] == [case.stage]


def test_a_wrong_rounded_certificate_is_discarded(run_plan):
    # a numeric "barrier" x^2 + 0.5*y^2 <= 0.3 for the rotation: init (1/2, 0) is inside, but
    # the ellipse is not invariant (the circle through (1/2, 0) leaves it): never accepted
    B = rounded_polynomial({(2, 0): 1.0, (0, 2): 0.5000001, (0, 0): -0.3}, (x, y))
    assert B == x ** 2 + y ** 2 / 2 - sympy.Rational(3, 10)
    wrong = Guess(sympy.Le(B, 0), "a rounded numeric certificate (test)", "sos")
    P = problem(ROTATION, "x = 1/2 & y = 0", "x^2 + y^2/2 <= 3/10")
    out = run_plan(generation_plan(P, given=(wrong,), stages=()))
    assert not out.closed and wrong.formula not in out.parts
    # the right one, rounded from noisy floats, is proved exactly and closes the problem
    C = rounded_polynomial({(2, 0): 0.99999999, (0, 2): 1.00000002, (0, 0): -0.2500001}, (x, y))
    right = Guess(sympy.Le(C, 0), "a rounded numeric certificate (test)", "sos")
    out = run_plan(generation_plan(problem(ROTATION, "x = 1/2 & y = 0", "x <= 1/2"),
                                   given=(right,), stages=()))
    assert out.closed and out.parts == (right.formula,)


def test_lyapunov_quadratic_is_exact():
    field = {x: -x + y, y: -x - 2 * y}
    V = lyapunov_quadratic(field, (x, y))
    assert V is not None
    A = sympy.Matrix([[-1, 1], [-1, -2]])
    P = sympy.hessian(V, (x, y)) / 2
    assert A.T * P + P * A == -sympy.eye(2)
    # the Lie derivative is -(x^2 + y^2): V decreases
    assert sympy.expand(lie_derivative(V, field) + x ** 2 + y ** 2) == 0
    assert lyapunov_quadratic({x: -x + 1, y: -y}, (x, y)) is None      # origin not an equilibrium
    assert lyapunov_quadratic({x: y, y: -x}, (x, y)) is None           # a centre: no solution


def test_levels_through_init():
    P = problem(ROTATION, "x = 1 & y = 2", "true")
    forms = {g.formula for g in level_guesses(P, x ** 2 + y ** 2, "W", "integrals")}
    assert sympy.Le(x ** 2 + y ** 2, 5, evaluate=False) in forms
    assert sympy.Eq(x ** 2 + y ** 2, 5, evaluate=False) in forms
    init = parse_formula("x^2 + y^2 - 4 <= 0 & y > 0", CTX)
    assert 4 in init_bound_levels(x ** 2 + y ** 2, init)
    # a box: the level suggested by queries bounds W on it (the deciders check it later)
    B = problem(ROTATION, "0 <= x & x <= 1 & 0 <= y & y <= 2", "true")
    ups = [g.formula for g in level_guesses(B, x ** 2 + y ** 2, "W", "integrals")
           if isinstance(g.formula, sympy.LessThan)]
    assert ups and all(u.rhs >= 5 for u in ups)


@pytest.mark.slow
def test_station_keeping_level_set_found(run_plan):
    """The default spec with init d = 1/2 & h = -1/2, post d <= 2 and no invariant: closed by a
    level set of V = d^2 + 2*d*h found by the tool (neither init nor post is inductive)."""
    from stationkeep_cli.commands.support import load_model
    from stationkeep_cli.spec.model import SafetyProperty
    model = load_model(None)
    d, h = model.symbols["d"], model.symbols["h"]
    prop = SafetyProperty("near", sympy.And(sympy.Eq(d, sympy.Rational(1, 2)),
                                            sympy.Eq(h, -sympy.Rational(1, 2))), None, d <= 2)
    out = run_plan(generation_plan(spec_problem(model, prop)))
    assert out.closed, out.reason
    V = d ** 2 + 2 * d * h
    assert sympy.Le(V, -sympy.Rational(1, 4), evaluate=False) in out.parts
    assert any("first integral" in c.found_by for c in out.conjuncts)


def test_sos_barrier_candidate_is_proved_exactly(run_plan):
    """Stage sos alone (cvxpy optional): the rounded certificate of a damped oscillator is
    kept only through the exact proof; without cvxpy the stage is skipped with a note."""
    from stationkeep_cli.prove.sos_barrier import sos_available
    P = problem({x: y, y: -x - y}, "x^2 + y^2 <= 1/4", "x <= 2")
    out = run_plan(generation_plan(P, stages=("sos",)))
    if not sos_available():
        assert not out.closed and any("cvxpy" in n for n in out.notes)
        return
    assert out.closed, out.reason
    assert all(c.stage == "sos" for c in out.conjuncts)


NEAR = """  near:
    init: d = 1/2 & h = -1/2
    post: POST"""
DEFAULT_SAFETY = """  station_keeping:
    init: d^2 + 2*d*h <= 0
    invariant: d^2 + 2*d*h <= 0
    post: d^2 + 2*d*h <= 0"""


@pytest.mark.slow
@pytest.mark.parametrize("post, proved", [("d <= 2", True), ("d <= 1/2", False)])
def test_check_generates_the_missing_invariant(tmp_path, post, proved):
    """skverify check on a safety claim without invariant: the generator runs; the true claim
    is proved with the generated level set, the false one (d grows from 1/2 where g < 0) is
    false, found before the generator runs."""
    from spectext import default_text, mutate, run, write
    text = mutate(default_text(), DEFAULT_SAFETY, NEAR.replace("POST", post))
    r = run("check", str(write(tmp_path, text)), "--only", "safety/near")
    line = next(ln for ln in r.output.splitlines() if "safety/near " in ln)
    if proved:
        assert line.startswith("PROVED") and "generated loop invariant d^2 + 2*d*h <= -1/4" \
            in line, r.output
    else:     # refuted before any invariant is searched for: d grows at once where g < 0
        assert line.startswith("FALSE"), r.output
        assert "generated" not in line


def test_darboux_guesses_take_the_other_polynomials_of_a_cofactor_space():
    # x' = x, y' = y: x and y are listed (cofactor 1); x*y (cofactor 2) is only a basis
    # polynomial of its space (a product), x^2 a power (its signs are x's or trivial)
    from stationkeep_cli.prove.invariant_candidates import (darboux_guesses, darboux_results,
                                                            space_guesses)
    P = problem({x: x, y: y}, "x = 1 & y = 1", "x*y >= 0")
    results = darboux_results(P, 2, 10.0)
    guesses = darboux_guesses(results) + space_guesses(results)
    polys = {sympy.expand(g.formula.lhs) for g in guesses}
    assert {x, y, x * y} <= polys
    assert x ** 2 not in polys and y ** 2 not in polys
    assert any("basis polynomial" in g.found_by for g in guesses if g.formula.lhs == x * y)


def test_factor_guesses_are_the_factors_of_the_fields_and_of_the_atoms_derivatives():
    # x' = (x - 1)*(y + 2), y' = -y; post x <= 3: its Lie derivative is x''s right-hand side
    from stationkeep_cli.prove.invariant_candidates import factor_guesses
    P = problem({x: (x - 1) * (y + 2), y: -y}, "x = 0 & y = 1", "x <= 3")
    polys = {sympy.expand(g.formula.lhs) for g in factor_guesses(P)}
    assert {x - 1, y + 2, y} <= polys
    assert x - 3 not in polys and y - 1 not in polys    # atoms already (stage atoms)
    rels = {type(g.formula) for g in factor_guesses(P) if g.formula.lhs == x - 1}
    assert rels == {sympy.GreaterThan, sympy.LessThan, sympy.StrictGreaterThan,
                    sympy.StrictLessThan}


def test_darboux_results_keep_their_limit_and_the_lower_degrees(monkeypatch):
    # a search that never ends at degree 3 (as one Groebner basis can run far past the soft
    # limit) is killed at its hard limit; degree 1 (x - 1, cofactor y) is searched instead
    import time
    from stationkeep_cli.maths import darboux
    from stationkeep_cli.prove.invariant_candidates import darboux_results
    real = darboux.darboux_polynomials

    def stuck_above_one(fld, variables, degree, **kw):
        if degree > 1:
            time.sleep(3600)
        return real(fld, variables, degree, **kw)

    monkeypatch.setattr(darboux, "darboux_polynomials", stuck_above_one)
    P = problem({x: (x - 1) * y, y: -y + x ** 2}, "x = 0 & y = 0", "x < 1")
    (o, r), = darboux_results(P, 3, 1.5)
    assert r.degree == 1
    assert x - 1 in {sympy.expand(p.polynomial) for p in r.polynomials}


def test_the_darboux_searches_of_all_modes_end_by_the_generators_deadline(monkeypatch):
    """With a deadline each mode's search gets at most an equal share of the time left (the
    children are killed at their limits): k modes no longer run k x the limit past it.
    Without one each mode keeps the whole limit.  (A fake clock: every search runs to its
    limit and finds nothing.)"""
    from types import SimpleNamespace
    from stationkeep_cli.prove import invariant_candidates as ic
    x, y = sympy.symbols("x y", real=True)
    P = Problem(tuple(ODE({x: c * y, y: -c * x}, sympy.true) for c in (1, 2, 3, 4)),
                x > 0, x < 5, state=(x, y))
    clock = SimpleNamespace(now=100.0)
    monkeypatch.setattr(ic, "time", SimpleNamespace(monotonic=lambda: clock.now))
    asked = []

    def search(fld, gens, degree, constants, limit):
        asked.append(limit)
        clock.now += max(limit, 0.0)

    monkeypatch.setattr(ic, "_contained_darboux", search)
    ic.darboux_results(P, 2, 20.0, deadline=104.0)
    assert len(asked) == 8 and clock.now <= 104.0 + 1e-9, (asked, clock.now)
    asked.clear()
    ic.darboux_results(P, 2, 20.0)
    assert asked[::2] == [20.0 * ic.FULL_DEGREE_SHARE] * 4
