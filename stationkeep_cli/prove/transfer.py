"""The abstraction transfer as plans (obligations/transfer.py builds the obligations):

* ``coherence_transfer``: each coherence conjunct follows from the links' relations, restricts
  the original states, or contradicts them (the abstraction claim's part);
* ``links_verdict``: the abstraction claim's verdict from its link equations and that
  classification (a contradicting conjunct: not proved);
* ``transferred_safety``: a safety claim's plan with its non-vacuity decided beside it; a
  proved claim with no initial state is vacuous (not proved); one with an exactly checked
  original initial state, and coherence sound, gets the note of what was proved instead of
  the "not checked" scope note;
* ``reach_nonvacuity``: the same emptiness check for the reachability claims' initial sets.
"""
from __future__ import annotations

from typing import Generator

import sympy

from ..backends.base import Verdict
from ..obligations.coherence import coherence_atoms
from ..obligations.transfer import (classify, coherence_obligations, conjunct_text, contradiction_obligation,
                                    derived_relations, nonvacuity_obligation, original_state,
                                    transfer_text)
from ..spec.formula import to_infix
from ..spec.model import HybridModel, SafetyProperty
from .claims import ClaimResult, ClaimVerdict
from .invariance import Attempt
from .plans import decide_one, parallel

__all__ = ["coherence_transfer", "links_verdict", "transferred_safety", "reach_nonvacuity"]


def coherence_transfer(model: HybridModel, relations) -> Generator:
    """Returns (Classification, attempts): which coherence conjuncts follow from the
    relations (proved ``abstraction/coherence/<n>``), and of the others which contradict them
    (``.../contradicts`` proved) or restrict the original states (refuted by a state)."""
    follows = coherence_obligations(model, relations)
    results = (yield follows) if follows else []
    todo = [n for n, r in enumerate(results, 1) if r.verdict is not Verdict.PROVED]
    contra = [contradiction_obligation(model, relations, n) for n in todo]
    cres = (yield contra) if contra else []
    klass = classify(coherence_atoms(model), results, dict(zip(todo, cres)))
    attempts = [Attempt(o, r, "consequence of the links", used=r.verdict is Verdict.PROVED)
                for o, r in zip(follows, results)]
    attempts += [Attempt(o, r, "contradiction with the links", used=r.verdict is Verdict.PROVED)
                 for o, r in zip(contra, cres)]
    return klass, attempts


def links_verdict(model: HybridModel, verdict: ClaimVerdict, why: str, klass) -> tuple:
    """The abstraction claim's (verdict, reason): the link equations' verdict, unless a
    coherence conjunct contradicts the links (not proved) or could not be classified
    (unknown)."""
    if verdict is not ClaimVerdict.PROVED:
        return verdict, why
    if klass.contradicts:
        bad = ", ".join(f"{conjunct_text(model, a)} (abstraction/coherence/{n}/contradicts)"
                        for n, a in klass.contradicts)
        rel = " & ".join(to_infix(r.formula) for r in derived_relations(model))
        return (ClaimVerdict.NOT_PROVED,
                f"coherence contradicts the abstraction links: {bad} is impossible where "
                f"{rel}, so no original state satisfies coherence")
    if klass.undecided:
        return (ClaimVerdict.UNKNOWN, "coherence conjuncts not classified: " + "; ".join(
            f"{conjunct_text(model, a)} ({why})" for _, a, why in klass.undecided))
    return verdict, why


def transferred_safety(model: HybridModel, prop: SafetyProperty, plan: Generator) -> Generator:
    """``plan`` (the safety claim's) with its non-vacuity and the coherence classification
    decided beside it; returns the ClaimResult, its verdict and scope note adjusted."""
    relations = derived_relations(model)
    cid = f"safety/{prop.name}"
    vac = nonvacuity_obligation(model, relations, cid, prop.init,
                                model.spec.line("safety", prop.name, "init"))
    claim, vres, (klass, _) = yield from parallel(
        [plan, decide_one(vac), coherence_transfer(model, relations)])
    if claim.verdict is not ClaimVerdict.PROVED:
        return claim
    if vres.verdict is Verdict.PROVED:
        claim.attempts.append(Attempt(vac, vres, "non-vacuity", used=True))
        claim.verdict = ClaimVerdict.NOT_PROVED
        claim.reason = (f"vacuous: no initial state satisfies coherence & {to_infix(prop.init)}"
                        + (" and the relations of the abstraction links" if relations else "")
                        + f" ({vac.id} proved)")
        return claim
    claim.attempts.append(Attempt(vac, vres, "non-vacuity", used=False))
    witness = (original_state(model, vac, vres.counterexample)
               if vres.verdict is Verdict.REFUTED and vres.counterexample else None)
    if witness is not None and klass.sound and model.abstractions():
        claim.notes = (transfer_text(model, klass, witness),)
        claim.rule = claim.rule or (claim.method + "; " +
                                    transfer_text(model, klass, witness, verbose=True))
    elif witness is None and claim.notes:
        claim.notes = claim.notes + ("no original initial state was exhibited: the claim "
                                     "may be vacuous for the original system",)
    return claim



def reach_nonvacuity_obligations(model: HybridModel) -> dict:
    """claim id -> the ``nonvacuous`` obligation of each reachability claim's initial set
    (each SP lemma's ``from``, Theorem 2's ``generic``); {} without a reachability block."""
    from ..obligations.reach import parse_reachability
    reach = parse_reachability(model)
    if reach is None:
        return {}
    relations = derived_relations(model)
    starts = {f"reachability/{n}": lemma.frm for n, lemma in reach.lemmas.items()}
    starts["reachability"] = reach.generic if reach.generic is not None else sympy.true
    return {cid: nonvacuity_obligation(model, relations, cid, start,
                                       model.spec.line("reachability"))
            for cid, start in starts.items()}


def reach_nonvacuity(model: HybridModel, claims: dict, known: dict | None = None) -> Generator:
    """The reachability claims' initial sets (each SP lemma's ``from``, Theorem 2's
    ``generic``) with coherence and the links' relations: a proved (or conditional) claim
    whose set is proved empty is vacuous (not proved).  Sets the decider cannot decide
    (angles) change nothing.  ``known``: obligation id -> (obligation, result) decided
    before (beside the build: spec_claims), used for that very obligation."""
    todo = [(claims[cid], ob) for cid, ob in reach_nonvacuity_obligations(model).items()
            if cid in claims and
            claims[cid].verdict in (ClaimVerdict.PROVED, ClaimVerdict.CONDITIONAL)]
    known = known or {}
    ask = [ob for _c, ob in todo if known.get(ob.id, (None,))[0] != ob]
    asked = dict(zip(map(id, ask), (yield ask))) if ask else {}
    results = [asked[id(ob)] if id(ob) in asked else known[ob.id][1] for _c, ob in todo]
    for (claim, ob), res in zip(todo, results):
        vacuous = res.verdict is Verdict.PROVED
        claim.attempts.append(Attempt(ob, res, "non-vacuity", used=vacuous))
        if vacuous:
            claim.verdict = ClaimVerdict.NOT_PROVED
            claim.reason = (f"vacuous: no state satisfies coherence, its initial set and the "
                            f"relations of the abstraction links ({ob.id} proved)")
