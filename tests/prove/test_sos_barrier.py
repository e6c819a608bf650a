"""prove/sos_barrier.py: SOS barrier certificates as candidates (cvxpy optional): the sparse
program, robust barriers over parameters (zero derivative, their facts as multipliers), the
size limit; a certificate is only ever a candidate (the exact proof is invgen's)."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.prove.invariance import ODE
from stationkeep_cli.prove.invariant_candidates import Problem
from stationkeep_cli.prove.sos_barrier import contained_sos_guesses, sos_guesses
from cases import CTX, SYMBOLS
from stationkeep_cli.spec.formula import parse_formula

x, y, a = SYMBOLS["x"], SYMBOLS["y"], SYMBOLS["u"]


def barrier_problem(field, init, post, domain, context="true", params=()) -> Problem:
    f = {k: sympy.sympify(v) for k, v in field.items()}
    C = parse_formula(context, CTX)
    Q = parse_formula(domain, CTX)
    gens = (x, y) + tuple(params)
    return Problem((ODE(f, Q, C, gens, (), "flow"),), sympy.And(C, parse_formula(init, CTX), Q),
                   parse_formula(post, CTX), C, Q, (x, y), {}, tuple(params))


BOX = "-2 <= x & x <= 2 & -2 <= y & y <= 2"


def holds(formula, point) -> bool:
    return bool(formula.subs(point))


def test_a_barrier_separates_init_from_the_unsafe_disc():
    pytest.importorskip("cvxpy")
    P = barrier_problem({x: y, y: -x - y}, "(x - 3/2)^2 + y^2 <= 1/16",
                        "(x + 1)^2 + (y + 1)^2 > 1/16", BOX)
    guesses = sos_guesses(P)
    assert guesses and all(g.stage == "sos" for g in guesses)
    B = guesses[0].formula
    assert holds(B, {x: sympy.Rational(3, 2), y: 0})                # init inside
    assert not holds(B, {x: -1, y: -1})                              # unsafe outside


def test_a_robust_barrier_over_an_interval_parameter():
    pytest.importorskip("cvxpy")
    P = barrier_problem({x: y, y: -x - a * y}, "(x - 3/2)^2 + y^2 <= 1/16",
                        "(x + 1)^2 + (y + 1)^2 > 1/16", BOX, "9/10 <= u & u <= 11/10", (a,))
    guesses = sos_guesses(P)
    assert guesses
    assert guesses[0].formula.free_symbols <= {x, y, a}


def test_no_certificate_when_the_unsafe_set_is_reached():
    """x' = 1 from near x = 0 reaches x >= 1 inside the box: no barrier exists (the program is
    infeasible; whatever a solver returned would still have to be proved)."""
    pytest.importorskip("cvxpy")
    P = barrier_problem({x: 1, y: 0}, "x^2 + y^2 <= 1/16", "x < 1", BOX)
    assert sos_guesses(P) == []


def test_the_contained_stage_ends_by_its_limit():
    """Cut off (a note) or stopped by its own deadline before a program: no guesses."""
    pytest.importorskip("cvxpy")
    P = barrier_problem({x: y, y: -x - y}, "(x - 3/2)^2 + y^2 <= 1/16",
                        "(x + 1)^2 + (y + 1)^2 > 1/16", BOX)
    guesses, note = contained_sos_guesses(P, 0.01)
    assert guesses == [] and (note == "" or note.startswith("stage sos")), note
    assert contained_sos_guesses(P, 30.0)[0]


def test_an_unsafe_box_from_a_negated_conjunction():
    """post !(box): one unsafe set with four atoms (the negation's DNF has one disjunct)."""
    pytest.importorskip("cvxpy")
    from stationkeep_cli.prove.sos_barrier import sos_sets
    P = barrier_problem({x: y, y: -x - y}, "(x - 3/2)^2 + y^2 <= 1/16",
                        "!(-3/2 <= x & x <= -1/2 & -3/2 <= y & y <= -1/2)", BOX)
    xs, init, domains, unsafe = sos_sets(P)
    assert len(unsafe) == 1 and len(unsafe[0][0]) == 4
    guesses = sos_guesses(P)
    assert guesses and not holds(guesses[0].formula, {x: -1, y: -1})


def test_outside_the_shape_no_program():
    from stationkeep_cli.prove.sos_barrier import sos_sets
    P = barrier_problem({x: y, y: -x}, "x^2 + y^2 <= 1/16", "x^2 + y^2 = 1/16", BOX)
    assert sos_sets(P) is None                  # the unsafe set (an atom !=) is no closed set


def test_affine_parameters_in_a_box_become_its_vertices():
    from stationkeep_cli.prove.sos_barrier import vertex_problem
    P = barrier_problem({x: y, y: -x - a * y}, "(x - 3/2)^2 + y^2 <= 1/16",
                        "(x + 1)^2 + (y + 1)^2 > 1/16", BOX, "9/10 <= u & u <= 11/10", (a,))
    V = vertex_problem(P)
    assert V is not None and V.parameters == () and len(V.odes) == 2
    assert {o.field[y] for o in V.odes} == {-x - sympy.Rational(9, 10) * y,
                                            -x - sympy.Rational(11, 10) * y}
    assert not (V.init.free_symbols & {a})
    unbounded = barrier_problem({x: y, y: -x - a * y}, "x^2 + y^2 <= 1/16", "x < 1", BOX,
                                "u >= 0", (a,))
    assert vertex_problem(unbounded) is None
    squared = barrier_problem({x: y, y: -x - a ** 2 * y}, "x^2 + y^2 <= 1/16", "x < 1", BOX,
                              "0 <= u & u <= 1", (a,))
    assert vertex_problem(squared) is None             # not affine in the parameter


def test_a_robust_barrier_is_proved_for_the_box_and_not_for_a_wider_one(run_plan):
    """x' = u*x: decays for u in [-2, -1] (from x near 1/2 it never reaches x >= 1), grows for
    u = 1 in [-2, 1]: the generator closes the first, never the second."""
    pytest.importorskip("cvxpy")
    from stationkeep_cli.prove.invgen import generation_plan
    safe = barrier_problem({x: a * x, y: -y}, "(x - 1/2)^2 + y^2 <= 1/16", "x < 1", BOX,
                           "-2 <= u & u <= -1", (a,))
    out = run_plan(generation_plan(safe, stages=("sos",)))
    assert out.closed, out.reason
    wide = barrier_problem({x: a * x, y: -y}, "(x - 1/2)^2 + y^2 <= 1/16", "x < 1", BOX,
                           "-2 <= u & u <= 1", (a,))
    assert not run_plan(generation_plan(wide, stages=("sos",))).closed
