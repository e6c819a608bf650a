"""A box-fragment entry that is a hybrid automaton -> a spec with ``transitions:``.

The shape (after ``if`` is expanded)::

    pre -> [ { {x' = f & Q} ; { ?G1; r1 ++ ... ++ ?Gn; rn } }* ] post

one ODE, then a choice of branches, each tests followed by assignments (``x := e``, ``x := *``);
a branch without assignment is "no jump" (the spec always allows it: more runs, sound for
proofs).  The spec has one mode ``flow`` (domain ``Q``) with one transition to itself per
branch that assigns: guard ``G``, reset the branch's assignments made simultaneous (each right-
hand side over the values before the jump).  Variables that an ODE changes are state variables,
those only assigned are ``discrete: true``, the rest are parameters (dynamics ``0``); the
precondition's facts over parameters are the coherence; the invariant is the loop invariant
that check-kyx proved (or the annotation).
"""
from __future__ import annotations

import sympy
import yaml

from ..errors import Unsupported
from ..prove import programs as P
from ..spec.formula import to_infix
from .convert import BoxProblem

__all__ = ["automaton_shape", "automaton_spec_data", "automaton_spec_yaml"]


def _branches(p) -> list:
    return list(p.branches) if isinstance(p, P.Choice) else [p]


def _branch(p) -> tuple:
    """(guards, reset) of one branch: tests first, then assignments, made simultaneous."""
    items = list(p.parts) if isinstance(p, P.Seq) else [p]
    guards, reset, assigned = [], {}, False
    for it in items:
        if isinstance(it, P.Test) and not assigned:
            if not P.is_first_order(it.cond):
                raise Unsupported("a guard with a modality")
            guards.append(it.cond)
        elif isinstance(it, P.Assign):
            assigned = True
            if any(reset.get(s, 0) is None for s in it.expr.free_symbols):
                raise Unsupported("an assignment reads a variable set to any value")
            reset[it.var] = sympy.expand(it.expr.xreplace(
                {x: e for x, e in reset.items() if e is not None}))
        elif isinstance(it, P.AssignAny):
            assigned = True
            reset[it.var] = None
        else:
            raise Unsupported("a branch after the ODE is not tests then assignments")
    return tuple(guards), reset


def automaton_shape(box: BoxProblem):
    """(pre, ode, [(guards, reset)], loop, post) or :class:`Unsupported` with the reason."""
    f = box.problem
    if not (isinstance(f, P.Connective) and f.op == "->" and P.is_first_order(f.args[0])):
        raise Unsupported("not pre -> [loop] post")
    pre, box_f = f.args
    if not (isinstance(box_f, P.Box) and isinstance(box_f.program, P.Loop)
            and P.is_first_order(box_f.post)):
        raise Unsupported("not pre -> [loop] post")
    body = box_f.program.body
    parts = list(body.parts) if isinstance(body, P.Seq) else [body]
    if len(parts) != 2 or not isinstance(parts[0], P.Evolve):
        raise Unsupported("the loop body is not an ODE followed by its jumps")
    jumps = [_branch(b) for b in _branches(parts[1])]
    if not any(reset for _, reset in jumps):
        raise Unsupported("no branch after the ODE assigns a variable")
    if not P.is_first_order(parts[0].domain):
        raise Unsupported("an ODE domain with a modality")
    return pre, parts[0], jumps, box_f.program, box_f.post


def automaton_spec_data(box: BoxProblem, invariant) -> dict:
    """The spec (plain data) of an entry of :func:`automaton_shape` with ``invariant``."""
    pre, ode, jumps, _, post = automaton_shape(box)
    names = {s: s.name for s in box.dl_names}
    state = list(ode.variables)
    discrete = sorted({x for _, r in jumps for x in r} - set(state), key=lambda s: s.name)
    used = set(pre.free_symbols) | set(post.free_symbols) | set(invariant.free_symbols)
    used |= set(ode.domain.free_symbols).union(*[sympy.sympify(e, strict=True).free_symbols
                                                 for _, e in ode.field])
    for g, r in jumps:
        used |= set().union(*[c.free_symbols for c in g], *[e.free_symbols for e in r.values()
                                                             if e is not None])
    params = sorted(used - set(state) - set(discrete), key=lambda s: s.name)
    facts = [a for a in (pre.args if isinstance(pre, sympy.And) else (pre,))
             if isinstance(a, sympy.core.relational.Relational) and a.free_symbols
             and a.free_symbols <= set(params)]
    data: dict = {"name": box.spec_name, "title": box.entry,
                  "description": f"Imported by skverify from {box.file or '<kyx>'}, {box.kind} "
                                 f"{box.entry!r}: a loop of one ODE and its jumps."}
    variables = {x.name: {} for x in state}
    variables.update({x.name: {"discrete": True} for x in discrete})
    variables.update({p.name: {} for p in params})
    data["variables"] = variables
    if facts:
        data["coherence"] = to_infix(sympy.And(*facts), names)
    dyn = {x.name: to_infix(e) for x, e in ode.field}
    dyn.update({p.name: "0" for p in params})
    data["dynamics"] = dyn
    transitions = []
    for guards, reset in jumps:
        if not reset:
            continue
        t: dict = {"to": "flow"}
        if guards:
            t["guard"] = to_infix(sympy.And(*guards))
        t["reset"] = {x.name: "*" if e is None else to_infix(e) for x, e in reset.items()}
        transitions.append(t)
    mode: dict = {"transitions": transitions}
    if ode.domain is not sympy.true:
        mode = {"domain": to_infix(ode.domain), **mode}
    data["modes"] = {"flow": mode}
    data["initial_mode"] = "flow"
    data["safety"] = {"problem": {"init": to_infix(pre), "invariant": to_infix(invariant),
                                  "post": to_infix(post)}}
    return data


def automaton_spec_yaml(box: BoxProblem, invariant) -> str:
    return yaml.safe_dump(automaton_spec_data(box, invariant), sort_keys=False,
                          allow_unicode=False, default_flow_style=False, width=100000)
