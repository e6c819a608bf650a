"""The safety ArchiveEntry: the loop of the modes' guarded ODEs, the loop invariant, and per
mode the tactic of the rule that proved the invariant there (prove/invariance.py)."""
from __future__ import annotations

from typing import Mapping

import sympy

from ..maths.lie import atoms_nnf
from ..obligations.coherence import coherence_atoms, darboux_cofactor
from ..spec.model import HybridModel, SafetyProperty
from .common import conjunct_text, formula_text

__all__ = ["safety_layout", "safety_entry_name", "mode_tactic", "step_tactic", "RULE_TACTICS",
           "coherence_split"]


def safety_entry_name(model: HybridModel, prop: SafetyProperty) -> str:
    """The name of a safety property's ArchiveEntry (the self-check finds it by this name)."""
    return f"{model.name}: safety {prop.name}"


def coherence_split(model: HybridModel) -> tuple[list, dict]:
    """(the coherence equations whose derivative vanishes in every mode: they go into the loop
    invariant, proved by dI after a dC; mode -> its domain with the other coherence atoms
    added, as the paper did for d*e = 1)."""
    atoms = coherence_atoms(model)
    gens = list(model.state)
    in_invariant, in_domain = [], []
    for a in atoms:
        if a.rel_op == "==" and all(darboux_cofactor(a.lhs, m.field, gens) == 0
                                    for m in model.modes.values()):
            in_invariant.append(a)
        else:
            in_domain.append(a)
    domains = {}
    for m in model.modes.values():
        extra = [a for a in in_domain if a not in _normal_set(m.domain)]
        domains[m.name] = sympy.And(m.domain, *extra) if extra else m.domain
    return in_invariant, domains


def safety_layout(model: HybridModel, prop: SafetyProperty, names: Mapping,
                  proofs: Mapping | None = None) -> dict:
    """The pieces of the safety ArchiveEntry (also used by the self-check); ``proofs``: mode ->
    the InvarianceOutcome that proved the invariant there (prove/invariance.py)."""
    proofs = proofs or {}
    in_invariant, domains = coherence_split(model)
    modes = []
    for m in model.modes.values():
        domain = domains[m.name]
        ode = ", ".join(f"{names[x]}' = {formula_text(rhs, names)}" for x, rhs in m.field.items())
        modes.append({"name": m.name, "ode": ode, "domain": formula_text(domain, names),
                      "domain_formula": domain})
    loop_inv = sympy.And(prop.invariant, *in_invariant)
    cut = sympy.And(*in_invariant) if in_invariant else None
    branches = [mode_tactic(proofs.get(m.name), cut, names) for m in model.modes.values()]
    # a ++ (b ++ c): choiceb splits off the first mode, andR gives its goal and the rest
    step = branches[-1]
    for branch in reversed(branches[:-1]):
        step = f"choiceb(1); andR(1); <( {branch}, {step} )"
    antecedent = sympy.And(model.constant_facts, model.coherence, prop.init)
    # no 'true & true & ...' when a spec has no constants or no coherence
    parts = [f for f in (model.constant_facts, model.coherence, prop.init) if f is not sympy.true]
    return {"modes": modes, "loop_invariant": formula_text(loop_inv, names), "step_tactic": step,
            "antecedent": " & ".join(conjunct_text(f, names) for f in parts) or "true",
            "post": formula_text(prop.post, names),
            "antecedent_formula": antecedent, "post_formula": prop.post}


RULE_TACTICS = {"dW": "dW(1); QE", "dI": "dI(1)", "barrier": "barrier(1)", "lzz": "ODE(1)"}


def step_tactic(step, names) -> str:
    """The KeYmaera X tactic of one proof step (TACTICS.md: dI, dbx with its cofactor, barrier,
    ODE for what LZZ decided, dW then QE)."""
    if step.rule == "dbx":
        return f'dbx("{formula_text(step.cofactor, names)}", 1)'
    return RULE_TACTICS[step.rule]


def mode_tactic(outcome, cut, names) -> str:
    """The tactic of one mode's ODE goal ``[f & Q] J`` (J the loop invariant, with the cut
    coherence equations ``cut`` conjoined when there are any): the proof that succeeded
    locally, as a chain of differential cuts closed by dW; ``ODE(1)`` where none did."""
    if outcome is None or not outcome.proved:
        body = "ODE(1)"
    elif len(outcome.steps) == 1 and outcome.steps[0].rule == "dI":
        body = "dI(1)"
    else:
        body = "dW(1); QE"
        for step in reversed(outcome.steps):
            body = f'dC("{formula_text(step.formula, names)}", 1); <( {body}, {step_tactic(step, names)} )'
    if cut is None:
        return body
    return f'dC("{formula_text(cut, names)}", 1); <( {body}, dI(1) )'


def _normal_set(f):
    g = atoms_nnf(f)
    return set(g.args) if isinstance(g, sympy.And) else {g}
