"""Model + obligations -> KeYmaera X archives (text; no I/O).

One archive per spec, ``<name>.kyx``: an ArchiveEntry per safety theorem (safety.py), the
reachability lemmas and Theorem 2 (reach.py), then one Lemma per real-arithmetic obligation,
whose Problem is the obligation's closed formula: what skverify proves locally is exactly what
it hands to KeYmaera X.  ``self_check`` re-parses the text with skverify's own KeYmaera X parser
and compares it with the obligations (crosscheck.py) before anything is written.
"""
from __future__ import annotations

from typing import Mapping, Sequence

from .. import __version__
from ..errors import InternalCheckError, KyxSyntaxError
from ..obligation import Obligation
from ..spec.formula import to_infix
from ..spec.model import HybridModel
from .common import (constant_comment, formula_names, formula_text, is_real_arithmetic,
                     kyx_names, kyx_string, renamings, template)
from .crosscheck import compare_with_obligations
from .reach import render_reach_entries
from .hybrid import hybrid_layout, is_automaton
from .safety import safety_entry_name, safety_layout

__all__ = ["render_archives", "self_check", "archive_obligations"]


def archive_obligations(model: HybridModel, claims) -> list:
    """What the archive states as Lemmas: the premises of the proofs (each once, in claim
    order), never a refutation."""
    seen, out = set(), []
    for c in claims:
        for a in c.attempts:
            if a.used and a.obligation.kind != "refutation" and a.obligation.id not in seen:
                seen.add(a.obligation.id)
                out.append(a.obligation)
    return out


def _lemma(ob: Obligation, names: Mapping, model: HybridModel) -> dict | None:
    if not is_real_arithmetic(ob):
        return None
    f = ob.closed_formula
    names = formula_names(f, names)
    free = sorted(f.free_symbols, key=lambda s: s.name)
    consts = [names[s] for s in free if s in model.constants]
    variables = [names[s] for s in free if s not in model.constants]
    return {"name": ob.id, "description": kyx_string(ob.description), "constants": consts,
            "variables": variables, "formula": formula_text(f, names)}


def _entry_layout(model: HybridModel, prop, names: Mapping, proofs=None) -> dict:
    """The automaton (render/hybrid.py) for transitions or per-mode invariants, else the loop
    of the modes' guarded ODEs (render/safety.py); the self-check re-derives it itself."""
    if is_automaton(model, prop):
        return hybrid_layout(model, prop, names, proofs)
    return safety_layout(model, prop, names, proofs)


def render_archives(model: HybridModel, obligations: Sequence[Obligation],
                    proofs: Mapping | None = None) -> dict[str, str]:
    """``proofs``: claim id -> {mode: InvarianceOutcome} (the safety tactics follow them)."""
    proofs = proofs or {}
    names = kyx_names(model)
    constants = [{"name": names[c.symbol], "comment": constant_comment(c)}
                 for c in model.constants.values()]
    variables = [names[x] for x in model.state]
    lemmas = [lem for ob in obligations if (lem := _lemma(ob, names, model)) is not None]
    parts = []
    # a property without an invariant (to be generated; prove/spec_claims) has no entry: its
    # loop tactic would have no invariant to name.  The Lemmas still close the file.
    stated = [p for p in model.safety.values() if p.invariant is not None]
    if lemmas and model.safety and not stated:
        parts.append(template("safety.kyx.j2").render(
            version=__version__, source=kyx_string(model.source), title=kyx_string(model.title),
            entry_name=None, renamed=renamings(names), lemmas=lemmas))
    for i, prop in enumerate(stated):
        layout = _entry_layout(model, prop, names, proofs.get(f"safety/{prop.name}"))
        parts.append(template("safety.kyx.j2").render(
            version=__version__, source=kyx_string(model.source), title=kyx_string(model.title),
            entry_name=safety_entry_name(model, prop),
            description=kyx_string(f"{model.title}: {to_infix(prop.init)} -> [alpha] {to_infix(prop.post)}"),
            constants=constants, renamed=renamings(names),
            variables=variables + [layout["mode_variable"]] if "mode_variable" in layout
            else variables,
            lemmas=lemmas if i == len(stated) - 1 else [],
            **layout))
    parts.append(render_reach_entries(model, obligations, names))
    if not any(parts):                  # nothing to state (no entry, no Lemma)
        return {}
    return {f"{model.name}.kyx": "\n".join(parts)}


def self_check(filename: str, text: str, model: HybridModel, obligations: Sequence[Obligation]) -> None:
    """Re-parse an archive before it is written and compare what it states with the
    obligations; a failure is an InternalCheckError (exit 1).  (That our printer re-prints a
    parsed archive to the same AST is a property of the printer, tested in tests/kyx and on the
    generated archives in tests/render: the written file is the rendered text, not a reprint.)"""
    from ..kyx.parser import parse_archive
    try:
        archive = parse_archive(text, file=filename)
    except KyxSyntaxError as exc:
        raise InternalCheckError(f"generated archive does not parse (template bug): {exc}") from None
    compare_with_obligations(filename, archive, model, obligations)
