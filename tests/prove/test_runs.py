"""prove/runs.py: counterexample runs of ODE claims, certified exactly (issue 10, section 4)."""
from __future__ import annotations

import time

import pytest
import sympy

from stationkeep_cli.prove.runs import TIME, closed_form, sample_states, simplest_between, violating_run

x, y, v, g = sympy.symbols("x y v g", real=True)


def _deadline(s=30.0):
    return time.monotonic() + s


def _solves(sol, field, gens):
    """x(0) = x0 and x'(t) = f(x(t)), exactly."""
    for z in gens:
        assert sympy.simplify(sol[z].subs(TIME, 0) - z) == 0
        assert sympy.simplify(sympy.diff(sol[z], TIME) - sympy.sympify(field.get(z, 0), strict=True).xreplace(sol)) == 0


# ----------------------------------------------------------------------------- closed forms

def test_closed_form_of_nilpotent_systems_is_polynomial():
    t = TIME
    f = {x: sympy.Integer(1), y: x}
    sol = closed_form(f, (x, y))
    assert sympy.expand(sol[y] - (y + x * t + t ** 2 / 2)) == 0
    _solves(sol, f, (x, y))
    f = {x: v, v: -g}                                   # g has no ODE: a constant
    sol = closed_form(f, (x, v, g))
    assert sympy.expand(sol[x] - (x + v * t - g * t ** 2 / 2)) == 0 and sol[g] == g
    _solves(sol, f, (x, v, g))


def test_closed_form_of_a_linear_system_is_exact():
    f = {x: -y, y: x}
    sol = closed_form(f, (x, y))
    _solves(sol, f, (x, y))
    assert sol[x].has(sympy.cos) and not sol[x].has(sympy.I)


def test_closed_forms_with_real_exponentials_are_exact():
    for f in ({x: -x}, {x: y, y: x}, {x: y, y: -2 * x - 3 * y}, {x: 2 * x + 1}):
        sol = closed_form(f, (x, y))
        _solves(sol, f, (x, y))
        assert sol[x].has(sympy.exp) and not sol[x].has(sympy.I)


def test_a_polynomial_closed_form_only_when_one_exists():
    assert closed_form({x: -x}, (x,), polynomial=True) is None
    assert closed_form({x: -y, y: x}, (x, y), polynomial=True) is None
    f = {x: x - y, y: x - y}            # a cycle, but nilpotent: (A t)^2 = 0
    sol = closed_form(f, (x, y), polynomial=True)
    _solves(sol, f, (x, y))
    assert sympy.expand(sol[x] - (x + (x - y) * TIME)) == 0


def test_no_closed_form_for_nonlinear_non_nilpotent_fields():
    assert closed_form({x: x ** 2}, (x,)) is None
    assert closed_form({x: x * y, y: sympy.Integer(1)}, (x, y)) is None


# ----------------------------------------------------------------------------- helpers

def test_simplest_rational_between():
    assert simplest_between(1, None) == 2
    assert simplest_between(0, 1) == sympy.Rational(1, 2)
    assert simplest_between(sympy.Rational(3, 10), sympy.Rational(4, 10)) == sympy.Rational(1, 3)
    assert simplest_between(sympy.Rational(7, 5), sympy.Rational(3, 2)) == sympy.Rational(10, 7)


def test_sampled_states_satisfy_the_start_exactly():
    start = sympy.And(sympy.Eq(x + 2 * y, 1), x > 0)
    pts = sample_states(start, (x, y), seed=3)
    assert pts and all(p[x] + 2 * p[y] == 1 and p[x] > 0 for p in pts)
    assert all(val.is_Rational for p in pts for val in p.values())
    assert sample_states(sympy.And(x > 0, x < 0), (x,)) == []


# ----------------------------------------------------------------------------- runs

def test_the_issue_example_is_violated_at_t_2_from_x_0():
    r = violating_run({x: sympy.Integer(1)}, (x,), sympy.Eq(x, 0), sympy.true, x <= 1,
                      deadline=_deadline())
    assert r is not None and r.certified
    assert r.state == {"x": 0} and r.time == 2 and r.time > 1
    assert r.trajectory is None


def test_a_run_that_must_leave_the_domain_does_not_count():
    assert violating_run({x: sympy.Integer(1)}, (x,), sympy.Eq(x, 0), x <= 1, x <= 1,
                         deadline=_deadline()) is None
    # leaving through the domain's boundary: x' = 1 & x < 1 never reaches x >= 1
    assert violating_run({x: sympy.Integer(1)}, (x,), sympy.Eq(x, 0), x < 1, x < 1,
                         deadline=_deadline()) is None


@pytest.mark.parametrize("field,start,domain,post", [
    ({x: sympy.Integer(1)}, x >= 0, sympy.true, x >= 0),
    ({x: v, v: -g}, sympy.And(sympy.Eq(v, 0), g > 0, x <= 5), sympy.true, x <= 5),
    # from a state on the boundary of post (3/5, 4/5 on the unit circle: a whole circle as start
    # costs the sampler ~1 s of factoring for its few rational points)
    ({x: -y, y: x},
     sympy.And(sympy.Eq(x, sympy.Rational(3, 5)), sympy.Eq(y, sympy.Rational(4, 5))),
     sympy.true, x ** 2 + y ** 2 <= 1),
    ({x: x ** 2 - x}, sympy.And(x >= 0, x <= sympy.Rational(1, 2)), sympy.true, x <= 1),
])
def test_true_claims_give_none(field, start, domain, post):
    gens = tuple(sorted(set(field) | set().union(*[e.free_symbols for e in field.values()])
                        | start.free_symbols, key=str))
    assert violating_run(field, gens, start, domain, post, seed=1, deadline=_deadline()) is None


def test_polynomial_run_with_constants_and_an_irrational_crossing():
    # x' = v, v' = -g from x = 0, v = 1, g > 0: x(t) = t - g t^2/2 goes negative after 2/g
    r = violating_run({x: v, v: -g}, (x, v, g), sympy.And(sympy.Eq(x, 0), sympy.Eq(v, 1), g > 0),
                      sympy.true, x >= 0, deadline=_deadline())
    assert r is not None and r.certified
    gv = r.state["g"]
    t = r.time
    assert gv > 0 and t - gv * t ** 2 / 2 < 0
    # the domain x^2 < 2 is left at the irrational time sqrt(2) before post x < 3/2 fails
    assert violating_run({x: sympy.Integer(1)}, (x,), sympy.Eq(x, 0), x ** 2 < 2,
                         x < sympy.Rational(3, 2), deadline=_deadline()) is None
    r = violating_run({x: sympy.Integer(1)}, (x,), sympy.Eq(x, 0), x ** 2 < 2,
                      x < sympy.Rational(13, 10), deadline=_deadline())
    assert r.certified and sympy.Rational(13, 10) <= r.time and r.time ** 2 < 2


def test_linear_run_certified_by_interval_arithmetic():
    # rotation from (1, 0): x(t) = cos t < 0 for t in (pi/2, 3 pi/2)
    r = violating_run({x: -y, y: x}, (x, y), sympy.And(sympy.Eq(x, 1), sympy.Eq(y, 0)),
                      sympy.true, x > 0, deadline=_deadline())
    assert r is not None and r.certified and r.method == "linear"
    assert sympy.cos(r.time) < 0
    # x' = -x from x = 1 stays positive (exp(-t))
    assert violating_run({x: -x}, (x,), sympy.Eq(x, 1), sympy.true, x > 0,
                         deadline=_deadline()) is None


def test_a_short_violation_before_the_run_leaves_its_domain_is_certified():
    # x' = 30 - x from 20 (a heater): x(t) = 30 - 10 exp(-t) is above 21 from t ~ 0.112 and
    # leaves the domain x <= 22 at t ~ 0.223, so only that window violates x <= 21 in it
    f, start, post = {x: 30 - x}, sympy.Eq(x, 20), x <= 21
    r = violating_run(f, (x,), start, x <= 22, post, seed=0, deadline=_deadline())
    assert r is not None and r.certified and r.method == "linear"
    tau = sympy.Rational(r.time)
    value = 30 - 10 * sympy.exp(-tau)
    assert value > 21 and value <= 22            # at tau: outside post, inside the domain
    # shorter still (until 21.1, t ~ 0.117): the simulation sees it, the exact solution
    # certifies it at a rational time just after the simulated one
    r = violating_run(f, (x,), start, x <= sympy.Rational(211, 10), post, seed=0,
                      deadline=_deadline())
    assert r is not None and r.certified and r.method == "linear"
    value = 30 - 10 * sympy.exp(-sympy.Rational(r.time))
    assert 21 < value <= sympy.Rational(211, 10)
    # the true claim (the domain keeps x <= 22) has no violating run at all
    assert violating_run(f, (x,), start, x <= 22, x <= 22, seed=0, deadline=_deadline()) is None


def test_a_nonlinear_case_gives_only_an_uncertified_simulation_witness():
    # x' = x^2 from x = 1: x(t) = 1/(1 - t) reaches 2 at t = 1/2 -- no polynomial solution
    r = violating_run({x: x ** 2}, (x,), sympy.Eq(x, 1), sympy.true, x <= 2, seed=0,
                      deadline=_deadline())
    assert r is not None and not r.certified and r.method == "simulation"
    assert "violated in simulation" in r.reason
    assert abs(r.time - 0.5) < 0.05
    assert r.trajectory and r.trajectory[0][0] == 0.0 and r.trajectory[-1][1]["x"] > 2 - 0.01
    assert violating_run({x: x ** 2}, (x,), sympy.Eq(x, 1), sympy.true, x <= 2,
                         simulate=False, deadline=_deadline()) is None


def test_a_deadline_that_has_passed_gives_up():
    # cooperative: a passed deadline stops before any simulation (no witness, no verdict)
    assert violating_run({x: x ** 2}, (x,), sympy.Eq(x, 1), sympy.true, x <= 2,
                         deadline=time.monotonic() - 1) is None


def test_interval_search_reads_an_implication_in_the_domain_in_place():
    """A domain `c = 0 -> x > 0` was rebuilt as `c != 0 | x > 0`, whose new atom `c != 0` had no
    interval (KeyError, found by the fuzzer)."""
    x, c = sympy.symbols("x c")
    r = violating_run({x: x, c: sympy.Integer(0)}, (x, c), sympy.And(sympy.Eq(x, 1), sympy.Eq(c, 1)),
                      sympy.Implies(sympy.Eq(c, 0), x > 0), x <= 2, simulate=False)
    assert r is not None and r.time > sympy.log(2)


def test_a_kept_closed_form_is_the_same_and_not_shared():
    f = {x: v, v: -g}
    first = closed_form(f, (x, v, g))
    first[x] = sympy.Integer(0)                      # the caller's copy only
    again = closed_form(f, (x, v, g))
    assert sympy.expand(again[x] - (x + v * TIME - g * TIME ** 2 / 2)) == 0
    assert closed_form(f, (x, v, g), polynomial=True)[x] == again[x]
