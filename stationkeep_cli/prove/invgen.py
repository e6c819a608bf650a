"""Invariants found, not given: candidates generated cheap first, each proved by the invariance
proof search (invariance.py), combined by differential saturation (issue 14).

The problem is ``init -> [{x' = f_1 & Q_1 ++ ... ++ x' = f_n & Q_n}*] post`` (one ODE: n = 1 and
``post_domain`` its domain), constant facts in ``context``.  The candidates, in stages, cheap
first:

1. ``atoms``: the atoms of init, post and the domains, and their polynomials with both signs
   (``p ~ 0`` gives ``p <= 0`` and ``p >= 0``);
1b. ``sos``: barrier certificates by sum-of-squares programming (sos_barrier.py; optional:
   cvxpy and Clarabel, ``pip install 'skverify[sos]'``, else the stage is skipped with a note;
   only for problems in its shape): the numeric certificate B rounded to rationals, ``B <= 0``
   a candidate like any other -- proved exactly or discarded;
2. ``integrals``: first integrals of each mode (Darboux polynomials with cofactor 0, and the
   polynomial forms of the rational first integrals of maths/darboux.py, degree <= ``degree``)
   and their level sets through init: ``W <= max over init of W`` and ``W >= min``, ``W = c``
   when init fixes W's value;
3. ``darboux``: Darboux polynomials p of each mode: ``p >= 0``, ``p <= 0``, ``p = 0``, ``p > 0``,
   ``p < 0`` (init decides which);
4. ``lyapunov``: for a mode whose linearisation at the origin (an equilibrium) is A, the quadratic
   V = x^T P x with A^T P + P A = -I solved exactly over QQ, and its level set through init;
4b. ``factors``: the signs of the irreducible factors of the right-hand sides and of the Lie
   derivatives of the atoms (after Pegasus, FMSD 2021);
4c. ``spaces``: the signs of the other basis polynomials of the Darboux cofactor spaces
   (products of Darboux polynomials, a second polynomial with the same cofactor);
4d. ``equilibria``: Lyapunov quadratics at the other (rational, stable) equilibria and with
   other Q, levels between init and the unsafe states (lyapunov_candidates.py).

Before the stages, ``given`` candidates of the caller (stage "given").  Before those, a problem
made of independent subsystems (components.py: no variable of one in another's field, init,
domain and post split over them) is generated part by part: the stages on each component's
sub-problem (smaller: cheaper Darboux searches, LZZ within MAX_LZZ_VARIABLES), the conjunction of
the parts' invariants then decided against the whole post; when that does not close, the parts'
conjuncts stay accepted (invariant for the product, components.py says why) and the stages run on
the whole problem.

The level of a level set: exact where init fixes W's variables (evaluation, also parametric);
else an upper bound found by in-process queries (backends/queries: models of init & W > c,
climbing, then bisection) -- a suggestion only.  Every candidate must pass two obligations
decided by the deciders: ``context & init -> candidate``, and (by the proof search) its
invariance in every mode with the conjuncts accepted so far cut into the domain.  Accepted
conjuncts are kept in cut order; a pass that accepts one retries the others (saturation).  The
search stops as soon as ``context & post_domain & invariant -> post`` is proved.  Nothing is
accepted that is not proved: the generator never weakens soundness.

Soundness of the combination: conjunct k is proved invariant in mode m under the domain
``Q_m & J_1 & ... & J_(k-1)`` (the conjuncts accepted before it), so their conjunction is
invariant in every mode (differential cuts, one order for every mode); with init -> J_k for every
k it is a loop invariant.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Generator, Mapping

import sympy
from sympy.logic.boolalg import Boolean

from ..backends.base import Verdict
from ..obligation import Obligation, Provenance, implication
from ..spec.formula import to_infix
from .components import independent_parts
from .invariance import MAX_DEGREE, ODE, degree_bound, invariance_plan
from .invariant_candidates import (Guess, Problem, atom_guesses, darboux_guesses,
                                   darboux_results, factor_guesses, integral_polynomials,
                                   known_atoms, level_guesses, normal_form, space_guesses)
from .lyapunov_candidates import equilibria_guesses, lyapunov_guesses
from .plans import parallel

__all__ = ["Problem", "Guess", "Conjunct", "Generated", "generation_plan", "STAGES",
           "CHEAP_METHODS", "spec_problem"]

# sos right after atoms: on the barrier-type problems (a small init, an unsafe set, a domain
# box) it is the stage that closes, and the later ones (Darboux searches, Lyapunov level
# queries, factors, equilibria) ate the budget before it; a problem outside its shape skips it
# at once (sos_target).  Before it, on small systems, the level sets of the exact polynomial
# first integrals (kernel: the kernel of L_f alone, linear algebra, no Darboux search): a
# rotation's x^2 + y^2 <= 1, not a rounded numerical barrier 663*x^2/1024 + ... <= 1
STAGES = ("atoms", "kernel", "sos", "integrals", "darboux", "lyapunov", "factors", "spaces",
          "equilibria")
# stage kernel only for systems of at most this many state variables (its linear system has
# C(n + 4, 4) unknowns)
KERNEL_STAGE_VARIABLES = 3
# the rules tried on every candidate of a stage; LZZ (complete, dearer) once every stage is done
CHEAP_METHODS = ("dW", "dI", "darboux", "barrier")
# LZZ's conditions (Lie chains, Groebner bases) are built in this process, with no deadline:
# only tried on systems with at most this many state variables and parameters
MAX_LZZ_VARIABLES = 2      # (3 symbols, a cubic field: a Groebner basis of its Lie chain ran
                           # past the generator's deadline into its worker's kill, 45 s)
# the queries that suggest the levels of the first integrals over init: at most this many
# seconds in all (then only the levels that init fixes)
INTEGRAL_LEVEL_SECONDS = 4.0
# the SOS barrier programs (stage sos) run in a contained child killed after at most this many
# seconds, and at most SOS_SHARE of the generator's time left (the certificate still has to
# be proved, and the later stages need their turn)
SOS_SECONDS = 8.0
SOS_SHARE = 0.5
# a problem of independent parts (components.py): the parts' generations together may use this
# share of the time left (the rest: the stages on the whole problem)
PARTS_SHARE = 0.6


@dataclass(frozen=True)
class Conjunct:
    """An accepted conjunct: init implies it, and it is invariant in every mode (``proofs``:
    mode -> rule) under the conjuncts before it."""

    formula: Boolean
    found_by: str
    stage: str
    proofs: Mapping
    proof_pass: int = 0        # the pass that proved it: it may rest on every earlier pass


@dataclass
class Generated:
    """The outcome.  ``closed``: the conjunction is a proved loop invariant that implies post;
    else ``conjuncts`` are proved invariants that do not (yet) imply it."""

    conjuncts: tuple
    closed: bool
    reason: str = ""
    tried: int = 0                     # candidates generated
    passed_init: int = 0               # candidates that init implies
    stages: tuple = ()                 # the stages run
    seconds: float = 0.0
    # (Obligation, Result): the proofs of the conjuncts accepted (also of those left out) and post
    attempts: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    @property
    def invariant(self) -> Boolean | None:
        return sympy.And(*[c.formula for c in self.conjuncts]) if self.conjuncts else None

    @property
    def parts(self) -> tuple:
        return tuple(c.formula for c in self.conjuncts)

    def text(self, printer=to_infix) -> str:
        """The invariant in cut order (``And`` would sort its conjuncts)."""
        return " & ".join(printer(c.formula) for c in self.conjuncts)


# ------------------------------------------------------------------------------ the search

class _Generation:
    """The state of one generation (see ``generation_plan``)."""

    def __init__(self, problem: Problem, degree: int, prefix: str, provenance: Provenance,
                 deadline: float | None, stages: tuple, darboux_seconds: float,
                 given: tuple = ()):
        self.problem = problem
        self.degree = degree
        self.prefix = prefix
        self.provenance = provenance
        self.deadline = deadline
        self.stages = stages
        self.darboux_seconds = darboux_seconds
        self.given = tuple(given)
        self.accepted: list = []
        self.pending: list = []
        self.tried_under: dict = {}        # guess -> (methods, conjuncts accepted) last tried
        self.levelled: set = set()         # first integrals (expanded) whose levels were asked
        self.seen: set = set()
        self.out = Generated((), False)
        self._darboux = None
        self.count = 0
        self.passes = 0

    def late(self) -> bool:
        return self.deadline is not None and time.monotonic() > self.deadline

    def ob(self, tag: str, formula, description: str, kind: str) -> Obligation:
        p = self.provenance
        return Obligation(id=f"{self.prefix}/{tag}", formula=formula, description=description,
                          provenance=Provenance(p.theorem, lemma=p.lemma, premise=tag,
                                                line=p.line),
                          kind=kind, context=self.problem.context)

    def guesses(self, stage: str) -> list:
        P = self.problem
        if stage == "given":
            return list(self.given)
        if stage == "atoms":
            return atom_guesses(P)
        if stage in ("integrals", "darboux", "spaces") and self._darboux is None:
            self._darboux = darboux_results(P, self.degree, self.darboux_seconds,
                                            self.deadline)
        if stage in ("kernel", "integrals"):
            if stage == "kernel" and len(P.state) > KERNEL_STAGE_VARIABLES:
                return []
            out = []
            end = time.monotonic() + INTEGRAL_LEVEL_SECONDS
            end = end if self.deadline is None else min(end, self.deadline)
            # kernel: integral_polynomials without Darboux results is the kernel's, deduplicated
            found = integral_polynomials(P, [] if stage == "kernel" else self._darboux)
            for W, text in found:
                if W in self.levelled or -W in self.levelled:    # asked in stage kernel
                    continue
                self.levelled.add(W)
                out += level_guesses(P, W, text, stage, deadline=end)
            return out
        if stage == "darboux":
            return darboux_guesses(self._darboux)
        if stage == "factors":
            return factor_guesses(P)
        if stage == "spaces":
            return space_guesses(self._darboux)
        if stage == "lyapunov":
            return lyapunov_guesses(P, self.deadline)
        if stage == "equilibria":
            return equilibria_guesses(P, self.deadline)
        if stage == "sos":
            from .sos_barrier import contained_sos_guesses, sos_available, sos_target
            target = sos_target(P)
            if target is None:
                return []
            if not sos_available():
                self.out.notes.append("stage sos skipped: cvxpy is not installed "
                                      "(pip install 'skverify[sos]')")
                return []
            seconds = SOS_SECONDS if self.deadline is None else \
                min(SOS_SECONDS, SOS_SHARE * max(0.0, self.deadline - time.monotonic()))
            guesses, note = contained_sos_guesses(P, seconds, target)
            if note:
                self.out.notes.append(note)
            return guesses
        raise ValueError(stage)  # pragma: no cover

    def fresh(self, guesses: list) -> list:
        """The guesses not seen before, not known in every domain already, not too big."""
        known = [known_atoms(o.domain) for o in self.problem.odes]
        out = []
        for g in guesses:
            key = normal_form(g.formula)
            if key in self.seen or degree_bound(g.formula) > MAX_DEGREE:
                continue
            self.seen.add(key)
            if known and all(key in k for k in known):
                continue
            out.append(g)
        return out

    def init_filter(self, guesses: list) -> Generator:
        """Sub-plan: the guesses that init implies (decided)."""
        obs = []
        for g in guesses:
            self.count += 1
            obs.append(self.ob(f"g{self.count}/init", implication(self.problem.init, g.formula),
                               f"init implies the candidate {to_infix(g.formula)}",
                               "implication"))
        results = yield obs
        return [g for g, r in zip(guesses, results) if r.verdict is Verdict.PROVED]

    def mode_plans(self, g: Guess, cut: list, methods: tuple) -> Generator:
        """Sub-plan: the invariance searches of guess ``g`` in every mode (each of ``methods``)
        with ``cut`` in the domains; returns their outcomes, mode by mode."""
        self.count += 1
        return parallel([invariance_plan(
            ODE(o.field, sympy.And(o.domain, *cut), o.context, o.gens, o.ideal, o.mode),
            g.formula, prefix=f"{self.prefix}/g{self.count}/{o.mode or 'ode'}/{m}",
            provenance=self.provenance, method=m) for o in self.problem.odes for m in methods])

    def accept(self, g: Guess, outs: list, methods: tuple) -> bool:
        """Keep ``g`` when some method proved it in every mode."""
        odes = self.problem.odes
        per_mode = [outs[i * len(methods):(i + 1) * len(methods)] for i in range(len(odes))]
        proofs = [next((x for x in mine if x.proved), None) for mine in per_mode]
        if any(p is None for p in proofs):
            return False
        self.accepted.append(Conjunct(g.formula, g.found_by, g.stage, {
            (o.mode or "ode"): p.rule for o, p in zip(odes, proofs)}, self.passes))
        self.out.attempts += [(a.obligation, a.result) for p in proofs for a in p.attempts
                              if a.used]
        return True

    def proof_pass(self, methods: tuple, chunk: int | None = None) -> Generator:
        """Sub-plan: one pass over the pending guesses, each proved invariant in every mode
        (by any of ``methods``) with the conjuncts accepted before the pass cut into the
        domain; accepts those proved.  With ``chunk``: that many guesses at a time, and the
        pass ends after the first group that accepts one (or past the deadline).  Returns
        whether one was accepted."""
        cut = [c.formula for c in self.accepted]
        self.passes += 1
        # a guess already tried by these methods under this very cut would meet the same
        # premises again (a later stage's pass, no conjunct accepted since): left pending
        now = (methods, len(self.accepted))
        todo = [g for g in self.pending if self.tried_under.get(g) != now]
        still = [g for g in self.pending if self.tried_under.get(g) == now]
        progress = False
        size = chunk or max(1, len(todo))
        while todo:
            group, todo = todo[:size], todo[size:]
            for g in group:
                self.tried_under[g] = now
            outcomes = yield from parallel([self.mode_plans(g, cut, methods) for g in group])
            for g, outs in zip(group, outcomes):
                if self.accept(g, outs, methods):
                    progress = True
                else:
                    still.append(g)
            if chunk and (progress or self.late()):
                still += todo
                break
        self.pending = still
        return progress

    def saturate(self, lzz: bool) -> Generator:
        """Sub-plan: proof passes (the cheap rules; then, with ``lzz``, the complete one, two
        guesses at a time) while a pass accepts a guess.  Returns whether one was accepted."""
        any_new = False
        while self.pending and not self.late():
            if (yield from self.proof_pass(CHEAP_METHODS)):
                any_new = True
                continue
            if not lzz or self.late() or not (yield from self.proof_pass(("lzz",), chunk=2)):
                break
            any_new = True
        return any_new

    def post_holds(self, chosen: list) -> Generator:
        """Sub-plan: does the conjunction of ``chosen`` imply post (decided)?"""
        P = self.problem
        self.count += 1
        inv = sympy.And(*[c.formula for c in chosen])
        ob = self.ob(f"post{self.count}", implication(sympy.And(P.post_domain, inv), P.post),
                     f"the generated invariant implies the postcondition {to_infix(P.post)}",
                     "implication")
        (r,) = yield [ob]
        return (ob, r) if r.verdict is Verdict.PROVED else None

    def closes(self) -> Generator:
        """Sub-plan: does the conjunction of the accepted conjuncts imply post?  If so, the
        conjuncts that post does not need are left out, latest first -- only one that no kept
        conjunct of a later pass may rest on (its proof had it in the domain)."""
        proof = yield from self.post_holds(self.accepted)
        if proof is None:
            return False
        kept = list(self.accepted)
        for c in reversed(self.accepted):
            if len(kept) == 1 or any(k.proof_pass > c.proof_pass for k in kept if k is not c):
                continue
            fewer = [k for k in kept if k is not c]
            smaller = yield from self.post_holds(fewer)
            if smaller is not None:
                kept, proof = fewer, smaller
        self.accepted = kept
        self.out.attempts.append(proof)
        return True

    def by_parts(self) -> Generator:
        """Sub-plan: a problem of independent parts (components.py) generated part by part
        (each within its share of the time left); returns whether the conjunction of the parts'
        invariants closes the whole problem.  When it does not, the parts' conjuncts stay
        accepted (invariant for the product: components.py) for the whole problem's stages."""
        split = independent_parts(self.problem)
        if split is None:
            return False
        how, parts = split
        needed = [p for p in parts if p.has_post]
        end = None if self.deadline is None else \
            time.monotonic() + PARTS_SHARE * max(0.0, self.deadline - time.monotonic())
        stages = tuple(s for s in self.stages if s != "given")
        found, closed = [], []
        for k, part in enumerate(needed):
            now = time.monotonic()
            deadline = None if end is None else now + (end - now) / (len(needed) - k)
            sub = _Generation(part.problem, self.degree, f"{self.prefix}/part{k + 1}",
                              self.provenance, deadline, stages, self.darboux_seconds)
            out = yield from sub.plan()
            names = ", ".join(str(x) for x in part.variables)
            self.out.tried += out.tried
            self.out.passed_init += out.passed_init
            self.out.notes += [f"part {names}: {n}" for n in out.notes]
            self.out.attempts += out.attempts
            offset = self.passes
            conj = [replace(c, proof_pass=c.proof_pass + offset,
                            found_by=f"{c.found_by} (for the independent part {names})")
                    for c in out.conjuncts]
            self.passes += sub.passes + 1
            found += conj
            if out.closed:
                closed.append(conj)
                if how == "or":
                    break
            elif how == "and":
                break
        self.out.notes.append(f"independent parts: {len(parts)} ({how} of their posts), "
                              f"{len(closed)} of {len(needed)} closed")
        if closed and (how == "or" or len(closed) == len(needed)):
            self.accepted = [c for conj in closed for c in conj]
            if (yield from self.closes()):
                return True
        self.accepted = list(found)
        self.seen |= {normal_form(c.formula) for c in found}
        return False

    def plan(self) -> Generator:
        t0 = time.monotonic()
        run = []
        if (yield from self.by_parts()):
            return self.finish(True, ["parts"], t0)
        for stage in self.stages:
            if self.late():
                self.out.notes.append(f"the time budget ran out before stage {stage}")
                break
            run.append(stage)
            try:
                guesses = self.fresh(self.guesses(stage))
            except (sympy.PolynomialError, ValueError, NotImplementedError) as exc:
                self.out.notes.append(f"stage {stage}: {exc}")
                continue
            self.out.tried += len(guesses)
            kept = (yield from self.init_filter(guesses)) if guesses else []
            self.out.passed_init += len(kept)
            self.pending += kept
            if (yield from self.saturate(False)) and (yield from self.closes()):
                return self.finish(True, run, t0)
        lzz = len(self.problem.state) + len(self.problem.parameters) <= MAX_LZZ_VARIABLES
        if self.pending and not lzz:
            self.out.notes.append(f"LZZ not tried on the candidates: more than "
                                  f"{MAX_LZZ_VARIABLES} variables (its conditions are built "
                                  f"in this process, without a time limit)")
        if lzz and self.pending and not self.late() and (yield from self.saturate(True)) \
                and (yield from self.closes()):
            return self.finish(True, run, t0)
        return self.finish(False, run, t0)

    def finish(self, closed: bool, run: list, t0: float) -> Generated:
        out = self.out
        out.conjuncts, out.closed, out.stages = tuple(self.accepted), closed, tuple(run)
        out.seconds = time.monotonic() - t0
        if not closed:
            out.reason = (f"no conjunction of the {len(self.accepted)} proved candidates (of "
                          f"{out.tried} generated, {out.passed_init} true initially) implies "
                          f"the postcondition" if self.accepted else
                          f"none of the {out.tried} candidates generated ({out.passed_init} "
                          f"true initially) is proved invariant")
        return out


def generation_plan(problem: Problem, *, degree: int = 3, prefix: str = "invgen",
                    provenance: Provenance | None = None, deadline: float | None = None,
                    stages: tuple = STAGES, darboux_seconds: float = 20.0,
                    given: tuple = ()) -> Generator:
    """A plan (see ``plans``) that generates and proves an invariant for ``problem``; returns
    a :class:`Generated`.  ``deadline`` (time.monotonic()): no new stage or pass after it;
    ``darboux_seconds``: the Darboux search's limit per mode; ``given``: Guesses tried first
    (a stage "given": the conjuncts of an invariant that is not inductive as written, a
    rounded numeric certificate), proved like every other candidate."""
    provenance = provenance or Provenance("invgen")
    stages = (("given",) if given else ()) + tuple(stages)
    return _Generation(problem, degree, prefix, provenance, deadline, stages,
                       darboux_seconds, given).plan()


# ------------------------------------------------------------------------------ specs

def spec_problem(model, prop) -> Problem:
    """The generation problem of a spec's safety claim (the loop of the modes, coherence in
    every domain and in init).  ValueError for a model with transitions."""
    from ..obligations.flows import mode_flow
    from ..maths.darboux import coherence_equalities
    if getattr(model, "has_transitions", False):
        raise ValueError("the generator handles the loop of modes without transitions")
    C = model.coherence
    gens = tuple(model.state) + tuple(model.constants)
    odes = tuple(ODE(m.field, sympy.And(m.domain, C), model.constant_facts, gens,
                     tuple(mode_flow(model, m).ideal), m.name) for m in model.modes.values())
    eqs, positive = coherence_equalities(C)
    values = {s: c.value for s, c in model.constants.items() if c.value is not None}
    params = tuple(s for s, c in model.constants.items() if c.value is None)
    return Problem(odes, sympy.And(C, prop.init), prop.post, model.constant_facts, C,
                   tuple(model.state), values, params, tuple(eqs), tuple(positive))
