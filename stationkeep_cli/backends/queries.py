"""Auxiliary real-arithmetic questions the obligation builders ask while they build (which
obligations to emit, which epsilon to propose), answered by z3 in this process.  Nothing they
answer is trusted as a proof: what they suggest ends up in obligations that the deciders prove
like any other.  The only place outside ``z3backend`` that talks to z3.

* ``satisfiable(f, timeout_s, terms)``: is ``f`` satisfiable?  With a model (exact values of
  the symbols, and of ``terms`` at the model);
* ``unsat(f, context, timeout_s)``: is ``f & context`` unsatisfiable (False when unknown);
* ``is_infimum(S, q, m, context, timeout_s)``: ``forall delta > 0. exists state. S & q < m +
  delta`` under ``context`` (the state: the symbols of S and q that the context does not
  mention), by z3's nlqsat (complete for real arithmetic with quantifiers);
* ``valid(f, timeout_s)``: is ``f`` proved valid (False when refuted or unknown).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import sympy

from ..errors import Unsupported
from .z3backend import decision_context, to_z3, value, z3

__all__ = ["Model", "satisfiable", "unsat", "is_infimum", "valid"]


@dataclass(frozen=True)
class Model:
    status: str                          # "sat" | "unsat" | "unknown"
    values: dict = field(default_factory=dict)   # symbol name -> exact value (when sat)
    terms: tuple = ()                    # the requested terms' exact values (when sat)
    reason: str = ""


def satisfiable(f, timeout_s: float = 10.0, terms=()) -> Model:
    if z3 is None:  # pragma: no cover
        return Model("unknown", reason="z3 is not installed")
    ctx = decision_context()
    table: dict = {}
    facts: list = []
    try:
        goal = to_z3(f, ctx, table, facts)
        zterms = [to_z3(t, ctx, table, facts) for t in terms]
    except Unsupported as exc:
        return Model("unknown", reason=f"unsupported: {exc}")
    sol = z3.SolverFor("QF_NRA", ctx=ctx)
    sol.set("timeout", max(1, int(timeout_s * 1000)))
    sol.add(goal, *facts)
    r = sol.check()
    if r == z3.unsat:
        return Model("unsat")
    if r != z3.sat:
        return Model("unknown", reason=f"z3: {sol.reason_unknown()}")
    m = sol.model()
    values = {sym.name: value(m.eval(c, model_completion=True))
              for sym, c in table.items() if isinstance(sym, sympy.Symbol)}
    return Model("sat", values, tuple(value(m.eval(t, model_completion=True)) for t in zterms))


def unsat(f, context=sympy.true, timeout_s: float = 5.0) -> bool:
    return satisfiable(sympy.And(context, f), timeout_s).status == "unsat"


def is_infimum(S, q, m, context=sympy.true, timeout_s: float = 10.0) -> bool:
    """forall delta > 0. exists state. S & q < m + delta  (with ``context`` assumed)."""
    if z3 is None:  # pragma: no cover
        return False
    ctx = decision_context()
    table: dict = {}
    facts: list = []
    try:
        zS = to_z3(S, ctx, table, facts)
        zq = to_z3(q, ctx, table, facts)
        zm = to_z3(m, ctx, table, facts)
        zc = to_z3(context, ctx, table, facts)
    except Unsupported:
        return False
    state = [c for sym, c in table.items() if isinstance(sym, sympy.Symbol)
             and sym not in context.free_symbols]
    delta = z3.Real("_delta", ctx)
    body = z3.And(zS, zq < zm + delta)
    claim = z3.ForAll([delta], z3.Implies(delta > 0, z3.Exists(state, body) if state else body))
    sol = z3.Then("simplify", "nlqsat", ctx=ctx).solver()
    sol.set("timeout", max(1, int(timeout_s * 1000)))
    sol.add(zc, *facts, claim)
    try:
        return sol.check() == z3.sat
    except z3.Z3Exception:  # pragma: no cover - nlqsat gave up
        return False


def valid(f, timeout_s: float = 10.0) -> bool:
    from ..obligation import Obligation, Provenance
    from .base import Verdict
    from .z3backend import Z3Backend
    ob = Obligation("query", f, "", Provenance("query"), "query")
    return Z3Backend().check(ob, timeout_s).verdict is Verdict.PROVED
