"""What we hand to KeYmaera X is what we proved: compare a parsed archive with the obligations.

Every entry of a generated archive is translated back from its KeYmaera X AST to sympy (with the
renderer's name map inverted) and compared with the objects it was printed from:

* a ``Lemma`` named after an obligation: its Problem must be that obligation's closed formula;
* the safety ``ArchiveEntry``: antecedent = constant facts & coherence & init, postcondition =
  the property's post, and one ODE per mode with the mode's field and rendered domain.

Structural equality of the sympy objects comes first; where the printer and sympy's canonical
forms differ only in how a formula is associated, the two are shown equivalent by z3 instead.
Any mismatch is an InternalCheckError: a template or printer bug, never shipped.
"""
from __future__ import annotations

from typing import Sequence

import sympy

from ..errors import InternalCheckError, Unsupported
from ..kyx import ast as A
from ..spec.model import HybridModel
from ..obligation import Obligation
from .common import formula_names, is_real_arithmetic, kyx_names
from .hybrid import entry_layout
from .safety import safety_entry_name

__all__ = ["compare_with_obligations"]


def _same(a, b) -> bool:
    if a == b:
        return True
    from ..backends.queries import valid
    return valid(sympy.Equivalent(a, b) if _is_formula(a) else sympy.Eq(a, b), 10)


def _is_formula(x) -> bool:
    return isinstance(x, sympy.logic.boolalg.Boolean) and not isinstance(x, sympy.Expr)


def _choices(p: A.Program) -> list:
    if isinstance(p, A.Choice):
        return _choices(p.left) + _choices(p.right)
    return [p]


def _compare_ode(entry, ode, mode, lay, table, formula, fail, expected) -> None:
    """One mode's ODE: its field (``expected``) and its rendered domain."""
    from ..kyx.to_sympy import term_to_sympy
    if not isinstance(ode, A.ODESystem):
        fail(entry, f"mode {mode.name}: not an ODE system")
    field = {}
    for eq in ode.odes:
        sym = table.get(eq.var.name)
        if sym is None:
            fail(entry, f"mode {mode.name}: unknown variable {eq.var.name}")
        field[sym] = term_to_sympy(eq.rhs, dict(table), strict=True)
    if set(field) != set(expected) or any(
            sympy.expand(field[x] - expected[x]) != 0 for x in field):
        fail(entry, f"mode {mode.name}: ODE differs from the model's field")
    if not _same(formula(entry, ode.domain), lay["domain_formula"]):
        fail(entry, f"mode {mode.name}: domain differs")


def _sequence(p: A.Program) -> list:
    if isinstance(p, A.Seq):
        return _sequence(p.first) + _sequence(p.second)
    return [p]


def _compare_automaton(entry, body, model, layout, table, formula, fail) -> None:
    """The automaton's loop body: {flows} {jumps}: per mode ?q = i; its ODE (no discrete
    variable); per transition ?q = i & guard; its resets in order; q := j; then ?true."""
    from ..kyx.to_sympy import term_to_sympy
    from .hybrid import flowing, hybrid_steps, mode_numbers
    if not isinstance(body, A.Seq):
        fail(entry, "the loop body is not  flows ; jumps")
    q, number = layout["mode_symbol"], mode_numbers(model)
    flows = _choices(body.first)
    if len(flows) != len(model.modes):
        fail(entry, f"{len(flows)} flows for {len(model.modes)} modes")
    for flow, mode, lay in zip(flows, model.modes.values(), layout["modes"]):
        parts = _sequence(flow)
        if len(parts) != 2 or not isinstance(parts[0], A.Test) or not _same(
                formula(entry, parts[0].formula), sympy.Eq(q, number[mode.name])):
            fail(entry, f"mode {mode.name}: the flow is not  ?q = {number[mode.name]}; ODE")
        _compare_ode(entry, parts[1], mode, lay, table, formula, fail, flowing(model, mode))
    jumps = _choices(body.second)
    steps = hybrid_steps(model, model.safety[_prop_name(model, entry)])
    if len(jumps) != len(steps) + 1:
        fail(entry, f"{len(jumps)} jump branches for {len(steps)} transitions and none")
    for branch, t in zip(jumps, steps):
        parts = _sequence(branch)
        want = [(x, e) for x, e in t.reset.items()] + [(q, sympy.Integer(number[t.target]))]
        if not isinstance(parts[0], A.Test) or not _same(
                formula(entry, parts[0].formula), sympy.And(sympy.Eq(q, number[t.source]), t.guard)):
            fail(entry, f"jump {t.source} -> {t.target}: its test differs from q & guard")
        if len(parts) != len(want) + 1:
            fail(entry, f"jump {t.source} -> {t.target}: resets differ")
        for p, (x, e) in zip(parts[1:], want):
            if table.get(p.target.name) != x or (e is None) != isinstance(p, A.AssignAny) or (
                    e is not None and sympy.expand(term_to_sympy(p.term, dict(table), strict=True) - e) != 0):
                fail(entry, f"jump {t.source} -> {t.target}: the reset of {x.name} differs")
    last = jumps[-1]
    if not (isinstance(last, A.Test) and isinstance(last.formula, A.TrueF)):
        fail(entry, "the last jump branch is not ?true (no transition)")


def _prop_name(model, entry: str) -> str:
    return next(p.name for p in model.safety.values() if entry == safety_entry_name(model, p))


def compare_with_obligations(filename: str, archive: A.Archive, model: HybridModel,
                             obligations: Sequence[Obligation]) -> None:
    from ..kyx.to_sympy import formula_to_sympy

    names = kyx_names(model)
    table = {kname: sym for sym, kname in names.items()}
    by_id = {ob.id: ob for ob in obligations}

    def fail(entry: str, what: str):
        raise InternalCheckError(f"{filename}: entry {entry!r}: {what} (renderer bug)")

    def formula(entry_name, ast):
        try:
            return formula_to_sympy(ast, dict(table), strict=True)
        except Unsupported as exc:
            fail(entry_name, f"cannot translate back: {exc}")

    for entry in archive.entries:
        if entry.name in by_id:
            # the Lemma's own names: the renderer's, and those of fresh symbols ('*' resets)
            own = {k: s for s, k in formula_names(by_id[entry.name].closed_formula, names).items()}
            try:
                got = formula_to_sympy(entry.problem, own, strict=True)
            except Unsupported as exc:
                fail(entry.name, f"cannot translate back: {exc}")
            if not _same(got, by_id[entry.name].closed_formula):
                fail(entry.name, "Problem differs from the obligation checked locally")
            continue
        prop = next((p for p in model.safety.values()
                     if entry.name == safety_entry_name(model, p)), None)
        if prop is None:
            continue            # entries of other stages check themselves
        layout = entry_layout(model, prop, names)
        if "mode_variable" in layout:
            table[layout["mode_variable"]] = layout["mode_symbol"]
        prob = entry.problem
        if not (isinstance(prob, A.BinaryFormula) and prob.op == "->" and isinstance(prob.right, A.Box)):
            fail(entry.name, "Problem is not  antecedent -> [alpha] post")
        if not _same(formula(entry.name, prob.left), layout["antecedent_formula"]):
            fail(entry.name, "antecedent differs from constant facts & coherence & init")
        if not _same(formula(entry.name, prob.right.body), layout["post_formula"]):
            fail(entry.name, "postcondition differs from the property's post")
        loop = prob.right.program
        if not isinstance(loop, A.Loop):
            fail(entry.name, "the program is not a loop")
        if "mode_variable" in layout:
            _compare_automaton(entry.name, loop.body, model, layout, table, formula, fail)
            table.pop(layout["mode_variable"], None)
            continue
        odes = _choices(loop.body)
        if len(odes) != len(model.modes):
            fail(entry.name, f"{len(odes)} branch{'' if len(odes) == 1 else 'es'} for "
                             f"{len(model.modes)} mode{'' if len(model.modes) == 1 else 's'}")
        for ode, mode, lay in zip(odes, model.modes.values(), layout["modes"]):
            _compare_ode(entry.name, ode, mode, lay, table, formula, fail, mode.field)
    missing = [ob.id for ob in obligations if is_real_arithmetic(ob)
               and not any(e.name == ob.id for e in archive.entries)]
    if missing:
        fail(missing[0], "obligation checked locally but missing from the archive")
