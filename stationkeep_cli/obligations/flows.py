"""A mode's flow for the LZZ procedure: its field over the state and the constant symbols, with
Lie derivatives reduced modulo an invariant ideal built from the equations of the constants'
facts (s^2 = 2) and of the coherence formula (g^2 + h^2 = 1, d*e = 1)."""
from __future__ import annotations

import sympy

from ..maths.lie import atoms_nnf
from ..maths.lzz import Flow, is_invariant_ideal
from ..spec.model import HybridModel, Mode

__all__ = ["mode_flow", "mode_ideal", "equations"]


def equations(formula) -> list:
    """The left-hand sides p of the top-level conjuncts p = 0 of ``formula``."""
    f = atoms_nnf(formula)
    conj = f.args if isinstance(f, sympy.And) else (f,)
    return [a.lhs for a in conj if isinstance(a, sympy.core.relational.Relational) and a.rel_op == "=="]


def mode_flow(model: HybridModel, mode: Mode) -> Flow:
    return Flow(mode.field, list(model.state) + list(model.constants), mode_ideal(model, mode))


_IDEALS: dict = {}    # (id(model), mode name) -> (weak reference to the model, the ideal)


def mode_ideal(model: HybridModel, mode: Mode) -> tuple:
    """The invariant ideal of the mode's flow (``mode_flow(model, mode).ideal``: expanded,
    without zeros), found once per model and mode (the claims' plans ask for it again and
    again; each try of a part is a Groebner basis)."""
    import weakref
    hit = _IDEALS.get((id(model), mode.name))
    if hit is not None and hit[0]() is model:
        return hit[1]
    gens = list(model.state) + list(model.constants)
    ideal = [q for c in model.constants.values() for q in equations(c.facts)]
    ideal += equations(model.coherence)
    # keep a largest invariant part (all of it for the station-keeping coherence)
    while ideal and not is_invariant_ideal(ideal, mode.field, gens):
        for q in list(ideal):
            rest = [r for r in ideal if r is not q]
            if is_invariant_ideal(rest, mode.field, gens):
                ideal = rest
                break
        else:
            ideal = []
    out = tuple(sympy.expand(q) for q in ideal if sympy.expand(q) != 0)   # as Flow keeps it
    _IDEALS[(id(model), mode.name)] = (weakref.ref(model), out)
    return out
