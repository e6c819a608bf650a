"""Verdicts for entries of dL's box fragment (convert.BoxProblem): the proof and refutation
plans of prove/programs.py, their questions run as worker tasks (runner.py).

* ``proved`` -- every premise of the proof is proved (``reason``: the rule of each loop/ODE);
* ``false`` -- a run of the discrete steps alone (loops repeated a bounded number of times, ODEs
  of duration 0) violates the postcondition: a counterexample re-checked exactly by the backends;
* ``not_proved`` -- some premise failed (never "false": the premise belongs to one method);
* ``unknown`` -- some premise was not decided (a time limit).

:func:`invariant_candidates` is the one place where candidates for a loop or an ODE invariant
are produced (annotations, tactic hints, then guesses).
"""
from __future__ import annotations

import time

import sympy

from ..backends.base import Result, Verdict, format_value
from ..kyx.to_sympy import lattice
from ..obligation import Obligation, Provenance
from ..prove.programs import (Candidate, CandidateRequest, InvarianceAnswer,
                              InvarianceQuestion, RunQuestion, proof_plan, refutation_plan)
from ..spec.formula import to_infix
from .convert import BoxProblem
from .runner import Task, TaskFailed, parallel

__all__ = ["invariant_candidates", "plan_box_entry", "loop_invariant_of", "INVARIANCE_BUDGET"]

INVARIANCE_BUDGET = 4      # as check.py: one invariance search may use this many x timeout


def invariant_candidates(req: CandidateRequest, problem: BoxProblem,
                         hints: bool = True) -> list:
    """The invariants to try for a loop (``req.kind == "loop"``) or an ODE, in order: the
    annotations (given), for an ODE the invariant of the loop around it, the tactics'
    loop(...)/dC(...) formulas (given, unless ``hints`` is off), then the guesses (the goal
    after it, the precondition, both; for an ODE also the tests on the way to it).  The
    conjunctions are built once (``to_sympy.lattice``: the plans ask again for the same
    requests; 47 distinct of 152 in basic+essential)."""
    out: list = []

    def add(source, formula, given=True):
        if formula is None or formula is sympy.true:
            return
        if any(c.formula == formula for c in out):
            return
        out.append(Candidate(source, formula, given))

    goal, pre = req.goal, req.precondition
    if req.kind == "loop":
        for j in req.node.invariants:
            add("@invariant on the loop", j)
        if hints:
            for j in problem.loop_hints:
                add("loop(...) in the tactic", j)
        add("the postcondition (guess)", goal, False)
        if pre is not sympy.true:
            add("the precondition (guess)", pre, False)
            if goal is not None:
                add("precondition & postcondition (guess)", lattice(sympy.And, (pre, goal)), False)
        return out
    then = [goal] if goal is not None else []
    if req.node.cuts:
        add("@invariant on the ODE (differential cuts in order, then the goal)",
            lattice(sympy.And, (*req.node.cuts, *then)))
    outer = req.loop_invariants[:1]
    if outer:
        add("the invariant of the loop around the ODE", outer[0])
    if hints and problem.cut_hints:
        # the tactic's cuts belong to some ODE of the entry: tried after the loop invariant
        add("dC/diffInvariant in the tactic (cuts in order, then the goal)",
            lattice(sympy.And, (*problem.cut_hints, *then)))
        if len(problem.cut_hints) > 1:
            for h in problem.cut_hints:
                add("one dC/diffInvariant of the tactic, then the goal",
                    lattice(sympy.And, (h, *then)))
    if req.tests:
        add("the tests before the ODE & the loop invariant (guess)",
            lattice(sympy.And, (*req.tests, *(outer or then))), False)
    add("the goal after the ODE (guess)", goal, False)
    if req.node.domain is not sympy.true and goal is not None:
        add("the domain & the goal (guess)", lattice(sympy.And, (req.node.domain, goal)),
            False)
    if pre is not sympy.true:
        add("the precondition (guess)", pre, False)
    return out


def _as_tasks(plan, backend: str, timeout: float, names: dict | None = None,
              deadline: float | None = None):
    """Sub-plan: ``plan``'s questions (obligations, invariance and run questions) as worker
    tasks (an invariance search gets at most what is left before ``deadline``, at least one
    limit)."""
    try:
        batch = next(plan)
        while True:
            tasks = [_task(q, backend, timeout, names or {}, deadline) for q in batch]
            values = yield tasks
            batch = plan.send([_answer(q, v) for q, v in zip(batch, values)])
    except StopIteration as stop:
        return stop.value


def _task(q, backend: str, timeout: float, names: dict, deadline: float | None = None) -> Task:
    if isinstance(q, RunQuestion):
        return Task("stationkeep_cli.kyximport.tasks:violating_run",
                    (q.id, q.provenance, dict(q.field), q.gens, q.start, q.domain, q.post,
                     {s: names.get(s, s.name) for s in q.gens}, backend, timeout),
                    1.5 * timeout, label=q.id, on_timeout=lambda limit: None)
    if isinstance(q, Obligation):
        return Task("stationkeep_cli.kyximport.tasks:check", (q, backend, timeout), timeout,
                    label=q.id)
    budget = INVARIANCE_BUDGET * timeout
    if deadline is not None:
        budget = min(budget, max(timeout, deadline - time.monotonic()))
    return Task("stationkeep_cli.kyximport.tasks:invariance",
                (q.ode, q.inv, q.prefix, q.provenance, backend, timeout, budget, q.method),
                budget + timeout, label=q.prefix)


def _answer(q, v):
    if isinstance(q, RunQuestion):
        return None if isinstance(v, TaskFailed) else v
    if isinstance(q, InvarianceQuestion):
        if isinstance(v, TaskFailed):
            return InvarianceAnswer(False, reason=f"invariance search: {v.kind}",
                                    unknown=v.kind == "timeout")
        if v["proved"]:
            return InvarianceAnswer(True, rule=v["rule"])
        if v["left_at"] is not None:
            return InvarianceAnswer(False, reason="not invariant (LZZ, exact)")
        tried = "; ".join(f"{rule}: {(reason or '').strip().splitlines()[-1] if reason else verdict}"
                          for rule, _, verdict, reason, _ in v["failures"][:4])
        return InvarianceAnswer(False, reason=f"not shown invariant ({tried or 'no rule'})",
                                unknown=v["unknown"])
    if isinstance(v, Result):
        return v
    if isinstance(v, TaskFailed):
        why = "time limit exceeded: worker killed" if v.kind == "timeout" else "task failed"
        return Result(q.id, "-", Verdict.UNKNOWN if v.kind == "timeout" else Verdict.ERROR,
                      None, why)
    return Result(q.id, "-", Verdict.ERROR, None, f"unexpected task value {v!r}")


def _printer(names: dict):
    """``to_infix`` with the archive's names, each formula printed once (a plan describes the
    same invariants and goals in many premises)."""
    printed: dict = {}

    def text(f) -> str:
        out = printed.get(f)
        if out is None:
            out = printed[f] = to_infix(f, names)
        return out
    return text


def plan_box_entry(problem: BoxProblem, *, backend: str = "z3", timeout: float = 10.0,
                   hints: bool = True, budget_s: float | None = None):
    """The plan (see runner.py) that decides one box-fragment entry; returns the fields of its
    check.Outcome (verdict, reason, ...).  ``budget_s``: the entry's wall time from its start;
    after it no premise is asked (the proof ends unknown, the refutations find nothing), so
    an entry ends within it plus one premise's limit."""
    deadline = None if budget_s is None else time.monotonic() + budget_s
    Outcome = dict      # noqa: N806 - the fields, made an Outcome by check.py
    names = {s: n for s, n in problem.dl_names.items()}
    text = _printer(names)
    prov = Provenance("kyx", lemma=problem.spec_name)
    base = dict(entry=problem.entry, index=problem.index, spec_name=problem.spec_name,
                kind=problem.kind)
    proof = proof_plan(problem.problem, name=problem.spec_name,
                       candidates=lambda req: invariant_candidates(req, problem, hints),
                       precondition=problem.precondition, provenance=prov, text=text,
                       deadline=deadline)
    refutable = problem.refutable if problem.refutable is not None else problem.problem
    refute = refutation_plan(refutable, name=problem.spec_name, provenance=prov, text=text,
                             deadline=deadline)
    proved, refuted = yield from parallel([_as_tasks(proof, backend, timeout,
                                                     deadline=deadline),
                                           _as_tasks(refute, backend, timeout,
                                                     deadline=deadline)])
    if refuted is None and not proved.proved:
        runs = refutation_plan(refutable, name=problem.spec_name, provenance=prov,
                               text=text, runs=True, deadline=deadline)
        refuted = yield from _as_tasks(runs, backend, timeout, names, deadline)
    backend_text = backend
    if refuted is not None and proved.proved:
        return Outcome(verdict="error", reason="internal: proved and refuted: "
                       + refuted.obligation.id, **base)
    if refuted is not None and refuted.run is not None:
        run = refuted.run
        return Outcome(verdict="false", reason=f"a real counterexample run ({refuted.where}): "
                       f"{run.reason}", counterexample={k: format_value(v) for k, v in
                                                        run.state.items()},
                       time=str(run.time), premise=f"{refuted.where}/run",
                       backend=backend_text, **base)
    if refuted is not None:
        cex = {_dl(str(k), problem): format_value(v)
               for k, v in refuted.result.counterexample.items()}
        return Outcome(verdict="false", reason="a run of the discrete steps alone (ODEs of "
                       f"duration 0; {_repetitions(refuted.where)}) violates the postcondition",
                       counterexample=cex, time="0", premise=refuted.obligation.id,
                       backend=backend_text, **base)
    if proved.proved:
        top = proved.loop_invariants[0] if proved.loop_invariants else None
        return Outcome(verdict="proved", reason="; ".join(proved.rules) or "dL's axioms and QE",
                       backend=backend_text, invariant=None if top is None else text(top[1]),
                       invariant_source=None if top is None else top[2], **base)
    verdict = "unknown" if proved.unknown else "not_proved"
    detail = "; ".join(proved.failures[:4])
    return Outcome(verdict=verdict, reason=f"not proved: {detail}", backend=backend_text,
                   **base)


def _repetitions(path: str) -> str:
    """How often the loops on a refuter's path (``repeatK`` parts) were repeated, in words."""
    counts = [part[len("repeat"):] for part in path.split(".") if part.startswith("repeat")]
    if not counts:
        return "no loop on the path"
    return "the loop" + ("s" if len(counts) > 1 else "") + " repeated " + ", ".join(counts) + \
        (" time" if counts == ["1"] else " times")


def _dl(name: str, problem: BoxProblem) -> str:
    """A counterexample's variable name in the archive's spelling (fresh copies keep their
    ``__k`` suffix: the value after k steps)."""
    by_name = {s.name: n for s, n in problem.dl_names.items()}
    base, sep, k = name.partition("__")
    return by_name.get(base, base) + (sep + k if sep else "")


def loop_invariant_of(problem: BoxProblem, outcome):
    """The outermost loop's invariant that proved ``outcome`` (a proved Outcome of
    :func:`plan_box_entry`), as a formula: its candidate whose text the outcome names."""
    from ..prove.programs import Box, Connective, Loop, is_first_order
    if outcome.invariant is None:
        return None
    f = problem.problem
    while isinstance(f, Connective) and f.op == "->":
        f = f.args[1]
    if not (isinstance(f, Box) and isinstance(f.program, Loop)):
        return None
    goal = f.post if is_first_order(f.post) else None
    req = CandidateRequest("loop", f.program, goal, (), problem.precondition)
    names = dict(problem.dl_names)
    for c in invariant_candidates(req, problem):
        if to_infix(c.formula, names) == outcome.invariant:
            return c.formula
    return None
