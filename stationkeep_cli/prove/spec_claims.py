"""The claims of a spec, decided by proof search.

* ``abstraction``: every abstraction link (``v`` abstracts ``A``: ``A``'s derivative along the
  original dynamics is ``v``'s right-hand side) -- fixed obligations (obligations/coherence.py);
* ``coherence``: the coherence formula is invariant in every mode (the invariance portfolio of
  invariance.py, per mode);
* ``safety/<name>``: ``coherence & init -> [alpha] post`` by the loop invariant: init, post and,
  per mode, the invariance of the invariant under the mode's domain and coherence (the
  portfolio); with transitions (issue 13) also one jump obligation per transition, and each
  mode's own invariant (obligations/safety.py).  It rests on ``coherence`` (cut into every
  domain) and ``abstraction``.  When the proof fails, counterexamples are looked for: a state of
  ``init`` outside ``post`` (the run of zero iterations), a state of ``init`` from which an
  initial mode's flow violates ``post`` at once (exact, LZZ), a run certified through a
  closed-form solution (runs.py), and with transitions a run that jumps, certified by two
  obligations (hybrid_runs.py); a spec without an invariant gives an unknown claim;
* ``reachability/...``: the SP-exit lemmas, Theorem 2 and the special case (obligations/reach.py):
  fixed obligations and the Theorem objects that say how they give each statement.
"""
from __future__ import annotations

from typing import Generator

import sympy

from ..backends.base import Verdict, format_value
from ..errors import SpecError, Unsupported
from ..spec.model import HybridModel, SafetyProperty
from ..obligation import Obligation, Provenance, implication
from ..obligations.coherence import abstraction_obligations
from ..obligations.flows import equations, mode_ideal
from ..obligations.safety import safety_premises, safety_theorem, transfer_note
from ..obligations.transfer import derived_relations
from ..spec.formula import to_infix
from .claims import ClaimResult, ClaimVerdict, fixed_attempts
from .invariance import MAX_DEGREE, ODE, Attempt, degree_bound, invariance_plan
from .hybrid_runs import jumping_refutation
from .plans import parallel
from .reach_build import background_build, built_reach, reach_plan
from .transfer import (coherence_transfer, links_verdict, reach_nonvacuity,
                       reach_nonvacuity_obligations, transferred_safety)

__all__ = ["model_plan", "claim_ids", "select", "interrupted_claims", "REFUTATION_SECONDS"]

# a search for a counterexample is given at most this long per obligation (it is evidence of
# falsity, never a premise of a proof: when it runs out the claim is just not proved)
REFUTATION_SECONDS = 5.0
# the searches for a violating run of one flow and for a run that jumps (runs.py,
# hybrid_runs.py): wall-clock budgets, evidence only
RUN_SEARCH_SECONDS = 2.0
JUMP_SEARCH_SECONDS = 5.0


# ------------------------------------------------------------------------------ helpers

def _batch(obligations) -> Generator:
    results = yield list(obligations)
    return results


def _cex_text(cex) -> str:
    return ", ".join(f"{k}={format_value(v)}" for k, v in cex.items())


def _fixed_verdict(attempts) -> tuple[ClaimVerdict, str]:
    bad = [a for a in attempts if a.result.verdict is not Verdict.PROVED]
    if not bad:
        return ClaimVerdict.PROVED, ""
    failed = [a for a in bad if a.result.verdict is Verdict.REFUTED]
    a = failed[0] if failed else bad[0]
    why = f"{a.obligation.id}: {a.obligation.description}"
    if a.result.counterexample:
        why += f"; fails at {_cex_text(a.result.counterexample)}"
    elif a.result.reason:
        why += f" ({a.result.reason})"
    return (ClaimVerdict.NOT_PROVED if failed else ClaimVerdict.UNKNOWN), why


def _mode_ode(model: HybridModel, mode, domain, *, with_coherence: bool) -> ODE:
    gens = tuple(model.state) + tuple(model.constants)
    if with_coherence:
        ideal = mode_ideal(model, mode)
    else:
        ideal = tuple(q for c in model.constants.values() for q in equations(c.facts))
    return ODE(mode.field, domain, model.constant_facts, gens, ideal, mode.name)


def _modes_text(proofs: dict) -> str:
    return ", ".join(f"{m}: {o.rule}" for m, o in proofs.items())


# ------------------------------------------------------------------------------ claims

def abstraction_plan(model: HybridModel) -> Generator:
    obs = abstraction_obligations(model)
    results, (klass, transfer) = yield from parallel(
        [_batch(obs), coherence_transfer(model, derived_relations(model))])
    attempts = fixed_attempts(obs, results, "abstraction")
    verdict, why = links_verdict(model, *_fixed_verdict(attempts), klass)
    attempts += transfer
    links = ", ".join(f"{v.name} = {to_infix(v.abstracts)}" for v in model.variables
                      if v.abstracts is not None)
    # a failed link equation is a coherent state where v's right-hand side is not the
    # derivative of its term; it shows the claim false only if the state is one the links can
    # take, which coherence need not ensure (issue 15 section 2): the claim is not proved
    return ClaimResult("abstraction", "abstraction", f"the abstraction links {links} persist",
                       verdict, "derivative of each abstracted term", attempts, reason=why)


def coherence_plan(model: HybridModel) -> Generator:
    C = model.coherence
    line = model.spec.line("coherence")
    plans = [invariance_plan(_mode_ode(model, m, m.domain, with_coherence=False), C,
                             prefix=f"coherence/{m.name}",
                             provenance=Provenance("coherence", mode=m.name, line=line))
             for m in model.modes.values()]
    outcomes = yield from parallel(plans)
    proofs = dict(zip(model.modes, outcomes))
    attempts = [a for o in outcomes for a in o.attempts]
    statement = f"{to_infix(C)} is invariant in every mode"
    if all(o.proved for o in outcomes):
        return ClaimResult("coherence", "coherence", statement, ClaimVerdict.PROVED,
                           _modes_text(proofs), attempts, line=line, proofs=proofs)
    # an exact LZZ failure of the whole set (not of a cut) is a state of coherence in the
    # domain from which the flow leaves coherence at once: the claim is false
    for mname, o in proofs.items():
        left = o.left_at
        if left is not None and "/cut" not in left.obligation.id and \
                left.obligation.id.endswith("/lzz/inward") and left.result.counterexample:
            left.used = True
            return ClaimResult(
                "coherence", "coherence", statement, ClaimVerdict.FALSE, "lzz", attempts,
                dict(left.result.counterexample), "any small t > 0",
                reason=(f"in mode {mname} the flow leaves the coherence set at once from this "
                        f"state of it (LZZ, exact)"), line=line, proofs=proofs)
    verdict = (ClaimVerdict.UNKNOWN if any(o.unknown for o in outcomes if not o.proved)
               else ClaimVerdict.NOT_PROVED)
    why = "; ".join(f"mode {m}: {o.failure_text()}" for m, o in proofs.items() if not o.proved)
    return ClaimResult("coherence", "coherence", statement, verdict, _modes_text(proofs),
                       attempts, reason=why, line=line, proofs=proofs)


def _invariant_text(prop: SafetyProperty) -> str:
    if prop.mode_invariants is None:
        return to_infix(prop.invariant)
    return ", ".join(f"{m}: {to_infix(f)}" for m, f in prop.mode_invariants.items())


def _no_invariant(model: HybridModel, prop: SafetyProperty, depends: tuple,
                  reason: str = "no invariant given") -> ClaimResult:
    """A safety claim whose spec gives no invariant and none was generated: unknown."""
    return ClaimResult(id=f"safety/{prop.name}", kind="safety",
                       statement=safety_theorem(model, prop).statement,
                       verdict=ClaimVerdict.UNKNOWN, method="-", reason=reason,
                       depends=depends, line=model.spec.line("safety", prop.name))


# the generator's budget for a safety claim without an invariant (no new stage after it)
GENERATION_SECONDS = 120.0


def _generated_safety(model: HybridModel, prop: SafetyProperty, depends: tuple) -> Generator:
    """No invariant given: one is generated (invgen.py) and, when it implies post, the claim
    is decided with it exactly as if the spec gave it (a note says it was generated)."""
    import time
    from dataclasses import replace

    from .invgen import generation_plan, spec_problem
    try:
        problem = spec_problem(model, prop)
    except ValueError as exc:
        return _no_invariant(model, prop, depends, f"no invariant given ({exc})")
    # a false claim is shown false before any invariant is searched for (the generator could
    # only spend its whole budget on it)
    refutations, hit, run = yield from _refute_safety(model, prop, f"safety/{prop.name}",
                                                      list(model.initial_modes))
    false = _refuted(refutations, hit, run, _claim_fields(model, prop, depends, {}))
    if false is not None:
        return false
    out = yield from generation_plan(
        problem, prefix=f"safety/{prop.name}/generated",
        provenance=Provenance("safety", lemma=prop.name, premise="generated"),
        deadline=time.monotonic() + GENERATION_SECONDS)
    if not out.closed:
        return _no_invariant(model, prop, depends,
                             f"no invariant given, and none generated: {out.reason}")
    claim = yield from safety_plan(model, replace(prop, invariant=out.invariant,
                                                  mode_invariants=None), depends)
    how = "; ".join(f"{to_infix(c.formula)}: {c.found_by}" for c in out.conjuncts)
    claim.method = f"generated {claim.method}"
    claim.invariant = out.invariant
    claim.rule = f"{claim.method} (the spec gives no invariant; found: {how})"
    return claim


def safety_plan(model: HybridModel, prop: SafetyProperty, depends: tuple) -> Generator:
    if prop.invariant is None:
        return (yield from _generated_safety(model, prop, depends))
    C = model.coherence
    base = f"safety/{prop.name}"
    line = model.spec.line("safety", prop.name, "invariant")
    premises = safety_premises(model, prop)
    plans = [_batch(premises)]
    for m in model.modes.values():
        plans.append(invariance_plan(
            _mode_ode(model, m, sympy.And(m.domain, C), with_coherence=True),
            prop.invariant_of(m.name), prefix=f"{base}/{m.name}",
            provenance=Provenance("safety", lemma=prop.name, mode=m.name, line=line),
            method=prop.method))
    results, *outcomes = yield from parallel(plans)
    proofs = dict(zip(model.modes, outcomes))
    attempts = fixed_attempts(premises, results) + [a for o in outcomes for a in o.attempts]
    method = f"loop invariant {_invariant_text(prop)}; " + _modes_text(proofs)
    common = _claim_fields(model, prop, depends, proofs)
    if all(r.verdict is Verdict.PROVED for r in results) and all(o.proved for o in outcomes):
        return ClaimResult(verdict=ClaimVerdict.PROVED, method=method, attempts=attempts, **common)
    # the proof failed: is the claim false?
    # a mode where the invariant is proved cannot leave post from init when init and post are
    # proved too: only the other (initial) modes are searched for a violating run of one flow
    premises_ok = all(r.verdict is Verdict.PROVED for r in results)
    suspects = [m for m, o in proofs.items() if not (o.proved and premises_ok)
                and m in model.initial_modes]
    refutations, hit, run = yield from _refute_safety(model, prop, base, suspects)
    attempts += refutations
    if hit is None and not (run is not None and run.certified) and model.transitions:
        jumping, jrun = yield from jumping_refutation(
            model, prop, base, seconds=JUMP_SEARCH_SECONDS, time_limit=REFUTATION_SECONDS)
        attempts += jumping
        run = jrun if jrun is not None and (jrun.certified or run is None) else run
    false = _refuted(attempts, hit, run, common)
    if false is not None:
        return false
    verdict, why = _failed_premises(premises, results, proofs, run)
    offer = yield from _generated_offer(model, prop, all(o.proved for o in outcomes))
    return ClaimResult(verdict=verdict, method=method, attempts=attempts,
                       reason=f"{why}; {offer}" if offer else why, witness=run, **common)


# the generator's budget for an invariant offered in place of one that is not inductive, and
# its stages (the given invariant's conjuncts first)
OFFER_SECONDS = 30.0
OFFER_STAGES = ("atoms", "integrals", "darboux")


def _generated_offer(model: HybridModel, prop: SafetyProperty, inductive: bool) -> Generator:
    """The given invariant does not prove the claim (``inductive``: it is invariant in every
    mode, so its init or post premise failed): a generated one (invgen.py, the given conjuncts
    tried first) that proves the claim, as text for the reason ("" when none)."""
    import time
    from dataclasses import replace

    from .invgen import Guess, generation_plan, spec_problem
    from .invariance import conjuncts
    if prop.mode_invariants is not None:
        return ""
    try:
        problem = spec_problem(model, replace(prop, invariant=None))
    except ValueError:
        return ""
    given = tuple(Guess(c, "a conjunct of the given invariant", "given")
                  for c in conjuncts(prop.invariant))
    out = yield from generation_plan(
        problem, prefix=f"safety/{prop.name}/offer", stages=OFFER_STAGES, given=given,
        provenance=Provenance("safety", lemma=prop.name, premise="offer"),
        deadline=time.monotonic() + OFFER_SECONDS)
    if not out.closed:
        return ""
    given_fails = ("is invariant in every mode but its init or post premise fails"
                   if inductive else "is not shown inductive")
    return (f"the given invariant {given_fails}; a generated one proves the claim "
            f"(skverify invariant): invariant: {out.text()}")


def _failed_premises(premises, results, proofs: dict, run) -> tuple:
    """Not proved (a premise failed) or unknown (one undecided), with the reasons; a run seen
    only in a simulation first (evidence, never a verdict)."""
    reasons = []
    undecided = False
    for ob, r in zip(premises, results):
        if r.verdict is Verdict.REFUTED:
            reasons.append(f"{ob.id} fails at {_cex_text(r.counterexample or {})}")
        elif r.verdict is not Verdict.PROVED:
            undecided = True
            reasons.append(f"{ob.id} {r.verdict} ({r.reason})")
    for mname, o in proofs.items():
        if not o.proved:
            undecided = undecided or o.unknown
            reasons.append(f"mode {mname}: {o.failure_text()}")
    if run is not None:
        reasons.insert(0, run.reason)
    return (ClaimVerdict.UNKNOWN if undecided else ClaimVerdict.NOT_PROVED), "; ".join(reasons)


def _claim_fields(model: HybridModel, prop: SafetyProperty, depends: tuple, proofs: dict) -> dict:
    """What every verdict of a safety claim carries: its statement, scope note, line."""
    theorem = safety_theorem(model, prop)
    note = transfer_note(model)
    return dict(id=f"safety/{prop.name}", kind="safety", statement=theorem.statement,
                depends=depends, line=model.spec.line("safety", prop.name), proofs=proofs,
                assumptions=theorem.assumptions, notes=(note,) if note else ())


def _refuted(attempts: list, hit, run, common: dict) -> ClaimResult | None:
    """The claim is false when a refutation obligation found a counterexample (``hit``) or a
    violating run was certified exactly; else None."""
    if hit is not None:
        att, when, why = hit
        att.used = True
        return ClaimResult(verdict=ClaimVerdict.FALSE, method="counterexample",
                           attempts=attempts, counterexample=dict(att.result.counterexample),
                           counterexample_time=when, reason=why, **common)
    if run is not None and run.certified:
        return ClaimResult(verdict=ClaimVerdict.FALSE, method=f"counterexample run ({run.method})",
                           attempts=attempts, counterexample=dict(run.state),
                           counterexample_time=run.time, reason=run.reason, **common)
    return None


def _refute_safety(model: HybridModel, prop: SafetyProperty, base: str,
                   modes: list) -> Generator:
    """Obligations whose counterexample is a counterexample to the safety claim: the run of
    zero iterations, and per mode a state of init from which the flow (staying in the domain)
    violates post throughout some (0, delta) -- exact, by analyticity (lzz.Flow.inward)."""
    from ..maths.lzz import Flow, LieChainTooLong, integral_field, leaves_at_once
    C, ctx = model.coherence, model.constant_facts
    start = sympy.And(C, prop.init)
    obs = [Obligation(
        id=f"{base}/refute/zero", formula=implication(start, prop.post),
        description="no initial state violates the postcondition (the run of zero iterations)",
        provenance=Provenance("safety", lemma=prop.name, premise="refute/zero"),
        kind="refutation", context=ctx, time_limit=REFUTATION_SECONDS)]
    whys = ["this initial state violates the postcondition (the run of zero loop iterations)"]
    small = degree_bound(sympy.And(start, prop.post)) <= MAX_DEGREE
    for m in ([model.modes[n] for n in modes] if small else ()):
        gens = tuple(model.state) + tuple(model.constants)
        try:
            flow = Flow(integral_field(m.field, gens), gens, mode_ideal(model, m))
            bad = leaves_at_once(flow, start, m.domain, prop.post, also=C)
        except (LieChainTooLong, ValueError, sympy.PolynomialError):
            continue
        obs.append(Obligation(
            id=f"{base}/refute/{m.name}", formula=sympy.Not(bad),
            description=(f"no initial state from which mode {m.name}'s flow violates the "
                         f"postcondition at once"),
            provenance=Provenance("safety", lemma=prop.name, premise="refute", mode=m.name),
            kind="refutation", context=ctx, time_limit=REFUTATION_SECONDS))
        whys.append(f"from this initial state the flow of mode {m.name} stays in its domain and "
                    f"violates the postcondition for every duration in some (0, delta)")
    # the run of zero iterations first (cheap); the modes' runs only when it finds nothing
    results = yield obs[:1]
    if results[0].verdict is not Verdict.REFUTED and len(obs) > 1:
        results = results + (yield obs[1:])
    attempts = [Attempt(o, r, "refutation") for o, r in zip(obs, results)]
    for k, att in enumerate(attempts):
        if att.result.verdict is Verdict.REFUTED and att.result.counterexample:
            return attempts, (att, "0" if k == 0 else "any small t > 0", whys[k]), None
    return attempts, None, (_violating_run(model, prop, modes) if small else None)


def _violating_run(model: HybridModel, prop: SafetyProperty, modes: list,
                   seconds: float | None = None):
    """A run of one mode from an initial state that violates post (runs.py): certified exactly
    through a closed-form solution, or seen in a seeded simulation (evidence only)."""
    import time

    from .runs import violating_run
    gens = tuple(model.state) + tuple(model.constants)
    start = sympy.And(model.constant_facts, model.coherence, prop.init)
    deadline = time.monotonic() + (RUN_SEARCH_SECONDS if seconds is None else seconds)
    witness = None
    for m in (model.modes[n] for n in modes):
        try:
            run = violating_run(m.field, gens, start, sympy.And(m.domain, model.coherence),
                                prop.post, seed=0, deadline=deadline)
        except (ValueError, sympy.PolynomialError):
            continue
        if run is not None and run.certified:
            return run
        witness = witness or run
    return witness


def short_rule(rule: str, width: int = 90) -> str:
    """A rule's text for the one-line claim list: no parenthetical remarks, up to its first
    colon or semicolon, at most ``width`` characters (the whole rule is printed with -v)."""
    import re
    text = rule
    while True:
        shorter = re.sub(r" ?\([^()]*\)", "", text)
        if shorter == text:
            break
        text = shorter
    text = re.split(r": |(?<! ); ", text)[0].strip()
    if len(text) > width:
        text = text[:width].rsplit(" ", 1)[0] + " ..."
    return text


def theorem_claims(model: HybridModel, theorems: list, obligations: list, results: list,
                   claims: dict) -> list:
    """The reachability theorems' verdicts from their fixed obligations and the claims they
    rest on (``coherence/`` and ``abstraction/`` prefixes name the claims)."""
    out = []
    by_id = dict(zip([o.id for o in obligations], zip(obligations, results)))
    for t in theorems:
        depends = tuple(c for c in ("coherence", "abstraction") if f"{c}/" in t.obligations
                        and c in claims)
        own = [p for p in t.obligations if p not in ("coherence/", "abstraction/")]
        mine = [(o, r) for oid, (o, r) in by_id.items() if t.covers(oid) and
                any(oid == p or (p.endswith("/") and oid.startswith(p)) for p in own)]
        attempts = [Attempt(o, r, o.kind, used=True) for o, r in mine]
        verdict, why = _fixed_verdict(attempts)
        cex = None
        if verdict is ClaimVerdict.NOT_PROVED:
            hit = next((a for a in attempts if a.result.verdict is Verdict.REFUTED
                        and a.obligation.id in t.refuted_by), None)
            if hit is not None:
                verdict, cex = ClaimVerdict.FALSE, dict(hit.result.counterexample or {})
        out.append(ClaimResult(t.id, "reachability", t.statement, verdict, short_rule(t.rule),
                               attempts, cex, reason=why, assumptions=t.assumptions,
                               depends=depends, line=model.spec.line("reachability"),
                               rule=t.rule))
    return out


# ------------------------------------------------------------------------------ the model

def claim_ids(model: HybridModel, *, reachability: bool = True) -> list:
    """Every claim id of the model, in report order (the reachability claims only with
    ``reachability``: listing them builds the reachability obligations)."""
    ids = []
    if any(v.abstracts is not None for v in model.variables):
        ids.append("abstraction")
    if model.coherence is not sympy.true:
        ids.append("coherence")
    ids += [f"safety/{p}" for p in model.safety]
    if reachability and "reachability" in (model.spec.data or {}):
        ids += [t.id for t in built_reach(model)[1]] or ["reachability"]
    return ids


def _selected(ids: list, prefix: str) -> list:
    """The claims a ``--only`` prefix names: those whose id starts with it; else the claim
    whose obligations it names (the longest id it starts with, e.g. a mode's prefix)."""
    direct = [c for c in ids if c.startswith(prefix)]
    if direct:
        return direct
    inside = [c for c in ids if prefix.startswith(c + "/")]
    return [max(inside, key=len)] if inside else []


def select(model: HybridModel, only: tuple) -> list:
    """The claim ids that ``--only`` prefixes select ([] when none matches)."""
    reach = not only or any(p.startswith("reachability") or "reachability".startswith(p)
                            for p in only)
    ids = claim_ids(model, reachability=reach)
    if not only:
        return ids
    chosen = {c for p in only for c in _selected(ids, p)}
    return [c for c in ids if c in chosen]


def model_plan(model: HybridModel, only: tuple = ()) -> Generator:
    """A plan deciding the model's claims (those selected by ``only`` and what they rest on);
    returns [ClaimResult] in report order.  The reachability obligations may be built in a
    thread meanwhile (reach_build); a run that ends first (Ctrl-C, an error, the plan closed)
    stops the build's Darboux children."""
    build = background_build(model, only)
    try:
        return (yield from _claims_plan(model, only, build))
    except BaseException:
        if build is not None:
            build.stop()
        raise


def _claims_plan(model: HybridModel, only: tuple, build) -> Generator:
    """model_plan's work, with the build in its thread (or None)."""
    if build is None:
        wanted = set(select(model, only))
    else:                     # every claim: the reachability ones too (built in the thread)
        wanted = set(claim_ids(model, reachability=False)) | {"reachability"}
    theorems = [t for t in built_reach(model)[1] if t.id in wanted] if build is None and any(
        w.startswith("reachability") for w in wanted) else []
    deps = {"coherence", "abstraction"}
    need = set(wanted)
    if any(w.startswith("safety/") for w in wanted) or theorems or build is not None:
        need |= deps & set(claim_ids(model, reachability=False))
    has_abs = any(v.abstracts is not None for v in model.variables)
    plans, names = [], []
    if "abstraction" in need and has_abs:
        plans.append(abstraction_plan(model))
        names.append("abstraction")
    if "coherence" in need and model.coherence is not sympy.true:
        plans.append(coherence_plan(model))
        names.append("coherence")
    present = tuple(n for n in ("coherence", "abstraction") if n in names)
    for p in model.safety.values():
        if f"safety/{p.name}" in need:
            plans.append(transferred_safety(model, p, safety_plan(model, p, present)))
            names.append(f"safety/{p.name}")
    plans.append(reach_plan(model, wanted, build))
    names.append("_reach")
    early = _early_nonvacuity(model, build)
    plans.append(_batch(early))        # beside the build: not one more round at the end
    names.append("_nonvacuity")
    outcomes = yield from parallel(plans)
    claims = {n: o for n, o in zip(names, outcomes) if not n.startswith("_")}
    theorems, covered, reach_results = outcomes[names.index("_reach")]
    known = {o.id: (o, r) for o, r in zip(early, outcomes[names.index("_nonvacuity")])}
    why_not = built_reach(model)[2] if "reachability" in wanted else None
    if why_not:
        claims["reachability"] = ClaimResult(
            "reachability", "reachability", "the reachability lemmas and their theorem",
            ClaimVerdict.UNKNOWN, "-", reason="unsupported: " + why_not)
    if covered:
        for c in theorem_claims(model, theorems, covered, reach_results, claims):
            claims[c.id] = c
        yield from reach_nonvacuity(model, claims, known)
    order = claim_ids(model, reachability=bool(theorems) or "reachability" in claims)
    return [resolve(claims[c], claims) for c in order if c in claims]


def _early_nonvacuity(model: HybridModel, build) -> list:
    """The reachability claims' non-vacuity obligations, to decide beside the build (they do
    not depend on it; reach_nonvacuity uses those its claims need): [] without a build, or
    when the block cannot be read (the build reports why: its claim, or the spec error)."""
    if build is None:
        return []
    try:
        return list(reach_nonvacuity_obligations(model).values())
    except (SpecError, Unsupported):
        return []


def resolve(claim: ClaimResult, claims: dict) -> ClaimResult:
    """Apply what a claim rests on: a proved claim whose dependencies are not proved is not
    proved; one that rests on undischarged assumptions is conditional."""
    if claim.verdict is not ClaimVerdict.PROVED:
        return claim
    weak = [d for d in claim.depends if d in claims and
            claims[d].verdict is not ClaimVerdict.PROVED]
    if weak:
        worst = [claims[d].verdict for d in weak]
        claim.verdict = (ClaimVerdict.UNKNOWN if ClaimVerdict.UNKNOWN in worst
                         else ClaimVerdict.NOT_PROVED)
        claim.reason = "it rests on " + ", ".join(f"{d} ({claims[d].verdict})" for d in weak)
        return claim
    if claim.assumptions:
        claim.verdict = ClaimVerdict.CONDITIONAL
        claim.reason = "every obligation is proved, but the proof assumes what is listed"
    return claim


def interrupted_claims(model: HybridModel, only: tuple, decided: list) -> list:
    """The selected claims of an interrupted run: unknown, with the obligations decided so far
    (the table so far)."""
    out = []
    for cid in select(model, only):
        mine = [Attempt(o, r, o.kind) for o, r in decided
                if o.id.startswith(cid + "/") or o.id == cid]
        out.append(ClaimResult(cid, cid.split("/")[0], cid, ClaimVerdict.UNKNOWN, "-", mine,
                               reason="interrupted"))
    return out
