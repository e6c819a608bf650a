"""The model of a spec with transitions, discrete variables, symbolic constants and per-mode
invariants (issue 13); the faults of each new key at its line."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.errors import SpecError
from stationkeep_cli.resources import data_dir
from stationkeep_cli.spec.loader import load_spec, load_spec_text
from stationkeep_cli.spec.model import build_model

from spectext import mutate

SAMPLED = """\
name: sampled
constants:
  T: 1/2
  k: {parameter: 0 < k & k < 2}
variables:
  x: {}
  t: {}
  u: {discrete: true}
dynamics:
  x: u
  t: 1
modes:
  hold:
    domain: t <= T
    transitions:
      - to: hold
        guard: t = T
        reset: {t: 0, u: -k*x}
      - to: hold
        guard: x > 5
        reset: {x: '*'}
initial_mode: hold
safety:
  bounded:
    init: x = 1 & t = 0 & u = -k*x
    invariant: {hold: x^2 <= 1}
    post: x^2 <= 1
"""


def model_of(text, file="spec.yaml"):
    return build_model(load_spec_text(text, file))


def fault(text) -> SpecError:
    with pytest.raises(SpecError) as exc:
        model_of(text, "bad.yaml")
    return exc.value


def line_of(text, snippet) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), 1) if snippet in ln)


def test_specs_without_transitions_keep_their_meaning():
    m = build_model(load_spec())
    assert not m.has_transitions and m.transitions == () and m.initial_mode is None
    assert m.initial_modes == ("turn", "proportional") and m.parameters == () and m.discrete == ()
    prop = m.safety["station_keeping"]
    assert prop.mode_invariants is None
    assert prop.invariant_of("turn") == prop.invariant == prop.invariant_of("proportional")
    assert all(not c.symbolic for c in m.constants.values())


def test_bouncing_ball_model():
    m = build_model(load_spec(data_dir("models").joinpath("bouncing_ball.yaml")))
    g, c, H, h, v = (m.symbols[n] for n in "gcHhv")
    assert m.has_transitions and m.initial_mode == "fall"
    (jump,) = m.modes["fall"].transitions
    assert (jump.source, jump.target) == ("fall", "fall")
    assert jump.guard == sympy.And(sympy.Eq(h, 0), v <= 0)
    assert dict(jump.reset) == {v: -c * v} and jump.havocked == ()
    assert m.constants[g].symbolic and m.constants[g].value is None
    assert not m.constants[g].is_rational
    facts = sympy.And(g > 0, c >= 0, c <= 1, H >= 0)
    assert sympy.simplify_logic(sympy.Equivalent(m.constant_facts, facts)) == sympy.true
    assert m.modes["fall"].field == {h: v, v: -g}


def test_discrete_variables_parameters_and_nondeterministic_resets():
    m = model_of(SAMPLED)
    x, t, u, k, T = (m.symbols[n] for n in ("x", "t", "u", "k", "T"))
    assert m.discrete == (u,) and m.variable("u").discrete
    assert m.modes["hold"].field == {x: u, t: 1, u: 0}
    assert m.parameters == (k,) and m.constants[k].parameter
    assert m.constants[k].facts == sympy.And(sympy.Lt(0, k), k < 2)
    assert m.constants[T].value == sympy.Rational(1, 2)
    sample, escape = m.modes["hold"].transitions
    assert dict(sample.reset) == {t: 0, u: -k * x}
    assert escape.havocked == (x,) and escape.assignment() == {}
    fresh = sympy.Symbol("x_new", real=True)
    assert escape.assignment(fresh={x: fresh}) == {x: fresh}
    prop = m.safety["bounded"]
    assert prop.invariant_of("hold") == (x ** 2 <= 1)
    assert prop.mode_invariants == {"hold": x ** 2 <= 1}


def test_per_mode_invariants_and_a_missing_invariant():
    text = mutate(SAMPLED, "  hold:\n    domain: t <= T",
                  "  idle: {domain: t <= T}\n  hold:\n    domain: t <= T")
    text = mutate(text, "invariant: {hold: x^2 <= 1}", "invariant: {hold: x^2 <= 1, idle: x = 0}")
    m = model_of(text)
    x = m.symbols["x"]
    prop = m.safety["bounded"]
    assert prop.invariant_of("idle") == sympy.Eq(x, 0)
    assert prop.invariant == sympy.Or(x ** 2 <= 1, sympy.Eq(x, 0))
    assert not m.modes["idle"].transitions and m.has_transitions
    m = model_of(mutate(SAMPLED, "    invariant: {hold: x^2 <= 1}\n", ""))
    assert m.safety["bounded"].invariant is None
    assert m.safety["bounded"].invariant_of("hold") is None


@pytest.mark.parametrize("old, new, where, message", [
    ("- to: hold\n        guard: t = T", "- to: fly\n        guard: t = T", "- to: fly",
     "goes to 'fly', which is not a mode"),
    ("reset: {t: 0, u: -k*x}", "reset: {t: 0, w: 1}", "reset: {t: 0, w: 1}",
     "sets 'w', which is not a state variable"),
    ("reset: {t: 0, u: -k*x}", "reset: {t: 0, k: 1}", "reset: {t: 0, k: 1}",
     "sets 'k', which is a constant"),
    ("guard: t = T", "guard: t + T", "guard: t + T", "expected a formula"),
    ("guard: t = T", "gaurd: t = T", "gaurd: t = T", "unknown key 'gaurd'"),
    ("reset: {t: 0, u: -k*x}", "reset: {t: 0, u: t = 1}", "reset: {t: 0, u: t = 1}",
     "expected a term"),
    ("reset: {t: 0, u: -k*x}", "reset: [t]", "reset: [t]", "must be a mapping"),
    ("    transitions:\n      - to: hold\n        guard: t = T\n        reset: {t: 0, u: -k*x}\n"
     "      - to: hold\n        guard: x > 5\n        reset: {x: '*'}\n",
     "    transitions: {to: hold}\n", "transitions: {to: hold}", "must be a list"),
    ("initial_mode: hold", "initial_mode: fly", "initial_mode: fly", "initial_mode 'fly' is "
     "not a mode"),
    ("u: {discrete: true}", "u: {discrete: maybe}", "u: {discrete: maybe}",
     "must be true or false"),
    ("  t: 1\n", "  t: 1\n  u: 0\n", "  u: 0", "'u' is discrete"),
    ("k: {parameter: 0 < k & k < 2}", "k: {parameter: 0 < k, assume: k < 2}",
     "k: {parameter", "exactly one of 'assume' and 'parameter'"),
    ("k: {parameter: 0 < k & k < 2}", "k: {assume: 0 < x}", "k: {assume", "x"),
    ("k: {parameter: 0 < k & k < 2}", "k: {assume: k + 1}", "k: {assume", "expected a formula"),
    ("k: {parameter: 0 < k & k < 2}", "k: {asume: 0 < k}", "k: {asume", "unknown key 'asume'"),
    ("invariant: {hold: x^2 <= 1}", "invariant: {hold: x^2 <= 1, fly: true}",
     "invariant: {hold", "names 'fly', which is not a mode"),
    ("  x: u\n", "  x: u/k\n", "x: u/k", "symbolic constant"),
])
def test_faults_of_the_new_keys(old, new, where, message):
    text = mutate(SAMPLED, old, new)
    err = fault(text)
    assert message in str(err), str(err)
    assert err.file == "bad.yaml" and err.line == line_of(text, where), (str(err), where)


def test_a_mode_missing_from_per_mode_invariants():
    text = mutate(SAMPLED, "  hold:\n    domain: t <= T", "  idle: {}\n  hold:\n    domain: t <= T")
    err = fault(text)
    assert "no formula for mode 'idle'" in str(err) and err.line == line_of(text, "invariant:")


def test_a_reset_of_an_abstraction_linked_variable_is_refused():
    text = mutate(load_spec().text, "    domain: d > 0 & 2*g <= s\n",
                  "    domain: d > 0 & 2*g <= s\n    transitions:\n      - to: turn\n"
                  "        reset: {phi: 0}\n")
    err = fault(text)
    assert "abstraction" in str(err) and err.line == line_of(text, "reset: {phi: 0}")


def test_reachability_is_refused_beside_transitions():
    text = mutate(load_spec().text, "    domain: d > 0 & 2*g <= s\n",
                  "    domain: d > 0 & 2*g <= s\n    transitions:\n      - to: proportional\n")
    err = fault(text)
    assert "reachability is not supported" in str(err)
    assert err.line == line_of(text, "reachability:")
