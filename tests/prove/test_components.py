"""prove/components.py: a generation problem split into independent parts (products of
subsystems); the generation cases of products are in tests/cases.py (GENERATION_CASES)."""
from __future__ import annotations

import sympy

from cases import CTX, SYMBOLS
from stationkeep_cli.prove.components import independent_parts
from stationkeep_cli.prove.invariance import ODE
from stationkeep_cli.prove.invariant_candidates import Problem
from stationkeep_cli.spec.formula import parse_formula, parse_term

x, y, z, u = (SYMBOLS[n] for n in "xyzu")


def problem(field, init, post, domain="true") -> Problem:
    f = parse_formula
    fld = {SYMBOLS[k]: parse_term(v, CTX) for k, v in field.items()}
    return Problem((ODE(fld, f(domain, CTX)),), f(init, CTX), f(post, CTX),
                   post_domain=f(domain, CTX), state=tuple(fld))


PRODUCT = {"x": "-y", "y": "x", "z": "-z + u", "u": "-u"}


def test_a_product_splits_into_its_parts():
    P = problem(PRODUCT, "x = 1 & y = 0 & z = 1 & u = 0", "x <= 1 & z <= 1", "z > -5 & x < 3")
    how, parts = independent_parts(P)
    assert how == "and"
    by_vars = {frozenset(p.variables): p for p in parts}
    assert set(by_vars) == {frozenset({x, y}), frozenset({z, u})}
    xy, zu = by_vars[frozenset({x, y})].problem, by_vars[frozenset({z, u})].problem
    assert set(xy.odes[0].field) == {x, y} and set(zu.odes[0].field) == {z, u}
    assert xy.init == parse_formula("x = 1 & y = 0", CTX)
    assert zu.post == parse_formula("z <= 1", CTX)
    assert xy.odes[0].domain == parse_formula("x < 3", CTX)
    assert zu.post_domain == parse_formula("z > -5", CTX)


def test_coupled_variables_are_one_part():
    # u occurs in x's field: one component (the field couples them)
    assert independent_parts(problem({"x": "u", "u": "-x"}, "x = 1 & u = 0", "x <= 1")) is None
    # init, domain or a part of post that mixes two subsystems joins them
    assert independent_parts(problem({"x": "-x", "z": "-z"}, "x + z = 1", "x <= 1")) is None
    assert independent_parts(problem({"x": "-x", "z": "-z"}, "x = 1 & z = 1",
                                     "x <= 1", "x + z < 5")) is None
    assert independent_parts(problem({"x": "-x", "z": "-z"}, "x = 1 & z = 1",
                                     "x + z <= 2")) is None


def test_a_disjunctive_post_needs_one_part():
    how, parts = independent_parts(problem({"x": "-x", "z": "z"}, "x = 1 & z = 1",
                                           "x <= 1 | z <= 2"))
    assert how == "or" and all(p.has_post for p in parts)
    assert {p.problem.post for p in parts} == {parse_formula("x <= 1", CTX),
                                               parse_formula("z <= 2", CTX)}
    # a component with no part of post needs nothing
    how, parts = independent_parts(problem({"x": "-x", "z": "z"}, "x = 1 & z = 1", "x <= 1"))
    assert sorted(p.has_post for p in parts) == [False, True]
    assert next(p for p in parts if not p.has_post).problem.post is sympy.true
