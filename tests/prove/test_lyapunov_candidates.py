"""prove/lyapunov_candidates.py: Lyapunov quadratics at equilibria other than the origin, other
choices of Q, levels between init and the unsafe states -- candidates only, proved or dropped
by invgen.py (true and false problems)."""
from __future__ import annotations

import pytest
import sympy

from cases import CTX, SYMBOLS
from stationkeep_cli.maths.lie import lie_derivative
from stationkeep_cli.prove.invariance import ODE
from stationkeep_cli.prove.invariant_candidates import Problem
from stationkeep_cli.prove.invgen import generation_plan
from stationkeep_cli.prove.lyapunov_candidates import (equilibria_guesses, lyapunov_quadratic,
                                                       rational_equilibria)
from stationkeep_cli.spec.formula import parse_formula

x, y = SYMBOLS["x"], SYMBOLS["y"]
# a saddle at the origin, a stable node at (1, 1)
LOGISTIC = {x: x * (1 - x), y: x - y}


def problem(field, init, post, domain="true", parameters=()) -> Problem:
    f = parse_formula
    return Problem((ODE(field, f(domain, CTX)),), f(init, CTX), f(post, CTX),
                   post_domain=f(domain, CTX), state=(x, y), parameters=parameters)


def test_rational_equilibria_are_exact():
    eqs = rational_equilibria(LOGISTIC, (x, y))
    assert sorted((e[x], e[y]) for e in eqs) == [(0, 0), (1, 1)]
    # x' = x^2 - 2: the equilibria are irrational, none is rational
    assert rational_equilibria({x: x ** 2 - 2, y: -y}, (x, y)) == []


def test_lyapunov_quadratic_at_a_stable_equilibrium_and_with_weights():
    at = {x: 1, y: 1}
    V = lyapunov_quadratic(LOGISTIC, (x, y), at=at, definite=True)
    W = lyapunov_quadratic(LOGISTIC, (x, y), at=at, weights=(10, 1), definite=True)
    for Q in (V, W):
        assert Q is not None and Q.subs(at) == 0
        # definite: positive at a point off the equilibrium; it decreases near it
        assert Q.subs({x: 2, y: 1}) > 0 and Q.subs({x: 1, y: 2}) > 0
        d = lie_derivative(Q, LOGISTIC).subs({x: 1 + sympy.Rational(1, 100), y: 1})
        assert d < 0
    assert V != W
    # the origin is a saddle: no definite quadratic there
    assert lyapunov_quadratic(LOGISTIC, (x, y), definite=True) is None


@pytest.mark.slow
def test_levels_between_init_and_the_unsafe_states():
    P = problem(LOGISTIC, "(x - 1)^2 + (y - 1)^2 <= 1/100", "(x - 1)^2 + (y - 1)^2 < 1")
    guesses = equilibria_guesses(P)
    texts = [g.found_by for g in guesses]
    assert any("x = 1, y = 1" in t for t in texts)
    assert any("level between init's max" in t for t in texts)
    assert any("level under the unsafe states" in t for t in texts)


@pytest.mark.slow
def test_a_level_set_at_a_stable_equilibrium_closes_the_problem(run_plan):
    P = problem(LOGISTIC, "(x - 1)^2 + (y - 1)^2 <= 1/100", "(x - 1)^2 + (y - 1)^2 < 1")
    out = run_plan(generation_plan(P, stages=("equilibria",)))
    assert out.closed, out.reason
    assert all(c.stage == "equilibria" for c in out.conjuncts)
    # with a parameter u in [1/2, 2] (x' = u*x*(1 - x)): built at a point of init, proved
    # for every u that init allows (u >= 1/2 cut in first)
    u = SYMBOLS["u"]
    Q = problem({x: u * x * (1 - x), y: x - y}, "(x - 1)^2 + (y - 1)^2 <= 1/100 & 1/2 <= u & "
                "u <= 2", "(x - 1)^2 + (y - 1)^2 < 1", parameters=(u,))
    out = run_plan(generation_plan(Q, stages=("atoms", "equilibria")))
    assert out.closed, out.reason


@pytest.mark.slow
def test_a_false_problem_is_not_closed(run_plan):
    # from near (1, 1) the runs stay near it, but init already reaches y > 11/10 - 1/20
    P = problem(LOGISTIC, "(x - 1)^2 + (y - 11/10)^2 <= 1/100", "y <= 11/10")
    out = run_plan(generation_plan(P, stages=("equilibria",)))
    assert not out.closed
    # parameters are fixed at a point of init to build a candidate, proved for all of them
    a = SYMBOLS["u"]
    Q = problem({x: a * x * (1 - x), y: x - y}, "(x - 1)^2 + (y - 11/10)^2 <= 1/100 & u = 1",
                "y <= 11/10", parameters=(a,))
    assert not run_plan(generation_plan(Q, stages=("equilibria",))).closed
