"""Parametric verdicts (issue 15 section 3): for which values of the spec's parameters
(``constants: {c: {parameter: "0 < c & c < 2"}}``) each claim holds.

1. **The reference proof.**  The parameters are given exact reference values (``--at``, or a
   value of their ranges) and the claims are decided as usual (``model_plan``).  A proved
   claim's proof is a fixed set of premises: the obligations it used, and those of the claims
   it rests on (coherence, abstraction).
2. **Each premise's set, by quantifier elimination.**  A premise ``forall x. F(c, x)`` (the
   reference value's facts replaced by the declared range of ``c``) is handed to QEPCAD B with
   ``c`` free: its answer is the exact, quantifier-free set of the values of ``c`` where that
   premise holds (``backends/qepcad.eliminate``).  A premise that does not mention a
   parameter holds for every value.  A premise QEPCAD cannot take (too large, a timeout) is
   listed as not computed: the claim's set is then an upper bound on where this proof works,
   and only the samples speak for the rest.
3. **The claim's set** is the intersection, with the declared range: the values where every
   premise of the reference proof holds, i.e. where *this proof* proves the claim (the
   invariance rules chosen by proof search are part of the proof: at other values another rule
   might succeed, so the set is exact for this proof and a lower bound for the claim).
   For one parameter it is a union of intervals with exact algebraic end points.
4. **Checks by samples.**  A rational (or algebraic) value in every cell of the boundaries and
   at the boundaries: inside, the ordinary check at that value must prove the claim; outside,
   a premise that the set excludes must be refuted at that value by an exact counterexample.
   The obligations built at each sample are compared with the reference proof's (a builder
   that used the parameter's value, not its symbol, would differ): a difference is reported.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import sympy

from ..backends.base import exact_sign, format_value
from ..maths.algebraic import defining_facts
from ..spec.formula import to_infix
from ..spec.model import HybridModel

__all__ = ["Interval", "PremiseSet", "ClaimRange", "Analysis", "with_values", "premise_sets",
           "claim_range", "intervals", "interval_text", "sample_values", "inside",
           "proof_premises", "reference_values", "analyse"]


@dataclass(frozen=True)
class Interval:
    lo: sympy.Expr                   # -oo allowed
    hi: sympy.Expr                   # oo allowed
    lo_closed: bool
    hi_closed: bool

    def contains(self, v) -> bool:
        above = self.lo is sympy.S.NegativeInfinity or \
            (exact_sign(v - self.lo) >= 0 if self.lo_closed else exact_sign(v - self.lo) > 0)
        below = self.hi is sympy.S.Infinity or \
            (exact_sign(v - self.hi) <= 0 if self.hi_closed else exact_sign(v - self.hi) < 0)
        return above and below


@dataclass
class PremiseSet:
    id: str
    parameters: tuple                # the parameter symbols it mentions
    formula: object = None           # where it holds (quantifier-free in the parameters)
    reason: str = ""                 # why not computed
    obligation: object = None        # the premise, as built at the reference values


@dataclass
class ClaimRange:
    claim: str
    premises: list                   # PremiseSet of the reference proof
    formula: object = sympy.false    # the claim's set (with the declared range)
    sets: dict = field(default_factory=dict)     # parameter -> [Interval] (univariate parts)
    checks: list = field(default_factory=list)   # (values, inside, verdict text, ok)

    @property
    def uncomputed(self) -> list:
        return [p for p in self.premises if p.parameters and p.formula is None]

    @property
    def computed(self) -> list:
        return [p for p in self.premises if p.parameters and p.formula is not None]


# ------------------------------------------------------------------------ the model

def with_values(model: HybridModel, values: dict) -> HybridModel:
    """The model with each parameter in ``values`` (symbol -> exact number) an exact constant
    (its defining facts); ValueError when a value is outside the parameter's range."""
    consts = dict(model.constants)
    for sym, value in values.items():
        c = consts[sym]
        if _holds(c.facts, {**values}) is False:
            raise ValueError(f"{sym.name} = {value} is outside its range {to_infix(c.facts)}")
        consts[sym] = dataclasses.replace(c, value=value, facts=defining_facts(value, sym),
                                          parameter=False)
    return dataclasses.replace(model, constants=consts)


def _holds(formula, values: dict) -> bool | None:
    """The exact truth of ``formula`` at ``values`` (symbol -> number); None: undecided."""
    from ..backends.base import falsifies
    from ..obligation import Obligation, Provenance
    point = Obligation("point", formula, "", Provenance("parameters"), "point")
    false = falsifies(point, {sym.name: v for sym, v in values.items()})
    return None if false is None else not false


def _range_facts(model: HybridModel) -> sympy.Basic:
    return sympy.And(*[c.facts for c in model.constants.values() if c.parameter])


def _fixed_facts(model: HybridModel) -> sympy.Basic:
    return sympy.And(*[c.facts for c in model.constants.values() if not c.parameter])


# ------------------------------------------------------------------------ premises

def proof_premises(claim, claims: dict) -> list:
    """The obligations a proved claim's proof rests on: its own used premises and those of
    the claims it depends on (each id once; refutation searches are no premises)."""
    seen, out = set(), []
    for c in [claim] + [claims[d] for d in claim.depends if d in claims]:
        for a in c.used:
            ob = a.obligation
            if ob.kind != "refutation" and ob.id not in seen:
                seen.add(ob.id)
                out.append(ob)
    return out


def premise_sets(model: HybridModel, obligations, timeout_s: float = 30.0,
                 known: dict | None = None) -> list:
    """Each premise's set of parameter values (QEPCAD); ``known`` caches by obligation id."""
    from ..backends.qepcad import eliminate
    params = set(model.parameters)
    assume, fixed = _range_facts(model), _fixed_facts(model)
    known = {} if known is None else known
    out = []
    for ob in obligations:
        mine = tuple(sorted(ob.formula.free_symbols & params, key=lambda s: s.name))
        if not mine:
            out.append(PremiseSet(ob.id, (), sympy.true, obligation=ob))
            continue
        if ob.id not in known:
            body = sympy.Implies(fixed, ob.formula) if fixed is not sympy.true else ob.formula
            facts = sympy.And(*[a for a in sympy.And.make_args(assume)
                                if a.free_symbols <= set(mine)])
            status, value = eliminate(body, mine, facts, timeout_s)
            if status == "ok":
                value = sympy.And(facts, value)
            known[ob.id] = PremiseSet(ob.id, mine, value if status == "ok" else None,
                                      "" if status == "ok" else value, ob)
        out.append(known[ob.id])
    return out


def claim_range(model: HybridModel, claim_id: str, premises: list, reference: dict) -> ClaimRange:
    """The intersection of the premises' sets with the declared range; per parameter, its
    slice through the reference values of the others (a union of intervals)."""
    parts = [_range_facts(model)] + [p.formula for p in premises
                                     if p.parameters and p.formula is not None]
    seen = []
    for f in parts:
        for a in sympy.And.make_args(f):
            if a not in seen:
                seen.append(a)
    formula = sympy.And(*seen)
    out = ClaimRange(claim_id, premises, formula)
    for p in model.parameters:
        others = {q: v for q, v in reference.items() if q != p}
        out.sets[p] = intervals(formula, p, others)
    return out


# ------------------------------------------------------------------------ intervals

def _roots(formula, p, others: dict) -> list:
    """The real roots in ``p`` of the formula's polynomials, the other parameters at their
    values ``others``: an irrational value ``a`` of ``q`` is eliminated by the resultant with
    its minimal polynomial (a superset of the roots: extra ones only split cells)."""
    roots = set()
    for rel in formula.atoms(sympy.core.relational.Relational):
        expr = sympy.expand(rel.lhs - rel.rhs)
        for q, a in others.items():
            if q not in expr.free_symbols:
                continue
            if a.is_Rational:
                expr = sympy.expand(expr.subs(q, a))
            else:
                expr = sympy.resultant(expr, sympy.minimal_polynomial(a, q), q)
        if p not in expr.free_symbols or expr.free_symbols - {p}:
            continue
        for fac, _m in sympy.factor_list(sympy.Poly(expr, p))[1]:
            roots.update(sympy.Poly(fac, p).real_roots())
    return sorted(roots, key=lambda r: sympy.N(r, 50))


def _between(a, b) -> sympy.Rational:
    """A simple rational strictly between a and b (either may be infinite)."""
    if a is sympy.S.NegativeInfinity and b is sympy.S.Infinity:
        return sympy.Integer(0)
    if a is sympy.S.NegativeInfinity:
        return sympy.floor(sympy.N(b, 30)) - 1
    if b is sympy.S.Infinity:
        return sympy.ceiling(sympy.N(a, 30)) + 1
    for q in range(1, 10000):
        c = sympy.Rational(sympy.floor(sympy.N(a, 50) * q) + 1, q)
        if exact_sign(c - a) > 0 and exact_sign(c - b) < 0:
            return c
    raise ValueError(f"no rational found between {a} and {b}")  # pragma: no cover


def intervals(formula, p, others: dict | None = None) -> list:
    """The set of values of ``p`` where ``formula`` holds, the other parameters at their
    values ``others``, as sorted disjoint intervals with exact end points (the formula is
    evaluated exactly at every root of its polynomials and at a rational between consecutive
    roots)."""
    others = others or {}
    roots = _roots(formula, p, others)
    cells = []                                     # (sample, lo, hi) or (root, root, root)
    edges = [sympy.S.NegativeInfinity] + roots + [sympy.S.Infinity]
    for i in range(len(edges) - 1):
        cells.append(("open", edges[i], edges[i + 1], _between(edges[i], edges[i + 1])))
        if i + 1 < len(edges) - 1:
            r = edges[i + 1]
            cells.append(("point", r, r, r))
    out: list[Interval] = []
    for kind, lo, hi, v in cells:
        if not _holds(formula, {**others, p: v}):
            continue
        closed = kind == "point"
        if out and out[-1].hi == lo and (out[-1].hi_closed or closed):
            last = out.pop()
            out.append(Interval(last.lo, hi, last.lo_closed, closed))
        else:
            out.append(Interval(lo, hi, closed, closed))
    return out


def _end(v) -> str:
    if v.is_Rational or not isinstance(v, sympy.CRootOf):
        return to_infix(v)
    return format_value(v)


def interval_text(p, ivs: list) -> str:
    """``0 < s & s <= sqrt(2)``, unions joined by ``|``; ``false`` for the empty set."""
    if not ivs:
        return "false"
    parts = []
    for iv in ivs:
        n = p.name
        if iv.lo == iv.hi:
            parts.append(f"{n} = {_end(iv.lo)}")
            continue
        conds = []
        if iv.lo is not sympy.S.NegativeInfinity:
            conds.append(f"{_end(iv.lo)} {'<=' if iv.lo_closed else '<'} {n}")
        if iv.hi is not sympy.S.Infinity:
            conds.append(f"{n} {'<=' if iv.hi_closed else '<'} {_end(iv.hi)}")
        parts.append(" & ".join(conds) or "true")
    return " | ".join(parts) if len(parts) > 1 else parts[0]


def inside(ivs: list, v) -> bool:
    return any(iv.contains(v) for iv in ivs)


def sample_values(p, ranges: list, declared: list, limit: int = 9) -> list:
    """Values of ``p`` to check: every boundary of the claims' sets inside the declared range
    and a rational in every cell between them (at most ``limit``, boundaries first)."""
    points = set()
    for ivs in ranges:
        for iv in ivs:
            for e in (iv.lo, iv.hi):
                if e.is_finite and inside(declared, e):
                    points.add(e)
    edges = sorted(points, key=lambda r: sympy.N(r, 50))
    lo = [iv.lo for iv in declared][:1] or [sympy.S.NegativeInfinity]
    hi = [iv.hi for iv in declared][-1:] or [sympy.S.Infinity]
    cuts = lo + edges + hi
    cells = [_between(a, b) for a, b in zip(cuts, cuts[1:]) if a != b]
    cells = [c for c in cells if inside(declared, c)]
    return (edges + cells)[:limit]


# ------------------------------------------------------------------------ the analysis

@dataclass
class Analysis:
    reference: dict                  # parameter -> value
    ranges: list                     # ClaimRange, one per claim
    unproved: list                   # (claim id, verdict text) not proved at the reference
    differing: list = field(default_factory=list)   # (sample, obligation id): rebuilt apart


def reference_values(model: HybridModel, given: dict) -> dict:
    """The reference value of each parameter: ``given`` (symbol -> value), else a value of
    its range found by the auxiliary solver (a rational)."""
    from ..backends.queries import satisfiable
    out = dict(given)
    missing = [p for p in model.parameters if p not in out]
    if missing:
        m = satisfiable(sympy.And(_range_facts(model), *[sympy.Eq(k, v) for k, v in out.items()]))
        if m.status != "sat":
            raise ValueError("the parameters' ranges have no common value: " + m.status)
        for p in missing:
            out[p] = m.values.get(p.name, sympy.Integer(0))
    return out


def _claims_at(model: HybridModel, values: dict, drive_plan) -> dict:
    from .spec_claims import model_plan
    return {c.id: c for c in drive_plan(model_plan(with_values(model, values)))}


def analyse(model: HybridModel, drive_plan, given: dict, timeout_s: float = 30.0,
            samples: int = 7, progress=None) -> Analysis:
    """The whole analysis (module docstring); ``drive_plan(plan)`` decides a plan's
    obligations (prove.plans.drive over a Decider)."""
    from .claims import ClaimVerdict
    say = progress or (lambda _text: None)
    ref = reference_values(model, given)
    say("reference proof at " + ", ".join(f"{p.name} = {to_infix(v)}" for p, v in ref.items()))
    claims = _claims_at(model, ref, drive_plan)
    known: dict = {}
    ranges, unproved = [], []
    for cid, c in claims.items():
        if c.verdict is not ClaimVerdict.PROVED:
            unproved.append((cid, str(c.verdict)))
            continue
        say(f"quantifier elimination: {cid}")
        sets = premise_sets(model, proof_premises(c, claims), timeout_s, known)
        ranges.append(claim_range(model, cid, sets, ref))
    out = Analysis(ref, ranges, unproved)
    _check_samples(model, out, claims, drive_plan, samples, say)
    return out


def _check_samples(model, analysis: Analysis, ref_claims: dict, drive_plan, limit, say):
    """Run the ordinary check at the sample values; then recompute the sets (premises found
    value-dependent are void) and compare each sample's verdicts with them."""
    from .claims import ClaimVerdict
    declared = {p: intervals(model.constants[p].facts, p) for p in model.parameters
                if model.constants[p].facts.free_symbols <= {p}}
    runs, done = [], {}
    for p in model.parameters:
        ranges = [r.sets[p] for r in analysis.ranges if p in r.sets]
        for v in sample_values(p, ranges, declared.get(p, [Interval(
                sympy.S.NegativeInfinity, sympy.S.Infinity, False, False)]), limit):
            values = {**analysis.reference, p: v}
            key = tuple(sorted((q.name, str(x)) for q, x in values.items()))
            say(f"sample {p.name} = {to_infix(v)}")
            if key not in done:
                done[key] = _claims_at(model, values, drive_plan)
            claims = done[key]
            _compare_premises(analysis, ref_claims, claims, values)
            runs.append((p, values, claims))
    analysis.ranges = [claim_range(model, r.claim, r.premises, analysis.reference)
                       for r in analysis.ranges]
    for p, values, claims in runs:
        for r in analysis.ranges:
            c = claims.get(r.claim)
            verdict = c.verdict if c is not None else None
            expect = inside(r.sets[p], values[p])
            evidence = "" if expect else _evidence(model, r, values, drive_plan)
            # an upper bound (premises not computed) need not be proved inside
            ok = (verdict is ClaimVerdict.PROVED or bool(r.uncomputed)) if expect \
                else bool(evidence)
            r.checks.append((values, expect, str(verdict), evidence, ok))


def _compare_premises(analysis: Analysis, ref_claims: dict, claims: dict, values: dict):
    """A premise rebuilt differently at a sample was built from the parameter's value, not
    its symbol: its set is void (not computed), the claims that use it say so."""
    ref = {a.obligation.id: a.obligation.formula for c in ref_claims.values() for a in c.used}
    text = ", ".join(f"{p.name} = {to_infix(v)}" for p, v in values.items())
    for c in claims.values():
        for a in c.used:
            f = ref.get(a.obligation.id)
            if f is not None and f != a.obligation.formula:
                analysis.differing.append((dict(values), a.obligation.id))
                for r in analysis.ranges:
                    for p in r.premises:
                        if p.id == a.obligation.id and not p.reason.startswith("built"):
                            p.parameters = p.parameters or tuple(values)
                            p.formula = None
                            p.reason = (f"built from the parameters' values, not their "
                                        f"symbols (rebuilt differently at {text})")


def _evidence(model, r: ClaimRange, values: dict, drive_plan) -> str:
    """A premise of the reference proof whose set excludes ``values``, refuted there by an
    exact counterexample ("" when none is)."""
    from ..backends.base import Verdict
    from ..obligation import Obligation
    from .plans import decide_one
    at = with_values(model, values)
    for p in r.computed:
        if _holds(p.formula, values) is not False:
            continue
        ob = p.obligation
        probe = Obligation(ob.id, ob.formula, ob.description, ob.provenance, ob.kind,
                           context=at.constant_facts)
        res = drive_plan(decide_one(probe))
        if res.verdict is Verdict.REFUTED and res.counterexample:
            state = ", ".join(f"{k}={format_value(x)}" for k, x in res.counterexample.items())
            return f"{p.id} fails at {state}"
    return ""
