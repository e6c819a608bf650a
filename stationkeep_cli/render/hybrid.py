"""The safety ArchiveEntry of an automaton (transitions, or an invariant per mode): the dL
encoding with a mode variable q (mode number i: q = i, in spec order from 1),

  { { {?q = 1; {f_1 & Q_1}} ++ ... }  { {?q = i & guard; x := e; y := *; q := j;} ++ ... ++ {?true;} } }*

(obligations/safety.program_text prints the same program with mode names), its loop invariant
``facts & (q = 1 | ... | q = n) & (q = 1 -> J_1) & ... `` (J_m the mode's invariant with the cut
coherence equations) and the tactic: ``loop``; Init and Post by QE; Step: ``composeb`` and
``MR`` to the states after the flow (each mode's invariant and domain), then per mode the test,
``MR`` to J_m & Q_m, ``dC(J_m)`` (Use: dW; QE) and the ODE rule that proved J_m there
(render/safety.mode_tactic), and per transition its test,
its assignments (``assignb``; ``randomb; allR`` for ``*``) and QE (the jump obligation).
"""
from __future__ import annotations

from typing import Mapping

import sympy

from ..spec.model import HybridModel, SafetyProperty
from .common import conjunct_text, formula_text, mode_variable
from .safety import coherence_split, mode_tactic, safety_layout

__all__ = ["hybrid_layout", "mode_numbers", "flowing", "hybrid_steps", "entry_layout", "is_automaton"]


def is_automaton(model: HybridModel, prop: SafetyProperty) -> bool:
    """Is the claim's program the automaton with a mode variable (transitions, or an invariant
    per mode), as obligations/safety.is_hybrid decides for its obligations?"""
    return model.has_transitions or prop.mode_invariants is not None


def flowing(model: HybridModel, mode) -> dict:
    """The ODE a mode's flow writes: the field without the discrete variables (their
    derivative is 0), all of it when every variable is discrete (dL needs one equation)."""
    field = {x: e for x, e in mode.field.items() if x not in model.discrete}
    return field or dict(mode.field)


def mode_numbers(model: HybridModel) -> dict:
    """mode name -> its value of q (1, 2, ... in spec order)."""
    return {name: i + 1 for i, name in enumerate(model.modes)}


def hybrid_steps(model: HybridModel, prop: SafetyProperty) -> tuple:
    """The discrete steps of the program: the transitions (or the any-to-any switches of
    per-mode invariants), as obligations/safety builds their obligations."""
    from ..obligations.safety import switches
    return switches(model, prop)


def _chain(branches: list, split: str = "choiceb(1); andR(1)") -> str:
    """a ++ (b ++ c): choiceb splits off the first branch, andR gives its goal and the rest."""
    step = branches[-1]
    for branch in reversed(branches[:-1]):
        step = f"{split}; <( {branch}, {step} )"
    return step


def _assignments(t, names, q: str, number: int) -> tuple[str, list]:
    """The jump's program text after its test, and the tactic steps that unfold it."""
    prog, steps = [], []
    for x, e in t.reset.items():
        if e is None:
            prog.append(f"{names[x]} := *;")
            steps.append("randomb(1); allR(1)")
        else:
            prog.append(f"{names[x]} := {formula_text(e, names)};")
            steps.append("assignb(1)")
    prog.append(f"{q} := {number};")
    steps.append("assignb(1)")
    tactic = "; ".join(f"composeb(1); {s}" for s in steps[:-1]) + ("; " if steps[:-1] else "")
    return " ".join(prog), tactic + steps[-1]


def hybrid_layout(model: HybridModel, prop: SafetyProperty, names: Mapping,
                  proofs: Mapping | None = None) -> dict:
    """The pieces of the automaton's safety ArchiveEntry (also read by the self-check)."""
    proofs = proofs or {}
    q = mode_variable(names)
    qs = sympy.Symbol(q, real=True)
    number = mode_numbers(model)
    in_invariant, domains = coherence_split(model)
    cut = sympy.And(*in_invariant) if in_invariant else None
    modes, flows, after = [], [], []
    for m in model.modes.values():
        domain = domains[m.name]
        ode = ", ".join(f"{names[x]}' = {formula_text(rhs, names)}"
                        for x, rhs in flowing(model, m).items())
        inv = sympy.And(prop.invariant_of(m.name), *in_invariant)
        modes.append({"name": m.name, "number": number[m.name], "ode": ode,
                      "domain": formula_text(domain, names), "domain_formula": domain})
        tac = mode_tactic(proofs.get(m.name), cut, names)
        # [f & Q](J & Q): cut J into the domain (Use: dW; QE), Show: [f & Q] J by its rule
        flows.append(f'composeb(1); testb(1); implyR(1); '
                     f'MR("{formula_text(sympy.And(inv, domain), names)}", 1); <( '
                     f'dC("{formula_text(inv, names)}", 1); <( dW(1); QE, {tac} ), QE )')
        after.append((number[m.name], sympy.And(inv, domain)))
    jumps, jump_tactics = [], []
    for t in hybrid_steps(model, prop):
        test = sympy.And(sympy.Eq(qs, number[t.source]), t.guard)
        body, steps = _assignments(t, names, q, number[t.target])
        jumps.append({"source": t.source, "target": t.target, "transition": t,
                      "test": conjunct_text(test, {**names, qs: q}), "body": body})
        jump_tactics.append(f"composeb(1); testb(1); implyR(1); {steps}; QE")
    jump_tactics.append("testb(1); implyR(1); QE")
    some = sympy.Or(*[sympy.Eq(qs, number[n]) for n in model.modes])
    loop_inv = sympy.And(some, *[sympy.Implies(sympy.Eq(qs, i), f) for i, f in
                                 ((number[n], sympy.And(prop.invariant_of(n), *in_invariant))
                                  for n in model.modes)])
    mid = sympy.And(some, *[sympy.Implies(sympy.Eq(qs, i), f) for i, f in after])
    step = (f'composeb(1); MR("{formula_text(mid, {**names, qs: q})}", 1); <( '
            f'{_chain(flows)}, {_chain(jump_tactics)} )')
    starts = sympy.Or(*[sympy.Eq(qs, number[n]) for n in model.initial_modes])
    parts = [f for f in (model.constant_facts, model.coherence, prop.init, starts)
             if f is not sympy.true]
    qnames = {**names, qs: q}
    return {"modes": modes, "jumps": jumps, "mode_variable": q, "mode_symbol": qs,
            "loop_invariant": formula_text(loop_inv, qnames), "step_tactic": step,
            "antecedent": " & ".join(conjunct_text(f, qnames) for f in parts) or "true",
            "post": formula_text(prop.post, names),
            "antecedent_formula": sympy.And(*parts), "post_formula": prop.post}


def entry_layout(model: HybridModel, prop: SafetyProperty, names: Mapping, proofs=None) -> dict:
    """The safety entry's pieces: the automaton with its mode variable for transitions or
    per-mode invariants, else the loop of the modes' guarded ODEs (render/safety.py)."""
    if is_automaton(model, prop):
        return hybrid_layout(model, prop, names, proofs)
    return safety_layout(model, prop, names, proofs)
