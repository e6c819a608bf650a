"""Verdicts for imported KeYmaera X entries: proved / false / not proved / unknown / unsupported
(/ error).

For an entry ``pre -> [alpha] post`` (see convert.py) with invariant candidate ``J`` (a chain of
parts ``J_1 & ... & J_n``), ``C`` the parameter facts, ``Q_m``/``G_m`` the domain/guards of mode m:

  init              one ODE:  C & pre & Q -> J          loop:  C & pre -> J
  <m>/cuts-init     loop, when the ODE has @invariant cuts D:  C & J & G_m & Q_m -> D
  <m>/step          J (after D) is invariant under x' = f_m & Q_m, the facts C as context: the
                    shared proof search of prove/invariance.py (the rules of skverify check):
                    dW, dI, Darboux (dbx), barrier, differential cuts, and the complete LZZ
                    criterion -- in one worker task per mode (tasks.invariance), with a time
                    budget of INVARIANCE_BUDGET x its limit per obligation
  post              one ODE:  C & Q & J -> post         loop:  C & J -> post

A first-order premise ``H -> B_1 & ... & B_n`` is decided part by part (``H -> B_i``, each with
its own limit, as the Decider splits).  The candidates are tried in order until one is proved,
first with a short limit per obligation (``quick``: QUICK_SHARE x timeout); when none is proved
and no short counterexample run is found (exactly, by LZZ), the candidates that failed by time
limits alone are tried again with the full --timeout (iterative deepening: the time-outs of
hopeless premises cost the short limit, and a provable candidate is reached before them); then
an invariant is generated (generated.py, prove/invgen.py) and checked like the others
(``--no-hints`` drops the given ones first); only when that fails too are runs simulated
(prove/runs.py: numerical integration, the costly search), a certified one making the entry
false.  One budget per entry, ENTRY_BUDGET x timeout of obligations that ended unknown, shared
by its phases -- the given invariants, the guesses, the generator (PHASE_SHARES) -- so that the
time-outs of one phase do not starve the next: a phase may use what no later phase has reserved
(its share not yet spent), and always at least its own share not yet spent.  A phase with
nothing left tries no more candidates, deepening or generation, and the verdict is unknown
(never not proved: not every method was really tried).

Verdicts (of the entry, a claim; its obligations are only the premises of one method):

* ``proved`` -- every premise of one candidate is proved (``methods``: the rule per mode).
* ``false`` -- only with a real counterexample to the problem itself: a state satisfying pre
  (and, for one ODE, the domain: outside it there is no run) that violates post -- the run of
  duration 0; a state from which a real run of short duration violates post
  (tasks.refute_run, exact by the LZZ inward sets); or a run certified exactly by
  prove/runs.py (a closed-form solution: the initial state and the time are shown).
* ``not_proved`` -- every candidate and every method was tried and each failed; the reason
  names the first failing premise (and its state).  A violation seen only in a numerical
  simulation (no closed form) gives this verdict, with "violated in simulation" in the reason
  and the trajectory kept (``Outcome.trajectory``).
* ``unknown`` -- some premise hit a time limit (or was not decided), so not every method was
  really tried.
* ``unsupported`` -- the entry is outside the shape (convert.py gives the construct).
* ``error`` -- the entry does not parse, or an internal error.

A premise that fails (dI, say) means only "not proved by this method": it is never "false".  The
LZZ conditions are exact, so their counterexample is a state where the invariant is really
left -- still no counterexample to the problem (the initial states may never reach it).

One piece (about 900 lines): the planner of one entry (its phases share one time budget) and the
archive driver share the Outcome vocabulary.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Callable

import sympy

from ..backends.base import Result, Verdict, format_value
from ..backends.simplify import split
from ..errors import SpecError
from ..maths.lie import atoms_nnf
from ..obligation import Obligation, Provenance
from ..spec.formula import to_infix
from .abstraction import abstracted_plan
from .boxcheck import plan_box_entry
from .convert import BoxProblem, Candidate, Imported, Skipped, convert_archive
from .outcome import (OUTCOME_FIELDS, VERDICTS, ArchiveError, ArchiveReport, Outcome,
                      kept_outcomes, read_archive)
from .runner import Interrupted, Task, TaskFailed, parallel, run_plans

__all__ = ["Outcome", "ArchiveReport", "plan_entry", "check_archive", "check_imported",
           "kept_outcomes", "ArchiveError", "read_archive",
           "roundtrip_problems", "VERDICTS"]

# the invariance search of one mode may decide obligations for this many times its limit per
# obligation (then the rest are unknown); its worker is killed one limit (+ grace) later
INVARIANCE_BUDGET = 4
# one budget per entry, over all its phases (candidates at the short limit, then at the full
# one, the generator): once its obligations that ended unknown (time limits) have taken this
# many times --timeout, nothing more is tried that could end so (the verdict is then unknown)
ENTRY_BUDGET = 3
# the shares of ENTRY_BUDGET (x --timeout) reserved for each phase, in order: the given
# invariants (@invariant, tactics: their full-limit pass may need LZZ), the guesses (post,
# pre, ...: tried at the short limit, they live on what the others leave), the generator; a
# phase the entry does not have reserves nothing (its share goes to the others)
PHASE_SHARES = (("given", 1.5), ("guesses", 0.0), ("generation", 1.5))
# the short limit per obligation of the first pass over the candidates (and of the generator's
# obligations): this share of --timeout, at least QUICK_MIN_S; the full --timeout only in the
# second pass, for candidates that failed by a time limit alone (iterative deepening)
QUICK_SHARE = 0.1
QUICK_MIN_S = 0.5
# the invariant generator (generated.py) of an entry with no candidate proved: no new stage
# after this many times --timeout, at most what is left of ENTRY_BUDGET (its worker is killed at
# about twice that)
GENERATION_BUDGET = 4
# the short counterexample runs (exact, LZZ's Lie chains) of a problem with this many symbols
# or more (pinned parameters not counted) get one --timeout, fewer get two
SHORT_RUN_SYMBOLS = 5
# a first-order premise H -> B_1 & ... & B_n is decided part by part (H -> B_i) when it has at
# most this many parts (more: as one obligation)
MAX_PARTS = 24


# ------------------------------------------------------------------------------ the plan

@dataclass
class _Premise:
    name: str                 # init, post, ode1/step, ...
    ok: bool
    definite: bool = False    # failed for sure (a counterexample, or an exact LZZ refutation)
    reason: str = ""
    cex: dict | None = None
    method: str | None = None
    backends: tuple = ()
    unknown: bool = False     # not decided (a time limit, a solver that gave up)


def _joined(ob_id: str, parts: list) -> Result:
    """The result of an obligation from those of its parts (``_Planner.first_order``): proved
    when every part is; else a part's counterexample (a state of the hypothesis violating that
    part violates the whole), else an error, else unknown."""
    if len(parts) == 1:
        return parts[0]
    backend = "+".join(sorted({b for r in parts for b in r.backend.split("+")} - {"-"})) or "-"
    seconds = sum(r.seconds for r in parts)
    if all(r.verdict is Verdict.PROVED for r in parts):
        return Result(ob_id, backend, Verdict.PROVED, None,
                      f"each of its {len(parts)} parts proved", seconds)
    for v in (Verdict.REFUTED, Verdict.ERROR, Verdict.UNKNOWN):
        bad = next((r for r in parts if r.verdict is v), None)
        if bad is not None:
            n = parts.index(bad) + 1
            return Result(ob_id, bad.backend, v, bad.counterexample,
                          f"part {n} of {len(parts)}: {bad.reason}", seconds)
    return parts[0]  # pragma: no cover - every verdict is one of the above


def _last_line(text) -> str:
    lines = [ln for ln in str(text).strip().splitlines() if ln.strip()]
    return lines[-1].strip() if lines else str(text)


def _result_of(value, ob_id: str) -> Result:
    if isinstance(value, Result):
        return value
    if isinstance(value, TaskFailed):
        if value.kind == "timeout":
            return Result(ob_id, "-", Verdict.UNKNOWN, None,
                          f"time limit exceeded ({value.detail:.0f} s): worker killed")
        return Result(ob_id, "-", Verdict.ERROR, None, f"task failed: {_last_line(value.detail)}")
    return Result(ob_id, "-", Verdict.ERROR, None, f"unexpected task value {value!r}")


class _Planner:
    def __init__(self, imp: Imported, backend: str, timeout: float, use_lzz: bool,
                 generate: bool = True):
        self.imp = imp
        self.generate = generate          # no candidate proved: generate one (generated.py)
        self.backend = backend
        self.timeout = timeout
        self.use_lzz = use_lzz
        self.C = imp.facts
        self.gens = imp.symbols
        self.names = {s: imp.dl_names.get(s, s.name) for s in imp.symbols}
        self.backends_used: set = set()
        self.unknown_spent = 0.0          # seconds of this entry's obligations that ended unknown
        self.phase = "given"              # the phase now running (PHASE_SHARES)
        self.spent = {name: 0.0 for name, _ in PHASE_SHARES}   # unknown seconds per phase
        self.skipped: list = []           # candidates not tried (ENTRY_BUDGET used up)
        self.gave_up: list = []           # phases cut short for want of budget (verdict unknown)
        self.deep: set = set()            # the candidates (numbers) tried with every rule
        self.quick = min(timeout, max(QUICK_MIN_S, QUICK_SHARE * timeout))
        self.printed: dict = {}           # formula -> its text (text)

    # -- helpers -------------------------------------------------------------------------
    def text(self, f) -> str:
        """``f`` printed with the archive's names, once per formula (descriptions and reasons
        print the same invariants again)."""
        out = self.printed.get(f)
        if out is None:
            out = self.printed[f] = to_infix(f, self.names)
        return out

    def cex_text(self, cex) -> dict | None:
        if not cex:
            return None
        by_name = {s.name: self.names[s] for s in self.imp.symbols}
        return {by_name.get(k, k): format_value(v) for k, v in cex.items()}

    def ob(self, oid: str, formula, description: str, premise: str, kind: str,
           mode: str | None = None) -> Obligation:
        return Obligation(id=f"{self.imp.spec_name}/{oid}", formula=formula,
                          description=description,
                          provenance=Provenance("kyx", lemma=self.imp.spec_name, premise=premise,
                                                mode=mode),
                          kind=kind)

    def spend(self, seconds: float) -> None:
        """``seconds`` of obligations that ended unknown, charged to the running phase."""
        self.unknown_spent += seconds
        self.spent[self.phase] += seconds

    def has_phase(self, name: str) -> bool:
        if name == "generation":
            return self.generate
        return any(c.given == (name == "given") for c in self.imp.candidates)

    def left(self) -> float:
        """Seconds of ENTRY_BUDGET the running phase may still spend in obligations that end
        unknown: what the later phases (of this entry) have not reserved -- their shares not
        yet spent -- and at least the phase's own share not yet spent (so that the time-outs
        of an earlier phase never take a later phase's share)."""
        names = [name for name, _ in PHASE_SHARES]
        own = {name: share * self.timeout - self.spent[name] for name, share in PHASE_SHARES}
        later = names[names.index(self.phase) + 1:]
        reserved = sum(max(0.0, own[q]) for q in later if self.has_phase(q))
        return max(own[self.phase], ENTRY_BUDGET * self.timeout - self.unknown_spent - reserved)

    def check_task(self, ob: Obligation, limit: float | None = None) -> Task:
        """The task that decides ``ob`` within ``limit`` (default --timeout; a shorter one is
        also the obligation's own ``time_limit``, which a ``--decider`` honours)."""
        limit = self.timeout if limit is None else limit
        if limit < self.timeout:
            ob = dataclasses.replace(ob, time_limit=limit)
        return Task("stationkeep_cli.kyximport.tasks:check", (ob, self.backend, limit),
                    limit, label=ob.id)

    def first_order(self, obs: list, limit: float | None = None):
        """Sub-plan: the first-order obligations ``obs`` decided part by part (``H -> B & C`` as
        ``H -> B`` and ``H -> C``, the Decider's split: each part a task with its own time
        limit, so that one hard conjunct does not hide the easy ones behind one time-out);
        returns one Result per obligation (``_joined``)."""
        tasks, spans = [], []
        for ob in obs:
            parts = split(ob.formula)
            if not 1 < len(parts) <= MAX_PARTS:
                parts = [ob.formula]
            pieces = [ob] if len(parts) == 1 else [
                dataclasses.replace(ob, id=f"{ob.id}/part{i}", formula=f)
                for i, f in enumerate(parts, start=1)]
            spans.append((len(tasks), len(tasks) + len(pieces)))
            tasks += [self.check_task(o, limit) for o in pieces]
        values = yield tasks
        results = []
        for ob, (a, b) in zip(obs, spans):
            parts = [_result_of(v, t.label) for v, t in zip(values[a:b], tasks[a:b])]
            for r in parts:
                if r.verdict is Verdict.UNKNOWN:
                    self.spend(r.seconds or (limit or self.timeout))
            results.append(_joined(ob.id, parts))
        return results

    def note(self, r: Result):
        if r.backend and r.backend not in ("-", "lzz"):
            self.backends_used.update(b for b in r.backend.split("+")
                                      if b in ("z3", "cvc5", "qepcad"))

    def premise_from(self, name: str, r: Result, method: str | None = None) -> _Premise:
        self.note(r)
        if r.verdict is Verdict.PROVED:
            return _Premise(name, True, method=method)
        definite = r.verdict is Verdict.REFUTED
        return _Premise(name, False, definite, r.reason, self.cex_text(r.counterexample),
                        method, unknown=r.verdict is Verdict.UNKNOWN)

    # -- premises ------------------------------------------------------------------------
    def start(self, mode=None):
        """Where a run can start: the precondition, and for one ODE its domain."""
        imp = self.imp
        if imp.loop:
            return sympy.And(self.C, imp.pre)
        return sympy.And(self.C, imp.pre, imp.modes[0].domain)

    def invariance(self, cand: Candidate, mode, prefix: str, limit: float, deep: bool):
        """Sub-plan: is the candidate (with the mode's cuts) invariant in ``mode``?  Decided by
        the shared proof search (prove/invariance.py: dW, dI, dbx, barrier, differential cuts,
        LZZ), the same rules as ``skverify check``, run in one worker task (tasks.invariance:
        building its obligations can take long, and must not hold up the parent), each
        obligation with ``limit``, the search with INVARIANCE_BUDGET x limit (at most what is
        left of the entry's budget, at least one limit; its worker is killed then: every
        obligation it decides ends by then, only building them may go on); not ``deep``: the
        cheap rules only (a failure is then unknown: LZZ is left for the second pass).
        Returns a _Premise."""
        from ..prove.invariance import ODE
        imp = self.imp
        chain = tuple(mode.cuts) + tuple(cand.parts) if imp.loop else tuple(cand.parts)
        S = sympy.And(*chain)
        name = f"{mode.name}/step"
        # the pinned parameters (convert.py: substituted, in their conjunct u = c alone) are no
        # dimension of the problem: not in the ring of its Lie derivatives and LZZ conditions
        ode = ODE(field=dict(mode.field), domain=mode.domain,
                  context=imp.without_pins(self.C), gens=imp.ring, mode=mode.name)
        prov = Provenance("kyx", lemma=imp.spec_name, premise=name, mode=mode.name)
        budget = min(INVARIANCE_BUDGET * limit, max(limit, self.left()))
        task = Task("stationkeep_cli.kyximport.tasks:invariance",
                    (ode, S, f"{imp.spec_name}/{prefix}/{mode.name}", prov, self.backend,
                     limit, budget, "auto" if deep else "cheap"),
                    budget, label=f"{prefix}/{mode.name}/step")
        (out,) = yield [task]
        if isinstance(out, TaskFailed):
            if out.kind == "timeout":
                self.spend(task.limit)
            r = _result_of(out, f"{prefix}/{mode.name}/step")
            return _Premise(name, False, False, f"invariance search: {r.reason}",
                            unknown=out.kind == "timeout")
        self.backends_used.update(out["backends"])
        self.spend(out["unknown_seconds"])
        if out["proved"]:
            return _Premise(name, True, method=out["rule"])
        if out["left_at"] is not None:
            ob_id, cex = out["left_at"]
            which = ("the flow leaves the invariant at once from this state of the invariant"
                     if ob_id.endswith("inward") else
                     "the flow reaches this state outside the invariant from inside it")
            return _Premise(name, False, True, f"not invariant (LZZ, exact): {which}",
                            self.cex_text(cex), "lzz")
        cex = next((f[4] for f in out["failures"] if f[4]), None)
        reason = self._failure_text(out["failures"]) or "no rule applies"
        if not deep:
            reason += "; LZZ not tried yet"
        return _Premise(name, False, False, f"not shown invariant: {reason}",
                        self.cex_text(cex), unknown=out["unknown"] or not deep)

    def _failure_text(self, failures) -> str:
        """Each rule tried and its first failing premise (states in the archive's names)."""
        parts = []
        for rule, ob_id, verdict, reason, cex in failures:
            if ob_id is None:
                parts.append(f"{rule}: {reason}")
                continue
            short = "/".join(ob_id.rsplit("/", 2)[-2:])
            if cex:
                parts.append(f"{rule}: {short} fails at {_cex_line(self.cex_text(cex))}")
            elif verdict == "REFUTED":
                parts.append(f"{rule}: {short} fails")
            else:
                parts.append(f"{rule}: {short} {verdict.lower()} ({_last_line(reason)})")
        return "; ".join(parts)

    def candidate(self, cand: Candidate, n: int, deep: bool = False, first_order: bool = True,
                  phase: str | None = None):
        """Sub-plan: every premise of one candidate (``first_order`` False: its first-order
        premises are known to hold); at first (not ``deep``) each obligation with the short
        limit ``quick`` and the cheap invariance rules only, ``deep``: the full --timeout and
        every rule (LZZ too); ``phase`` (PHASE_SHARES) is charged with its time-outs (default:
        given or guesses).  Returns (ok, [failed _Premise], methods)."""
        imp = self.imp
        limit = self.timeout if deep else self.quick
        self.phase = phase or ("given" if cand.given else "guesses")
        if deep:
            self.deep.add(n)
        prefix = f"c{n}"
        J = cand.invariant
        Q = imp.modes[0].domain if not imp.loop else sympy.true
        init = self.ob(f"{prefix}/init", sympy.Implies(self.start(), J),
                       f"the initial states satisfy the invariant {self.text(J)}", "init",
                       "implication")
        post = self.ob(f"{prefix}/post", sympy.Implies(sympy.And(self.C, Q, J), imp.post),
                       f"the invariant implies the postcondition {self.text(imp.post)}", "post",
                       "implication")
        extra = []
        for m in imp.modes:
            if imp.loop and m.cuts:
                extra.append(self.ob(
                    f"{prefix}/{m.name}/cuts-init",
                    sympy.Implies(sympy.And(self.C, J, *m.guards, m.domain), sympy.And(*m.cuts)),
                    f"the @invariant cuts of {m.name} hold when it starts", f"{m.name}/cuts-init",
                    "implication", m.name))
        simple = [init, post] + extra if first_order else []

        def simple_plan():
            results = yield from self.first_order(simple, limit)
            return [self.premise_from(o.provenance.premise, r) for o, r in zip(simple, results)]

        # the first-order premises first: when one fails, the invariance searches (the costly
        # part) would not make the candidate proved
        premises = yield from simple_plan()
        if all(p.ok for p in premises):
            premises += yield from parallel([self.invariance(cand, m, prefix, limit, deep)
                                             for m in imp.modes])
        failed = [p for p in premises if not p.ok]
        methods = {p.name.split("/")[0]: p.method for p in premises if p.name.endswith("/step")}
        return not failed, failed, methods

    def zero_run(self):
        """Sub-plan: the run of duration 0 (no loop iteration / an ODE run of length 0)."""
        imp = self.imp
        if imp.sequence:
            what = ("a state satisfying the precondition, every domain and every test "
                    "violates the postcondition (the run of duration 0)")
        elif imp.loop:
            what = ("a state satisfying the precondition violates the postcondition (zero loop "
                    "iterations)")
        else:
            what = ("a state satisfying the precondition and the domain violates the "
                    "postcondition (the run of duration 0)")
        ob = self.ob("refute/zero", sympy.Implies(imp.zero_start, imp.post),
                     "the precondition implies the postcondition where a run starts",
                     "refute-zero", "implication")
        (v,) = yield [self.check_task(ob)]
        r = _result_of(v, ob.id)
        self.note(r)
        if r.verdict is Verdict.UNKNOWN:
            self.spend(r.seconds or self.timeout)
        return r, what

    def short_runs(self):
        """Sub-plan: a real counterexample run of short duration in some mode."""
        imp = self.imp
        tasks = []
        # the Lie chains of many symbols are rarely built in time (a 6-variable one ran into
        # its 10 s limit on every entry): one --timeout from SHORT_RUN_SYMBOLS on
        limit = (2 if len(imp.ring) < SHORT_RUN_SYMBOLS else 1) * self.timeout
        for m in imp.modes:
            start = sympy.And(imp.pre, *m.guards) if imp.loop else imp.pre
            prov = Provenance("kyx", lemma=imp.spec_name, premise="refute-run", mode=m.name)
            tasks.append(Task("stationkeep_cli.kyximport.tasks:refute_run",
                              (f"{imp.spec_name}/refute/{m.name}",
                               f"no run of {m.name} from the precondition leaves the "
                               f"postcondition at once", prov, dict(m.field), tuple(self.gens),
                               start, m.domain, sympy.And(*m.after), imp.post, self.backend,
                               self.timeout), limit, label=f"refute/{m.name}"))
        values = yield tasks
        for m, v in zip(imp.modes, values):
            r = _result_of(v, m.name)
            self.note(r)
            if r.verdict is Verdict.REFUTED:
                return m, r
        return None, None

    def runs(self, exact: bool = False):
        """Sub-plan: a run found by prove/runs.py in some mode (one iteration of a loop, from
        the precondition and the mode's guards, ending where its tests hold).  Returns
        (mode, RunCounterexample) -- a certified one first -- or (None, None).  The search has
        --timeout while the entry's budget lasts, then what is left of it (at least twice the
        short limit).  ``exact``: only the exact solutions of modes whose field has a closed
        form (no simulation), with the short limit -- cheap, so it runs before the costly
        phases."""
        imp = self.imp
        tasks = []
        names = dict(self.names)
        limit = self.quick if exact else min(self.timeout, max(2 * self.quick, self.left()))
        for m in imp.modes:
            if imp.loop:
                start = sympy.And(self.C, imp.pre, *m.guards)
                post = sympy.Implies(sympy.And(*m.after), imp.post)
            else:
                start, post = sympy.And(self.C, imp.pre), imp.post
            prov = Provenance("kyx", lemma=imp.spec_name, premise="refute-run", mode=m.name)
            tasks.append(Task("stationkeep_cli.kyximport.tasks:violating_run",
                              (f"{imp.spec_name}/run/{m.name}", prov, dict(m.field),
                               tuple(self.gens), start, m.domain, post, names, self.backend,
                               limit, 0, not exact), 1.5 * limit, label=f"run/{m.name}",
                              on_timeout=lambda limit: None))
        values = yield tasks
        found = [(m, v) for m, v in zip(imp.modes, values)
                 if v is not None and not isinstance(v, TaskFailed)]
        for m, v in found:
            if v.certified:
                return m, v
        return found[0] if found else (None, None)

    # -- the whole entry -----------------------------------------------------------------
    def plan(self):
        """The plan of the entry: refutation at time 0 and the candidates, then a run."""
        imp = self.imp
        base = dict(entry=imp.entry, index=imp.index, spec_name=imp.spec_name, kind=imp.kind)
        if not imp.candidates:
            return Outcome(verdict="not_proved", reason="no invariant candidate", **base)
        first = imp.candidates[0]
        if imp.premises:
            failed = yield from self.entry_premises(base)
            if failed is not None:
                return failed
        (zero, what), first_res = yield from parallel([self.zero_run(),
                                                        self.candidate(first, 1)])
        if zero.verdict is Verdict.REFUTED:
            return Outcome(verdict="false", reason=what, time="0",
                           counterexample=self.cex_text(zero.counterexample),
                           premise="refute/zero", backend=self._backend_text(), **base)
        tried, winner = yield from self._later_candidates(first, first_res)
        if winner is not None:
            return self._proved(winner, tried, base)
        # no candidate: is the problem false after all?  A short run first (exact and cheap),
        # then a generated invariant, then simulated runs (numerical integration, costly)
        refuted, _ = yield from self._counterexample_run(base, simulate=False, exact=True)
        if refuted is not None:
            return refuted
        winner = yield from self._deepened(tried, given=True)
        if winner is not None:
            return self._proved(winner, tried, base)
        why = ""
        if self.generate:
            gen, why = yield from self._generated(tried)
            if gen is not None:
                out = self._proved(gen, tried, base)
                given = [c for c, _ in tried if c.given]
                if given:
                    out.reason += (f"; the given invariant {self.text(given[0].invariant)} "
                                   f"({given[0].source}) is not shown inductive")
                return out
        # the guesses with every rule last (their atoms were the generator's first candidates)
        winner = yield from self._deepened(tried, given=False)
        if winner is not None:
            return self._proved(winner, tried, base)
        refuted, sim = yield from self._counterexample_run(base, short=False)
        if refuted is not None:
            return refuted
        out = self._not_proved(tried, sim, base)
        if why and why not in out.reason:
            out.reason += f"; {why}"
        return out

    def entry_premises(self, base: dict):
        """Sub-plan: the entry's own premises (convert.Imported.premises: its divisors are
        non-zero, reciprocals.py), decided first at the full --timeout; None when all are
        proved, else the outcome (not proved, or unknown on a time limit): no candidate is
        proved on an assumed fact."""
        obs = [self.ob(f"premise/{name}", f, description, f"premise/{name}", "implication")
               for name, f, description in self.imp.premises]
        results = yield from self.first_order(obs)
        for ob, r in zip(obs, results):
            p = self.premise_from(ob.provenance.premise, r)
            if not p.ok:
                detail = f" at {_cex_line(p.cex)}" if p.cex else ""
                return Outcome(verdict="unknown" if p.unknown else "not_proved",
                               reason=f"{ob.description}: not shown ({p.reason}){detail}",
                               premise=p.name, counterexample=p.cex,
                               backend=self._backend_text(), **base)
        return None

    def _generated(self, tried: list):
        """Sub-plan: no candidate is proved and no counterexample found: an invariant generated
        by prove/invgen.py (generated.py, in a worker, GENERATION_BUDGET x timeout at most, and
        no more than is left of the entry's budget; its obligations at the short limit), then
        checked like every candidate; returns (it when proved -- it joins imp.candidates -- or
        None, why not)."""
        from .generated import generated_candidate
        self.phase = "generation"
        budget = min(GENERATION_BUDGET * self.timeout, self.left())
        if budget < self.quick:
            self.gave_up.append(f"no invariant generated: {self.unknown_spent:.0f} s of time "
                                f"limits already spent")
            return None, self.gave_up[-1]
        task = Task("stationkeep_cli.kyximport.generated:generated_task",
                    (self.imp, self.backend, self.quick, budget),
                    2 * budget + self.timeout, label="generated")
        (out,) = yield [task]
        if isinstance(out, TaskFailed):
            if out.kind == "timeout":
                self.spend(task.limit)
                self.gave_up.append("the invariant generator ran out of time")
            return None, f"the invariant generator did not finish ({out.kind})"
        self.spend(out.get("unknown_seconds", 0.0))
        if out.get("cut_short"):         # not every candidate of it was decided: unknown
            self.gave_up.append("the invariant generator was stopped by its time budget")
        elif out.get("unknown_seconds", 0.0) > 0:    # some of its premises hit a time limit
            self.gave_up.append("some of the invariant generator's obligations hit their "
                                "time limit")
        cand = generated_candidate(out)
        if cand is None:
            return None, f"no invariant generated: {out['reason']}"
        self.imp.candidates.append(cand)
        n = len(self.imp.candidates)
        # its parts were proved by the generator at the short limit: the cheap rules at that
        # limit first, every rule at the full one only when they do not suffice
        res, first_order = (False, [], None), True
        if all("lzz" not in rule for proofs in out.get("proofs", ()) for rule in proofs.values()):
            res = yield from self.candidate(cand, n, phase="generation")
            first_order = _worth_deepening(res[1])
        if not res[0] and first_order is not None:
            res = yield from self.candidate(cand, n, deep=True, phase="generation",
                                            first_order=first_order)
        tried.append((cand, res))
        return (cand, "") if res[0] else (None, "the generated invariant is not proved here")

    def _backend_text(self) -> str:
        """The backends that decided this entry's obligations so far, joined by ``+``."""
        return "+".join(sorted(self.backends_used)) or "-"

    def _later_candidates(self, first: Candidate, first_res):
        """Sub-plan: the candidates after the first, in order, at the short limit, until one is
        proved or ENTRY_BUDGET is spent; returns ([(candidate, result)], the proved one or
        None)."""
        imp = self.imp
        tried = [(first, first_res)]
        winner = first if first_res[0] else None
        for n, cand in enumerate(imp.candidates[1:], start=2):
            if winner is not None:
                break
            self.phase = "given" if cand.given else "guesses"
            if self.left() <= 0:
                self.skipped = imp.candidates[n - 1:]
                break
            res = yield from self.candidate(cand, n)
            tried.append((cand, res))
            if res[0]:
                winner = cand
        return tried, winner

    def _deepened(self, tried: list, given: bool):
        """Sub-plan (iterative deepening): the candidates of ``tried`` (the given ones, or the
        guesses) that failed in the first pass by time limits or untried rules alone (no
        premise failed for sure) again, in order, each obligation with the full --timeout and
        every rule, while the entry's budget lasts; ``tried`` gets their new results.  Returns
        the proved one or None."""
        for i, (cand, (ok, failed, _)) in enumerate(tried):
            n = self.imp.candidates.index(cand) + 1
            first_order = _worth_deepening(failed) if failed else None
            if cand.given != given or n in self.deep or first_order is None or \
                    not any(p.unknown for p in failed):
                continue
            self.phase = "given" if given else "guesses"
            if self.left() <= 0:
                self.gave_up.append(f"not retried with the full time limit: "
                                    f"{self.unknown_spent:.0f} s of time limits already spent")
                return None
            res = yield from self.candidate(cand, n, deep=True, first_order=first_order)
            tried[i] = (cand, res)
            if res[0]:
                return cand
        return None

    def _proved(self, winner: Candidate, tried: list, base: dict) -> Outcome:
        """The outcome of an entry whose candidate ``winner`` is proved."""
        imp = self.imp
        ok, _, methods = next(r for c, r in tried if c is winner)
        note = "" if winner.given else " (a guess: the entry gives no invariant)"
        return Outcome(verdict="proved", backend=self._backend_text(),
                       invariant=self.text(winner.invariant),
                       invariant_source=winner.source + note, methods=methods,
                       candidate=imp.candidates.index(winner),
                       reason=f"invariant {self.text(winner.invariant)} from {winner.source}",
                       **base)

    def _counterexample_run(self, base: dict, short: bool = True, simulate: bool = True,
                            exact: bool = False):
        """Sub-plan: a real counterexample run (``short``: of short duration, exactly by LZZ;
        ``simulate``: by prove/runs.py, certified when the ODE has a closed form; ``exact``
        instead: only the exact solutions of closed forms, cheaply); returns (a false Outcome
        or None, the (mode, run) seen violating post in simulation only, or None)."""
        imp = self.imp
        if imp.sequence or imp.over_approximates:   # its runs are not the entry's
            return None, None
        short = short and self.use_lzz
        searched = simulate or exact
        subs = ([self.short_runs()] if short else []) + \
            ([self.runs(exact=exact)] if searched else [])
        found = list((yield from parallel(subs))) if subs else []
        m, r = found.pop(0) if short else (None, None)
        rm, run = found.pop(0) if searched else (None, None)
        if rm is not None and run.certified:
            # a time-rescaled field (convert: its premise 'L > 0' proved) reaches the same
            # states at other times: the state is a real counterexample, the time is not
            rescaled = any(name.startswith("rescaled/") for name, *_ in imp.premises)
            when = (f"{run.time} in the rescaled time of {rm.name} (the original run reaches "
                    f"the same state at another time)") if rescaled else str(run.time)
            return Outcome(verdict="false", backend=self._backend_text(),
                           reason=(f"a real counterexample run of {rm.name}: "
                                   f"{run.reason}"
                                   + (" (times in the rescaled time)" if rescaled else "")),
                           counterexample={k: format_value(v) for k, v in run.state.items()},
                           time=when, premise=f"run/{rm.name}", **base), None
        sim = (rm, run) if rm is not None else None
        if m is not None:
            return Outcome(verdict="false", backend=self._backend_text(),
                           reason=(f"from this state (precondition"
                                   f"{', guards' if imp.loop and m.guards else ''} and domain "
                                   f"hold) the flow of mode {m.name} violates the postcondition "
                                   f"for every duration in some (0, delta), staying in the "
                                   f"domain: a real counterexample run"),
                           counterexample=self.cex_text(r.counterexample),
                           time="every t in some (0, delta)",
                           premise=f"refute/{m.name}", **base), sim
        return None, sim

    def _not_proved(self, tried: list, sim, base: dict) -> Outcome:
        """The outcome when no candidate is proved and no real counterexample was found."""
        imp = self.imp
        given = [(c, r) for c, r in tried if c.given]
        errors = [p for _, (_, failed, _) in tried for p in failed if "task failed" in p.reason]
        report = given[0] if given else tried[0]
        cand, (_, failed, _) = report
        p = _pick(failed)
        detail = f"{p.name}: {p.reason}" if p.reason else p.name
        if p.cex:
            detail += f" at {_cex_line(p.cex)}"
        if errors and not given:
            verdict = "error"
        elif sim is None and (self.skipped or self.gave_up or
                              any(q.unknown for _, (_, f, _) in tried for q in f)):
            verdict = "unknown"
        else:
            verdict = "not_proved"
        reason = self._not_proved_reason(cand, bool(given), tried, detail)
        trajectory = None
        cex, premise = p.cex, p.name
        if sim is not None:
            rm, run = sim
            reason = f"{run.reason} (in {rm.name}); {reason}"
            trajectory = [[round(t, 9), vals] for t, vals in run.trajectory or []]
            cex, premise = {k: format_value(v) for k, v in run.state.items()}, f"run/{rm.name}"
        return Outcome(verdict=verdict, reason=reason, backend=self._backend_text(),
                       invariant=self.text(cand.invariant), invariant_source=cand.source,
                       premise=premise, counterexample=cex, trajectory=trajectory,
                       candidate=imp.candidates.index(cand), **base)

    def _not_proved_reason(self, cand: Candidate, given: bool, tried: list, detail: str) -> str:
        """Why the reported candidate failed (and how many candidates were not tried)."""
        if given:
            reason = f"invariant {self.text(cand.invariant)} ({cand.source}) not shown inductive: {detail}"
        else:
            guesses = ", ".join(c.source.replace(" (guess)", "") for c, _ in tried)
            reason = (f"no invariant given; none of the guesses ({guesses}) is shown "
                      f"inductive; {cand.source.replace(' (guess)', '')}: {detail}")
        for note in self.gave_up:
            reason += f"; {note}"
        if self.skipped:
            reason += (f"; {len(self.skipped)} more {'candidate' if len(self.skipped) == 1 else 'candidates'} not tried: "
                       f"{self.unknown_spent:.0f} s of time limits already spent")
        return reason


def _pick(failed: list) -> _Premise:
    """The most informative failing premise: a definite failure with a state first."""
    for p in failed:
        if p.definite and p.cex:
            return p
    for p in failed:
        if p.definite:
            return p
    return failed[0]


def _worth_deepening(failed: list) -> bool | None:
    """Whether a candidate whose premises ``failed`` (in a short pass) is worth a deep one, and
    how: None when a premise failed for sure (a counterexample, an exact LZZ refutation: no
    rule or limit can prove it), else ``first_order`` -- False when only the invariance steps
    failed (init and post, proved, are not decided again; with no failed premise at all,
    everything is decided again)."""
    if any(p.definite for p in failed):
        return None
    return not failed or not all(p.name.endswith("/step") for p in failed)


def _cex_line(cex: dict | None) -> str:
    return ", ".join(f"{k}={v}" for k, v in (cex or {}).items())


def plan_entry(imp: Imported, *, backend: str = "z3", timeout: float = 10.0,
               use_lzz: bool | None = None, generate: bool = True):
    """The plan (a generator, see runner.py) that decides one imported entry (``generate``:
    when no candidate is proved, the invariant generator runs)."""
    if use_lzz is None:
        from .tasks import lzz_available
        use_lzz = lzz_available()
    plan = _Planner(imp, backend, timeout, use_lzz, generate).plan()
    if imp.abstraction:         # its reason names it; no "false" when it over-approximates
        return abstracted_plan(plan, imp)
    return plan


def _box_plan(problem: BoxProblem, backend: str, timeout: float, hints: bool = True):
    """The plan of a box-fragment entry (boxcheck.py), its outcome as an :class:`Outcome`."""
    fields = yield from plan_box_entry(problem, backend=backend, timeout=timeout, hints=hints,
                                       budget_s=ENTRY_BUDGET * timeout)
    return Outcome(**fields)


# ---------------------------------------------------------------------- spec round trip

def roundtrip_problems(imp: Imported, candidate: Candidate | None = None) -> list[str]:
    """Load the spec that import writes and compare it with what the checker decides:
    differences (empty when the spec says the same thing)."""
    from ..spec.model import build_model
    from ..spec.loader import load_spec_text
    text = imp.spec_yaml(candidate)
    try:
        model = build_model(load_spec_text(text, f"<{imp.spec_name}.yaml>"))
    except SpecError as exc:
        return [f"the spec does not load: {exc}"]
    out = []

    def same(a, b) -> bool:
        """Equal after normalisation (every comparison p ~ 0, p expanded; NNF): the printer
        and the spec parser keep the structure, so nothing weaker is needed."""
        return a == b or atoms_nnf(a) == atoms_nnf(b)

    by_name = {s.name: s for s in imp.symbols}
    for m in imp.modes:
        mm = model.modes.get(m.name)
        if mm is None:
            out.append(f"mode {m.name} missing")
            continue
        for x, rhs in m.field.items():
            got = {s.name: e for s, e in mm.field.items()}.get(x.name)
            if got is None or sympy.expand(got - rhs) != 0:
                out.append(f"{m.name}: {x.name}' = {got} instead of {rhs}")
        for p in imp.params:
            got = {s.name: e for s, e in mm.field.items()}.get(p.name)
            if got is None or got != 0:
                out.append(f"{m.name}: parameter {p.name} changes ({got})")
        if not same(mm.domain, m.domain):
            out.append(f"{m.name}: domain {mm.domain} instead of {m.domain}")
    if not same(model.coherence, imp.coherence):
        out.append(f"coherence {model.coherence} instead of {imp.coherence}")
    prop = model.safety.get("problem")
    cand = candidate or imp.candidates[0]
    if prop is None:
        out.append("safety property missing")
    else:
        for key, want in (("init", imp.spec_init), ("invariant", cand.invariant),
                          ("post", imp.post)):
            if not same(getattr(prop, key), want):
                out.append(f"{key}: {getattr(prop, key)} instead of {want}")
    if set(by_name) != {v.name for v in model.variables}:
        out.append("variables differ")
    return out


# ------------------------------------------------------------------------ the archive

def _ended_unknown(value) -> bool:
    """Did a task's obligation(s) end unknown (a time limit, a solver that gave up)?"""
    if isinstance(value, TaskFailed):
        return value.kind == "timeout"
    if isinstance(value, Result):
        return value.verdict is Verdict.UNKNOWN
    if isinstance(value, list):
        return any(isinstance(v, Result) and v.verdict is Verdict.UNKNOWN for v in value)
    return False


def _skipped_outcome(s: Skipped) -> Outcome:
    return Outcome(entry=s.entry, index=s.index, verdict=s.verdict, reason=s.reason, kind=s.kind)


def _restored(fields: dict, it) -> Outcome:
    """A kept outcome (entry_cache.py) as the outcome of item ``it`` (its name and position)."""
    out = Outcome(**{k: v for k, v in fields.items() if k in OUTCOME_FIELDS})
    old = out.spec_name
    out.entry, out.index, out.kind = it.entry, it.index, it.kind
    out.spec_name = getattr(it, "spec_name", None)
    if old and out.spec_name and old != out.spec_name:
        out.reason = out.reason.replace(f"{old}/", f"{out.spec_name}/")
    out.seconds = out.cpu_seconds = out.unknown_cpu_seconds = 0.0
    out.cached = True
    return out


def _kept(outcome: Outcome) -> dict:
    """The fields of an outcome worth keeping (entry_cache.py)."""
    fields = dataclasses.asdict(outcome)
    for k in ("seconds", "cpu_seconds", "unknown_cpu_seconds", "cached"):
        fields.pop(k, None)
    return fields


class _Kept:
    """The entry cache as check_imported uses it: the two keys of every item, hits, stores."""

    def __init__(self, cache, items: list, text_keys: list | None):
        from .entry_cache import problem_key
        self.cache = cache
        n = len(items)
        tkeys = text_keys if cache is not None and text_keys and len(text_keys) == n else None
        self.keys = {}
        for i, it in enumerate(items):
            pkey = (problem_key(it, cache.salt) if cache is not None and
                    isinstance(it, (Imported, BoxProblem)) else None)
            self.keys[it.index] = (tkeys[i] if tkeys else None, pkey)

    def look_up(self, it) -> Outcome | None:
        if self.cache is None:
            return None
        tkey, pkey = self.keys[it.index]
        fields = self.cache.get(tkey)
        if fields is None:
            fields = self.cache.get(pkey)
            if fields is not None:
                self.cache.put([tkey], fields)
        if fields is None:
            return None
        self.cache.hits += 1
        return _restored(fields, it)

    def keep(self, key, outcome: Outcome, skipped: bool = False) -> None:
        from .entry_cache import KEPT
        if self.cache is None or not (outcome.verdict in KEPT or skipped):
            return
        self.cache.put(self.keys.get(key, (None, None)), _kept(outcome))


def _plans_of(items: list, kept: _Kept, outcomes: dict, backend: str, timeout: float,
              hints: bool, use_lzz, generate: bool) -> dict:
    """The plan of every item not skipped and not kept from an earlier run."""
    from .generated import without_hints
    plans = {}
    for it in items:
        if isinstance(it, Skipped):
            outcomes[it.index] = _skipped_outcome(it)
            kept.keep(it.index, outcomes[it.index], skipped=True)
            continue
        hit = kept.look_up(it)
        if hit is not None:
            outcomes[it.index] = hit
            continue
        if isinstance(it, BoxProblem):
            plans[it.index] = _box_plan(it, backend, timeout, hints)
            continue
        if not hints:
            it = without_hints(it)
        plans[it.index] = plan_entry(it, backend=backend, timeout=timeout, use_lzz=use_lzz,
                                     generate=generate)
    return plans


def check_imported(items: list, *, jobs: int = 1, timeout: float = 10.0, backend: str = "z3",
                   on_done: Callable[[Outcome], None] | None = None,
                   use_lzz: bool | None = None, inline: bool = False,
                   decider=None, hints: bool = True,
                   generate: bool = True, cache=None,
                   text_keys: list | None = None) -> tuple[list, bool]:
    """Imported/Skipped items -> ([Outcome] in archive order, interrupted?).  ``decider``: a
    ``backends.Decider`` that decides the single obligations (runner.run_plans).  ``hints``
    False: every @invariant and tactic invariant is ignored (generated.without_hints);
    ``generate``: the invariant generator runs for entries with no candidate proved.
    ``cache``: an ``entry_cache.EntryCache`` whose salt names these options (``text_keys``:
    the items' text keys, ``entry_cache.text_keys``): kept outcomes are not decided again,
    new ones are kept."""
    outcomes: dict = {}
    kept = _Kept(cache, items, text_keys)
    plans = _plans_of(items, kept, outcomes, backend, timeout, hints, use_lzz, generate)
    by_index = {it.index: it for it in items}
    if on_done is not None:
        for o in sorted(outcomes.values(), key=lambda o: o.index):
            on_done(o)

    unknown_cpu: dict = {}

    def task_done(key, task, value, seconds, cpu):
        if isinstance(value, dict) and "unknown_seconds" in value:
            unknown_cpu[key] = unknown_cpu.get(key, 0.0) + min(cpu, value["unknown_seconds"])
        elif _ended_unknown(value):
            unknown_cpu[key] = unknown_cpu.get(key, 0.0) + cpu

    def done(key, outcome, seconds, cpu):
        outcome.seconds = seconds
        outcome.cpu_seconds = cpu
        outcome.unknown_cpu_seconds = unknown_cpu.get(key, 0.0)
        outcomes[key] = outcome
        kept.keep(key, outcome)
        if on_done is not None:
            on_done(outcome)

    def crash(key, tb):
        it = by_index[key]
        return Outcome(entry=it.entry, index=key, verdict="error", spec_name=it.spec_name,
                       reason=f"internal error: {tb.strip().splitlines()[-1]}", kind=it.kind)

    if not plans:
        return [outcomes[k] for k in sorted(outcomes)], False
    # imported before the workers fork, so that no worker pays for it
    from ..backends import discharge  # noqa: F401
    from ..backends import z3backend  # noqa: F401
    from . import tasks
    if tasks.lzz_available():
        from ..maths import lzz  # noqa: F401
    interrupted = False
    try:
        run_plans(plans, jobs, on_done=done, on_crash=crash, inline=inline, on_task=task_done,
                  **({"decider": decider} if decider is not None else {}))
    except Interrupted:
        interrupted = True
        for key in plans:
            if key not in outcomes:
                it = by_index[key]
                outcomes[key] = Outcome(entry=it.entry, index=key, verdict="unknown",
                                        reason="interrupted", spec_name=it.spec_name, kind=it.kind)
    return [outcomes[k] for k in sorted(outcomes)], interrupted


def check_archive(path, *, jobs: int = 1, timeout: float = 10.0, backend: str = "z3",
                  on_done: Callable[[Outcome], None] | None = None,
                  use_lzz: bool | None = None, text: str | None = None,
                  decider=None, hints: bool = True, generate: bool = True,
                  cache=None) -> ArchiveReport:
    """Import every entry of an archive and decide it (see the module docstring); ``cache``:
    an ``entry_cache.EntryCache`` (see check_imported)."""
    start, cpu = time.perf_counter(), time.process_time()
    file = str(path)
    if text is None:
        text = read_archive(path)
    keys = None
    if cache is not None:
        outcomes, keys = kept_outcomes(text, cache)
        if outcomes is not None:
            for o in outcomes:
                if on_done is not None:
                    on_done(o)
            return ArchiveReport(file, outcomes, time.perf_counter() - start, False,
                                 time.process_time() - cpu)
    items = convert_archive(text, file)
    outcomes, interrupted = check_imported(items, jobs=jobs, timeout=timeout, backend=backend,
                                           on_done=on_done, use_lzz=use_lzz, decider=decider,
                                           hints=hints, generate=generate, cache=cache,
                                           text_keys=keys)
    used = time.process_time() - cpu + sum(o.cpu_seconds for o in outcomes)
    return ArchiveReport(file, outcomes, time.perf_counter() - start, interrupted, used)
