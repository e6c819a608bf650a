"""Reachability entries of the KeYmaera X archive (text only; the archive owner appends it).

``render_reach_entries(model, obligations)`` returns ArchiveEntry blocks for

* each lemma's diamond statement  consts & X0 -> <{f_m & H}> (XT)  (SP-exit, checked locally;
  no tactic), its comment naming how the existence of solutions is discharged (the Lemma
  entries reachability/<lemma>/existence/*) or that it is assumed;
* each lemma's invariance premise as a box  consts & S & !XT -> [{f_m & !XT}] S  (tactic
  ``ODE(1)``, indicative: KeYmaera X's invariance proving is complete for such sets);
* Theorem 2  consts & generic & coherence -> <{ {f_1 & Q_1} ++ ... }*> (goal);

and, as a closing comment, what only skverify checked and how (the angle translation, the
angle-branch argument, the SP-exit rule itself).  The real-arithmetic premises (progress, init,
domain, the LZZ conditions, the chain) are Lemma entries named by their obligation ids; the
archive renderer already emits one per obligation, so they are repeated here only with
``include_qe=True``.  Angle conditions appear in their exact polynomial translation (g, h);
phi stays a program variable with its ODE.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import sympy

from ..errors import Unsupported
from ..spec.model import HybridModel
from ..obligation import Obligation
from ..spec.formula import to_infix
from .common import kyx_names, kyx_string, template

__all__ = ["render_reach_entries"]


def _comment(s: str) -> str:
    return kyx_string(s).replace("*/", "* /").replace("/*", "/ *")


def render_reach_entries(model: HybridModel, obligations: Sequence[Obligation],
                         names: Mapping | None = None, *, include_qe: bool = False) -> str:
    """KeYmaera X text for the spec's reachability block ('' when there is none)."""
    from ..obligations.reach import RULE, lemma_summaries, parse_reachability
    from ..obligations.angles import AngleTranslator

    try:
        R = parse_reachability(model)
    except Unsupported:       # symbolic constants: no lemma can be stated (check says so)
        return ""
    if R is None:
        return ""
    names = dict(names) if names is not None else kyx_names(model)
    sums = lemma_summaries(model)
    T = AngleTranslator(model)
    variables = [names[x] for x in model.state]
    entries = []
    local = []
    by_id = {ob.id: ob for ob in obligations}
    for name, lem in R.lemmas.items():
        s = sums.get(name)
        if s is None:
            continue
        entries += _lemma_entries(model, names, T, lem, s)
        local += _local_notes(T, lem, s, by_id)
    entries.append(_theorem_entry(model, names, T, R))
    # the archive owner lists every obligation as a Lemma after the safety entries; a spec
    # without safety properties has none, so the reachability premises come here
    include_qe = include_qe or not model.safety
    qe = _qe_entries(model, obligations, names) if include_qe else []
    return template("reach.kyx.j2").render(rule=RULE, source=_comment(model.source),
                                           existence_note=_existence_note(R, sums),
                                           entries=entries, variables=variables, qe=qe,
                                           local=local)


def _txt(f, names: Mapping) -> str:
    """f in KeYmaera X syntax under the renderer's names."""
    return to_infix(f, names=_names_for(f, names))


def _constants_of(model: HybridModel, names: Mapping, *fs) -> list:
    """Declared constants: every free symbol that is not a state variable."""
    syms = set().union(*[f.free_symbols for f in fs]) - set(model.state)
    return sorted(names.get(s, s.name) for s in syms)


def _lemma_entries(model: HybridModel, names: Mapping, T, lem, s: Mapping) -> list:
    """A lemma's two entries: its diamond statement and its invariance premise as a box."""
    from ..obligations.reach import RULE, RULE_TEXT
    name, mode = lem.name, lem.mode
    facts = model.constant_facts
    ode = ", ".join(f"{names[x]}' = {_txt(fx, names)}" for x, fx in mode.field.items())
    ante = sympy.And(facts, T.facts_for(s["X0"]), s["X0"])
    diamond = {
        "name": f"{model.name}: reachability {name}",
        "description": kyx_string(f"{RULE} lemma {name}: X0 -> <{{f_{mode.name} & H}}> XT, "
                                  f"within {to_infix(s['bound'])}"),
        "comment": [f"Lemma {name} (mode {mode.name}), by {RULE_TEXT}.",
                    f"Premises: reachability/{name}/* (progress with epsilon = "
                    f"{_comment(to_infix(s['epsilon']))}, init, invariance, domain, exit"
                    + (", existence)." if s["existence"] is None else ")."),
                    f"Time bound p(x0)/epsilon = {_comment(to_infix(s['bound']))}.",
                    _existence_comment(name, s)],
        "constants": _constants_of(model, names, ante, s["XT"], s["H"]),
        "antecedent": _txt(ante, names), "modality": "<", "closing": ">", "loop": False,
        "ode": ode, "domain": _txt(s["H"], names), "post": _txt(s["XT"], names),
        "tactic": None}
    S, XT = s["S_tr"], s["XT"]
    notXT = sympy.Not(XT)
    ante = sympy.And(facts, T.facts_for(S), S, notXT)
    box = {
        "name": f"{model.name}: reachability {name} invariance",
        "description": kyx_string(f"SP invariance premise of {name}: S & !XT -> "
                                  f"[{{f_{mode.name} & !XT}}] S"),
        "comment": [f"The invariance premise of {name}, decided locally by LZZ as the "
                    f"obligations reachability/{name}/invariance/inward and "
                    f"reachability/{name}/invariance/closed."],
        "constants": _constants_of(model, names, ante),
        "antecedent": _txt(ante, names), "modality": "[", "closing": "]", "loop": False,
        "ode": ode, "domain": _txt(notXT, names), "post": _txt(S, names),
        "tactic": "implyR(1); ODE(1)", "tactic_name": "skverify: ODE invariance (indicative)"}
    return [diamond, box]


def _local_notes(T, lem, s: Mapping, by_id: Mapping) -> list:
    """The closing comment's lines for a lemma: what only skverify checked, and how."""
    from ..obligations.reach import RULE
    name = lem.name
    local = []
    if T.mentions(lem.progress):
        local.append(_comment(
            f"reachability/{name}/progress: p = {to_infix(lem.progress)} mentions an angle; "
            f"its Lemma entry is the exact polynomial translation on the circle "
            f"(g, h) = (cos(phi), sin(phi)) with phi in its range (p' from phi' = its "
            f"right-hand side); the translation is a symbolic identity checked by skverify, "
            f"not by KeYmaera X"))
    if f"reachability/{name}/angle-branch" in by_id:
        local.append(_comment(
            f"reachability/{name}/angle-branch (a Lemma entry): S and XT avoid the point "
            f"where phi wraps around; that this keeps phi continuous in (g, h) along the "
            f"runs is a meta-level argument of skverify"))
    local.append(_comment(
        f"{name}: the rule {RULE} itself (progress, init, invariance, domain, exit, "
        f"existence => the diamond"
        + (")" if s["existence"] is None else ", under the existence assumption)")
        + " is applied by skverify, not by a KeYmaera X tactic"
        + ("; the existence premises reachability/" + name + "/existence/* are Lemma "
           "entries, the bounded-solutions argument that joins them (Groenwall, the "
           "blow-up alternative; the existence premise of KeYmaera X's dV) is a meta-level argument of skverify"
           if s["existence"] is None else "")))
    return local


def _theorem_entry(model: HybridModel, names: Mapping, T, R) -> dict:
    """Theorem 2's entry: consts & generic & coherence -> <{ {f_1 & Q_1} ++ ... }*> (goal)."""
    from ..obligations.reach import RULE
    generic = T.translate(R.generic) if R.generic is not None else sympy.true
    goal = T.translate(R.regions[R.goal])
    ante = sympy.And(model.constant_facts, T.facts_for(generic), generic, model.coherence)
    modes = [{"name": m.name, "ode": ", ".join(f"{names[x]}' = {_txt(fx, names)}"
                                                for x, fx in m.field.items()),
              "domain": _txt(m.domain, names)} for m in model.modes.values()]
    chain = "; ".join(f"{st.region} -{st.lemma}-> {st.next}" for st in R.chain)
    return {
        "name": f"{model.name}: reachability theorem",
        "description": kyx_string(f"Theorem: generic & coherence -> <alpha> {R.goal} (chain {chain})"),
        "comment": [f"Theorem 2, by the chain {chain} of {RULE} lemmas; the chain's arithmetic "
                    f"is the Lemma entries reachability/chain/* and reachability/theorem.",
                    "generic is written in its exact (g, h) translation: "
                    + _comment(to_infix(R.generic) if R.generic is not None else "true")
                    + " becomes " + _comment(to_infix(generic)) + "."],
        "constants": _constants_of(model, names, ante, goal),
        "antecedent": _txt(ante, names), "modality": "<", "closing": ">", "loop": True,
        "modes": modes, "post": _txt(goal, names), "tactic": None}


def _qe_entries(model: HybridModel, obligations: Sequence[Obligation], names: Mapping) -> list:
    """One Lemma entry per reachability obligation (its closed formula)."""
    qe = []
    for ob in obligations:
        if not ob.id.startswith("reachability/"):
            continue
        f = ob.closed_formula
        fnames = _names_for(f, names)
        free = sorted(f.free_symbols, key=lambda x: x.name)
        qe.append({"name": f"{ob.id}", "description": kyx_string(ob.description),
                   "constants": [fnames[x] for x in free if x not in set(model.state)],
                   "variables": [fnames[x] for x in free if x in set(model.state)],
                   "formula": to_infix(f, names=fnames)})
    return qe


def _existence_note(R, sums: Mapping) -> str:
    """The archive's note on the existence of solutions: assumed for some lemmas, or discharged."""
    assumed = [n for n in R.lemmas if sums.get(n) is not None and sums[n]["existence"] is not None]
    if assumed:
        return ("The diamonds of " + ", ".join(assumed) + " rest on the existence of "
                "solutions for p(x0)/epsilon time units, assumed by skverify (not "
                "discharged: see each lemma's comment).")
    return ("Each diamond also needs the solution to exist until the target is "
            "reached: the Lemma entries reachability/<lemma>/existence/* bound every "
            "variable on S within finite time.")


def _existence_comment(name: str, s: Mapping) -> str:
    if s["existence"] is not None:
        return f"Assumes: {_comment(s['existence'])}."
    proof = s.get("existence_proof")
    how = f": {proof.text()}" if proof is not None and proof.bounds else ""
    return _comment(f"Existence of solutions until XT is reached (no assumption): every "
                    f"variable is bounded on S within finite time, by the Lemma entries "
                    f"reachability/{name}/existence/*{how}.")


def _names_for(f, names: Mapping) -> dict:
    """The renderer's names, plus fresh algebraic constants (cospi6, ...) under their own."""
    out = dict(names)
    for s in f.free_symbols:
        if s not in out:
            out[s] = s.name
    return out
