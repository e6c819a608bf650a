"""Generated invariants for imported KeYmaera X entries (issue 14): the entry as a generation
problem of prove/invgen.py, and the generator run over a decider.

For ``pre -> [{x' = f & Q}] post`` (one ODE) the run starts in ``facts & pre & Q`` and post is
checked with Q; for a loop of guarded ODEs the guards are dropped (more runs: sound for proofs)
and post is checked with the invariant alone -- the same premises as check.py's.  The
invariant found is a chain of parts (each proved under the ones before it), in the order
``@invariant(...)`` takes them.
"""
from __future__ import annotations

import time

import sympy

from ..obligation import Provenance
from ..prove.invariance import ODE
from ..prove.invgen import Generated, Problem, generation_plan
from ..prove.plans import drive

__all__ = ["imported_problem", "generate_for_entry", "generated_task"]


def imported_problem(imp) -> Problem:
    """The generation problem of an imported entry (convert.Imported)."""
    C = imp.facts
    gens = tuple(imp.symbols)
    odes = tuple(ODE(dict(m.field), m.domain, C, gens, (), m.name) for m in imp.modes)
    if imp.loop:
        init, post_domain = sympy.And(C, imp.pre), sympy.true
    else:
        init, post_domain = sympy.And(C, imp.pre, imp.modes[0].domain), imp.modes[0].domain
    return Problem(odes, init, imp.post, C, post_domain, tuple(imp.state), {},
                   tuple(imp.params))


def generate_for_entry(imp, decider, *, degree: int = 3, budget_s: float | None = None,
                       darboux_seconds: float = 10.0) -> Generated:
    """Run the generator for one entry over ``decider`` (anything with ``decide``)."""
    deadline = None if budget_s is None else time.monotonic() + budget_s
    plan = generation_plan(imported_problem(imp), degree=degree,
                           prefix=f"{imp.spec_name}/generated",
                           provenance=Provenance("kyx", lemma=imp.spec_name, premise="generated"),
                           deadline=deadline, darboux_seconds=darboux_seconds)
    return drive(plan, decider)


def generated_task(imp, backend: str, timeout: float, budget: float, degree: int = 3) -> dict:
    """A worker task (runner.Task): the generator for one entry with its own decider (closed at
    the end).  Returns {closed, parts, found_by, proofs, reason, seconds}."""
    from ..backends.decide import Decider
    with Decider("z3" if backend == "z3" else "auto", timeout_s=timeout, jobs=1) as decider:
        out = generate_for_entry(imp, decider, degree=degree, budget_s=budget,
                                 darboux_seconds=min(10.0, budget / 4))
    return {"closed": out.closed, "parts": out.parts,
            "found_by": [c.found_by for c in out.conjuncts],
            "proofs": [dict(c.proofs) for c in out.conjuncts], "reason": out.reason,
            "seconds": out.seconds}
