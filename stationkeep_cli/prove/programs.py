"""Weakest preconditions of dL's box fragment, loop induction, the ODE portfolio.

A problem is a dL formula built from first-order formulas (sympy), ``&``/``|``/``->``/``!``
(:class:`Connective`), ``\\forall`` (:class:`Forall`) and boxes ``[alpha]P`` (:class:`Box`)
over hybrid programs: ``x := e`` (:class:`Assign`), ``x := *`` (:class:`AssignAny`), ``?Q``
(:class:`Test`), ``a; b`` (:class:`Seq`), ``a ++ b`` (:class:`Choice`), ``{a}*`` (:class:`Loop`)
and ``{x' = f & Q}`` (:class:`Evolve`).

Proof (Platzer, "Logical Foundations of Cyber-Physical Systems", 2018, ch. 5-7 and 11): the
program is executed symbolically.  A state maps each program variable to a term over the initial
values and fresh symbols; a path condition collects what is known.  The rules are dL's axioms read
forwards, so that no substitution ever goes under a binder (no capture):

* ``[x := e]P <-> P(e)``: the state maps ``x`` to the value of ``e``;
* ``[x := *]P <-> \\forall x P``: ``x`` gets a fresh symbol (obligations are universally closed);
* ``[?Q]P <-> (Q -> P)``: ``Q`` joins the path condition;
* ``[a; b]P <-> [a][b]P``, ``[a ++ b]P <-> [a]P & [b]P`` (both branches are proved);
* ``{a}*`` by induction with an invariant ``J`` (the candidates, in order): ``init`` (``J`` now),
  ``step`` (from a fresh state of the loop's variables where ``J`` holds, ``[a]J``), ``use``
  (from another fresh state where ``J`` holds, the rest of the program);
* ``[x' = f & Q]P``: either an invariant ``J`` of the ODE (``init``: ``Q -> J`` now; ``J`` is
  invariant by the shared portfolio of prove/invariance.py -- dW, dI, dbx, barrier, dC, LZZ --
  with the path condition as the constant context; the rest runs from a fresh state where
  ``J & Q`` holds: ``[x'=f&Q]P <- [x'=f&Q]J & \\forall x (J & Q -> P)``, KeYmaera X's
  generalisation ``MR``), or, when the ODE has a polynomial closed form ``x(t)``, the solution:
  the rest runs from the state ``x(t)`` for a fresh ``t >= 0`` with ``Q`` at ``0`` and at ``t``
  (weaker than ``Q`` on all of ``[0, t]``, so the rule proves a stronger claim: sound).

The premises are questions: an :class:`~stationkeep_cli.obligation.Obligation` (a first-order
formula, answered by a ``Result``) or an :class:`InvarianceQuestion` (answered by an
:class:`InvarianceAnswer`).  :func:`proof_plan` is a plan in the sense of prove/plans.py over these
questions; a premise that fails makes the claim *not proved*, never false.

:func:`refutation_plan` looks for a real counterexample: the runs in which every loop repeats at
most once (``UNROLL`` times in the deeper search, fewer first) and every ODE lasts 0 (the discrete
steps alone, exactly: tests and domains are in the path condition); a counterexample to ``path condition -> postcondition``, re-checked exactly by
the backends, is such a run.  A hypothesis that had to be weakened (a box in an antecedent)
makes the search give up: its counterexample might not be a state of the real precondition.

One piece (about 870 lines): the program and formula types, the prover and the refuter are one
reading of dL's box fragment (the refuter is the prover's symbolic execution with loops
unrolled a bounded number of times and ODEs of duration 0).
"""
from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Callable, Generator

import sympy
from sympy.core.relational import Relational
from sympy.logic.boolalg import Boolean, BooleanFunction

from ..backends.base import Result, Verdict
from ..maths.lie import unevaluated_lattice
from ..obligation import Obligation, Provenance, implication
from .invariance import ODE
from .plans import parallel

__all__ = ["Assign", "AssignAny", "Test", "Seq", "Choice", "Loop", "Evolve", "Box",
           "Connective", "Forall", "InvarianceQuestion", "InvarianceAnswer", "ProofOutcome",
           "Refutation", "bound_variables", "discrete_wp", "is_first_order", "map_formulas", "proof_plan",
           "refutation_plan", "Candidate", "CandidateRequest", "drive_program", "RunQuestion",
           "substituted", "conjunction"]

MAX_QUESTIONS = 400        # premises one proof may ask; beyond that the rest are unknown
MAX_UNKNOWN = 8            # premises that ended unknown (time limits) before the rest are not asked


# ------------------------------------------------------------------------------ programs

@dataclass(frozen=True)
class Assign:
    var: sympy.Symbol
    expr: sympy.Expr


@dataclass(frozen=True)
class AssignAny:
    var: sympy.Symbol


@dataclass(frozen=True)
class Test:
    cond: object             # a problem formula (first-order, or with boxes)


@dataclass(frozen=True)
class Seq:
    parts: tuple


@dataclass(frozen=True)
class Choice:
    branches: tuple


@dataclass(frozen=True)
class Loop:
    body: object
    invariants: tuple = ()   # @invariant(...): a tuple of conjunct tuples (first-order)


@dataclass(frozen=True)
class Evolve:
    field: tuple             # ((x, f), ...)
    domain: Boolean = sympy.true
    cuts: tuple = ()         # @invariant(...) on the ODE: differential cuts in order

    @property
    def variables(self) -> tuple:
        return tuple(x for x, _ in self.field)


@dataclass(frozen=True)
class Box:
    program: object
    post: object


@dataclass(frozen=True)
class Connective:
    op: str                  # "&", "|", "->", "!"
    args: tuple


@dataclass(frozen=True)
class Forall:
    var: sympy.Symbol
    body: object


def bound_variables(p) -> set:
    """The variables a program may change."""
    if isinstance(p, (Assign, AssignAny)):
        return {p.var}
    if isinstance(p, Seq):
        return set().union(*[bound_variables(q) for q in p.parts])
    if isinstance(p, Choice):
        return set().union(*[bound_variables(q) for q in p.branches])
    if isinstance(p, Loop):
        return bound_variables(p.body)
    if isinstance(p, Evolve):
        return set(p.variables)
    return set()


def map_formulas(x, fn: Callable):
    """``x`` (a problem formula or a program) with ``fn`` applied to every first-order formula
    in it (tests, domains, cuts, invariants, postconditions)."""
    if is_first_order(x):
        return fn(x)
    if isinstance(x, Box):
        return Box(map_formulas(x.program, fn), map_formulas(x.post, fn))
    if isinstance(x, Connective):
        return Connective(x.op, tuple(map_formulas(a, fn) for a in x.args))
    if isinstance(x, Forall):
        return Forall(x.var, map_formulas(x.body, fn))
    if isinstance(x, Test):
        return Test(map_formulas(x.cond, fn))
    if isinstance(x, Seq):
        return Seq(tuple(map_formulas(q, fn) for q in x.parts))
    if isinstance(x, Choice):
        return Choice(tuple(map_formulas(q, fn) for q in x.branches))
    if isinstance(x, Loop):
        return Loop(map_formulas(x.body, fn), tuple(fn(j) for j in x.invariants))
    if isinstance(x, Evolve):
        return Evolve(x.field, fn(x.domain), tuple(fn(c) for c in x.cuts))
    return x


def is_first_order(f) -> bool:
    return isinstance(f, (Boolean, bool))


def discrete_wp(programs, post):
    """``[a1; ...; an]post`` as a first-order formula when every ``ai`` is built from
    assignments, tests of first-order formulas, sequences and choices (dL's axioms, exact), else
    None.  Substitution is simultaneous (``xreplace``) and sympy formulas bind nothing, so it
    cannot capture."""
    if not is_first_order(post):
        return None
    for p in reversed(list(programs)):
        post = _wp1(p, post)
        if post is None:
            return None
    return post


def _wp1(p, post):
    if isinstance(p, Assign):
        return post.xreplace({p.var: p.expr})
    if isinstance(p, Test):
        return sympy.Implies(p.cond, post) if is_first_order(p.cond) else None
    if isinstance(p, Seq):
        return discrete_wp(p.parts, post)
    if isinstance(p, Choice):
        parts = [_wp1(b, post) for b in p.branches]
        return None if any(q is None for q in parts) else sympy.And(*parts)
    return None


# ------------------------------------------------------------------------------ questions

@dataclass(frozen=True)
class InvarianceQuestion:
    """Is ``inv`` invariant under ``ode`` (prove/invariance.py)?  ``prefix`` names its
    obligations."""

    ode: ODE
    inv: Boolean
    prefix: str
    provenance: Provenance
    method: str = "auto"          # invariance.METHODS: "cheap" leaves LZZ out


@dataclass(frozen=True)
class RunQuestion:
    """Is there a run of ``x' = field & domain`` from a state of ``start`` that violates
    ``post``?  Answered by a ``prove.runs.RunCounterexample`` or None (all formulas over
    ``gens``, the program variables)."""

    id: str
    field: tuple
    gens: tuple
    start: Boolean
    domain: Boolean
    post: Boolean
    provenance: Provenance


@dataclass(frozen=True)
class InvarianceAnswer:
    proved: bool
    rule: str = ""
    reason: str = ""
    unknown: bool = False


@dataclass(frozen=True)
class Candidate:
    """An invariant to try for a loop or an ODE (first-order, over the program variables)."""

    source: str
    formula: Boolean
    given: bool = True


@dataclass(frozen=True)
class CandidateRequest:
    """What a candidate producer is told: ``kind`` "loop" or "ode", the node, the goal after it
    (first-order or None), the invariants of the loops around it (innermost first), and the
    problem's precondition."""

    kind: str
    node: object
    goal: Boolean | None
    loop_invariants: tuple
    precondition: Boolean
    tests: tuple = ()         # first-order tests on the way to the node that still hold


@dataclass
class ProofOutcome:
    proved: bool
    failures: list = field(default_factory=list)    # "id: reason" of failed premises
    unknown: bool = False
    rules: list = field(default_factory=list)       # what proved each loop/ODE
    loop_invariants: list = field(default_factory=list)   # (path, J, source) of each loop proved

    @staticmethod
    def all_of(outs: list) -> "ProofOutcome":
        return ProofOutcome(all(o.proved for o in outs),
                            [f for o in outs for f in o.failures],
                            any(o.unknown for o in outs), [r for o in outs for r in o.rules],
                            [j for o in outs for j in o.loop_invariants])


@dataclass
class Refutation:
    """A real counterexample: the obligation, its exactly re-checked state -- or a run
    certified exactly by prove/runs.py (``run``: its RunCounterexample; ``obligation`` None)."""

    obligation: Obligation | None
    result: Result | None
    run: object = None
    where: str = ""


# --------------------------------------------------------------------------- the state

# ODE -> (t, {x: x(t)}) or None: the polynomial closed forms found (prover and refuter share
# them: sympy's ODE solving is the costly part of a box-fragment plan)
_SOLUTIONS: dict = {}


# facts -> their conjunction (the states of one proof share their facts: And sorts them)
_CONDITIONS: dict = {}


def conjunction(facts) -> Boolean:
    """The conjunction of ``facts`` in their order (nested conjunctions flattened, repeats and
    ``true`` dropped, ``false`` absorbing), without sympy's And constructor, which
    canonicalises every comparison and sorts the arguments on each call: a path condition of
    a dozen facts cost about a millisecond, once per premise.  The same formula (not ``==``
    to sympy's And, whose arguments are sorted), its conjuncts in the order the program met
    them."""
    args: dict = {}
    stack = list(reversed(facts))
    while stack:
        f = stack.pop()
        if f is sympy.false:
            return sympy.false
        if isinstance(f, sympy.And):
            stack.extend(reversed(f.args))
        elif f is not sympy.true:
            args[f] = None
    if not args:
        return sympy.true
    if len(args) == 1:
        return next(iter(args))
    return unevaluated_lattice(sympy.And, tuple(args))


def substituted(f, mapping: dict):
    """``f.xreplace(mapping)`` with the comparisons rebuilt unevaluated, as the archives'
    formulas are built (kyx/to_sympy.py): sympy's evaluation of a comparison asks the
    assumptions system whether it is decided (``v___3**2 - 2*b*x >= 0`` over real symbols),
    which was most of the CPU of a box-fragment plan.  Only a comparison of two numbers is
    folded to true or false; the connectives are rebuilt as usual.  The formula means the
    same: a comparison that sympy would have decided is left to the deciders."""
    if isinstance(f, Relational):
        lhs, rhs = f.lhs.xreplace(mapping), f.rhs.xreplace(mapping)
        if lhs is f.lhs and rhs is f.rhs:
            return f
        if lhs.is_number and rhs.is_number:
            return f.func(lhs, rhs)
        return f.func(lhs, rhs, evaluate=False)
    if isinstance(f, BooleanFunction):
        args = [substituted(a, mapping) for a in f.args]
        if all(a is b for a, b in zip(args, f.args)):
            return f
        return conjunction(args) if isinstance(f, sympy.And) else f.func(*args)
    return f.xreplace(mapping)


@dataclass(frozen=True)
class _State:
    values: tuple = ()        # ((var, term), ...)
    facts: tuple = ()
    exact: bool = True        # every fact is exactly what the run knows (no weakening)

    def of(self, f):
        return substituted(f, self.mapping) if self.values else f

    @cached_property
    def mapping(self) -> dict:
        return dict(self.values)

    def set(self, var, term) -> "_State":
        vals = dict(self.values)
        vals[var] = term
        return replace(self, values=tuple(vals.items()))

    def assume(self, *fs, exact: bool = True) -> "_State":
        new = tuple(f for f in fs if f is not sympy.true)
        return replace(self, facts=self.facts + new, exact=self.exact and exact)

    def condition(self) -> Boolean:
        known = _CONDITIONS.get(self.facts)
        if known is None:
            if len(_CONDITIONS) >= 4096:
                _CONDITIONS.clear()
            known = _CONDITIONS[self.facts] = conjunction(self.facts)
        return known


@dataclass(frozen=True)
class _Where:
    path: str                 # e.g. "&1.++2.loop1"
    loops: tuple = ()         # invariants of the enclosing loops, innermost first
    tests: tuple = ()         # first-order tests passed that still hold of the variables

    def sub(self, part: str) -> "_Where":
        return replace(self, path=f"{self.path}.{part}" if self.path else part)

    def test(self, cond) -> "_Where":
        return replace(self, tests=self.tests + (cond,)) if is_first_order(cond) else self

    def changed(self, variables) -> "_Where":
        """Forget the tests about ``variables`` (they were assigned or evolved)."""
        keep = tuple(c for c in self.tests if not (c.free_symbols & set(variables)))
        return replace(self, tests=keep) if len(keep) != len(self.tests) else self


class _Prover:
    """The symbolic execution of one problem (``name``: the prefix of every question id)."""

    def __init__(self, name: str, candidates: Callable, precondition: Boolean,
                 provenance: Provenance, text: Callable, deadline: float | None):
        self.name = name
        self.candidates = candidates
        self.precondition = precondition
        self.provenance = provenance
        self.text = text
        self.deadline = deadline
        self.counter = itertools.count(1)
        self.asked = 0
        self.unknowns = 0
        self.solutions: dict = _SOLUTIONS     # shared: a closed form depends on the ODE only
        self.fresh_symbols: set = set()
        self.run_questions = 0

    def fresh(self, var) -> sympy.Symbol:
        # three underscores: no dL name has them (``x__1`` is ``x_`` with index 1, a program
        # variable of its own), so the symbol is fresh
        s = sympy.Symbol(f"{var.name}___{next(self.counter)}", real=True)
        self.fresh_symbols.add(s)
        return s

    def havoc(self, st: _State, variables) -> _State:
        for x in sorted(variables, key=lambda s: s.name):
            st = st.set(x, self.fresh(x))
        return st

    def out_of_budget(self) -> bool:
        return (self.asked >= MAX_QUESTIONS or self.unknowns >= MAX_UNKNOWN
                or (self.deadline is not None and time.monotonic() > self.deadline))

    # -- premises -----------------------------------------------------------------------
    def obligation(self, oid: str, formula, description: str) -> Obligation:
        prov = replace(self.provenance, premise=oid)
        return Obligation(id=f"{self.name}/{oid}", formula=formula, description=description,
                          provenance=prov, kind="implication")

    def first_order(self, st: _State, goal, where: _Where, rule: str, premise: str):
        """Sub-plan: ``path condition -> goal`` (goal first-order, in the state ``st``)."""
        oid = f"{where.path or 'top'}/{rule}/{premise}"
        if self.out_of_budget():
            return ProofOutcome(False, [f"{oid}: not decided (the proof's budget is used up)"],
                                True)
        self.asked += 1
        ob = self.obligation(oid, implication(st.condition(), st.of(goal)),
                             f"{rule} {premise}: {self.text(goal)}")
        (r,) = yield [ob]
        if r.verdict is Verdict.PROVED:
            return ProofOutcome(True)
        self.unknowns += r.verdict is Verdict.UNKNOWN
        why = r.reason.strip().splitlines()[-1] if r.reason and r.reason.strip() else ""
        if r.counterexample:
            why = "fails at " + ", ".join(f"{k}={v}" for k, v in r.counterexample.items())
        return ProofOutcome(False, [f"{oid}: {why or r.verdict.name.lower()}"],
                            r.verdict is Verdict.UNKNOWN)

    def assume(self, st: _State, f) -> _State:
        """``st`` with the hypothesis ``f``: exactly when it is first-order (or a discrete box),
        else weakened (what it says at once, or nothing) and marked inexact."""
        g, exact = self.consequence(st, f)
        return st.assume(g, exact=exact)

    def consequence(self, st: _State, f) -> tuple:
        """(a first-order formula implied by ``f`` in ``st``, exact?)."""
        if is_first_order(f):
            return st.of(f), True
        if isinstance(f, Connective) and f.op == "&":
            parts = [self.consequence(st, a) for a in f.args]
            return sympy.And(*[p for p, _ in parts]), all(e for _, e in parts)
        if isinstance(f, Box):
            wp = discrete_wp([f.program], f.post)
            if wp is not None:
                return st.of(wp), True
            if isinstance(f.program, Evolve) and is_first_order(f.post):
                # the run of duration 0: Q -> P now
                return st.of(sympy.Implies(f.program.domain, f.post)), False
        if isinstance(f, Forall) and is_first_order(f.body):
            return st.of(sympy.And(*_instances(f.var, f.body))), False
        return sympy.true, False

    # -- formulas -----------------------------------------------------------------------
    def prove(self, st: _State, f, where: _Where):
        """Sub-plan: ``f`` holds in ``st`` (under its path condition)."""
        if is_first_order(f):
            return (yield from self.first_order(st, f, where, "fo", "post"))
        if isinstance(f, Box):
            return (yield from self.execute(st, [f.program], f.post, where))
        if isinstance(f, Forall):
            return (yield from self.prove(st.set(f.var, self.fresh(f.var)), f.body, where))
        if isinstance(f, Connective) and f.op == "&":
            outs = yield from parallel([self.prove(st, a, where.sub(f"&{i + 1}"))
                                        for i, a in enumerate(f.args)])
            return ProofOutcome.all_of(outs)
        if isinstance(f, Connective) and f.op == "->":
            a, b = f.args
            return (yield from self.prove(self.assume(st, a), b, where))
        if isinstance(f, Connective) and f.op == "|":
            a, b = f.args
            if is_first_order(a):
                return (yield from self.prove(st.assume(st.of(sympy.Not(a))), b, where))
            if is_first_order(b):
                return (yield from self.prove(st.assume(st.of(sympy.Not(b))), a, where))
        return ProofOutcome(False, [f"{where.path or 'top'}: {type(f).__name__} "
                                    f"{getattr(f, 'op', '')} of modal formulas is not supported"])

    def discrete_step(self, st: _State, p, where: _Where):
        """``(state, where)`` after ``x := e``, ``x := *`` or ``?Q``; None for other programs."""
        if isinstance(p, Assign):
            return st.set(p.var, st.of(p.expr)), where.changed({p.var})
        if isinstance(p, AssignAny):
            return st.set(p.var, self.fresh(p.var)), where.changed({p.var})
        if isinstance(p, Test):
            return self.assume(st, p.cond), where.test(p.cond)
        return None

    def execute(self, st: _State, stack: list, goal, where: _Where):
        """Sub-plan: ``[stack[0]; stack[1]; ...]goal`` in ``st``."""
        while stack:
            p, stack = stack[0], list(stack[1:])
            stepped = self.discrete_step(st, p, where)
            if stepped is not None:
                st, where = stepped
            elif isinstance(p, Seq):
                stack = list(p.parts) + stack
            elif isinstance(p, Choice):
                outs = yield from parallel([self.execute(st, [b] + stack, goal,
                                                         where.sub(f"++{i + 1}"))
                                            for i, b in enumerate(p.branches)])
                return ProofOutcome.all_of(outs)
            elif isinstance(p, Loop):
                return (yield from self.loop(st, p, stack, goal, where))
            elif isinstance(p, Evolve):
                return (yield from self.evolve(st, p, stack, goal, where))
            else:
                raise TypeError(f"not a program: {p!r}")
        return (yield from self.prove(st, goal, where))

    # -- loops ----------------------------------------------------------------------------
    def request(self, kind, node, stack, goal, where) -> CandidateRequest:
        target = discrete_wp(stack, goal) if is_first_order(goal) else None
        return CandidateRequest(kind, node, target, where.loops, self.precondition, where.tests)

    def loop(self, st: _State, node: Loop, stack: list, goal, where: _Where):
        """Sub-plan: loop induction, one candidate after the other."""
        cands = self.candidates(self.request("loop", node, stack, goal, where))
        bv = bound_variables(node.body)
        failures, unknown = [], False
        for k, cand in enumerate(cands, start=1):
            if self.out_of_budget():
                unknown = True
                break
            w = where.sub(f"loop{k}").changed(bv)
            J = cand.formula
            inner = replace(w, loops=(J,) + where.loops, tests=())
            s1 = self.havoc(st, bv)
            s2 = self.havoc(st, bv)
            outs = yield from parallel([
                self.first_order(st, J, w, "loop", "init"),
                self.execute(s1.assume(s1.of(J)), [node.body], J, inner.sub("step")),
                self.execute(s2.assume(s2.of(J)), stack, goal, w.sub("use"))])
            res = ProofOutcome.all_of(outs)
            if res.proved:
                res.rules.insert(0, f"loop induction with {self.text(J)} ({cand.source})")
                res.loop_invariants.insert(0, (w.path, J, cand.source))
                return res
            failures += [f"[{cand.source}] {x}" for x in res.failures[:3]]
            unknown = unknown or res.unknown
        if not cands:
            failures.append(f"{where.path or 'top'}: no loop invariant candidate")
        return ProofOutcome(False, failures, unknown)

    # -- ODEs -----------------------------------------------------------------------------
    def solution(self, node: Evolve):
        """``(t, {x: x(t)})`` when the ODE has a polynomial closed form, else None."""
        if node not in self.solutions:
            from .runs import closed_form
            t = sympy.Symbol("t__ode", real=True)
            xs = node.variables
            others = set().union(*[sympy.sympify(f, strict=True).free_symbols for _, f in node.field]) - set(xs)
            gens = tuple(xs) + tuple(sorted(others, key=lambda s: s.name))
            try:
                sol = closed_form(dict(node.field), gens, t=t, deadline=time.monotonic() + 2,
                                  polynomial=True)
            except Exception:  # noqa: BLE001 - sympy may fail on odd fields: no closed form
                sol = None
            if sol is not None and not all(sympy.expand(sol[x]).is_polynomial(t, *gens)
                                           for x in xs):
                sol = None
            if len(self.solutions) >= 512:
                self.solutions.clear()
            self.solutions[node] = None if sol is None else (t, {x: sol[x] for x in xs})
        return self.solutions[node]

    def evolve(self, st: _State, node: Evolve, stack: list, goal, where: _Where):
        """Sub-plan: the ODE by an invariant (given cuts first, then the candidates) or by its
        solution."""
        cands = list(self.candidates(self.request("ode", node, stack, goal, where)))
        attempts = [("inv", c) for c in cands if c.given]
        if self.solution(node) is not None:
            # the given invariants by the cheap rules, then the solution, then the given ones
            # by every rule (LZZ is costly: not built when the solution proves the ODE)
            attempts = [("cheap", c) for _, c in attempts] + [("solve", None)] + attempts
        attempts += [("inv", c) for c in cands if not c.given]
        failures, unknown = [], False
        for k, (how, cand) in enumerate(attempts, start=1):
            if self.out_of_budget():
                unknown = True
                break
            w = where.sub(f"ode{k}")
            if how == "solve":
                res = yield from self.solve(st, node, stack, goal, w)
                label = "solve"
            else:
                res = yield from self.ode_invariant(st, node, cand.formula, stack, goal, w,
                                                    "cheap" if how == "cheap" else "auto")
                label = f"{self.text(cand.formula)} ({cand.source})"
            if res.proved:
                return res
            failures += [f"[{label}] {x}" for x in res.failures[:3]]
            unknown = unknown or res.unknown
        if not attempts:
            failures.append(f"{where.path or 'top'}: no ODE invariant candidate and no "
                            f"polynomial solution")
        return ProofOutcome(False, failures, unknown)

    def ode_invariant(self, st: _State, node: Evolve, J, stack: list, goal, w: _Where,
                      method: str = "auto"):
        """Sub-plan: ``J`` holds at the start (where the domain does), ``J`` is invariant (by
        the invariance rules ``method``), and the rest holds from every state of ``J`` and the
        domain."""
        xs = node.variables
        after = self.havoc(st, xs)
        sub = dict(after.values)
        fld = {sub[x]: _moved(f, st, sub, xs) for x, f in node.field}
        inv, dom = after.of(J), after.of(node.domain)
        context = st.condition()
        syms = set().union(*[e.free_symbols for e in fld.values()], inv.free_symbols,
                           dom.free_symbols, context.free_symbols) | set(fld)
        gens = tuple(sorted(syms, key=lambda s: s.name))
        ode = ODE(field=fld, domain=dom, context=context, gens=gens, mode=w.path)
        q = InvarianceQuestion(ode, inv, f"{self.name}/{w.path}/ode",
                               replace(self.provenance, premise=f"{w.path}/ode/invariance"),
                               method)
        outs = yield from parallel([
            self.first_order(st.assume(st.of(node.domain)), J, w, "ode", "init"),
            self.ask_invariance(q, w),
            self.execute(after.assume(inv, dom), stack, goal, w.sub("then").changed(xs))])
        res = ProofOutcome.all_of(outs)
        if res.proved:
            rule = outs[1].rules[0] if outs[1].rules else "invariant"
            res.rules = [f"ODE invariant {self.text(J)} by {rule}"] + outs[2].rules
        return res

    def ask_invariance(self, q: InvarianceQuestion, w: _Where):
        if self.out_of_budget():
            return ProofOutcome(False, [f"{w.path}/ode/invariance: not decided (budget)"], True)
        self.asked += 1
        (a,) = yield [q]
        if a.proved:
            return ProofOutcome(True, rules=[a.rule])
        self.unknowns += a.unknown
        return ProofOutcome(False, [f"{w.path}/ode/invariance: {a.reason}"], a.unknown)

    def solve(self, st: _State, node: Evolve, stack: list, goal, w: _Where):
        """Sub-plan: the rest from the solution at a fresh time ``t >= 0`` (domain at 0 and t)."""
        t0, sol = self.solution(node)
        t = self.fresh(sympy.Symbol("t"))
        now = dict(st.values)
        start = {x: now.get(x, x) for x in set().union(*[e.free_symbols for e in sol.values()])}
        start[t0] = t
        after = st
        for x in node.variables:
            after = after.set(x, sol[x].xreplace(start))
        after = after.assume(sympy.Ge(t, 0), st.of(node.domain), after.of(node.domain),
                             exact=False)
        res = yield from self.execute(after, stack, goal, w.sub("solve").changed(node.variables))
        if res.proved:
            res.rules.insert(0, "ODE solved (polynomial closed form)")
        return res


def _instances(var, body) -> list:
    """Instances of ``\\forall var body`` (each implied by it): ``var`` replaced by the root of
    every comparison of ``body`` that is linear in ``var``."""
    out = []
    for atom in body.atoms(sympy.core.relational.Relational):
        p = sympy.expand(atom.lhs - atom.rhs)
        if var not in p.free_symbols or sympy.degree(p, var) != 1:
            continue
        a, b = p.coeff(var, 1), p.coeff(var, 0)
        if a.is_number and a != 0:
            inst = body.xreplace({var: -b / a})
            if inst not in out:
                out.append(inst)
    return out


def _moved(f, st: _State, sub: dict, xs) -> sympy.Expr:
    """The right-hand side ``f`` over the ODE's fresh variables (``sub``) and, for every other
    symbol, its value in ``st``."""
    vals = dict(st.values)
    m = {}
    for s in sympy.sympify(f, strict=True).free_symbols:
        m[s] = sub[s] if s in xs else vals.get(s, s)
    return sympy.expand(sympy.sympify(f, strict=True).xreplace(m))


# ------------------------------------------------------------------------------ refutation

MAX_RUN_QUESTIONS = 4      # ODE runs a refutation may ask for
UNROLL = 8                 # the deeper refutation (``runs``): each loop repeated 0 to 8 times


class _Refuter(_Prover):
    """The runs with loops repeated at most once and ODEs of duration 0; with ``runs``, loops
    repeated up to UNROLL times (fewer repetitions first, within the question budget) and also
    the runs whose first ODE lasts longer (certified by prove/runs.py) when the state before
    it is a plain description of the program variables."""

    def __init__(self, *args, runs: bool = False, **kw):
        super().__init__(*args, **kw)
        self.with_runs = runs
        self.unroll = UNROLL if runs else 1

    def counterexample(self, st: _State, f, where: _Where):
        """Sub-plan: a real counterexample to ``f`` in ``st``, or None."""
        if not st.exact or self.out_of_budget():
            return None
        if is_first_order(f):
            self.asked += 1
            oid = f"{where.path or 'top'}/refute/zero"
            ob = replace(self.obligation(oid, implication(st.condition(), st.of(f)),
                                         "no run of the discrete steps alone violates the "
                                         "postcondition"), kind="refutation")
            (r,) = yield [ob]
            if r.verdict is Verdict.REFUTED and (r.counterexample
                                                 or not ob.formula.free_symbols):
                return Refutation(ob, r, where=where.path)
            if r.verdict is Verdict.UNKNOWN:   # a time limit: at most MAX_UNKNOWN of them
                self.unknowns += 1
            return None
        if isinstance(f, Box):
            return (yield from self.runs(st, [f.program], f.post, where))
        if isinstance(f, Forall):
            return (yield from self.counterexample(st.set(f.var, self.fresh(f.var)), f.body,
                                                   where))
        if isinstance(f, Connective) and f.op == "&":
            for i, a in enumerate(f.args):
                r = yield from self.counterexample(st, a, where.sub(f"&{i + 1}"))
                if r is not None:
                    return r
            return None
        if isinstance(f, Connective) and f.op == "->":
            a, b = f.args
            return (yield from self.counterexample(self.assume(st, a), b, where))
        return None

    def runs(self, st: _State, stack: list, goal, where: _Where):
        """Sub-plan: a counterexample among the runs of ``[stack]goal`` from ``st``, or None."""
        while stack:
            p, stack = stack[0], list(stack[1:])
            stepped = self.discrete_step(st, p, where)
            if stepped is not None:
                st, where = stepped
            elif isinstance(p, Seq):
                stack = list(p.parts) + stack
            elif isinstance(p, Evolve):
                if self.with_runs:
                    r = yield from self.ode_run(st, p, stack, goal, where)
                    if r is not None:
                        return r
                st = st.assume(st.of(p.domain))          # the run of duration 0
            elif isinstance(p, (Choice, Loop)):
                options = (list(p.branches) if isinstance(p, Choice)
                           else [Seq((p.body,) * k) for k in range(self.unroll + 1)])
                for i, b in enumerate(options):
                    if self.out_of_budget():     # no more paths: with UNROLL, 9^k of them
                        return None
                    step = f"run{i + 1}" if isinstance(p, Choice) else f"repeat{i}"
                    r = yield from self.runs(st, [b] + stack, goal, where.sub(step))
                    if r is not None:
                        return r
                return None
        return (yield from self.counterexample(st, goal, where))


    def run_start(self, st: _State, variables: set):
        """The states of ``variables`` the ODE may start in, as a formula over the program
        variables: the path condition and the assigned values -- or None when that needs a
        quantifier (a fresh symbol, or an overwritten variable the path condition mentions)."""
        vals = {x: e for x, e in st.values if e != x}
        cond = st.condition()
        used = set(cond.free_symbols).union(*[vals.get(x, x).free_symbols
                                              if hasattr(vals.get(x, x), "free_symbols")
                                              else set() for x in variables])
        if used & self.fresh_symbols or used & set(vals):
            return None
        eqs = [sympy.Eq(x, vals[x]) for x in sorted(variables & set(vals), key=lambda s: s.name)]
        return sympy.And(cond, *eqs)

    def ode_run(self, st: _State, node: Evolve, stack: list, goal, where: _Where):
        """Sub-plan: a certified run of ``node`` from the current states to a violation of the
        rest (a discrete rest, first-order goal), or None."""
        post = discrete_wp(stack, goal) if is_first_order(goal) else None
        if post is None or not st.exact or self.run_questions >= MAX_RUN_QUESTIONS:
            return None
        syms = set(post.free_symbols) | set(node.domain.free_symbols) | set(node.variables)
        for _, f in node.field:
            syms |= sympy.sympify(f, strict=True).free_symbols
        start = self.run_start(st, syms)
        if start is None:
            return None
        self.run_questions += 1
        gens = tuple(sorted(syms | start.free_symbols, key=lambda s: s.name))
        q = RunQuestion(f"{self.name}/{where.path or 'top'}/run", node.field, gens, start,
                        node.domain, post, replace(self.provenance, premise="refute-run"))
        (run,) = yield [q]
        if run is not None and getattr(run, "certified", False):
            return Refutation(None, None, run, where.path or "top")
        return None


# ------------------------------------------------------------------------------ the plans

def proof_plan(problem, *, name: str, candidates: Callable, precondition=sympy.true,
               provenance: Provenance | None = None, text: Callable = str,
               deadline: float | None = None) -> Generator:
    """A plan that proves ``problem``; returns a :class:`ProofOutcome`.  ``candidates`` maps a
    :class:`CandidateRequest` to the :class:`Candidate` list to try, in order."""
    prov = provenance or Provenance("kyx", lemma=name)
    return _Prover(name, candidates, precondition, prov, text, deadline).prove(
        _State(), problem, _Where(""))


def refutation_plan(problem, *, name: str, provenance: Provenance | None = None,
                    text: Callable = str, deadline: float | None = None,
                    runs: bool = False) -> Generator:
    """A plan that looks for a real counterexample run of the discrete steps alone (with
    ``runs``: also runs whose first ODE has a positive duration, :class:`RunQuestion`);
    returns a :class:`Refutation` or None."""
    prov = provenance or Provenance("kyx", lemma=name)
    return _Refuter(name, lambda req: [], sympy.true, prov, text, deadline,
                    runs=runs).counterexample(_State(), problem, _Where(""))



def drive_program(plan: Generator, decider):
    """Run a proof or refutation plan to its end in this process: obligations go to
    ``decider.decide``, invariance questions to prove/invariance.py's search over the same
    decider (check-kyx runs them as worker tasks instead, kyximport/boxcheck.py)."""
    from .invariance import invariance_plan
    from .plans import drive
    try:
        batch = next(plan)
        while True:
            answers = []
            for q in batch:
                if isinstance(q, InvarianceQuestion):
                    out = drive(invariance_plan(q.ode, q.inv, prefix=q.prefix,
                                                provenance=q.provenance), decider)
                    answers.append(InvarianceAnswer(out.proved, out.rule, out.failure_text(),
                                                    out.unknown))
                elif isinstance(q, RunQuestion):
                    from .runs import violating_run
                    answers.append(violating_run(dict(q.field), q.gens, q.start, q.domain,
                                                 q.post, deadline=time.monotonic() + 10))
                else:
                    answers.append(decider.decide([q])[0])
            batch = plan.send(answers)
    except StopIteration as stop:
        return stop.value
