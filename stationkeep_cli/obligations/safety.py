"""Obligations of a safety property ``coherence & init -> [alpha] post`` (alpha the loop of the
modes' guarded ODEs), proved by the loop invariant ``invariant``:

  init:            coherence & init -> invariant
  post:            coherence & invariant -> post
  per mode:        invariant & domain_m & coherence -> [f_m & domain_m & coherence] invariant,
                   decided by proof search (prove/invariance.py: dW, dI, Darboux, barrier,
                   differential cuts, LZZ); its premises are obligations
                   ``safety/<name>/<mode>/<rule>/<premise>``.

Coherence is used inside each mode because it is itself invariant (the coherence claim), i.e.
it is cut into every mode's domain (dC) first.

With transitions (issue 13) alpha is ``{ flow of mode q ; one enabled transition or none }*``
and the loop invariant is ``AND_m (q = m -> inv_m)`` (inv_m: the mode's own invariant, or the
single one).  Its premises: init ``coherence & init -> inv_m`` for every initial mode m (one
obligation, their conjunction); per mode the invariance above with inv_m; per transition
``m -> n`` (``safety/<name>/<m>-><n>/jump``) ``coherence & domain_m & inv_m & guard ->
(inv_n & coherence)[reset]``, a variable reset to ``'*'`` replaced by a fresh symbol (universally
quantified, as every free symbol is); post ``coherence & (inv_1 | ... | inv_k) -> post``.  The
domain holds at the jump because the flow before it stayed in it.  Without transitions but
with per-mode invariants, every mode may follow every other: a jump with guard true and no
reset between each two modes.
"""
from __future__ import annotations

import sympy

from ..spec.model import HybridModel, SafetyProperty, Transition
from ..spec.formula import to_infix
from ..obligation import Obligation, Provenance, Theorem, implication

__all__ = ["mode_variable", "safety_premises", "safety_theorem", "transfer_note", "switches", "jump_ids",
           "is_hybrid", "program_text", "fresh_values"]


def is_hybrid(model: HybridModel, prop: SafetyProperty) -> bool:
    """Does the claim need the mode variable (transitions, or an invariant per mode)?"""
    return model.has_transitions or prop.mode_invariants is not None


def switches(model: HybridModel, prop: SafetyProperty) -> tuple:
    """The discrete steps the loop invariant must survive: the spec's transitions; without
    any, a step between each two distinct modes when the invariant is per mode (else none: a
    switch keeps the one invariant)."""
    if model.has_transitions:
        return model.transitions
    if prop.mode_invariants is None:
        return ()
    return tuple(Transition(a, b, sympy.true, {}) for a in model.modes for b in model.modes
                 if a != b)


def jump_ids(transitions) -> list:
    """``<from>-><to>/jump`` per transition (``jump2``, ``jump3`` ... for further transitions
    between the same two modes)."""
    seen: dict = {}
    out = []
    for t in transitions:
        k = seen[(t.source, t.target)] = seen.get((t.source, t.target), 0) + 1
        out.append(f"{t.source}->{t.target}/jump{'' if k == 1 else k}")
    return out


def fresh_values(model: HybridModel, xs) -> dict:
    """A symbol per variable in ``xs`` for the value a ``'*'`` reset gives it, named apart from
    every name of the model (``v_any``, ``v_any2`` ...)."""
    taken = set(model.symbols) | {c.name for c in model.controls}
    out = {}
    for x in xs:
        name, k = f"{x.name}_any", 1
        while name in taken:
            k += 1
            name = f"{x.name}_any{k}"
        taken.add(name)
        out[x] = sympy.Symbol(name, real=True)
    return out


def _jump_obligation(model: HybridModel, prop: SafetyProperty, t: Transition,
                     oid: str) -> Obligation:
    C = model.coherence
    source = model.modes[t.source]
    fresh = fresh_values(model, t.havocked)
    after = sympy.And(prop.invariant_of(t.target), C).xreplace(t.assignment(fresh=fresh))
    reset = ", ".join(f"{x.name} := {'*' if e is None else to_infix(e)}"
                      for x, e in t.reset.items()) or "no reset"
    return Obligation(
        id=f"safety/{prop.name}/{oid}",
        formula=implication(sympy.And(C, source.domain, prop.invariant_of(t.source), t.guard),
                            after),
        description=(f"the jump {t.source} -> {t.target} (guard {to_infix(t.guard)}; {reset}) "
                     f"keeps the invariant"),
        provenance=Provenance("safety", lemma=prop.name, premise="jump", mode=t.source,
                              line=t.line),
        kind="implication", context=model.constant_facts)


def safety_premises(model: HybridModel, prop: SafetyProperty) -> list[Obligation]:
    """The loop-invariant premises that do not depend on the modes: init and post (each mode's
    invariance is decided by proof search: prove/invariance.py)."""
    if prop.invariant is None:          # to be generated (prove/spec_claims.safety_plan)
        return []
    C = model.coherence
    ctx = model.constant_facts
    base = f"safety/{prop.name}"
    line = model.spec.line
    hybrid = is_hybrid(model, prop)
    start = (sympy.And(*dict.fromkeys(prop.invariant_of(m) for m in model.initial_modes))
             if hybrid else prop.invariant)
    out = [Obligation(
        id=f"{base}/init",
        formula=implication(sympy.And(C, prop.init), start),
        description=f"the initial states satisfy the invariant {to_infix(start)}",
        provenance=Provenance("safety", lemma=prop.name, premise="init",
                              line=line("safety", prop.name, "init")),
        kind="implication", context=ctx)]
    out.append(Obligation(
        id=f"{base}/post",
        formula=implication(sympy.And(C, prop.invariant), prop.post),
        description=f"the invariant implies the postcondition {to_infix(prop.post)}",
        provenance=Provenance("safety", lemma=prop.name, premise="post",
                              line=line("safety", prop.name, "post")),
        kind="implication", context=ctx))
    if hybrid:
        steps = switches(model, prop)
        out[1:1] = [_jump_obligation(model, prop, t, oid)
                    for t, oid in zip(steps, jump_ids(steps))]
    return out


def _ode_text(model: HybridModel, mode) -> str:
    odes = ", ".join(f"{x.name}' = {to_infix(e)}" for x, e in mode.field.items()
                     if x not in model.discrete)
    return f"{{{odes or 'true'} & {to_infix(mode.domain)}}}"


def program_text(model: HybridModel, prop: SafetyProperty | None = None) -> str:
    """The hybrid program in dL with the mode variable q (q = m: the system is in mode m):
    ``{ {?q = m; {x' = f_m & Q_m}} ++ ... ; {?q = m & guard; reset; q := n} ++ ... ++ ?true }*``
    (README, "Transitions").  ``prop`` decides the any-to-any switches of a spec without
    transitions but with per-mode invariants."""
    steps = model.transitions if prop is None or model.has_transitions else switches(model, prop)
    q = mode_variable(model)
    flows = " ++ ".join(f"{{?{q} = {m.name}; {_ode_text(model, m)}}}" for m in model.modes.values())
    jumps = []
    for t in steps:
        guard = "" if t.guard is sympy.true else f" & {to_infix(t.guard)}"
        assigns = "".join(f"{x.name} := {'*' if e is None else to_infix(e)}; "
                          for x, e in t.reset.items())
        jumps.append(f"{{?{q} = {t.source}{guard}; {assigns}{q} := {t.target}}}")
    return f"{{{{{flows}}}; {{{' ++ '.join(jumps + ['?true'])}}}}}*"


def safety_theorem(model: HybridModel, prop: SafetyProperty) -> Theorem:
    """The claim's statement (about the polynomial model) and, as a note, its scope: what it
    says about the original system is not checked here."""
    if is_hybrid(model, prop):
        return _hybrid_theorem(model, prop)
    modes = " ++ ".join(f"{{f_{m} & {to_infix(model.modes[m].domain)}}}" for m in model.modes)
    return Theorem(
        id=f"safety/{prop.name}",
        statement=(f"{_assumed(model)}{'' if model.coherence is sympy.true else 'coherence & '}"
                   f"{to_infix(prop.init)} -> [{{{modes}}}*] ({to_infix(prop.post)})"),
        obligations=(f"safety/{prop.name}/", "coherence/", "abstraction/"),
        rule=(("loop invariant " + to_infix(prop.invariant) if prop.invariant is not None
               else "a loop invariant to be found") + "; coherence cut into every "
              "domain, then invariance in each mode by proof search"),
        assumptions=())


def mode_variable(model: HybridModel) -> str:
    """The name of the mode variable in printed statements: ``q``, or ``q_mode``, ``q_mode2``,
    ... when the spec already uses that name."""
    taken = set(model.symbols)
    name, k = "q", 1
    while name in taken:
        name, k = ("q_mode" if k == 1 else f"q_mode{k}"), k + 1
    return name


def _assumed(model: HybridModel) -> str:
    """The assumptions on the symbolic constants, as the statement's first conjuncts ("" when
    there are none): the claim is only stated, and proved, under them."""
    facts = [to_infix(c.facts) for c in model.constants.values()
             if c.symbolic and c.facts is not sympy.true]
    return "".join(f"({f}) & " if " | " in f or "->" in f else f"{f} & " for f in facts)


def _hybrid_theorem(model: HybridModel, prop: SafetyProperty) -> Theorem:
    """The statement of a claim about the automaton: its dL encoding with the mode variable q."""
    q = mode_variable(model)
    starts = " | ".join(f"{q} = {m}" for m in model.initial_modes)
    starts = starts if len(model.initial_modes) == 1 else f"({starts})"
    pre = _assumed(model) + " & ".join(["coherence"] * (model.coherence is not sympy.true)
                                       + [to_infix(prop.init), starts])
    if prop.invariant is None:
        inv = "a loop invariant to be found"
    elif prop.mode_invariants is None:
        inv = "loop invariant " + to_infix(prop.invariant)
    else:
        inv = "loop invariant " + " & ".join(f"({q} = {m} -> {to_infix(f)})"
                                             for m, f in prop.mode_invariants.items())
    return Theorem(
        id=f"safety/{prop.name}",
        statement=f"{pre} -> [{program_text(model, prop)}] ({to_infix(prop.post)})",
        obligations=(f"safety/{prop.name}/", "coherence/", "abstraction/"),
        rule=(inv + "; coherence cut into every domain, invariance in each mode by proof "
              "search, each jump by its guard and reset"),
        assumptions=())


def transfer_note(model: HybridModel) -> str | None:
    """The scope of a claim about a model with abstraction variables."""
    links = ", ".join(f"{v.name} = {to_infix(v.abstracts)}" for v in model.variables
                      if v.abstracts is not None)
    if not links:
        return None
    return (f"a statement about the polynomial model; it carries over to the original system "
            f"for initial states where the abstraction links hold ({links}), which coherence "
            f"is meant to encode (not checked)")
