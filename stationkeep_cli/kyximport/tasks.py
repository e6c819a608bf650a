"""What the worker processes run (top-level functions: they are called by name, see runner.py).

Everything here is exact: obligations go to the decision procedures, counterexamples come back
re-checked by the backends (see backends/base.py).

``backend``: ``z3``, ``cvc5``, ``qepcad`` or ``all`` decide each obligation in this worker with
those backends (``discharge.combine``); ``auto`` goes through a ``backends.Decider`` owned by
this worker (one decision worker, reused: the installed backends race, answers are cached on
disk unless ``$SKVERIFY_NO_CACHE`` is set); it is closed when the worker ends, and dies with it
when the runner kills the worker (the whole process tree).
"""
from __future__ import annotations

import time

import sympy

from ..backends.base import Result, Verdict
from ..obligation import Obligation, Provenance

__all__ = ["check", "refute_run", "lzz_available", "violating_run", "invariance", "refuted_by",
           "exactly_true", "close_deciders"]

_BACKENDS: dict = {}
_DECIDERS: dict = {}
_DECIDED: dict = {}       # (backend, timeout, closed formula) -> Result, proved or refuted
MEMO_MAX = 20000
SOLVERS = ("z3", "cvc5", "qepcad")     # backend names reported (not the decider's own steps)


def _backends(choice: str):
    if choice not in _BACKENDS:
        from ..backends import get_backends
        _BACKENDS[choice] = get_backends(choice)
    return _BACKENDS[choice]


def _decider(timeout: float):
    d = _DECIDERS.get(timeout)
    if d is None:
        import os

        from ..backends import Decider
        d = Decider("auto", timeout_s=timeout, jobs=1,
                    cache=not os.environ.get("SKVERIFY_NO_CACHE"))
        _DECIDERS[timeout] = d
    return d


def close_deciders() -> None:
    """Stop the deciders of this worker (called when the worker ends)."""
    while _DECIDERS:
        _, d = _DECIDERS.popitem()
        try:
            d.close()
        except Exception:  # noqa: BLE001
            pass


def _discharge_all(obs: list, backend: str, timeout: float) -> list:
    if backend == "auto":
        return _decider(timeout).decide(obs) if obs else []
    return [_discharge(ob, backend, timeout) for ob in obs]


def _discharge(ob: Obligation, backend: str, timeout: float) -> Result:
    """One obligation, decided by ``backend``; in this worker a formula decided before (proved
    or refuted: never unknown) is answered again from memory, and a formula that is true by
    exact simplification (``backends.decide.simplify``: e.g. ``true``, ``0 <= 0``,
    ``x > 0 & y > 0 -> x > 0``) is proved without a backend."""
    if backend == "auto":
        return _decider(timeout).decide([ob])[0]
    from dataclasses import replace

    from ..backends.discharge import combine
    key = (backend, timeout, ob.closed_formula)
    known = _DECIDED.get(key)
    if known is not None:
        return replace(known, obligation_id=ob.id, seconds=0.0, cached=True)
    r = exactly_true(ob, expand=True)
    if r is None and backend == "z3":
        r = _z3_with_boxes(ob, timeout)
    elif r is None:
        r = _simplified_true(ob)
    if r is None:
        r = combine(ob, [b.check(ob, timeout) for b in _backends(backend)])
    if r.verdict in (Verdict.PROVED, Verdict.REFUTED):
        if len(_DECIDED) >= MEMO_MAX:
            _DECIDED.clear()
        _DECIDED[key] = r
    return r


_SIMPLIFIER: list = []     # this worker's backends.simplify.Simplifier (its memo of atoms)
_Z3_STAGES: dict = {}      # "quick" / "full" -> backends.z3backend.Z3Backend


def _z3_stage(stages: str):
    b = _Z3_STAGES.get(stages)
    if b is None:
        from ..backends.z3backend import Z3Backend
        b = _Z3_STAGES[stages] = Z3Backend(stages)
    return b


def _z3_with_boxes(ob: Obligation, timeout: float) -> Result:
    """z3's short first attempt; then exact simplification (``_simplified_true``) and, as the
    decider does (auto, z3), exact interval branch and prune on bounded parts, each with what
    is left of ``timeout``; then the rest of z3 (which always answers).  z3's first
    attempt answers about nine tenths of the premises of basic+essential in a few ms, where
    the boxes proved 11 of 163 and cost 2 ms each, and the simplification 17 of 191 at
    0.6 ms each; they are for what z3 does not answer at once (a z3 answer is sound in any
    order: a proof is a proof, a counterexample is re-checked exactly by ``Backend.check``)."""
    from ..backends.intervals import proved_on_boxes
    start = time.monotonic()
    quick = _z3_stage("quick").check(ob, timeout)
    if quick.verdict in (Verdict.PROVED, Verdict.REFUTED):
        return quick
    r = _simplified_true(ob)
    if r is not None:
        return r

    def left() -> float:          # the task is killed at limit + grace
        return max(timeout - (time.monotonic() - start), 0.05)
    r = proved_on_boxes(ob, left(), _SIMPLIFIER[0] if _SIMPLIFIER else None)
    if r is None:           # exact SOS certificates (backends/sos.py): proofs only
        from ..backends.sos import SOS_SHARE, proved_by_sos
        r = proved_by_sos(ob, left(), _SIMPLIFIER[0] if _SIMPLIFIER else None, SOS_SHARE)
    if r is None and quick.verdict is Verdict.ERROR:
        r = quick       # a model that does not falsify it, and no exact proof: as before
    if r is None:
        r = _z3_stage("full").check(ob, left())
    return r


def _simplified_true(ob: Obligation) -> Result | None:
    """PROVED when exact simplification (``backends.simplify``, the decider's first stage:
    equivalences only) leaves nothing to decide -- about a seventh of what the searches of
    basic+essential still asked z3 after ``exactly_true``."""
    from ..backends.simplify import Simplifier, simplified_parts
    if not _SIMPLIFIER or len(_SIMPLIFIER[0].memo) > MEMO_MAX:
        _SIMPLIFIER[:] = [Simplifier()]
    try:
        parts = simplified_parts(ob.closed_formula, _SIMPLIFIER[0])
    except Exception:  # noqa: BLE001 - a formula it cannot normalise goes to the backends
        return None
    if all(p is sympy.true for p in parts):
        return Result(ob.id, "exact", Verdict.PROVED, None, "valid by exact simplification")
    return None


def exactly_true(ob: Obligation, expand: bool = False) -> Result | None:
    """PROVED when the closed formula is true by its form alone (``trivially_true``; with
    ``expand``, also comparisons whose sides expand to the same polynomial)."""
    if trivially_true(ob.closed_formula, expand=expand):
        return Result(ob.id, "exact", Verdict.PROVED, None, "true by its form (exactly)")
    return None


def _conjuncts(f) -> tuple:
    return f.args if isinstance(f, sympy.And) else (f,)


EXPANDED_DEGREE = 12      # trivially_true expands differences of at most this degree


def _small(d) -> bool:
    """Cheap to expand: a low degree bound, read off the tree (a huge power is not expanded
    here, outside any time limit of the solvers)."""
    from ..prove.invariance import degree_bound
    return degree_bound(d) <= EXPANDED_DEGREE


def trivially_true(f, hyps: frozenset = frozenset(), expand: bool = False) -> bool:
    """Is ``f`` true by its form alone: ``true``, a comparison of rational numbers that holds,
    a conclusion among its hypotheses (``x > 0 & y > 0 -> x > 0``), or a conjunction or
    implication of such?  With ``expand``, a comparison whose difference of sides expands to a
    rational number is decided by it too (dbx's ``p' = q*p`` when the remainder is 0: about a
    tenth of the premises a search asked z3 about).  Never guesses: False means only "not seen
    at once"."""
    if f is sympy.true or f in hyps:
        return True
    if isinstance(f, sympy.And):
        return all(trivially_true(a, hyps, expand) for a in f.args)
    if isinstance(f, sympy.Implies):
        h, c = f.args
        return trivially_true(c, hyps | frozenset(_conjuncts(h)), expand)
    if isinstance(f, sympy.core.relational.Relational) and (expand or not f.free_symbols):
        d = f.lhs - f.rhs
        if expand and not d.is_Rational and _small(d):
            d = sympy.expand(d)
        if not d.is_Rational:
            return False
        return {"==": d == 0, "!=": d != 0, "<": d < 0, "<=": d <= 0, ">": d > 0,
                ">=": d >= 0}[f.rel_op]
    return False


def check(ob: Obligation, backend: str, timeout: float) -> Result:
    return _discharge(ob, backend, timeout)


def lzz_available() -> bool:
    try:
        from ..maths import lzz  # noqa: F401
    except ImportError:
        return False
    return True


def refute_run(ob_id: str, description: str, provenance: Provenance, field: dict, gens: tuple,
               start, domain, end, post, backend: str, timeout: float) -> Result:
    """Look for a real counterexample run of short duration: a state satisfying ``start`` (the
    precondition and the guards) and the domain, from which the flow stays in the domain and in
    ``end`` (tests after the ODE) and violates the postcondition throughout some (0, delta).

    ``In_f`` (lzz.Flow.inward) is exact: for polynomial ODEs the solution is analytic, so the
    sign of p(x(t)) near 0+ is the sign of its first non-vanishing Lie derivative.  The
    obligation says *no such state exists*; a refutation is a counterexample to the problem (the
    run of any duration in (0, delta))."""
    from ..maths.lzz import Flow, LieChainTooLong, integral_field, leaves_at_once
    try:
        flow = Flow(integral_field(field, gens), gens)
        bad = leaves_at_once(flow, start, domain, post, also=end)
    except LieChainTooLong as exc:
        return Result(ob_id, "lzz", Verdict.UNKNOWN, None, str(exc))
    ob = Obligation(id=ob_id, formula=sympy.Not(bad), description=description,
                    provenance=provenance, kind="refutation")
    return _discharge(ob, backend, timeout)


def violating_run(ob_id: str, provenance: Provenance, field: dict, gens: tuple, start, domain,
                  post, names: dict, backend: str, timeout: float, seed: int = 0,
                  simulate: bool = True):
    """A run from ``start & domain`` that stays in the domain and violates ``post``
    (prove/runs.py): a :class:`~stationkeep_cli.prove.runs.RunCounterexample` (certified, or a
    simulation witness) or None.  A state of ``start & domain`` found by the backend seeds the
    search (and when there is none, no run exists).  ``simulate=False``: only the exact
    solution of a field with a closed form (polynomial or linear) is searched."""
    import time as _time

    from ..prove.runs import closed_form, violating_run as search
    deadline = _time.monotonic() + 0.8 * timeout
    if not simulate and closed_form(field, gens, deadline=deadline) is None:
        return None                 # nothing exact to search (the closed form is kept)
    hint = Obligation(id=f"{ob_id}/start", formula=sympy.Not(sympy.And(start, domain)),
                      description="no state satisfies the precondition and the domain",
                      provenance=provenance, kind="refutation")
    r = _discharge(hint, backend, max(0.5, timeout / 4))
    if r.verdict is Verdict.PROVED:
        return None
    hints = [dict(r.counterexample)] if r.verdict is Verdict.REFUTED and r.counterexample else []
    return search(field, gens, start, domain, post, seed=seed, deadline=deadline, hints=hints,
                  names=names, simulate=simulate)


REUSED_STATES = 3     # states that falsified premises, tried on the next premises of a search


def _not_printed(f) -> str:
    """The formulas in the descriptions of a search's obligations: not printed (the summary
    that ``invariance`` returns keeps no description, and printing every formula of every
    premise cost about a tenth of a search)."""
    return "(the formula)"


def refuted_by(ob: Obligation, states: list) -> Result | None:
    """REFUTED when one of ``states`` (symbols it lacks set to 0) falsifies ``ob`` exactly
    (``backends.base.falsifies``), else None.  The premises of one search share most of their
    hypotheses (the domain, the context, the cuts), so a state where dW's premise fails often
    refutes the next rule's, or the same rule's after a cut: no solver is asked.  The symbols
    of the conclusion that no hypothesis mentions may take other values too (``VARIANTS``):
    the state still satisfies the hypotheses (dW's ``Q -> J`` for a J about variables that the
    domain does not constrain)."""
    from ..backends.base import falsifies
    if not states:
        return None
    (conclusion, csyms), free, hypotheses = _unconstrained(ob)
    syms = csyms.union(*[h for _, h in hypotheses])
    names = {s.name for s in syms}
    for state in states:
        if not names & state.keys():
            continue
        full = {n: state.get(n, sympy.Integer(0)) for n in names}
        if not free:
            if falsifies(ob, full, syms) is True:
                return _reused(ob, full)
            continue
        # the variants change only symbols that no hypothesis mentions: where the hypotheses
        # fail (or are undecided) at this state, they fail at every variant too
        if any(falsifies(h, full, hsyms) is not False for h, hsyms in hypotheses):
            continue
        for other in [full] + [{**full, **{n: v for n in free}} for v in VARIANTS]:
            if falsifies(conclusion, other, csyms) is True:
                if falsifies(ob, other, syms) is True:      # the whole, exactly, once
                    return _reused(ob, other)
                break
    return None


VARIANTS = tuple(sympy.Rational(v) for v in ("-1", "1", "-2", "2", "10", "-10", "1/2", "-1/2"))


def _seed_states(ode, inv) -> list:
    """Two states tried on a search's premises before any has failed: every symbol 0, every
    symbol 1 (with ``VARIANTS`` for the unconstrained ones, they refute about 40% of the first
    dW premises, which otherwise each cost a solver call)."""
    syms = inv.free_symbols | ode.domain.free_symbols | ode.context.free_symbols | set(ode.field)
    return [{s.name: sympy.Integer(k) for s in syms} for k in (0, 1)]


def _reused(ob: Obligation, state: dict) -> Result:
    return Result(ob.id, "exact", Verdict.REFUTED, state,
                  "falsified exactly by a state that falsified an earlier premise")


def _unconstrained(ob: Obligation) -> tuple:
    """(the conclusion ``c`` of the closed formula ``h1 -> (h2 -> c)`` as an obligation, the
    names of its symbols that no hypothesis mentions, the hypotheses ``h1``, ``h2`` as
    obligations); each obligation with its free symbols."""
    f, mentioned, hyps = ob.closed_formula, set(), []
    while isinstance(f, sympy.Implies):
        h, f = f.args
        hsyms = _free_symbols(h)
        mentioned |= hsyms
        hyps.append((h, hsyms))
    fsyms = _free_symbols(f)
    free = sorted(s.name for s in fsyms - mentioned)
    hypotheses = tuple((Obligation(ob.id, h, "", ob.provenance, ob.kind), hsyms)
                       for h, hsyms in hyps)
    return (Obligation(ob.id, f, "", ob.provenance, ob.kind), fsyms), free, hypotheses


_FREE: dict = {}          # formula -> its free symbols (sympy walks the tree on every ask)


def _free_symbols(f) -> frozenset:
    """``f.free_symbols``, remembered: the premises of one search share their hypotheses (the
    domain, the context, the cuts), and sympy recomputes the set on every ask (a quarter of
    ``refuted_by``'s time)."""
    out = _FREE.get(f)
    if out is None:
        if len(_FREE) >= MEMO_MAX:
            _FREE.clear()
        out = _FREE[f] = frozenset(f.free_symbols)
    return out


def invariance(ode, inv, prefix: str, provenance: Provenance, backend: str, timeout: float,
               budget: float, method: str = "auto") -> dict:
    """Run the shared invariance proof search (prove/invariance.py) in this worker, deciding its
    obligations one after another (each with ``timeout``; once ``budget`` seconds have passed
    the rest are answered unknown without being decided).  Building the rules' obligations
    (Lie derivatives, cofactors, the LZZ conditions' Groebner bases) can itself take long, so
    the whole search runs here, under the runner's hard limit, and not in the parent.

    Returns a summary: proved, rule, unknown, left_at ((obligation id, counterexample) of an
    exact LZZ failure) or None, failures [(rule, obligation id, verdict name, reason, cex)],
    backends (names used), unknown_seconds (time of the obligations that ended unknown)."""
    import time as _time

    from ..prove.invariance import invariance_plan
    deadline = _time.monotonic() + budget
    plan = invariance_plan(ode, inv, prefix=prefix, provenance=provenance, method=method,
                           text=_not_printed, deadline=deadline, premise_seconds=timeout)
    unknown_s = 0.0
    used: set = set()
    states: list = []         # the last states that falsified a premise of this search
    seeds = _seed_states(ode, inv)
    try:
        batch = next(plan)
        while True:
            results = []
            if backend == "auto" and deadline - _time.monotonic() > 0.1:
                results = _discharge_all(batch, backend, timeout)
                unknown_s += sum(r.seconds for r in results if r.verdict is Verdict.UNKNOWN)
            for ob in batch[len(results):]:
                left = deadline - _time.monotonic()
                if left <= 0.1:
                    results.append(Result(ob.id, "-", Verdict.UNKNOWN, None,
                                          f"not decided: the invariance search's time budget "
                                          f"({budget:g} s) is used up"))
                    continue
                t0 = _time.monotonic()
                r = refuted_by(ob, states + seeds)
                if r is None:
                    r = _discharge(ob, backend, min(timeout, left, ob.time_limit or left))
                if r.verdict is Verdict.UNKNOWN:
                    unknown_s += _time.monotonic() - t0
                elif r.verdict is Verdict.REFUTED and r.counterexample:
                    states[:] = [dict(r.counterexample)] + states[:REUSED_STATES - 1]
                results.append(r)
            for r in results:
                if r.backend and r.backend not in ("-", "lzz"):
                    used.update(b for b in r.backend.split("+") if b in SOLVERS)
            batch = plan.send(results)
    except StopIteration as stop:
        out = stop.value
    failures = []
    for rule, att, reason in out.failures:
        if att is None:
            failures.append((rule, None, None, reason, None))
        else:
            r = att.result
            failures.append((rule, att.obligation.id, r.verdict.name, r.reason,
                             dict(r.counterexample) if r.counterexample else None))
    left = None
    if out.left_at is not None:
        left = (out.left_at.obligation.id, dict(out.left_at.result.counterexample or {}))
    return {"proved": out.proved, "rule": out.rule, "unknown": out.unknown, "left_at": left,
            "failures": failures, "backends": sorted(used), "unknown_seconds": unknown_s}
