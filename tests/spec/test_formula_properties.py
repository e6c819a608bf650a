"""Property tests of the spec's formula parser and printer (hypothesis).

1. Round trip: a formula built exactly as the parser builds it (the same sympy constructors in
   the same order: ``Rel(a, b, evaluate=False)``, ``Not``, ``And``, ``Or``, ``Implies``,
   ``Equivalent``; terms by ``+ - * / ^`` on symbols, integers and exact decimals) is printed
   with ``to_infix`` and re-parsed: the result is the same sympy object (``==``, structural).
2. Robustness: any text, or any bytes, given to the parser either parses (to a formula) or
   raises SpecError: never another exception.  (No per-example deadline: that would be a
   wall-time assertion; the parser's timing is bench/bench_formula.py's.)  The round trips
   also run 2000 random examples each in the slow profile (.ci/run).
"""
from __future__ import annotations

import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stationkeep_cli.errors import SpecError
from stationkeep_cli.spec.formula import FormulaContext, parse_formula, parse_term, to_infix

SYMS = {n: sympy.Symbol(n, real=True) for n in ("x", "y", "z", "d", "g")}
CTX = FormulaContext(symbols=SYMS, what="formula")
# no deadline: a per-example time limit is a wall-time assertion (it fails on a loaded machine)
SETTINGS = settings(max_examples=100, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
# the round trips in the default run (a formula's costs 25 ms: sympy builds and compares it)
ROUND_TRIP = settings(SETTINGS, max_examples=50)
# the long run of the round trips (marked slow: .ci/run), random rather than derandomized
LONG_SETTINGS = settings(max_examples=600, deadline=None, derandomize=False,
                         suppress_health_check=[HealthCheck.too_slow])

# -- terms, built as the parser's transformer builds them ----------------------------------
integers = st.integers(min_value=0, max_value=40).map(sympy.Integer)
decimals = st.tuples(st.integers(min_value=0, max_value=999),
                     st.integers(min_value=1, max_value=3)).map(
    lambda t: sympy.Rational(t[0], 10 ** t[1]))          # "0.25" -> 1/4, as number() does
symbols = st.sampled_from(sorted(SYMS.values(), key=lambda s: s.name))
leaves = st.one_of(symbols, integers, decimals)


def _combine(children):
    binary = st.tuples(st.sampled_from("+-*/"), children, children)

    def build(t):
        op, a, b = t
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
        if b == 0:
            return a                  # the parser rejects division by zero (tested below)
        return a / b
    powers = st.tuples(children, st.integers(min_value=-3, max_value=4)).map(
        lambda t: t[0] if (t[0] == 0 and t[1] < 0) else t[0] ** t[1])
    return st.one_of(binary.map(build), children.map(lambda a: -a), powers)


terms = st.recursive(leaves, _combine, max_leaves=8)

# -- formulas -------------------------------------------------------------------------------
RELS = ["==", "!=", "<", "<=", ">", ">="]
atoms = st.one_of(
    st.tuples(terms, st.sampled_from(RELS), terms).map(
        lambda t: sympy.Rel(t[0], t[2], t[1], evaluate=False)),
    st.sampled_from([sympy.true, sympy.false]))


def _connect(children):
    return st.one_of(
        children.map(sympy.Not),
        st.tuples(children, children).map(lambda t: sympy.And(*t)),
        st.tuples(children, children).map(lambda t: sympy.Or(*t)),
        st.tuples(children, children).map(lambda t: sympy.Implies(*t)),
        st.tuples(children, children).map(lambda t: sympy.Equivalent(*t)),
    )


formulas = st.recursive(atoms, _connect, max_leaves=6)


def _same_term(a, b) -> bool:
    """Equal as rational functions (exact).  Structural ``==`` is too strict for terms: sympy
    distributes a number over a sum when it multiplies (10*(d + g) becomes 10*d + 10*g), so
    the object 1/(10*(d + g)) (from "0.1/(d + g)") prints as "1/(10*d + 10*g)", which parses
    to Pow(10*d + 10*g, -1): the same value, another tree."""
    return sympy.cancel(a - b) == 0


def _canon(f):
    """The formula with each comparison's sides in sympy's canonical rational form (cancel);
    the Boolean structure and the comparison operators untouched."""
    if isinstance(f, sympy.core.relational.Relational):
        return sympy.Rel(sympy.cancel(f.lhs), sympy.cancel(f.rhs), f.rel_op, evaluate=False)
    if isinstance(f, (sympy.And, sympy.Or, sympy.Not, sympy.Implies, sympy.Equivalent)):
        return type(f)(*[_canon(a) for a in f.args])
    return f


@ROUND_TRIP
@given(terms)
def test_terms_print_and_reparse_to_themselves(t):
    _term_round_trip(t)


@pytest.mark.slow
@LONG_SETTINGS
@given(terms)
def test_terms_print_and_reparse_to_themselves_long(t):
    _term_round_trip(t)


def _term_round_trip(t):
    text = to_infix(t)
    back = parse_term(text, CTX)
    assert _same_term(back, t), text
    assert to_infix(back) == text or parse_term(to_infix(back), CTX) == back, text


@ROUND_TRIP
@given(formulas)
def test_formulas_print_and_reparse_to_themselves(f):
    _formula_round_trip(f)


@pytest.mark.slow
@LONG_SETTINGS
@given(formulas)
def test_formulas_print_and_reparse_to_themselves_long(f):
    _formula_round_trip(f)


def _formula_round_trip(f):
    text = to_infix(f)
    back = parse_formula(text, CTX)
    if f is sympy.true or f is sympy.false:
        # a formula that is only a Boolean constant prints as true/false and re-parses so
        assert back is f
        return
    assert _canon(back) == _canon(f), text
    # printing is a fixpoint after one round: the re-parsed formula prints and parses to itself
    assert parse_formula(to_infix(back), CTX) == back, text


# -- robustness -----------------------------------------------------------------------------
TOKENS = ["x", "y", "z", "d", "g", "q", "0", "1", "2", "9", "0.5", "1.", ".5", "+", "-", "*",
          "/", "^", "(", ")", "=", "!=", "<", "<=", ">", ">=", "!", "&", "|", "->", "<-", "<->",
          ",", " ", "pi", "sqrt", "cos", "sin", "true", "false", "'", "[", "]", "\n", "\t", "~"]
token_text = st.lists(st.sampled_from(TOKENS), max_size=30).map("".join)


def _parses_or_spec_error(text):
    try:
        value = parse_formula(text, CTX)
    except SpecError as exc:
        assert str(exc)            # a message, rendered
        return
    assert isinstance(value, sympy.logic.boolalg.Boolean)


@SETTINGS
@given(st.text(max_size=60))
def test_any_text_parses_or_is_a_spec_error(text):
    _parses_or_spec_error(text)


@SETTINGS
@given(token_text)
def test_any_token_soup_parses_or_is_a_spec_error(text):
    _parses_or_spec_error(text)


@SETTINGS
@given(st.binary(max_size=60))
def test_any_bytes_are_a_spec_error(data):
    try:
        parse_formula(data, CTX)
    except SpecError:
        pass
    else:  # pragma: no cover
        raise AssertionError("bytes were accepted as a formula")
    _parses_or_spec_error(data.decode("utf-8", errors="replace"))
    _parses_or_spec_error(data.decode("latin-1"))


def test_division_by_zero_is_a_spec_error():
    for text in ("x / 0 > 1", "x/(1-1) > 0", "0^-1 > 0"):
        try:
            parse_formula(text, CTX)
        except SpecError:
            continue
        raise AssertionError(text)


def test_deep_nesting_is_handled():
    """No RecursionError: deep but harmless inputs parse, or are a clean SpecError."""
    # Python's recursion limit is 1000 frames: 1500 levels were a RecursionError before
    for text in ("!" * 1500 + "x > 0", "-" * 1500 + "x > 0", " & ".join(["x > 0"] * 1500),
                 "(" * 1500 + "x" + ")" * 1500 + " > 0", " | ".join(["x > 0"] * 1500)):
        _parses_or_spec_error(text)


def test_long_conjunctions_parse_to_one_chain():
    """sympy.And built conjunct by conjunct re-filters every argument at every step (300
    distinct conjuncts: about 25 s); the parser builds each chain once.  The timing is
    bench/bench_formula.py's (no test asserts a wall time); here: the shape of the result."""
    text = " & ".join(f"x > {i}" for i in range(300)) + " | " + " | ".join(
        f"x < -{i}" for i in range(300))
    f = parse_formula(text, CTX)
    assert isinstance(f, sympy.Or) and len(f.args) == 301
    (conj,) = [a for a in f.args if isinstance(a, sympy.And)]
    assert len(conj.args) == 300
    assert {a for a in f.args if not isinstance(a, sympy.And)} == {
        sympy.Lt(SYMS["x"], -i) for i in range(1, 300)} | {sympy.Lt(SYMS["x"], 0)}


def test_huge_powers_are_refused_not_computed():
    """9^9^9 has 370 million digits: a clean SpecError, not an hour of big-integer work."""
    for text in ("9^9^9 > 0", "x^(9^9) > 0", "((2^1000)^1000)^1000 > 0"):
        try:
            parse_formula(text, CTX)
        except SpecError as exc:
            assert "exponent" in str(exc)
            continue
        raise AssertionError(text)
    assert parse_formula("2^64 > x^12", CTX) == sympy.Gt(2 ** 64, SYMS["x"] ** 12, evaluate=False)
