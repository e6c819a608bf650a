"""Reachability (the paper's Section 5): a chain of staging-set lemmas and Theorem 2.

Rule SP-exit (what skverify implements; the paper's SP with the domain semantics of dL)
------------------------------------------------------------------------------------------
For a lemma ``X0 -> <{x' = f & H}> XT`` with staging set S, progress p and epsilon > 0:

  progress    S -> epsilon > 0 & p >= 0 & p' <= -epsilon
  init        X0 & !XT -> S
  invariance  S & !XT -> [{x' = f & !XT}] S            (decided exactly by LZZ, lzz.py)
  domain      X0 | S -> H
  exit        (a)  XT & In_{-f}(S) -> H                 the first state of XT reached from S
              (b)  S & !XT & In_f(XT) -> In_f(H)         ... or XT is entered at once from S
  --------------------------------------------------------------------------------------
  existence   every solution that stays in S on a finite interval is bounded there
              (existence.py: premises reachability/<lemma>/existence/*)
  --------------------------------------------------------------------------------------
  X0 -> <{x' = f & H}> XT, within time p(x0)/epsilon.

When no bounds are found the existence premise is not discharged: the lemma then holds only
under the assumption that the solution from x0 exists on [0, p(x0)/epsilon] (printed with the
theorem, which is then never counted as proved).  It is no formality: x' = x^2, y' = 1 from
x = 1, y = 0 with progress 2 - y meets every other premise for the target y >= 2, but the
solution x = 1/(1 - t) ends at t = 1 (Tan & Platzer, FM 2019 / FAC 2021, on dV's existence
premise).

Soundness.  Take x0 in X0; if x0 is in XT, the run of length 0 is in H (domain).  Otherwise x0 is
in S (init).  Let [0, tau) be the maximal interval of existence of the solution (f is
polynomial).  If the solution never entered XT on it, it would stay in !XT, hence in S
(invariance), where p decreases at rate >= epsilon and stays >= 0 (progress): tau <=
p(x0)/epsilon would be finite, the solution bounded on [0, tau) (existence), which the blow-up
alternative of ODEs excludes.  So let t* < tau be the infimum of the times at which x(t) is in
XT.  Before t* the solution stays in !XT, hence in S, so t* <= p(x0)/epsilon.  On [0, t*) the
solution is in S, hence in H (domain).  If x(t*) is in XT, it is a state of XT whose backward flow
lies in S, so it is in H by (a).  If not, x([0, t*]) lies in !XT, so x(t*) is in S (invariance),
and states of XT come arbitrarily soon after t*; as the solution is analytic, it lies in XT on a
whole interval (t*, t* + delta), and by (b) in H on a interval after t*: stopping inside both
gives a run in H that ends in XT.  In either case the run ends in XT within p(x0)/epsilon.

The paper prints SP (Sogokon & Jackson, FM 2015) with the invariance premise under the domain
!(H & XT) and no exit premise.  That printed rule is sound too under the existence assumption
(the same argument with t* the first time in H & XT), but its invariance premise alone
already fails for the paper's own lemmas 1 and 2 (the strict domain 2*g > s), at the
very states the exit premise reports (tests/obligations/test_reach.py checks both).  The unsound reading is
the domain H & !XT: a staging set that leaves H outside the target satisfies that premise
vacuously where it leaves.  SP-exit asks invariance only under !XT and puts the domain question
into the exit premise, which names the state; when XT & coherence lies in H (the default spec)
the exit premise holds trivially and SP-exit is the printed rule.

Angles: conditions on phi (and pi) are translated into polynomial conditions on its cosine and
sine variables (angles.py).  The translation needs phi in its range along the runs used; the
``angle-branch`` premise shows that S (and XT) avoid the state where phi would wrap around, so a
run inside S keeps phi in its range and phi is a continuous function of (g, h) there: p cannot
jump by 2*pi.

Theorem 2: generic & coherence -> <alpha> goal, from the chain: every generic state lies in a
region (coverage), each region lies in its lemma's initial set (link), each lemma's target lies
in its next region or the goal (handover); a lemma's run is one iteration of alpha (the lemma's
mode, whose domain contains H), coherence holds at its end (coherence obligations), and
<alpha><alpha>P -> <alpha>P composes the lemmas along the (acyclic) chain.

One piece (about 1,000 lines): the SP-exit premises, the chain and the special case share one builder and its translation of angles.
"""
from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass, field

import sympy
from sympy.logic.boolalg import Boolean

from ..errors import SpecError, Unsupported
from ..maths.lie import atoms_nnf, lie_derivative
from ..maths.lzz import Flow, LieChainTooLong, exit_conditions, invariance_conditions
from ..spec.model import HybridModel, Mode, check_keys
from ..spec.formula import to_infix
from .angles import AngleError, AngleTranslator
from ..obligation import Obligation, Provenance
from .flows import mode_flow

__all__ = ["RULE", "Lemma", "ChainStep", "Reachability", "parse_reachability",
           "obligations_built", "obligations_so_far", "stop_searches", "kept_build", "keep_build",
           "reachability_obligations", "reachability_theorems", "lemma_summaries", "RULE_TEXT"]

RULE = "SP-exit"
DARBOUX_SECONDS = 5.0    # the Darboux search for existence bounds, per mode
RULE_TEXT = ("SP-exit: the staging-set rule of Sogokon & Jackson (FM 2015, Prop. 10) with dL's "
             "domain semantics: invariance of S under !XT (exact, LZZ) and an exit premise "
             "(the first state of XT reached from S, or XT entered at once, is in H)")

REACH_KEYS = {"generic": "the generic initial states (Theorem 2's hypothesis)",
              "regions": "named regions that cover the generic states",
              "lemmas": "the SP lemmas, one mode each",
              "chain": "the list of {region, lemma, next} steps",
              "goal": "the region reached at the end (Theorem 2's postcondition)",
              "description": "free text"}
LEMMA_KEYS = {"mode": "the mode the lemma runs", "from": "the initial set X0",
              "to": "the target XT", "progress": "the progress function p",
              "epsilon": "the rate: p' <= -epsilon in the staging set (optional: largest found)",
              "staging": "the staging set S (default: from)",
              "domain": "the evolution domain H (default: the mode's domain)",
              "description": "free text"}
STEP_KEYS = {"region": "the region the step starts in", "lemma": "the lemma that leaves it",
             "next": "the region (or the goal) the lemma's target lies in"}


@dataclass(frozen=True)
class Lemma:
    name: str
    mode: Mode
    frm: Boolean
    to: Boolean
    progress: sympy.Expr
    epsilon: sympy.Expr | None
    staging: Boolean | None
    domain: Boolean | None
    line: int | None
    lines: dict = field(default_factory=dict, compare=False)

    @property
    def H(self) -> Boolean:
        return self.domain if self.domain is not None else self.mode.domain


@dataclass(frozen=True)
class ChainStep:
    region: str
    lemma: str
    next: str
    line: int | None


@dataclass(frozen=True)
class Reachability:
    generic: Boolean | None
    regions: dict
    lemmas: dict
    chain: tuple
    goal: str
    line: int | None
    region_lines: dict = field(default_factory=dict, compare=False)


# ---------------------------------------------------------------------------------------------
# the spec block

def parse_reachability(model: HybridModel) -> Reachability | None:
    """The model's reachability block, read once per model (the model and the result are
    immutable: the build, its theorems and the abstraction transfer each ask for it)."""
    hit = _PARSED.get(id(model))
    if hit is not None and hit[0]() is model:
        return hit[1]
    R = _read_reachability(model)
    _PARSED[id(model)] = (weakref.ref(model), R)
    return R


_PARSED: dict = {}        # id(model) -> (weak reference to the model, its Reachability)


def _read_reachability(model: HybridModel) -> Reachability | None:
    spec = model.spec
    raw = spec.data.get("reachability")
    if raw is None:
        return None
    base = ("reachability",)
    check_keys(spec, raw, REACH_KEYS, *base, what="reachability")
    for key in ("regions", "lemmas", "chain", "goal"):
        if key not in raw:
            raise spec.error(f"reachability has no '{key}' ({REACH_KEYS[key]})", *base)
    symbolic = sorted(c.name for c in model.constants.values() if c.value is None)
    if symbolic:          # the epsilons, bounds and angles below are exact numbers
        raise Unsupported(f"the reachability lemmas need a value for every constant; "
                          f"{', '.join(symbolic)} {'is' if len(symbolic) == 1 else 'are'} "
                          f"symbolic (`skverify parameters` decides the lemmas over their "
                          f"ranges)")
    generic = None
    if raw.get("generic") is not None:
        generic = _reach_formula(model, raw["generic"], "reachability generic set",
                                 *base, "generic")
    regions = _parse_regions(model, raw["regions"], base)
    goal = raw["goal"]
    if not isinstance(goal, str) or goal not in regions:
        raise spec.error(f"goal '{goal}' is not one of the regions ({', '.join(regions)})",
                         *base, "goal")
    lemmas_raw = raw["lemmas"]
    if not isinstance(lemmas_raw, dict) or not lemmas_raw:
        raise spec.error("reachability lemmas must be a non-empty mapping of lemma names",
                         *base, "lemmas")
    lemmas = {}
    for name, data in lemmas_raw.items():
        lemmas[name] = _parse_lemma(model, name, data, base)
    chain, starts = _parse_chain(spec, raw["chain"], regions, lemmas, goal, base)
    _check_chain_leads_to_goal(spec, chain, starts, regions, goal, base)
    return Reachability(generic, regions, lemmas, tuple(chain), goal, spec.line(*base),
                        {n: spec.line(*base, "regions", n) for n in regions})


def _reach_formula(model: HybridModel, text, what, *path):
    """A formula of the reachability block, polynomial in the state, with non-zero divisors."""
    # the reader of every other formula of the spec (safety, domains): YAML booleans are
    # the formulas true/false, anything else must be text
    spec = model.spec
    state = set(model.state)
    f = _polynomial(model, model.formula(text, what, *path), what, *path)
    _check_divisions(model, f, what, *path)
    bad = f.free_symbols - state - set(model.constants)
    if bad:  # pragma: no cover - the symbol table has nothing else
        raise spec.error(f"{what} mentions {sorted(map(str, bad))}", *path)
    return f


def _parse_regions(model: HybridModel, regions_raw, base) -> dict:
    """The named regions: a non-empty mapping from names to formulas."""
    spec = model.spec
    if not isinstance(regions_raw, dict) or not regions_raw:
        raise spec.error("reachability regions must be a non-empty mapping from names to "
                         "formulas", *base, "regions")
    regions = {}
    for name, text in regions_raw.items():
        _name(spec, name, *base, "regions", name, what="region")
        regions[name] = _reach_formula(model, text, f"region {name}", *base, "regions", name)
    return regions


def _parse_lemma(model: HybridModel, name, data, base) -> Lemma:
    """One entry of reachability.lemmas, checked and read into a Lemma."""
    spec = model.spec
    _name(spec, name, *base, "lemmas", name, what="lemma")
    path = (*base, "lemmas", name)
    check_keys(spec, data, LEMMA_KEYS, *path, what=f"lemma '{name}'")
    for key in ("mode", "from", "to", "progress"):
        if key not in data:
            raise spec.error(f"lemma '{name}' has no '{key}' ({LEMMA_KEYS[key]})", *path)
    mode_name = data["mode"]
    if not isinstance(mode_name, str) or mode_name not in model.modes:
        raise spec.error(f"lemma '{name}': unknown mode '{mode_name}' (modes: "
                         f"{', '.join(model.modes)})", *path, "mode")
    progress_text = data["progress"]
    if isinstance(progress_text, bool) or progress_text is None:
        raise spec.error(f"lemma '{name}': progress must be a term", *path, "progress")
    progress = model.term(progress_text if isinstance(progress_text, str) else str(progress_text),
                          f"progress of lemma '{name}'", *path, "progress")
    progress = _polynomial(model, progress, f"lemma '{name}': progress", *path, "progress")
    _check_divisions(model, progress, f"lemma '{name}': progress", *path, "progress")
    eps = None
    if data.get("epsilon") is not None:
        eps = _parse_epsilon(model, name, data["epsilon"], path)
    staging = domain = None
    if data.get("staging") is not None:
        staging = _reach_formula(model, data["staging"], f"staging set of lemma '{name}'",
                                 *path, "staging")
    if data.get("domain") is not None:
        domain = _reach_formula(model, data["domain"], f"domain of lemma '{name}'", *path, "domain")
    lines = {k: spec.line(*path, k) for k in data}
    return Lemma(name, model.modes[mode_name],
                 _reach_formula(model, data["from"], f"initial set of lemma '{name}'", *path, "from"),
                 _reach_formula(model, data["to"], f"target of lemma '{name}'", *path, "to"),
                 progress, eps, staging, domain, spec.line(*path), lines)


def _parse_epsilon(model: HybridModel, name, et, path):
    """A lemma's given epsilon: a term of constants, algebraic, decidably > 0."""
    spec = model.spec
    if isinstance(et, bool):
        raise spec.error(f"lemma '{name}': epsilon must be a number", *path, "epsilon")
    eps = model.term(str(et), f"epsilon of lemma '{name}'", *path, "epsilon")
    _check_divisions(model, eps, f"lemma '{name}': epsilon", *path, "epsilon")
    if eps.free_symbols - set(model.constants):
        raise spec.error(f"lemma '{name}': epsilon must be a constant (it may use the "
                         f"spec's constants, not the state)", *path, "epsilon")
    if eps.has(sympy.pi):
        raise spec.error(f"lemma '{name}': epsilon must be algebraic (no pi)",
                         *path, "epsilon")
    sign = _exact_sign(_constant_value(model, eps))
    if sign is None:
        raise spec.error(f"lemma '{name}': cannot decide whether epsilon = "
                         f"{to_infix(eps)} is positive", *path, "epsilon")
    if sign <= 0:
        raise spec.error(f"lemma '{name}': epsilon must be > 0 (SP's rate: p' <= "
                         f"-epsilon), found {to_infix(eps)}"
                         + ("" if eps.is_Rational else
                            f" = {to_infix(_constant_value(model, eps))}"),
                         *path, "epsilon")
    return eps


def _parse_chain(spec, chain_raw, regions, lemmas, goal, base):
    """The chain steps, and the index of the step each region starts."""
    if not isinstance(chain_raw, list) or not chain_raw:
        raise spec.error("reachability chain must be a non-empty list of {region, lemma, next}",
                         *base, "chain")
    chain = []
    starts = {}
    for i, step in enumerate(chain_raw):
        path = (*base, "chain", i)
        check_keys(spec, step, STEP_KEYS, *path, what=f"chain step {i + 1}")
        for key in STEP_KEYS:
            if key not in step:
                raise spec.error(f"chain step {i + 1} has no '{key}' ({STEP_KEYS[key]})", *path)
        region, lemma, nxt = step["region"], step["lemma"], step["next"]
        if not isinstance(region, str) or region not in regions:
            raise spec.error(f"chain step {i + 1}: unknown region '{region}'", *path, "region")
        if region == goal:
            raise spec.error(f"chain step {i + 1}: '{region}' is the goal; no lemma needs to "
                             f"leave it", *path, "region")
        if not isinstance(lemma, str) or lemma not in lemmas:
            raise spec.error(f"chain step {i + 1}: unknown lemma '{lemma}'", *path, "lemma")
        if not isinstance(nxt, str) or nxt not in regions:
            raise spec.error(f"chain step {i + 1}: unknown next region '{nxt}'", *path, "next")
        if region in starts:
            raise spec.error(f"chain step {i + 1}: region '{region}' already starts step "
                             f"{starts[region] + 1}", *path, "region")
        starts[region] = i
        chain.append(ChainStep(region, lemma, nxt, spec.line(*path)))
    return chain, starts


def _check_chain_leads_to_goal(spec, chain, starts, regions, goal, base):
    """Every region but the goal starts a step, and following next never cycles."""
    for name in regions:
        if name != goal and name not in starts:
            raise spec.error(f"region '{name}' is neither the goal nor the start of a chain "
                             f"step: nothing leads from it to the goal", *base, "regions", name)
    # acyclic: following next from every region reaches the goal
    nxt_of = {st.region: st.next for st in chain}
    for st in chain:
        seen, cur = [st.region], st.next
        while cur != goal:
            if cur in seen:
                raise spec.error(f"the chain has a cycle: {' -> '.join(seen + [cur])} (the "
                                 f"lemmas must lead to the goal)", *base, "chain",
                                 starts[st.region])
            seen.append(cur)
            cur = nxt_of[cur]


def _constant_value(model: HybridModel, expr):
    """expr with the spec's constants replaced by their exact values."""
    return sympy.expand(sympy.sympify(expr, strict=True).xreplace(
        {c.symbol: c.value for c in model.constants.values()}))


def _exact_sign(value) -> int | None:
    """The sign of an exact real number (rational or algebraic): 0 exactly when its minimal
    polynomial is x; otherwise from enough digits to separate it from 0.  None when it cannot
    be decided (not a real algebraic number)."""
    if value.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo) or value.free_symbols:
        return None
    if value.is_Rational:
        return int(sympy.sign(value))
    x = sympy.Dummy("x")
    try:
        if sympy.minimal_polynomial(value, x) == x:
            return 0
    except (NotImplementedError, ValueError, sympy.PolynomialError):
        return None
    for digits in (30, 100, 400):
        approx = sympy.N(value, digits)
        if not approx.is_real:
            return None
        if abs(approx) > sympy.Float(10) ** (10 - digits):
            return 1 if approx > 0 else -1
    return None


def _polynomial(model: HybridModel, f, what: str, *path):
    """f with the abstracted terms replaced by their variables (1/d by e, cos(phi) by g), as
    in the dynamics; what remains must be polynomial in the state (the LZZ conditions and the
    deciders need it)."""
    out = f
    for var, term in model.abstractions().items():
        if term.is_Pow and term.exp == -1:      # 1/d^k -> e^k, and d itself stays d
            out = out.xreplace({p: var ** -p.exp for p in out.atoms(sympy.Pow)
                                if p.base == term.base and p.exp.is_Integer and p.exp < 0})
        else:
            out = out.xreplace({term: var})
    state = list(model.state)
    exprs = ([a.lhs - a.rhs for a in out.atoms(sympy.core.relational.Relational)]
             if isinstance(out, Boolean) and not isinstance(out, sympy.Expr) else [out])
    for e in exprs:
        if not _polynomial_in(e, tuple(state)):
            raise model.spec.error(f"{what}: {to_infix(e)} is not polynomial in the state "
                                   f"(divide through, or add a variable that abstracts the "
                                   f"non-polynomial term, e.g. 'e: {{abstracts: 1/d}}')", *path)
    return out


def _polynomial_in(e, state: tuple) -> bool:
    """e is a polynomial in ``state`` with coefficients free of it and of cos/sin (kept per
    (e, state): the regions, lemmas and domains repeat their atoms)."""
    key = (e, state)
    if key not in _POLYNOMIAL:
        if len(_POLYNOMIAL) > 4096:
            _POLYNOMIAL.clear()
        try:
            poly = sympy.Poly(sympy.expand(e), *state)
        except sympy.PolynomialError:
            poly = None
        _POLYNOMIAL[key] = poly is not None and not any(
            c.free_symbols & set(state) or c.has(sympy.cos, sympy.sin) for c in poly.coeffs())
    return _POLYNOMIAL[key]


_POLYNOMIAL: dict = {}    # (expression, state) -> _polynomial_in's answer


def _check_divisions(model: HybridModel, expr, what: str, *path):
    """Every division by a term of constants is by a non-zero number (the parser rejects a
    literal 0, not a constant that is 0, e.g. 1/(s - sqrt(2)) with s = sqrt(2))."""
    spec = model.spec
    state = set(model.state)
    for p in sympy.sympify(expr, strict=True).atoms(sympy.Pow):
        if p.exp.is_negative and not p.base.free_symbols & state and p.base.free_symbols:
            if _exact_sign(_constant_value(model, p.base)) == 0:
                raise spec.error(f"{what}: division by {to_infix(p.base)}, which is 0 for the "
                                 f"spec's constants", *path)


def _name(spec, name, *path, what):
    if not isinstance(name, str) or not name or not name[0].isalpha() or not \
            name.replace("_", "").isalnum() or not name.isascii():
        raise spec.error(f"{what} name '{name}' is not a name (letters, digits and _)", *path)


# ---------------------------------------------------------------------------------------------
# obligations

class ReachabilityBuilder:
    def __init__(self, model: HybridModel, R: Reachability):
        self.model = model
        self.R = R
        self.T = AngleTranslator(model)
        self.C = model.coherence
        self.out: list[Obligation] = []
        self.uses_angles = any(self.T.mentions(f) for f in self._all_formulas())
        self.flows: dict = {}
        self.hyps: dict = {}               # parts -> hyp(*parts)
        self.darboux: dict = {}
        self.children: dict = {}      # mode name -> the child running its Darboux search
        self.pending: list = []       # modes whose Darboux search is still to start
        self.lock = threading.Lock()   # children and pending (stop_searches: another thread)
        self.deferred: list = []       # (lemma, S, bound, position): existence_proofs
        self.summaries: dict = {}

    def _all_formulas(self):
        R = self.R
        if R.generic is not None:
            yield R.generic
        yield from R.regions.values()
        for lem in R.lemmas.values():
            yield from (lem.frm, lem.to, lem.H)
            if lem.staging is not None:
                yield lem.staging
            yield sympy.Ge(lem.progress, 0, evaluate=False)

    # -- helpers -----------------------------------------------------------------------------
    def tr(self, f, line=None, what="formula") -> Boolean:
        try:
            return self.T.translate(f)
        except AngleError as exc:
            raise SpecError(f"{what}: {exc}", file=self.model.source, line=line) from None

    def hyp(self, *parts) -> Boolean:
        """An antecedent: the parts, and the unit circle when angles are translated (the link
        g = cos(phi), h = sin(phi) implies it)."""
        if parts not in self.hyps:     # the same antecedents again and again: built once
            extra = (self.T.circle(),) if self.uses_angles else ()
            self.hyps[parts] = sympy.And(*parts, *extra)
        return self.hyps[parts]

    def ob(self, id_, formula, description, *, lemma=None, premise=None, mode=None, line=None,
           kind="implication", notes=(), assumptions=()):
        ctx = sympy.And(self.model.constant_facts, self.T.facts_for(formula))
        fresh = self.T.fresh_constants(formula)
        if fresh:
            notes = tuple(notes) + tuple(f"{sym} = {to_infix(v)} (exact algebraic constant: "
                                         f"{to_infix(self.T.facts_for(sym))})" for sym, v in fresh)
        o = Obligation(id=id_, formula=formula, description=description,
                       provenance=Provenance("reachability", lemma=lemma, premise=premise,
                                             mode=mode, line=line),
                       kind=kind, context=ctx, assumptions=tuple(assumptions), notes=tuple(notes))
        self.out.append(o)
        return o

    def lift_hyp(self, f):
        """An LZZ condition, under the unit circle when angles are in play."""
        return sympy.Implies(self.hyp(), f) if self.uses_angles else f

    def flow(self, mode: Mode) -> Flow:
        """The mode's flow, Lie derivatives modulo the invariant coherence ideal (flows.py)."""
        if mode.name not in self.flows:
            self.flows[mode.name] = mode_flow(self.model, mode)
        return self.flows[mode.name]

    # -- per lemma ---------------------------------------------------------------------------
    def lemma(self, lem: Lemma):
        name, mode = lem.name, lem.mode
        L = lem.lines
        pre = f"reachability/{name}"
        C = self.C
        X0 = self.tr(lem.frm, L.get("from"), f"lemma {name}: from")
        XT = self.tr(lem.to, L.get("to"), f"lemma {name}: to")
        H = self.tr(lem.H, L.get("domain", lem.mode.line), f"lemma {name}: domain")
        Sraw = lem.staging if lem.staging is not None else lem.frm
        S0 = self.tr(Sraw, L.get("staging", L.get("from")), f"lemma {name}: staging set")
        S = atoms_nnf(sympy.And(S0, C))
        X0C = atoms_nnf(sympy.And(X0, C))
        flow = self.flow(mode)
        ode = ", ".join(f"{x}' = {to_infix(fx)}" for x, fx in mode.field.items())

        eps_term, eps_how = self._progress_ob(lem, S, to_infix(sympy.And(Sraw, C)), ode)
        self.ob(f"{pre}/init", sympy.Implies(self.hyp(X0C, sympy.Not(XT)), S),
                f"SP init: X0 = {to_infix(lem.frm)} & coherence, outside the target, lies in S",
                lemma=name, premise="init", mode=mode.name, line=L.get("from"))
        fwd, bwd, reached, entered, lzz_notes = self._lzz_conditions(lem, flow, S, XT, H)
        self._invariance_obs(lem, fwd, bwd, ode, lzz_notes)
        self.ob(f"{pre}/domain", sympy.Implies(self.hyp(sympy.Or(X0C, S)), H),
                f"SP domain: X0 and S lie in the evolution domain H = {to_infix(lem.H)}",
                lemma=name, premise="domain", mode=mode.name,
                line=L.get("domain", lem.mode.line))
        bound0 = self._time_bound(lem.progress, eps_term)
        conclusion = (f"{RULE} conclusion {name}: X0 -> <{{x' = f_{mode.name} & "
                      f"{to_infix(lem.H)}}}> {to_infix(lem.to)}, reached within p(x0)/epsilon = "
                      f"{to_infix(bound0)}")
        self._exit_obs(lem, reached, entered, lzz_notes)
        if self.uses_angles:
            self._angle_branch_ob(lem, S, XT)
        self.deferred.append((lem, S, bound0, len(self.out)))     # existence_proofs
        if lem.domain is not None:
            self._lift_ob(lem, H)
        self.summaries[name] = {"mode": mode.name, "bound": bound0, "epsilon": eps_term,
                                "statement": (f"{to_infix(X0C)} -> <{{x' = f_{mode.name} & "
                                              f"{to_infix(lem.H)}}}> ({to_infix(lem.to)})"),
                                "existence": None, "conclusion": conclusion,
                                "existence_proof": None,
                                "S": sympy.And(Sraw, C), "S_tr": S, "X0": X0C, "XT": XT, "H": H,
                                "eps_how": eps_how}

    def existence_proofs(self, *, ready_only: bool = False):
        """The existence premises of the lemmas built so far (``_existence_obs``), in order,
        put where ``lemma`` would have put them (before its lift premise).  With
        ``ready_only`` (after each lemma: a build in a child process then sends them while
        the next lemmas are built) it stops at the first lemma whose mode's Darboux search
        (start_darboux) has not answered yet, rather than wait for it; the rest come later."""
        offset, left = 0, []
        for i, (lem, S, bound0, slot) in enumerate(self.deferred):
            if ready_only and not self._darboux_ready(lem.mode):
                left = [(*entry[:3], entry[3] + offset) for entry in self.deferred[i:]]
                break
            before, self.out = self.out, []
            try:
                proof, existence = self._existence_obs(lem, S, bound0)
            finally:
                made, self.out = self.out, before
            self.out[slot + offset:slot + offset] = made
            offset += len(made)
            self.summaries[lem.name]["existence"] = existence
            self.summaries[lem.name]["existence_proof"] = proof
        self.deferred = left

    def _darboux_ready(self, mode: Mode) -> bool:
        """Can darboux_pairs answer for the mode without waiting (found, or its child's answer
        in the pipe)?"""
        import select
        child = self.children.get(mode.name)
        return mode.name in self.darboux or child is None or \
            bool(select.select([child.fd], [], [], 0)[0])

    def _epsilon(self, lem: Lemma, S, dp):
        """The lemma's epsilon: given, or the largest found on S; how it was found; its notes."""
        m = self.model
        if lem.epsilon is not None:
            return lem.epsilon, "given", []
        from .epsilon import largest_epsilon
        q_term = sympy.expand(-dp)
        if self.T.mentions(q_term):
            raise SpecError(f"lemma {lem.name}: p' = {to_infix(dp)} mentions an angle; give "
                            f"epsilon", file=m.source, line=lem.lines.get("progress"))
        search = largest_epsilon(self.hyp(S), q_term, m.constant_facts,
                                 list(m.constants.values()))
        if search.value is None:
            eps = sympy.Rational(1, 1024)
            eps_how = f"not given; no epsilon > 0 found ({search.infimum_text})"
        else:
            eps = self.T.constant(search.value)
            eps_how = ("not given; the largest: " if search.exact else
                       "not given; the largest proved: ") + search.infimum_text
        return eps, eps_how, [f"epsilon {eps_how}"]

    def _progress_ob(self, lem: Lemma, S, s_text: str, ode: str):
        """The progress premise S -> epsilon > 0 & p >= 0 & p' <= -epsilon; (epsilon, how)."""
        name, mode, L = lem.name, lem.mode, lem.lines
        p = lem.progress
        dp = lie_derivative(p, mode.field)
        eps, eps_how, eps_notes = self._epsilon(lem, S, dp)
        eps_term = eps if eps.free_symbols or eps.is_Rational else self.T.constant(eps)
        p_nonneg = self.tr(sympy.Ge(p, 0, evaluate=False), L.get("progress"), f"lemma {name}: p >= 0")
        rate = self.tr(sympy.Le(dp + eps_term, 0, evaluate=False), L.get("progress"),
                       f"lemma {name}: p' <= -epsilon")
        eps_pos = sympy.Gt(eps_term, 0, evaluate=False)
        self.ob(f"reachability/{name}/progress",
                sympy.Implies(self.hyp(S), sympy.And(eps_pos, p_nonneg, rate)),
                (f"SP progress: in the staging set S = {s_text}, p = {to_infix(p)} >= 0 and "
                 f"p' = {to_infix(dp)} <= -epsilon with epsilon = {to_infix(eps_term)} > 0 "
                 f"(mode {mode.name})"),
                lemma=name, premise="progress", mode=mode.name, line=L.get("progress"),
                kind="progress",
                notes=(f"p' is the Lie derivative of p along {ode}",
                       *( [f"conditions on angles translated exactly into (g, h) conditions"]
                          if self.T.mentions(p) else []), *eps_notes))
        return eps_term, eps_how

    def _lzz_conditions(self, lem: Lemma, flow: Flow, S, XT, H):
        """The LZZ conditions of invariance and exit, and the notes that name the ideal."""
        try:
            fwd, bwd = invariance_conditions(flow, S, atoms_nnf(sympy.Not(XT)))
            reached, entered = exit_conditions(flow, S, XT, H)
        except LieChainTooLong as exc:
            raise SpecError(f"lemma {lem.name}: {exc}", file=self.model.source,
                            line=lem.line) from None
        chains = ", ".join(f"{to_infix(pp)}: {len(flow.chain(pp))}" for pp in _polys(S, XT, H))
        lzz_notes = (f"LZZ with the invariant ideal <{', '.join(to_infix(q) for q in flow.ideal)}>;"
                     f" ideal-chain lengths (Lie derivatives used): {chains}",)
        return fwd, bwd, reached, entered, lzz_notes

    def _invariance_obs(self, lem: Lemma, fwd, bwd, ode: str, lzz_notes):
        """The invariance premise, one obligation per LZZ condition (z3 decides each faster alone)."""
        name, mode, L = lem.name, lem.mode, lem.lines
        pre = f"reachability/{name}"
        box = f"S & !XT -> [{{{ode} & !({to_infix(lem.to)})}}] S"
        inv_line = L.get("staging", L.get("from"))
        self.ob(f"{pre}/invariance/inward", self.lift_hyp(fwd),
                (f"SP invariance ({box}), LZZ condition 1 of 2: from every state of S & !XT where "
                 f"the flow stays in !XT, it stays in S for a while (S -> In_f(S)); a "
                 f"counterexample is a state of S where the flow leaves S at once"),
                lemma=name, premise="invariance", mode=mode.name, line=inv_line, kind="lzz",
                notes=lzz_notes)
        self.ob(f"{pre}/invariance/closed", self.lift_hyp(bwd),
                (f"SP invariance ({box}), LZZ condition 2 of 2: a state of !XT reached from inside "
                 f"S through !XT is in S (In_-f(S) -> S); a counterexample is a state outside S "
                 f"where the flow arrives from S, i.e. where it leaves S"),
                lemma=name, premise="invariance", mode=mode.name, line=inv_line, kind="lzz",
                notes=lzz_notes)

    def _time_bound(self, p, eps_term):
        """p(x0)/epsilon with the constants' values, in the initial variables x0."""
        m = self.model
        # expanded, radicals out of denominators, common factors pulled out: sympy.simplify's
        # form on these quotients, without its first call's import of sympy.physics (0.3 s)
        bound = sympy.factor_terms(sympy.radsimp(sympy.expand(
            (p / eps_term).subs({c.symbol: c.value for c in m.constants.values()}))))
        return bound.subs({x: sympy.Symbol(f"{x.name}0") for x in m.state})

    def _exit_obs(self, lem: Lemma, reached, entered, lzz_notes):
        """The exit premises (a) and (b), LZZ conditions."""
        name, mode, L = lem.name, lem.mode, lem.lines
        pre = f"reachability/{name}"
        self.ob(f"{pre}/exit/reached", self.lift_hyp(reached),
                (f"SP exit (a): a state of the target XT = {to_infix(lem.to)} that the flow reaches "
                 f"from inside S (XT & In_-f(S)) is in the domain H = {to_infix(lem.H)}; a "
                 f"counterexample is the state where the flow leaves S into XT outside H"),
                lemma=name, premise="exit", mode=mode.name, line=L.get("to"), kind="lzz",
                notes=lzz_notes)
        self.ob(f"{pre}/exit/entered", self.lift_hyp(entered),
                (f"SP exit (b): where the flow enters the target XT = {to_infix(lem.to)} at once "
                 f"from a state of S outside it (S & !XT & In_f(XT)), it stays in the domain "
                 f"H = {to_infix(lem.H)} for a while (In_f(H)); a counterexample is a state of S "
                 f"where the flow enters XT while leaving H"),
                lemma=name, premise="exit", mode=mode.name, line=L.get("to"), kind="lzz",
                notes=lzz_notes)

    def _angle_branch_ob(self, lem: Lemma, S, XT):
        """S and the target avoid the cut where the (first) angle would wrap around."""
        for angle in self.T.angles.values():
            cut = self.T.cut(angle)
            self.ob(f"reachability/{lem.name}/angle-branch",
                    sympy.Implies(self.hyp(sympy.Or(S, sympy.And(XT, self.C))), sympy.Not(cut)),
                    (f"{angle.symbol} stays in its range along the runs: S and the target avoid "
                     f"{to_infix(cut)}, where {angle.symbol} would wrap around, so "
                     f"{angle.symbol} is a continuous function of ({angle.cos}, {angle.sin}) "
                     f"inside S (no 2*pi jump of p) and at the end of the run"),
                    lemma=lem.name, premise="angle-branch", mode=lem.mode.name, line=lem.line,
                    kind="angle")
            break

    def _existence_obs(self, lem: Lemma, S, bound0):
        """Existence of solutions until XT: premises bounding every variable on S (existence.py),
        or the assumption's text when none are found; (proof, assumption or None)."""
        mode = lem.mode
        proof = self.existence_proof(mode, S)
        if not proof.complete:
            return proof, self._existence(lem, S, bound0, proof)
        for prem in proof.premises:
            self.ob(f"reachability/{lem.name}/existence/{prem.name}",
                    sympy.Implies(self.hyp(S), prem.claim),
                    prem.description + f" (mode {mode.name}; the run stays in S until it "
                    f"reaches the target)", lemma=lem.name, premise="existence", mode=mode.name,
                    line=lem.lines.get("staging", lem.lines.get("from")), kind="existence",
                    notes=("bounded solutions exist: a solution of a polynomial ODE that "
                           "stays bounded on a finite interval extends past it (the "
                           "existence premise of dV, Tan & Platzer FM 2019 / FAC 2021); "
                           "these premises bound every variable on S",))
        return proof, None

    def _lift_ob(self, lem: Lemma, H):
        """The lemma's own domain lies in its mode's domain, so its runs are runs of alpha."""
        mode = lem.mode
        Q = self.tr(mode.domain, mode.line, f"domain of mode {mode.name}")
        self.ob(f"reachability/{lem.name}/lift", sympy.Implies(self.hyp(H, self.C), Q),
                (f"the lemma's domain {to_infix(lem.H)} lies in mode {mode.name}'s domain "
                 f"{to_infix(mode.domain)}, so its runs are runs of alpha"),
                lemma=lem.name, premise="lift", mode=mode.name, line=lem.lines.get("domain"))

    def darboux_pairs(self, mode: Mode) -> list:
        """(polynomial, cofactor) of the mode's Darboux polynomials up to degree 2 modulo the
        coherence equations, with rational coefficients (candidates only: each one used is
        re-checked exactly and becomes an obligation).  From the child started for the mode
        (start_darboux), else computed here: the same function of the same arguments."""
        if mode.name in self.darboux:
            return self.darboux[mode.name]
        from ..backends.procs import await_child
        args = self._darboux_args(mode)
        out = []
        if args is not None:
            child = self.children.get(mode.name)     # kept there: stop_darboux may kill it
            got = await_child(child, DARBOUX_SECONDS + 5.0) if child is not None else None
            with self.lock:
                self.children.pop(mode.name, None)
            self._start_next_darboux()
            out = got[1] if got is not None and got[0] == "ok" else _darboux_candidates(*args)
        self.darboux[mode.name] = out
        return out

    def _darboux_args(self, mode: Mode):
        """(field, state, constants, equations) of the mode's Darboux search, None when no
        variable needs one."""
        from ..maths.darboux import coherence_equalities
        # the variables some right-hand side or coherence equation uses, closed under the
        # dynamics (a variable no one depends on, such as phi, is bounded by its own
        # right-hand side once the others are)
        eqs = coherence_equalities(atoms_nnf(self.C))[0]
        state = set().union(*[fx.free_symbols for fx in mode.field.values()],
                            *[q.free_symbols for q in eqs]) & set(mode.field)
        todo = list(state)
        while todo:
            for y in mode.field[todo.pop()].free_symbols & set(mode.field):
                if y not in state:
                    state.add(y)
                    todo.append(y)
        state = tuple(x for x in self.model.state if x in state)
        eqs = tuple(q for q in eqs if q.free_symbols <= set(state))
        return (mode.field, state, self.model.constants, eqs) if state else None

    def start_darboux(self):
        """Start the Darboux search of each lemma's mode in a contained child process
        (backends/procs): they run beside the builder, which takes an answer when the existence
        search asks for it (darboux_pairs; existence_proofs comes after the lemma's other
        premises, so that the search has had their time), or kills them (stop_darboux)."""
        modes = {lem.mode.name: lem.mode for lem in self.R.lemmas.values()}   # each once
        self.pending = list(modes.values())
        self._start_next_darboux()

    def _start_next_darboux(self):
        from ..backends.procs import Child
        with self.lock:                 # stop_darboux may run in another thread (stop_searches)
            if _halted(self.model):
                self.pending = []
            while self.pending:
                mode = self.pending.pop(0)
                if mode.name in self.darboux or mode.name in self.children:
                    continue
                args = self._darboux_args(mode)
                if args is not None:
                    self.children[mode.name] = Child(_darboux_candidates, *args)

    def stop_darboux(self):
        with self.lock:
            self.pending = []
            children = list(self.children.values())
            self.children.clear()
        for child in children:
            child.kill()

    def existence_proof(self, mode: Mode, S):
        from .existence import find_existence_proof
        m = self.model
        hyp = self.hyp(S)
        context = sympy.And(m.constant_facts, self.T.facts_for(hyp))
        values = {c.symbol: c.value for c in m.constants.values()}
        values.update({sym: v for (sym, _f, v) in self.T.fresh.values()})
        return find_existence_proof(
            mode.field, m.state, values, atoms_nnf(sympy.And(hyp, context)),
            unsat=lambda f: _unsat(sympy.And(hyp, f), context),
            darboux=lambda: self.darboux_pairs(mode))

    def _existence(self, lem: Lemma, S, bound0, proof) -> str:
        text = (f"solutions of mode {lem.mode.name} from X0 exist on [0, {to_infix(bound0)}] "
                f"(the SP assumption)")
        if proof.unbounded:
            text += (f"; not discharged: no bound found on S for "
                     f"{', '.join(map(str, proof.unbounded))}")
        # can a reciprocal abstraction blow up inside S?  (e = 1/d: is d bounded away from 0?)
        for v in self.model.variables:
            a = v.abstracts
            if a is None or not (a.is_Pow and a.exp == -1 and a.base.is_Symbol):
                continue
            w = a.base
            if _infimum_is_zero(self.hyp(S), w, self.model.constant_facts):
                text += (f"; not discharged: inf {w} = 0 on S (decided), so {v.name} = 1/{w} is "
                         f"unbounded there and a bound on {w} cannot rule out blow-up")
        return text

    # -- the chain ---------------------------------------------------------------------------
    def chain(self):
        R, C = self.R, self.C
        regions = {n: self.tr(f, R.region_lines.get(n), f"region {n}") for n, f in R.regions.items()}
        goal = regions[R.goal]
        glue = []
        generic = self.tr(R.generic, self.model.spec.line("reachability", "generic"),
                          "generic") if R.generic is not None else sympy.true
        cover = sympy.Implies(self.hyp(generic, C), sympy.Or(*regions.values()))
        glue.append(cover)
        self.ob("reachability/chain/coverage", cover,
                (f"the regions {', '.join(R.regions)} cover the generic states "
                 f"{to_infix(R.generic) if R.generic is not None else 'true'} & coherence"),
                premise="coverage", line=self.model.spec.line("reachability", "regions"),
                kind="chain")
        for st in R.chain:
            lem = R.lemmas[st.lemma]
            X0 = self.tr(lem.frm, lem.lines.get("from"), "from")
            f = sympy.Implies(self.hyp(regions[st.region], C), X0)
            glue.append(f)
            self.ob(f"reachability/chain/link-{st.region}-{st.lemma}", f,
                    (f"region {st.region} = {to_infix(R.regions[st.region])} lies in lemma "
                     f"{st.lemma}'s initial set {to_infix(lem.frm)}"),
                    lemma=st.lemma, premise="link", line=st.line, kind="chain")
            XT = self.tr(lem.to, lem.lines.get("to"), "to")
            target = regions[st.next] if st.next == R.goal else sympy.Or(regions[st.next], goal)
            f = sympy.Implies(self.hyp(XT, C), target)
            glue.append(f)
            self.ob(f"reachability/chain/handover-{st.lemma}-{st.next}", f,
                    (f"lemma {st.lemma}'s target {to_infix(lem.to)} (with coherence, invariant) "
                     f"lies in region {st.next}" + ("" if st.next == R.goal else
                                                    f" or the goal {R.goal}")),
                    lemma=st.lemma, premise="handover", line=st.line, kind="chain")
        return glue

    # -- outside generic -----------------------------------------------------------------------
    def special(self):
        R, m, C = self.R, self.model, self.C
        if R.generic is None:
            return
        line = m.spec.line("reachability", "generic")
        Z = atoms_nnf(sympy.And(C, sympy.Not(self.tr(R.generic, line, "generic"))))
        if _unsat(self.hyp(Z), m.constant_facts):
            return
        goal = self.tr(R.regions[R.goal], R.region_lines.get(R.goal), "goal")
        ztext = to_infix(sympy.And(C, sympy.Not(R.generic)))
        facts = []
        self.summaries["_special"] = {"facts": facts}
        for mode in m.modes.values():
            H = self.tr(mode.domain, mode.line, f"domain of mode {mode.name}")
            pre = f"reachability/special/{mode.name}"
            if _unsat(self.hyp(Z, H), m.constant_facts):
                self.ob(f"{pre}/excluded", sympy.Implies(self.hyp(Z), sympy.Not(H)),
                        (f"outside generic ({ztext}) mode {mode.name} cannot run: its domain "
                         f"{to_infix(mode.domain)} fails there"),
                        premise="special", mode=mode.name, line=line, kind="special")
                facts.append(f"mode {mode.name} cannot run")
                continue
            flow = self.flow(mode)
            darboux = _darboux_text(Z, mode, m)
            facts.append(f"the set is invariant in mode {mode.name}" + darboux)
            fwd, bwd = invariance_conditions(flow, Z, H)
            for part, cond, what in (("inward", fwd, "LZZ condition 1 of 2, Z -> In_f(Z)"),
                                     ("closed", bwd, "LZZ condition 2 of 2, In_-f(Z) -> Z")):
                self.ob(f"{pre}/invariant/{part}", self.lift_hyp(cond),
                        (f"outside generic, Z = {ztext} is invariant in mode {mode.name} under "
                         f"its domain ({what})" + darboux),
                        premise="special", mode=mode.name, line=line, kind="lzz")
            self.ob(f"{pre}/no-goal", sympy.Implies(self.hyp(Z), sympy.Not(goal)),
                    (f"outside generic the goal {R.goal} = {to_infix(R.regions[R.goal])} never "
                     f"holds: with the invariance above and the other modes excluded, no run of "
                     f"alpha from there reaches it (Theorem 2 needs 'generic')"),
                    premise="special", mode=mode.name, line=line, kind="special")
            for v in m.variables:
                a = v.abstracts
                if a is None or not (a.is_Pow and a.exp == -1 and a.base.is_Symbol):
                    continue
                w = a.base
                rate = _reduce_on(lie_derivative(w, mode.field), Z, m)
                if rate is None or not rate.is_Rational or rate >= 0:
                    continue
                t_blow = sympy.Symbol(f"{w.name}0") / -rate       # rate: a rational < 0
                self.ob(f"{pre}/rate-{w.name}",
                        sympy.Implies(self.hyp(Z), sympy.Eq(lie_derivative(w, mode.field), rate,
                                                             evaluate=False)),
                        (f"outside generic, {w}' = {rate} in mode {mode.name}: {w} reaches 0 at "
                         f"t = {to_infix(t_blow)}, where {v.name} = 1/{w} blows up (finite-time "
                         f"blow-up; the special case of the paper)"),
                        premise="special", mode=mode.name, line=line, kind="special")
                facts.append(f"{w}' = {rate} there, so {w} reaches 0 at t = {to_infix(t_blow)} "
                             f"and {v.name} = 1/{w} blows up (finite-time blow-up)")

    # -- Theorem 2 ---------------------------------------------------------------------------
    def theorem(self, glue):
        R = self.R
        chain_text = " -> ".join([R.chain[0].region] + [f"({st.lemma}) {st.next}" for st in R.chain]) \
            if _is_path(R) else "; ".join(f"{st.region} -({st.lemma})-> {st.next}" for st in R.chain)
        self.ob("reachability/theorem", sympy.And(*glue),
                (f"Theorem: {to_infix(R.generic) if R.generic is not None else 'true'} & coherence "
                 f"-> <alpha> {to_infix(R.regions[R.goal])}, by the chain {chain_text} of {RULE} "
                 f"lemmas; this obligation re-checks the chain's arithmetic as one formula, the "
                 f"lemmas' premises are reachability/<lemma>/*"),
                premise="theorem", line=R.line, kind="theorem",
                notes=("Theorem 2 holds when this and every reachability/<lemma>/*, coherence/* "
                       "and abstraction/* obligation is proved",))


def _darboux_candidates(field, state, constants, eqs) -> list:
    """(polynomial, cofactor) pairs with rational coefficients of the Darboux polynomials of
    ``field`` on ``state`` up to degree 2 modulo ``eqs`` ([] when the search fails)."""
    from ..maths.darboux import darboux_polynomials
    try:
        result = darboux_polynomials(field, state, 2, constants=constants, modulo=eqs,
                                     time_limit=DARBOUX_SECONDS, space_bases=False)
    except (ValueError, ArithmeticError, RuntimeError, NotImplementedError,
            sympy.PolynomialError):
        return []
    out = []
    for item in result.polynomials:
        polys = [sympy.Poly(e, *state) for e in (item.polynomial, item.cofactor)]
        if all(c.is_Rational for P in polys for c in P.coeffs()):
            out.append((item.polynomial, item.cofactor))
    return out


def _is_path(R: Reachability) -> bool:
    return all(R.chain[i].next == R.chain[i + 1].region for i in range(len(R.chain) - 1)) and \
        R.chain[-1].next == R.goal


def _conjuncts(f):
    f = atoms_nnf(f)
    if f is sympy.true:
        return []
    return list(f.args) if isinstance(f, sympy.And) else [f]


def _polys(*formulas):
    out = []
    for f in formulas:
        for a in sorted(atoms_nnf(f).atoms(sympy.core.relational.Relational),
                        key=sympy.default_sort_key):     # not set order: the hash seed
            if a.lhs not in out and -a.lhs not in out and a.lhs.free_symbols:
                out.append(a.lhs)
    return out


def _unsat(f, context) -> bool:
    """z3 says f & context is unsatisfiable (used to choose which obligations to emit; the
    emitted obligations are then proved like any other)."""
    if sympy.And(context, f) is sympy.false:     # false already (an atom and its negation)
        return True
    from ..backends.queries import unsat
    return unsat(f, context, 5.0)


def _infimum_is_zero(S, w, context) -> bool:
    """forall delta > 0. exists x. S & w < delta  (z3's nlqsat; informative only)."""
    from ..backends.queries import is_infimum
    return is_infimum(S, w, sympy.Integer(0), context, 5.0)


def _reduce_on(expr, Z, model):
    """expr reduced modulo the equations of Z (a conjunction): its value on Z when constant."""
    eqs = [a.lhs for a in _conjuncts(Z) if getattr(a, "rel_op", None) == "=="]
    for c in model.constants.values():
        eqs += [a.lhs for a in _conjuncts(c.facts) if a.rel_op == "=="]
    if not eqs:
        return None
    gens = list(model.state) + list(model.constants)
    G = sympy.groebner(eqs, *gens, order="grevlex")
    _q, r = G.reduce(sympy.expand(expr))
    return sympy.expand(r)


def _darboux_text(Z, mode, model) -> str:
    from ..maths.lzz import darboux_cofactor_in
    gens = list(model.state) + list(model.constants)
    parts = []
    for a in _conjuncts(Z):
        if getattr(a, "rel_op", None) == "==" and a.lhs.free_symbols <= set(model.state):
            c = darboux_cofactor_in(a.lhs, mode.field, gens)
            if c is not None and c != 0:
                parts.append(f"{to_infix(a.lhs)} is Darboux, cofactor {to_infix(c)}")
    return f"; {'; '.join(parts)}" if parts else ""


def _links_text(model: HybridModel) -> str:
    """'(0 <= phi & phi < 2*pi & g = cos(phi) & ...) & ' when generic needs the angle
    translation (the spec has a translatable angle), else ''."""
    T = AngleTranslator(model)
    if not T.angles:
        return ""
    parts = []
    for v in model.variables:
        if v.symbol in T.angles:
            lo, hi, lo_closed, hi_closed = v.range
            parts.append(f"{to_infix(lo)} {'<=' if lo_closed else '<'} {v.name} & {v.name} "
                         f"{'<=' if hi_closed else '<'} {to_infix(hi)}")
    parts += [f"{v.name} = {to_infix(v.abstracts)}" for v in model.variables
              if v.abstracts is not None]
    return f"({' & '.join(parts)}) & "


def reachability_theorems(model: HybridModel) -> list:
    """The lemmas' SP-exit conclusions and Theorem 2, with the obligations each rests on and
    the existence assumptions ([] when the spec has no reachability block)."""
    from ..obligation import Theorem
    R = parse_reachability(model)
    if R is None:
        return []
    sums = lemma_summaries(model)
    out = []
    for name, s in sums.items():
        if name.startswith("_"):
            continue
        existence = (f"; solutions exist until XT is reached: every variable is bounded on S "
                     f"in finite time (reachability/{name}/existence/*)"
                     if s["existence"] is None else "")
        out.append(Theorem(
            id=f"reachability/{name}", statement=s["statement"],
            obligations=(f"reachability/{name}/", "coherence/"),
            rule=(f"{RULE} (Sogokon & Jackson's SP with dL domain semantics: invariance of S under "
                  f"!XT by LZZ, exit premise), progress {to_infix(R.lemmas[name].progress)} with "
                  f"epsilon {to_infix(s['epsilon'])} ({s['eps_how']}): XT reached within "
                  f"p(x0)/epsilon = {to_infix(s['bound'])}" + existence),
            assumptions=(s["existence"],) if s["existence"] is not None else ()))
    modes = " ++ ".join(f"{{f_{m} & {to_infix(model.modes[m].domain)}}}" for m in model.modes)
    generic = to_infix(R.generic) if R.generic is not None else "true"
    assumptions = [f"{name}: {s['existence']}" for name, s in sums.items()
                   if not name.startswith("_") and s["existence"] is not None]
    # the statement is about states of the original system: an angle in its range and the
    # abstraction links (the angle translation of generic rests on them); abstraction/* shows
    # that the links persist along the flow, so they are hypotheses, not assumptions
    links = _links_text(model)
    out.append(Theorem(
        id="reachability", statement=(f"{links}{generic} & coherence -> <{{{modes}}}*> "
                                      f"({to_infix(R.regions[R.goal])})"),
        obligations=(*[f"reachability/{name}/" for name in R.lemmas], "reachability/chain/",
                     "reachability/theorem", "coherence/", "abstraction/"),
        rule=(f"chain {' ; '.join(f'{st.region} -{st.lemma}-> {st.next}' for st in R.chain)} of "
              f"{RULE} lemmas (each one iteration of the loop in its mode), glued by "
              f"reachability/chain/* and reachability/theorem"),
        assumptions=tuple(assumptions)))
    special = sums.get("_special")
    if special:
        out.append(Theorem(
            id="reachability/special",
            statement=(f"coherence & !({generic}) -> [{{{modes}}}*] "
                       f"!({to_infix(R.regions[R.goal])})"),
            obligations=("reachability/special/", "coherence/"),
            rule=("outside generic " + "; ".join(special["facts"]) + ": every run of alpha "
                  "stays there, where the goal never holds, so Theorem 2 needs 'generic'"),
            assumptions=(),
            # a state outside generic that satisfies the goal falsifies the statement (the
            # run of zero iterations ends there)
            refuted_by=tuple(f"reachability/special/{m}/no-goal" for m in model.modes)))
    return out


def reachability_obligations(model: HybridModel) -> list[Obligation]:
    """Obligations of the spec's reachability block ([] when there is none).  Built once per
    model (the model is immutable; the existence search runs the Darboux engine)."""
    hit = _OBLIGATIONS.get(id(model))
    if hit is not None and hit[0]() is model:
        return list(hit[1])
    R = parse_reachability(model)
    if R is None:
        return []
    b = ReachabilityBuilder(model, R)
    _LIVE.add(b)
    try:
        b.start_darboux()
        try:
            for lem in R.lemmas.values():
                b.lemma(lem)
                b.existence_proofs(ready_only=True)
            b.existence_proofs()
        finally:
            b.stop_darboux()
        glue = b.chain()
        b.special()
        b.theorem(glue)
    finally:
        _LIVE.discard(b)
    _SUMMARIES[id(model)] = (weakref.ref(model), b.summaries)
    _OBLIGATIONS[id(model)] = (weakref.ref(model), tuple(b.out))
    return b.out


_SUMMARIES: dict = {}     # id(model) -> (weak reference to the model, summaries)
_LIVE: set = set()        # builders at work (their Darboux children: stop_searches)


def obligations_so_far(model: HybridModel) -> list:
    """The obligations a build of the model's reachability block at work (in another thread)
    has made so far ([] when none is at work): each is final as made, but existence_proofs
    inserts the existence premises before others made earlier (take new ones by identity)."""
    for b in list(_LIVE):
        if b.model is model:
            return list(b.out)
    return []


_HALTED: dict = {}        # id(model) -> weak reference: its builds start no Darboux child


def stop_searches(model: HybridModel | None = None) -> None:
    """Kill the Darboux children of every build at work (one in another thread, when the run
    is interrupted: that thread is left to die with the process, its children are not).  With
    ``model``: a build of it that is not at work yet (its thread may not have got there)
    starts none either -- it searches in its own process, with the same results."""
    if model is not None:
        _HALTED[id(model)] = weakref.ref(model)
    for b in list(_LIVE):
        b.stop_darboux()


def _halted(model: HybridModel) -> bool:
    hit = _HALTED.get(id(model))
    return hit is not None and hit() is model
_OBLIGATIONS: dict = {}   # id(model) -> (weak reference to the model, obligations)


def obligations_built(model: HybridModel) -> bool:
    """Are the model's reachability obligations built already (listing them is then cheap)?"""
    hit = _OBLIGATIONS.get(id(model))
    return hit is not None and hit[0]() is model


def kept_build(model: HybridModel):
    """(obligations, summaries) of the model's finished build in this process, else None."""
    hit, sums = _OBLIGATIONS.get(id(model)), _SUMMARIES.get(id(model))
    if hit is None or sums is None or hit[0]() is not model or sums[0]() is not model:
        return None
    return list(hit[1]), sums[1]


def keep_build(model: HybridModel, obligations: list, summaries: dict) -> None:
    """Adopt a build of the model made elsewhere (``kept_build`` in a child process, its
    answer sent back: prove/reach_build.py) as if made here."""
    _SUMMARIES[id(model)] = (weakref.ref(model), summaries)
    _OBLIGATIONS[id(model)] = (weakref.ref(model), tuple(obligations))


def lemma_summaries(model: HybridModel) -> dict:
    """Per lemma: mode, time bound, epsilon, existence assumption, conclusion, and the
    translated sets (computed by reachability_obligations; recomputed if needed)."""
    hit = _SUMMARIES.get(id(model))
    if hit is None or hit[0]() is not model:
        reachability_obligations(model)
        hit = _SUMMARIES.get(id(model))
    return hit[1] if hit else {}
