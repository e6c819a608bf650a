"""The abstraction transfer's pieces: derived relations (checked by exact substitution), the
coherence conjuncts' obligations, original initial states (exactly checked), the verdicts."""
from __future__ import annotations

import sympy

from stationkeep_cli.backends.base import Result, Verdict
from stationkeep_cli.obligations.transfer import (classify, coherence_obligations,
                                                  derived_relations, nonvacuity_obligation,
                                                  original_state, relations_formula)
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

from spectext import default_text, mutate

SQRT = """name: root
variables: {x: {}, t: {range: "[0, 2*pi)"}, r: {abstracts: sqrt(x)}, c: {abstracts: cos(t)}}
dynamics: {x: 1, t: 1, r: 0, c: 0}
modes: {only: {control: {}, domain: "true"}}
"""


def model_of(text, name="m.yaml"):
    return build_model(load_spec_text(text, name))


def texts(relations):
    return sorted(str(r.formula) for r in relations)


def test_the_default_links_give_the_circle_and_the_reciprocal():
    m = model_of(default_text())
    assert texts(derived_relations(m)) == sorted(
        ["Eq(g**2 + h**2, 1)", "Eq(d*e, 1)", "Ne(d, 0)"])


def test_sqrt_and_a_lone_cosine():
    m = model_of(SQRT)
    assert texts(derived_relations(m)) == sorted(["Eq(r**2, x)", "r >= 0", "c**2 - 1 <= 0"])


def test_coherence_obligations_one_per_conjunct():
    m = model_of(default_text())
    obs = coherence_obligations(m, derived_relations(m))
    assert [o.id for o in obs] == [f"abstraction/coherence/{n}" for n in (1, 2, 3)]
    assert all(o.formula.args[0] == relations_formula(derived_relations(m)) for o in obs)


def test_an_original_state_is_completed_and_checked_exactly():
    m = model_of(default_text())
    prop = m.safety["station_keeping"]
    ob = nonvacuity_obligation(m, derived_relations(m), "safety/station_keeping", prop.init)
    one = sympy.Integer(1)
    state = original_state(m, ob, {"d": one, "g": 0 * one, "h": -one, "e": one})
    assert state["phi"] == 3 * sympy.pi / 2               # atan2(-1, 0) + 2*pi, in [0, 2*pi)
    half = sympy.Rational(1, 2)
    state = original_state(m, ob, {"d": half, "g": sympy.Rational(3, 5),
                                   "h": sympy.Rational(-4, 5), "e": 2 * one})
    assert sympy.simplify(sympy.cos(state["phi"]) - sympy.Rational(3, 5)) == 0
    # a state off the links (e = 2 where d = 1) or outside init is no witness
    assert original_state(m, ob, {"d": one, "g": 0 * one, "h": -one, "e": 2 * one}) is None
    assert original_state(m, ob, {"d": one, "g": one, "h": 0 * one, "e": one}) is None


def _r(verdict):
    return Result("x", "test", verdict)


def test_classify_sorts_the_conjuncts():
    atoms = ["a1", "a2", "a3", "a4"]
    follows = [_r(Verdict.PROVED), _r(Verdict.REFUTED), _r(Verdict.REFUTED), _r(Verdict.UNKNOWN)]
    contra = {2: _r(Verdict.REFUTED), 3: _r(Verdict.PROVED), 4: _r(Verdict.UNKNOWN)}
    k = classify(atoms, follows, contra)
    assert k.follows == ((1, "a1"),) and k.restricts == ((2, "a2"),)
    assert k.contradicts == ((3, "a3"),) and [u[:2] for u in k.undecided] == [(4, "a4")]
    assert not k.sound
    assert classify(atoms[:2], follows[:2], {2: _r(Verdict.REFUTED)}).sound


def test_no_links_no_relations():
    m = model_of(mutate(SQRT, "r: {abstracts: sqrt(x)}, c: {abstracts: cos(t)}",
                        "r: {}, c: {}"))
    assert derived_relations(m) == []
