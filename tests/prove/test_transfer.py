"""The abstraction transfer end to end (issue 15 section 2): the default spec's safety claim
carries over with d > 0 as a hypothesis; a coherence no original state satisfies, or an
initial set that is empty, is never reported proved."""
from __future__ import annotations

import pytest

from stationkeep_cli.prove.claims import ClaimVerdict
from stationkeep_cli.prove.spec_claims import model_plan
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

from cases import TRANSFER_CASES
from spectext import default_text, mutate


def claims_of(run_plan, text, only=("safety/",)):
    model = build_model(load_spec_text(text, "m.yaml"))
    return {c.id: c for c in run_plan(model_plan(model, only))}


def test_the_default_safety_claim_transfers(default_safety_claims):
    _model, claims = default_safety_claims
    c = claims["safety/station_keeping"]
    assert c.verdict is ClaimVerdict.PROVED and not c.assumptions
    (note,) = c.notes
    assert "holds for the original system" in note and "not checked" not in note
    assert "with d > 0 (hypothesis)" in note            # a restriction, never a consequence
    assert "d*e = 1, g^2 + h^2 = 1 follow from the links" in note
    assert "not vacuous" in note
    a = claims["abstraction"]
    assert a.verdict is ClaimVerdict.PROVED
    proved = {x.obligation.id for x in a.used}
    assert {"abstraction/coherence/2", "abstraction/coherence/3"} <= proved
    assert "abstraction/coherence/1" not in proved      # d > 0 does not follow


@pytest.mark.parametrize("case", TRANSFER_CASES, ids=[c.name for c in TRANSFER_CASES])
def test_a_coherence_without_original_states_is_not_proved(run_plan, case):
    claims = claims_of(run_plan, case.text)
    a = claims["abstraction"]
    assert a.verdict is ClaimVerdict.NOT_PROVED
    assert "g^2 + h^2 = 4" in a.reason and "contradicts" in a.reason
    c = claims[case.claim]
    assert c.verdict is not ClaimVerdict.PROVED
    assert "vacuous" in c.reason
    # the sound claim beside it is not proved either: it rests on the abstraction claim
    assert claims["safety/station_keeping"].verdict is not ClaimVerdict.PROVED


def test_an_empty_initial_set_is_vacuous(run_plan):
    text = mutate(default_text(), "    init: d^2 + 2*d*h <= 0\n", "    init: d < 0\n")
    c = claims_of(run_plan, text)["safety/station_keeping"]
    assert c.verdict is ClaimVerdict.NOT_PROVED and c.reason.startswith("vacuous")
    assert any(a.obligation.id == "safety/station_keeping/nonvacuous" and a.used
               for a in c.attempts)


def test_a_spec_without_links_is_checked_for_vacuity_only(run_plan):
    spec = ("name: line\nvariables: {x: {}}\ndynamics: {x: 1}\n"
            "modes: {only: {control: {}, domain: 'true'}}\n"
            "safety:\n  up: {init: x >= 0, invariant: x >= 0, post: x >= 0}\n"
            "  none: {init: x > 0 & x < 0, invariant: x >= 0, post: x >= 0}\n")
    claims = claims_of(run_plan, spec)
    assert claims["safety/up"].verdict is ClaimVerdict.PROVED and not claims["safety/up"].notes
    assert claims["safety/none"].verdict is ClaimVerdict.NOT_PROVED


def test_a_reachability_lemma_from_an_empty_set_is_vacuous(run_plan):
    from cases import BLOWUP
    text = mutate(BLOWUP, "from: x >= 1 & y < 2", "from: x >= 1 & x < 0 & y < 2")
    claims = claims_of(run_plan, text, ())
    c = claims["reachability/go"]
    assert c.verdict is ClaimVerdict.NOT_PROVED and c.reason.startswith("vacuous"), c.reason
    # the blow-up spec itself is not vacuous: it stays conditional (section 1)
    assert claims_of(run_plan, BLOWUP, ())["reachability/go"].verdict is ClaimVerdict.CONDITIONAL
