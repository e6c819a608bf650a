"""Invariance of a set under an ODE, by proof search: cheap sufficient rules first, then a
complete one.

The question is ``I & Q -> [x' = f & Q] I`` (every obligation's antecedent also holds the ODE's
``context``: facts about symbols the ODE does not change).  The rules, tried in this order, stop
at the first that holds:

1. ``dW`` (differential weakening): ``Q -> I``.
2. ``dI`` (differential invariant, Platzer): ``Q -> (I)'`` with the field substituted.
3. ``dbx`` (Darboux, Platzer & Tan, "Differential equation invariance axiomatization", JACM
   2020, Sec. 5): for an atom ``p ~ 0`` a polynomial cofactor ``q`` (found by dividing ``p'`` by
   ``p``, modulo the invariant ideal) with ``Q -> p' = q*p`` (for ``=``), ``Q -> p' >= q*p``
   (``>=``), ``Q & p > 0 -> p' >= q*p`` (``>``), and the mirrored forms for ``<=``, ``<``,
   ``!=``.  Soundness: ``z = p*exp(-int q)`` is monotone along the solution.
4. ``barrier`` (strict barrier certificate; Ghorbal, Sogokon & Platzer, "A hierarchy of proof
   rules for checking positive invariance of algebraic and semi-algebraic sets", 2017):
   for ``p <= 0`` or ``p < 0``, ``Q & p = 0 -> p' < 0`` (``p' > 0`` for ``p >= 0``, ``p > 0``):
   the first time the solution would cross ``p = 0`` it would have to move outward.
5. Differential cuts (``dC``): a conjunction ``J1 & ... & Jn`` proved conjunct by conjunct, each
   with the ones before it added to the domain (what ``@invariant(a, b, c)`` means in KeYmaera X);
   each conjunct by rules 1-4, or by 6 alone.
6. ``lzz``: the complete Liu-Zhan-Zhao criterion (``lzz.py``): two conditions whose universal
   closures are valid iff ``I`` is invariant.

Time (with a deadline): a premise of rules 2-4 that no solver decides does not starve the rules
after it -- their first tries in a pass share the time left (``FIRST_SHARES``: the premises'
``time_limit``), and a premise cut off there is tried again with the whole limit before LZZ;
LZZ's conditions are
built only in the time left (measured on the published nonlinear suite: the searches that ran
out of time spent it building LZZ's conditions, not deciding the other rules' premises).

One piece (about 650 lines): the rules share one search state (its cuts, memo, attempts and
clock), and the rules' premises are built by it.

Each rule's premises are obligations with ids ``<prefix>/<rule>/<premise>`` (``<prefix>/cut<k>/
<rule>/<premise>`` inside a cut chain).  A premise that fails says only that its rule does not
apply: the set may still be invariant.  The LZZ conditions are exact, so their failure is a state
where the set is really left -- still no counterexample to a claim whose initial states may
never reach it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable, Generator, Mapping

import sympy
from sympy.logic.boolalg import Boolean

from ..backends.base import Result, Verdict
from ..maths.lie import atoms_nnf, differential_formula, lie_derivative
from ..obligation import Obligation, Provenance, implication
from ..spec.formula import to_infix

__all__ = ["ODE", "Step", "Attempt", "InvarianceOutcome", "invariance_plan", "METHODS",
           "RULE_KINDS", "conjuncts", "degree_bound", "MAX_DEGREE"]

# method names a spec (or a caller) may force; "auto" tries them all in order, "cheap" all but
# the complete (and costly) LZZ criterion
METHODS = ("auto", "cheap", "dW", "dI", "darboux", "barrier", "lzz")
RULE_KINDS = {"dW": "domain", "dI": "di-step", "dbx": "darboux", "barrier": "barrier",
              "lzz": "lzz"}
_PREMISE = {"dW": "domain", "dI": "step", "dbx": "cofactor", "barrier": "boundary"}
# beyond this total degree, rules that expand derivatives are not tried (never a verdict)
MAX_DEGREE = 120
# LZZ's conditions (Lie chains, Groebner bases) over this many symbols or more are built under
# a hard limit of LZZ_BUILD_SECONDS (a 4-variable chain's bases ran 24 s in check-kyx's parent,
# past the entry's budget, with no deadline); the search is then unknown.  procs.bounded_call:
# in this process under a timer where it can be (a fork per build, as before, cost
# benchmarks-basic about 0.4 s of system time; its 26 builds take 0.1 s), else in a contained
# child.  Fewer symbols: built in this process with no limit (cheap)
LZZ_CHILD_SYMBOLS = 4
LZZ_BUILD_SECONDS = 8.0
# with a deadline, the build of LZZ's conditions keeps this much of the time left for deciding
# them (a build cut off there is unknown: the search ends with what it has, not killed)
LZZ_DECIDE_SECONDS = 1.0
# with a deadline and a premise time limit, the first try of dI and dbx in a pass takes at
# most 1/3 and 1/2 of the time left (its obligations' ``time_limit``), so that a premise no
# solver decides does not starve the rules after it (barrier); a premise cut off there
# (unknown) is tried again with the whole limit before LZZ
FIRST_SHARES = {"dI": 1 / 3, "dbx": 1 / 2}


@dataclass(frozen=True)
class ODE:
    """``x' = field & domain``; symbols without an entry in ``field`` are constant.
    ``context``: facts about the constants (antecedent of every obligation); ``gens``: the
    polynomial ring's generators (state and constants; default: the symbols that occur);
    ``ideal``: polynomials that vanish on every state considered and form an invariant ideal
    (LZZ reduces Lie derivatives modulo it)."""

    field: Mapping
    domain: Boolean = sympy.true
    context: Boolean = sympy.true
    gens: tuple = ()
    ideal: tuple = ()
    mode: str | None = None


@dataclass(frozen=True)
class Step:
    """One conjunct of a proof and the rule that proved it (``cofactor`` for dbx)."""

    formula: Boolean
    rule: str
    cofactor: sympy.Expr | None = None


@dataclass
class Attempt:
    """An obligation that was decided while searching, with the rule it belongs to; ``used``
    when it is a premise of the proof that succeeded."""

    obligation: Obligation
    result: Result
    rule: str
    used: bool = False


@dataclass
class InvarianceOutcome:
    proved: bool
    steps: tuple = ()                 # the proof (cut order); empty when not proved
    attempts: list = field(default_factory=list)
    failures: list = field(default_factory=list)   # (rule, Attempt or None, reason) per rule tried
    unknown: bool = False             # the complete rule was not decided (time, size, unsupported)
    left_at: Attempt | None = None    # LZZ failed exactly: a state where the set is left

    @property
    def rule(self) -> str:
        """A short name of the proof: ``dI``, ``dbx``, ``dC(dW, dI)``, ``lzz``..."""
        if not self.steps:
            return "none"
        if len(self.steps) == 1:
            return self.steps[0].rule
        return "dC(" + ", ".join(s.rule for s in self.steps) + ")"

    @property
    def obligations(self) -> tuple:
        return tuple(a.obligation for a in self.attempts if a.used)

    def failure_text(self) -> str:
        parts = []
        for rule, att, reason in self.failures:
            if att is not None and att.result.counterexample:
                from ..backends.base import format_value
                cex = ", ".join(f"{k}={format_value(v)}" for k, v in att.result.counterexample.items())
                parts.append(f"{rule}: {att.obligation.id} fails at {cex}")
            elif att is not None:
                parts.append(f"{rule}: {att.obligation.id} {att.result.verdict} ({att.result.reason})")
            else:
                parts.append(f"{rule}: {reason}")
        return "; ".join(parts)


def conjuncts(f) -> list:
    """The top-level conjuncts of ``f`` in normal form (``p ~ 0``)."""
    g = atoms_nnf(f)
    if g is sympy.true:
        return []
    return list(g.args) if isinstance(g, sympy.And) else [g]


def degree_bound(f) -> int:
    """An upper bound on the total degree of the polynomials in a formula or term, read off
    the expression tree without expanding anything (so a huge power costs nothing)."""
    if isinstance(f, sympy.Symbol):
        return 1
    if isinstance(f, (sympy.Number, sympy.NumberSymbol)) or f in (sympy.true, sympy.false):
        return 0
    if isinstance(f, sympy.Pow):
        base, ex = f.args
        if ex.is_Integer and ex >= 0:
            return degree_bound(base) * int(ex)
        return 10 ** 6 if base.free_symbols else 0
    if isinstance(f, sympy.Mul):
        return sum(degree_bound(a) for a in f.args)
    if isinstance(f, sympy.Function):      # cos(x), exp(x): not a polynomial at all
        return 10 ** 6
    args = getattr(f, "args", ())
    return max((degree_bound(a) for a in args), default=0)


def _is_atom(f) -> bool:
    return isinstance(f, sympy.core.relational.Relational)


_COFACTORS: dict = {}    # (p, field, ideal, gens) -> _cofactor's answer, in this process


def _cofactor(p, ode: ODE, gens) -> sympy.Expr | None:
    """q with p' = q*p + r, r reduced by p and the invariant ideal (None when q = 0); kept
    per process (the short and the full pass of a candidate ask again).  Only a candidate:
    the dbx premise with q is decided like any other."""
    key = (p, tuple(ode.field.items()), tuple(ode.ideal), tuple(gens), ode.domain)
    if key not in _COFACTORS:
        if len(_COFACTORS) >= 4096:
            _COFACTORS.clear()
        _COFACTORS[key] = _divided(p, ode, gens)
    return _COFACTORS[key]


def _divided(p, ode: ODE, gens) -> sympy.Expr | None:
    dp = lie_derivative(p, ode.field)
    if dp == 0:
        return None
    q, exact = _quotient(dp, p, ode, gens)
    if not exact:
        # the domain's definitions (y = x^2 with y in no other side) substituted first: on
        # the domain p' and p are those normal forms, so a q dividing them is as good there
        defs = _definitions(ode.domain)
        if defs:
            q2, exact2 = _quotient(sympy.expand(dp.xreplace(defs)),
                                   sympy.expand(p.xreplace(defs)), ode, gens)
            if exact2:
                q = q2
    return q


def _quotient(dp, p, ode: ODE, gens) -> tuple:
    """(q, the remainder is 0): the quotient of dp by p, reduced with the invariant ideal (q
    None when it is 0 or p cannot divide; an inexact q still serves dbx's inequality forms)."""
    if p == 0 or not p.free_symbols:
        return None, False
    try:
        quotients, r = sympy.reduced(dp, [p, *ode.ideal], *gens, order="grevlex")
    except (sympy.PolynomialError, sympy.polys.polyerrors.PolificationFailed):
        return None, False
    q = sympy.expand(quotients[0])
    return (None if q == 0 else q), r == 0 and q != 0


def _definitions(domain) -> dict:
    """``v -> g`` for the domain's top-level equations ``v = g`` (v a symbol with a number
    coefficient, g free of v), each applied to the ones before (no cycles)."""
    out: dict = {}
    for a in sympy.And.make_args(domain):
        if not isinstance(a, sympy.Eq):
            continue
        e = sympy.expand(a.lhs - a.rhs).xreplace(out)
        for v in sorted(e.free_symbols, key=lambda s: s.name):
            c = e.coeff(v)
            rest = sympy.expand(e - c * v)
            if c.is_Number and c != 0 and v not in rest.free_symbols and v not in out:
                g = sympy.expand(-rest / c)
                out = {w: sympy.expand(t.xreplace({v: g})) for w, t in out.items()}
                out[v] = g
                break
    return out


def _dbx_formula(atom, q, field_):
    p, op = atom.lhs, atom.rel_op
    dp = lie_derivative(p, field_)
    qp = sympy.expand(q * p)
    if op == "==":
        return sympy.Eq(dp, qp, evaluate=False), sympy.true
    if op == ">=":
        return sympy.Ge(dp, qp, evaluate=False), sympy.true
    if op == ">":
        return sympy.Ge(dp, qp, evaluate=False), sympy.Gt(p, 0, evaluate=False)
    if op == "<=":
        return sympy.Le(dp, qp, evaluate=False), sympy.true
    if op == "<":
        return sympy.Le(dp, qp, evaluate=False), sympy.Lt(p, 0, evaluate=False)
    return sympy.Eq(dp, qp, evaluate=False), sympy.Ne(p, 0, evaluate=False)   # !=


def _barrier_formula(atom, field_):
    p, op = atom.lhs, atom.rel_op
    if op not in ("<=", "<", ">=", ">"):
        return None
    dp = lie_derivative(p, field_)
    on = sympy.Eq(p, 0, evaluate=False)
    goal = sympy.Lt(dp, 0, evaluate=False) if op in ("<=", "<") else sympy.Gt(dp, 0, evaluate=False)
    return on, goal


_FLOWS: dict = {}      # (field, gens, ideal) -> its lzz.Flow, in this process


def _flow(ode: ODE, gens: tuple):
    """The LZZ flow of the ODE over ``gens`` (its field made integral; the ideal dropped when it
    is not invariant), made once per process: its ideal chains, bases and signs are kept
    inside it for every conjunct, pass and search (and its ideal is checked once)."""
    from ..maths.lzz import Flow, integral_field
    key = (tuple(ode.field.items()), gens, tuple(ode.ideal))
    flow = _FLOWS.get(key)
    if flow is None:
        field_ = integral_field(ode.field, gens)
        try:
            flow = Flow(field_, gens, ode.ideal)
        except ValueError:        # the ideal is not invariant under this field
            flow = Flow(field_, gens)
        if len(_FLOWS) >= 64:
            _FLOWS.clear()
        _FLOWS[key] = flow
    return flow


def _lzz_conditions(ode: ODE, gens: tuple, S, H) -> tuple:
    """LZZ's two conditions for ``S`` under ``H`` -> (forward, backward), or (None, why not):
    in this process, from LZZ_CHILD_SYMBOLS on under a hard limit (``_Search.lzz``)."""
    from ..maths.lzz import LieChainTooLong, invariance_conditions
    try:
        return invariance_conditions(_flow(ode, gens), S, H)
    except LieChainTooLong as exc:
        return None, str(exc)
    except (sympy.PolynomialError, sympy.polys.polyerrors.PolificationFailed) as exc:
        return None, f"not polynomial: {exc}"


class _Search:
    """The state of one invariance search (see ``invariance_plan``)."""

    def __init__(self, ode: ODE, inv, prefix: str, provenance: Provenance, method: str,
                 text: Callable, deadline: float | None = None,
                 premise_seconds: float | None = None):
        self.ode = ode
        self.deadline = deadline
        self.premise_seconds = premise_seconds
        self.inv = inv
        self.prefix = prefix
        self.provenance = provenance
        self.method = method
        self.printer = text
        self.printed: dict = {}
        self.domains: dict = {}            # the cuts proved (in order) -> domain_before
        self.memo: dict = {}               # (rule, conjunct) -> what it derives (derived)
        self.gens = tuple(ode.gens) or tuple(sorted(
            inv.free_symbols | ode.domain.free_symbols | ode.context.free_symbols
            | set(ode.field) | set().union(*[sympy.sympify(v, strict=True).free_symbols
                                             for v in ode.field.values()]),
            key=lambda s: s.name))
        self.too_big = max(degree_bound(inv), degree_bound(ode.domain)) > MAX_DEGREE
        # a huge polynomial is not normalised (expanding it costs more than any time limit):
        # only dW is tried, its premise decided under the decider's deadline
        self.parts = [inv] if self.too_big else (conjuncts(inv) or [sympy.true])
        self.attempts: list[Attempt] = []
        self.failures: list = []
        self.lzz_not_built = False       # LZZ's conditions cut off (lzz): unknown, not failed

    # -- obligations ---------------------------------------------------------------------
    def text(self, f) -> str:
        """``f`` printed for a description, once per formula (a conjunct is described by
        every rule and in every pass)."""
        out = self.printed.get(f)
        if out is None:
            out = self.printed[f] = self.printer(f)
        return out

    def derived(self, key, build):
        """What a rule derives from conjunct k alone (its Lie derivative, cofactor, ...): built
        once, although the rule is tried again in each pass that adds cuts."""
        if key not in self.memo:
            self.memo[key] = build()
        return self.memo[key]

    def ob(self, rule: str, premise: str, where: str | None, formula,
           description: str) -> Obligation:
        where = f"{where}/" if where else ""
        return Obligation(
            id=f"{self.prefix}/{where}{rule}/{premise}", formula=formula,
            description=description,
            provenance=Provenance(self.provenance.theorem, lemma=self.provenance.lemma,
                                  premise=f"{where}{rule}/{premise}", mode=self.ode.mode,
                                  line=self.provenance.line),
            kind=RULE_KINDS[rule], context=self.ode.context)

    def domain_before(self, proved: dict):
        """The domain with the conjuncts proved so far cut in (in proof order); built once
        per set of cuts (every rule of a pass asks for it)."""
        cuts = tuple(proved)
        out = self.domains.get(cuts)
        if out is None:
            out = self.domains[cuts] = sympy.And(self.ode.domain,
                                                 *[step.formula for step, _ in proved.values()])
        return out

    def cheap(self, rule: str, k: int, proved: dict, passes: int) -> tuple[Obligation, Step] | None:
        """The premise of a cheap rule for conjunct k, with the conjuncts proved so far in the
        domain (None when the rule does not apply)."""
        J = self.parts[k]
        D = self.domain_before(proved)
        idx = self.where(k, passes)
        after = " (after the cuts before it)" if proved else ""
        mode = f"mode {self.ode.mode}" if self.ode.mode else "the ODE"
        Jt = self.text(J)
        if rule == "dW":
            return (self.ob("dW", "domain", idx, implication(D, J),
                            f"{Jt} holds throughout {mode}: its domain implies it{after} (dW)"),
                    Step(J, "dW"))
        if self.too_big:
            return None
        if rule == "dI":
            step = self.derived(("dI", k), lambda: differential_formula(J, self.ode.field))
            return (self.ob("dI", "step", idx, implication(D, step),
                            f"{Jt} is a differential invariant of {mode}{after}: "
                            f"{self.text(step)} in the domain (dI)"), Step(J, "dI"))
        if not _is_atom(J):
            return None
        if rule == "dbx":
            q = self.derived(("q", k), lambda: _cofactor(J.lhs, self.ode, self.gens))
            if q is None:
                return None
            goal, extra = self.derived(("dbx", k), lambda: _dbx_formula(J, q, self.ode.field))
            return (self.ob("dbx", "cofactor", idx, implication(sympy.And(D, extra), goal),
                            f"{Jt} is invariant in {mode} by Darboux{after}: "
                            f"{self.text(goal)} with cofactor {self.text(q)} (dbx)"),
                    Step(J, "dbx", q))
        if rule == "barrier":
            parts = self.derived(("barrier", k), lambda: _barrier_formula(J, self.ode.field))
            if parts is None:
                return None
            on, goal = parts
            return (self.ob("barrier", "boundary", idx,
                            implication(sympy.And(D, on), goal),
                            f"{Jt} is invariant in {mode} by a strict barrier{after}: "
                            f"{self.text(goal)} where {self.text(on)} (barrier)"),
                    Step(J, "barrier"))
        raise ValueError(rule)  # pragma: no cover

    def lzz(self, S, H, where: str | None):
        """The two LZZ obligations for ``S`` under the domain ``H`` (None, reason when the
        conditions cannot be built)."""
        if self.too_big:
            return None, f"degree above {MAX_DEGREE}: not tried"
        if len(self.gens) < LZZ_CHILD_SYMBOLS:
            fwd, bwd = _lzz_conditions(self.ode, self.gens, S, H)
        else:
            from ..backends.procs import bounded_call
            limit = LZZ_BUILD_SECONDS
            if self.deadline is not None:
                left = self.deadline - time.monotonic() - LZZ_DECIDE_SECONDS
                if left <= 0.1:
                    self.lzz_not_built = True
                    return None, "no time left to build its conditions"
                limit = min(limit, left)
            answer = bounded_call(_lzz_conditions, (self.ode, self.gens, S, H), limit)
            if answer[0] == "timeout":
                self.lzz_not_built = True
                return None, f"its conditions were not built within {limit:.3g} s"
            if answer[0] != "ok":           # the build failed: no verdict either
                self.lzz_not_built = True
                return None, f"its conditions were not built: {answer[1]}"
            fwd, bwd = answer[1]
        if fwd is None:
            return None, bwd
        St = self.text(S)
        mode = f"mode {self.ode.mode}" if self.ode.mode else "the ODE"
        return [self.ob("lzz", "inward", where, fwd,
                        f"{St} is invariant in {mode} (LZZ, exact): from every state of it in "
                        f"the domain the flow stays in it for a while"),
                self.ob("lzz", "closed", where, bwd,
                        f"{St} is invariant in {mode} (LZZ, exact): no state outside it is "
                        f"reached from inside it through the domain")], ""

    def record(self, obs, results, rules) -> list[Attempt]:
        out = [Attempt(o, r, rule) for o, r, rule in zip(obs, results, rules)]
        self.attempts.extend(out)
        return out

    # -- the search ------------------------------------------------------------------------
    def plan(self) -> Generator:
        """Differential saturation: every conjunct not yet proved is tried with the ones proved
        so far in the domain (cheap rules first, LZZ when they make no progress), until all
        are proved or a pass adds none; then LZZ on the whole set."""
        n = len(self.parts)
        allowed = self.allowed()
        proved: dict = {}                  # k -> (Step, [Attempt]), in proof (cut) order
        passes = 0
        tried: dict = {}                   # (k, rule) -> the cuts it was tried with
        while len(proved) < n:
            passes += 1
            before = len(proved)
            yield from self.cheap_pass(allowed, tried, proved, passes)
            if len(proved) == n:
                break
            if len(proved) > before:
                continue                   # more cuts in the domain: the cheap rules again
            if "lzz" not in allowed:
                break
            todo = []
            for k in range(n):
                if k in proved or not self.first_try(tried, k, "lzz", proved):
                    continue
                obs, reason = self.lzz(self.parts[k], self.domain_before(proved),
                                       self.where(k, passes))
                if obs is None:
                    self.failures.append(("lzz", None, reason))
                else:
                    todo.append((k, obs))
            if not todo:
                break
            results = yield [o for _, obs in todo for o in obs]
            for i, (k, obs) in enumerate(todo):
                atts = self.record(obs, results[2 * i:2 * i + 2], ["lzz", "lzz"])
                if all(a.result.verdict is Verdict.PROVED for a in atts):
                    proved[k] = (Step(self.parts[k], "lzz"), atts)
                else:
                    bad = next(a for a in atts if a.result.verdict is not Verdict.PROVED)
                    self.failures.append(("lzz", bad, ""))
            if len(proved) == before:
                break
        if len(proved) == n:
            return self.success(list(proved.values()))
        if n == 1 or "lzz" not in allowed:
            # one conjunct: its LZZ (under the ODE's own domain) was LZZ on the whole set
            return self.failure(unknown=self._lzz_unknown() if "lzz" in allowed
                                else self._any_unknown(), whole_set_lzz=n == 1)
        # the cuts failed: LZZ on the whole set
        obs, reason = self.lzz(self.inv, self.ode.domain, None)
        if obs is None:
            self.failures.append(("lzz", None, reason))
            return self.failure(unknown=True)
        results = yield obs
        atts = self.record(obs, results, ["lzz", "lzz"])
        if all(a.result.verdict is Verdict.PROVED for a in atts):
            return self.success([(Step(self.inv, "lzz"), atts)])
        bad = next(a for a in atts if a.result.verdict is not Verdict.PROVED)
        self.failures.append(("lzz", bad, ""))
        return self.failure(unknown=bad.result.verdict is not Verdict.REFUTED,
                            whole_set_lzz=True)

    def cheap_pass(self, allowed: set, tried: dict, proved: dict, passes: int) -> Generator:
        """One pass of the cheap rules over the conjuncts not yet proved (adding to
        ``proved``), one rule per batch: a conjunct proved by a rule is not tried by the next
        one, and the next sees it cut into the domain.  The premises cut off by their share
        of the time are tried again at the end of a pass that proved nothing."""
        n = len(self.parts)
        before = len(proved)
        cut: list = []
        for rule in ("dW", "dI", "dbx", "barrier"):
            if rule not in allowed:
                continue
            todo = [(k, rule, made) for k in range(n) if k not in proved
                    if self.first_try(tried, k, rule, proved)
                    and (made := self.cheap(rule, k, proved, passes)) is not None]
            if not todo:
                continue
            batch = self.shared([o for _, _, (o, _) in todo], rule)
            results = yield batch
            atts = self.record(batch, results, [rule] * len(todo))
            for (k, _r, (_o, step)), att in zip(todo, atts):
                if k not in proved and att.result.verdict is Verdict.PROVED:
                    proved[k] = (step, [att])
                elif att.obligation.time_limit is not None \
                        and att.result.verdict is Verdict.UNKNOWN:
                    cut.append((k, rule, (att.obligation, step)))
            self._note_failures(todo, atts, proved)
        if len(proved) == before and cut:
            yield from self.again(cut, proved)

    def shared(self, obligations: list, rule: str) -> list:
        """A rule's first tries in a pass, each with its share of the time left as its
        ``time_limit`` when that is below the driver's limit (``FIRST_SHARES``)."""
        share = FIRST_SHARES.get(rule)
        if share is None or self.deadline is None or not self.premise_seconds:
            return obligations
        limit = share * (self.deadline - time.monotonic())
        if limit >= self.premise_seconds:
            return obligations
        return [replace(o, time_limit=max(limit, 0.05)) for o in obligations]

    def again(self, cut: list, proved: dict) -> Generator:
        """The premises cut off by their share, tried again (conjuncts still unproved, in
        order) with the driver's whole limit when that is now longer (at least 1.5 times)."""
        limit = min(self.premise_seconds, self.deadline - time.monotonic())
        # the driver's limit, or what is left of the search when that is less (the retry comes
        # late: the whole limit could run past the search's deadline into its worker's kill)
        again = None if limit >= self.premise_seconds else limit
        todo = [(k, r, (replace(o, time_limit=again), step)) for k, r, (o, step) in cut
                if k not in proved and limit >= 1.5 * o.time_limit]
        if not todo:
            return
        obs = [o for _, _, (o, _) in todo]
        results = yield obs
        atts = self.record(obs, results, [r for _, r, _ in todo])
        for (k, _r, (_o, step)), att in zip(todo, atts):
            if k not in proved and att.result.verdict is Verdict.PROVED:
                proved[k] = (step, [att])

    @staticmethod
    def first_try(tried: dict, k: int, rule: str, proved: dict) -> bool:
        """Is conjunct k not yet tried by ``rule`` with these cuts in the domain?  (The same
        premise again would fail again.)  Records the try."""
        cuts = tuple(proved)
        if tried.get((k, rule)) == cuts:
            return False
        tried[(k, rule)] = cuts
        return True

    def where(self, k: int, passes: int) -> str | None:
        """The id segment of conjunct k in pass ``passes`` (None for a single conjunct)."""
        if len(self.parts) == 1:
            return None
        return f"cut{k + 1}" + (f"-{passes}" if passes > 1 else "")

    def allowed(self) -> set:
        if self.too_big:
            self.failures.append(("dI", None, f"degree above {MAX_DEGREE}: only dW tried"))
            return {"dW"} & self._allowed()
        return self._allowed()

    def _allowed(self) -> set:
        m = self.method
        if m == "auto":
            return {"dW", "dI", "dbx", "barrier", "lzz"}
        if m == "cheap":
            return {"dW", "dI", "dbx", "barrier"}
        return {"darboux": {"dbx"}, "dW": {"dW"}, "dI": {"dI"}, "barrier": {"barrier"},
                "lzz": {"lzz"}}[m]

    def _note_failures(self, todo, atts, proved):
        for (k, r, _), att in zip(todo, atts):
            if k not in proved and att.result.verdict is not Verdict.PROVED:
                if not any(f[0] == r for f in self.failures):
                    self.failures.append((r, att, ""))

    def _any_unknown(self) -> bool:
        return any(a.result.verdict in (Verdict.UNKNOWN, Verdict.ERROR) for a in self.attempts)

    def _lzz_unknown(self) -> bool:
        lz = [a for a in self.attempts if a.rule == "lzz"]
        if not lz or self.lzz_not_built:
            return True
        return not any(a.result.verdict is Verdict.REFUTED for a in lz)

    def success(self, parts) -> InvarianceOutcome:
        steps = []
        for step, atts in parts:
            steps.append(step)
            for a in atts:
                a.used = True
        return InvarianceOutcome(True, tuple(steps), self.attempts, [], False)

    def failure(self, unknown: bool, whole_set_lzz: bool = False) -> InvarianceOutcome:
        """``left_at``: LZZ's exact refutation of the whole set under the ODE's domain -- the
        last LZZ failure, and only when it was about the whole set (``whole_set_lzz``).  LZZ
        refuting one conjunct with only some of the others cut into the domain says nothing
        about the whole set (x <= 1 & y <= 0 can be invariant while y <= 0 alone is not)."""
        last = self.failures[-1] if self.failures else None
        left = None
        if (whole_set_lzz and last is not None and last[0] == "lzz" and last[1] is not None
                and last[1].result.verdict is Verdict.REFUTED):
            left = last[1]
        return InvarianceOutcome(False, (), self.attempts, list(self.failures), unknown, left)


def invariance_plan(ode: ODE, inv, *, prefix: str, provenance: Provenance,
                    method: str = "auto", text: Callable | None = None,
                    deadline: float | None = None,
                    premise_seconds: float | None = None) -> Generator:
    """A plan (see ``plans``) that decides ``inv & Q -> [x' = f & Q] inv`` by the rules of the
    module docstring; returns an :class:`InvarianceOutcome`.  ``method`` forces one rule
    (``METHODS``); ``text`` prints formulas in descriptions (default ``to_infix``);
    ``deadline`` (``time.monotonic()``): when the driver stops deciding, and
    ``premise_seconds``: its time limit per premise (with both, the rules share the time:
    see the module docstring)."""
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r} (expected one of {', '.join(METHODS)})")
    return _Search(ode, inv, prefix, provenance, method, text or to_infix, deadline,
                   premise_seconds).plan()
