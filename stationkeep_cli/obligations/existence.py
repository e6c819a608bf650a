"""Existence of solutions for an SP-exit lemma: every variable stays bounded on S in finite time.

The rule (bounded solutions)
----------------------------
The field f of a mode is polynomial, hence locally Lipschitz on all of R^n: the solution from x0
exists on a maximal interval [0, tau), and if tau is finite the solution is unbounded on
[0, tau) -- it leaves every compact set (the blow-up alternative of ODE theory; in dL, Tan &
Platzer, "An axiomatic approach to existence and liveness for differential equations", FM 2019
/ Formal Aspects of Computing 2021, derive existence from boundedness of the solution).  SP-exit
needs the solution to exist until it reaches the target XT: the existence premise of the
differential-variant rule dV, which Tan & Platzer show cannot be dropped (finite-time blow-up).
KeYmaera X's dV (btactics/ODELiveness.scala) keeps it as the premise <t'=1, x'=f & Q> t > T,
which its odeReduce discharges group by group of mutually dependent variables when a group is
affine (a vectorial differential ghost) or given a norm bound; the rules below are of that
kind.  It suffices to show

    (E)  every solution that stays in S on a finite interval [0, tau) is bounded on it.

Indeed, if XT were not reached before tau, the solution would stay in !XT, hence in S
(invariance premise), where p decreases at rate >= epsilon and p >= 0: tau <= p(x0)/epsilon is
finite, and (E) contradicts the blow-up alternative.  So XT is reached within the interval of
existence, within p(x0)/epsilon.

(E) is shown variable by variable, each step resting on premises that are ordinary obligations
``reachability/<lemma>/existence/<premise>`` (every formula below is claimed on S, where the
run stays; an equation of S, e.g. coherence, holds along it):

* equation or atom bound (``bound-x``): S -> a*x^2 <= -L, where q = a*x^2 + N + L = 0 is an
  equation of S with N a sum of positive multiples of even monomials and L a polynomial in
  variables already bounded (g^2 + h^2 = 1 gives g^2 <= 1); or x lies between two constants
  by the atoms of S; or the same with q a first integral (q = q(x0) along the run);
* bounded derivative, linear growth (``rate-x``): x' is a polynomial in bounded variables, so
  |x(t)| <= |x0| + t*sup|x'|; more generally a block of variables whose right-hand sides are
  affine in the block with coefficients in bounded variables is bounded by Groenwall's
  inequality (when a constant bound M of |x'| follows from the constant bounds, S -> x'^2 <= M^2
  is stated as a premise);
* first integral (``integral-k``): S -> q' = 0, so q(t) = q(x0);
* Darboux polynomial with a bounded cofactor (``darboux-k``, ``cofactor-k``): S -> q' = c*q
  with c a polynomial in bounded variables (S -> c^2 <= M^2 when a constant bound follows), so
  q(t) = q(x0)*exp(int c), and |q(t)| >= |q(x0)|*exp(-t*sup|c|) (Groenwall); with
  ``sign-k``, S -> q > 0 (or < 0), q stays bounded away from 0 on the finite interval;
* reciprocal bound (``bound-x``): S -> x^2*q^2 <= R with q bounded away from 0 as above and R
  a polynomial in bounded variables (the normal form of x^2*q^2 modulo the equations of S):
  e = 1/d is bounded when d*h (proportional mode, cofactor -g) or d^2 + 2*d*h (turn mode, a
  first integral, > 0 on S) is bounded away from 0.

Candidates come from the Darboux engine (darboux.py: Darboux polynomials of the mode up to
degree 2 modulo the coherence equations, and products of up to three of them, whose cofactors
add up), from the atoms of S and their factors, and from the equations of S.  The search runs
while the obligations are built and trusts nothing it finds: each premise is decided like every
other obligation, and a variable left without a bound leaves the existence assumption in place.

One piece (about 630 lines): the rules are one search over one state (the bounds found, the
candidates, their normal forms), and each rule reads what the others found.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import sympy
from sympy.polys.domains import QQ
from sympy.polys.orderings import lex
from sympy.polys.polyerrors import CoercionFailed
from sympy.polys.rings import PolyRing

from ..maths.lie import lie_derivative
from ..maths.normal_form import NormalForms
from ..spec.formula import to_infix

__all__ = ["Premise", "Bound", "ExistenceProof", "find_existence_proof"]

MAX_PRODUCT = 3          # factors in a product of Darboux candidates
MAX_BASE = 8             # Darboux candidates combined into products
MAX_SIGN_CHECKS = 8      # sign decisions (z3, 5 s each at most) per lemma


@dataclass(frozen=True)
class Premise:
    name: str                 # the last part of reachability/<lemma>/existence/<name>
    claim: object             # a formula that must hold on S
    description: str


@dataclass(frozen=True)
class Bound:
    variable: sympy.Symbol
    how: str                  # why it is bounded, one clause
    constant: sympy.Expr | None = None   # K with x^2 <= K on S, when there is a uniform one


@dataclass(frozen=True)
class ExistenceProof:
    complete: bool            # every state variable is bounded: (E) holds
    premises: tuple           # Premise, in the order they are used
    bounds: tuple             # Bound, in the order found
    unbounded: tuple          # state variables left without a bound

    def text(self) -> str:
        return "; ".join(f"{b.variable}: {b.how}" for b in self.bounds)


@dataclass
class _Candidate:
    combo: tuple              # indices of the Darboux polynomials multiplied (the cofactor:
    #                           the sum of theirs, in normal form: _Search.cofactor_nf)
    q: sympy.Expr | None = None          # the product, once needed
    constant: bool | None = None         # constant on S (e.g. d*e = 1): says nothing
    sign: int | None = None   # +1 / -1 once decided on S, 0 when undecided
    name: str | None = None   # premise name suffix once emitted


def _conjuncts(S) -> list:
    if S is sympy.true:
        return []
    return list(S.args) if isinstance(S, sympy.And) else [S]


def _times(M) -> str:
    return "t" if M == 1 else f"{to_infix(M)}*t"


_KEPT: dict = {}          # (kind, arguments) -> the value of a pure function of them


def _kept(kind: str, key, compute):
    """compute(), kept per (kind, key) in this process (bases, normal forms, factors)."""
    if (kind, key) not in _KEPT:
        if len(_KEPT) > 8192:
            _KEPT.clear()
        _KEPT[(kind, key)] = compute()
    return _KEPT[(kind, key)]


def _cofactor(dq, q, state):
    """c with dq = c*q exactly (polynomial division in the state), else 0."""
    cof, rem = sympy.div(sympy.Poly(dq, *state), sympy.Poly(q, *state))
    return cof.as_expr() if rem.is_zero else 0


def _expanded_product(factors) -> sympy.Expr:
    """sympy.expand of the product: in QQ[its symbols] when the factors have rational
    coefficients (an expanded polynomial has one expression, the canonical sum of its terms)."""
    gens = sorted(set().union(*[f.free_symbols for f in factors]), key=sympy.default_sort_key)
    try:
        ring = PolyRing(gens, QQ, lex)
        out = ring.one
        for f in factors:
            out = out * ring.from_expr(f)
        return out.as_expr()
    except (ValueError, CoercionFailed):
        return sympy.expand(sympy.Mul(*factors))


def _rational_above(v) -> sympy.Rational | None:
    v = sympy.nsimplify(v) if v.is_Float else v
    if v.is_Rational:
        return sympy.Rational(v)
    if not v.is_real or not v.is_number:
        return None
    approx = sympy.Rational(str(sympy.N(v, 30)))
    return approx + sympy.Rational(1, 10 ** 20)


class _Search:
    def __init__(self, field, state, values, S, unsat, darboux):
        self.field = {x: sympy.expand(fx) for x, fx in field.items()}
        self.state = tuple(state)
        self.values = dict(values)
        self.S = S
        self.unsat = unsat
        self.darboux = darboux
        self.conj = _conjuncts(S)
        state_set = set(self.state)
        self.eqs = [a.lhs for a in self.conj
                    if getattr(a, "rel_op", None) == "==" and a.lhs.free_symbols & state_set]
        self.ideal = [a.lhs for a in self.conj if getattr(a, "rel_op", None) == "=="]
        self.B: dict = {}                 # symbol -> Bound
        self.premises: list = []
        self.names: set = set()
        self.candidates: list | None = None
        self.base: list = []
        self._nf_key = None
        self._base_nf: list = []
        self._base_polys = None
        self._cofactors: dict = {}
        self._integrals_key = None
        self._integrals: list = []
        self._polys: dict = {}
        self.sign_checks = 0
        self._nf: dict = {}               # (variable order, expression) -> normal form
        self._lie: dict = {}              # polynomial -> its Lie derivative
        self._values: dict = {}           # coefficient -> its value (value, kept)
        self._consts = self.consts()

    # -- exact helpers -----------------------------------------------------------------------
    def value(self, c):
        """c with the constants' exact values, expanded (kept per c)."""
        if c not in self._values:
            self._values[c] = sympy.expand(sympy.sympify(c, strict=True).xreplace(self.values))
        return self._values[c]

    def positive(self, c) -> bool:
        v = self.value(c)
        if v.free_symbols:
            return False
        return bool(v.is_positive)

    def unbounded(self) -> list:
        return [x for x in self.state if x not in self.B]

    def consts(self) -> list:
        syms = set().union(self.S.free_symbols, *[
            e.free_symbols for e in self.field.values()]) - set(self.state)
        return sorted(syms, key=lambda s: s.name)

    def nf(self, expr, first=()):
        """The normal form of expr modulo the equations of S, lex with the variables not yet
        bounded first (``first`` before them): a representative free of them if one exists."""
        if not self.ideal:
            return sympy.expand(expr)
        U = [x for x in first] + [x for x in self.unbounded() if x not in first]
        order = tuple(U + [x for x in self.state if x not in U] + self._consts)
        ideal = tuple(self.ideal)
        key = (order, expr)
        if key not in self._nf:       # the lemmas' staging sets share their equations
            forms = _kept("basis", (ideal, order), lambda: NormalForms(ideal, order, "lex"))
            self._nf[key] = _kept("nf", (ideal, order, expr), lambda: forms.normal_form(expr))
        return self._nf[key]

    def lie(self, q) -> sympy.Expr:
        """The Lie derivative of q (expanded) along the mode's field, kept per q."""
        if q not in self._lie:
            self._lie[q] = lie_derivative(q, self.field)
        return self._lie[q]

    def in_bounded(self, expr) -> bool:
        return not (sympy.sympify(expr, strict=True).free_symbols & set(self.unbounded()))

    def constant_bound(self, r) -> sympy.Rational | None:
        """M with |r| <= M on S, from the uniform bounds x^2 <= K of r's variables."""
        r = sympy.expand(r)
        xs = [x for x in self.state if x in r.free_symbols]
        if any(x not in self.B or self.B[x].constant is None for x in xs):
            return None
        if not xs:
            v = self.value(r)
            return _rational_above(abs(v)) if not v.free_symbols else None
        poly = sympy.Poly(r, *xs)
        total = sympy.Integer(0)
        for monom, coeff in poly.terms():
            v = self.value(coeff)
            if v.free_symbols:
                return None
            term = abs(v)
            for x, k in zip(xs, monom):
                term *= sympy.sqrt(self.B[x].constant) ** k
            total += term
        return _rational_above(total)

    def add(self, name: str, claim, description: str) -> str:
        for p in self.premises:         # the same claim twice (|d'| = |g| <= 1 and g^2 <= 1)
            if p.claim == claim:
                return f"existence/{p.name}"
        base, k = name, 2
        while name in self.names:
            name = f"{base}-{k}"
            k += 1
        self.names.add(name)
        self.premises.append(Premise(name, claim, description))
        return f"existence/{name}"

    # -- rule: an equation, an integral or two atoms of S bound x ------------------------------
    def split(self, q, x):
        """(a, L) with q = a*x^2 + N + L, a > 0, N >= 0 (positive multiples of even monomials
        in unbounded variables), L free of unbounded variables; None otherwise."""
        U = set(self.unbounded())
        if q not in self._polys:
            self._polys[q] = _kept("terms", (q, self.state),
                                   lambda: sympy.Poly(sympy.expand(q), *self.state).terms())
        a, L = None, sympy.Integer(0)
        square = tuple(2 if v == x else 0 for v in self.state)     # the monomial x^2
        for monom, coeff in self._polys[q]:
            vs = {v for v, k in zip(self.state, monom) if k}
            if monom == square:
                if not self.positive(coeff):
                    return None
                a = coeff
            elif vs and all(k % 2 == 0 for k in monom) and self.positive(coeff):
                continue                # N: a positive multiple of an even monomial
            elif vs & U:
                return None
            else:
                L += coeff * _kept("monomial", (monom, self.state), lambda: sympy.Mul(
                    *[v ** k for v, k in zip(self.state, monom)]))
        return None if a is None else (a, sympy.expand(L))

    def by_equation(self, x) -> bool:
        """q = 0 an equation of S, q <= 0 (or q < 0) an atom of S, or q a first integral."""
        state = set(self.state)
        # the text of a source is written when it is used (to_infix is not cheap)
        sources = [(q, None, (q, -q), ("the equation {} = 0 of S", q)) for q in self.eqs]
        for a in self.conj:
            op = getattr(a, "rel_op", None)
            if op in ("<", "<=", ">", ">=") and a.lhs.free_symbols & state:
                sources.append((a.lhs, None, (a.lhs if op in ("<", "<=") else -a.lhs,),
                                (f"the atom {{}} {op} 0 of S", a.lhs)))
        for cand in self.integrals():
            sources.append((cand.q, cand, (cand.q, -cand.q), None))
        for q, cand, signs, text in sources:
            for qq in signs:
                got = self.split(qq, x)
                if got is None:
                    continue
                a, L = got
                bound = sympy.expand(-L) if cand is None else sympy.expand(qq - L)
                K = None
                if not bound.free_symbols - set(self.values):
                    v = self.value(bound / a)
                    if v.free_symbols or v.is_negative:
                        continue
                    K = _rational_above(v)
                if cand is not None:
                    what = f"the first integral {to_infix(cand.q)} ({self.emit(cand)})"
                else:
                    what = text[0].format(to_infix(text[1]))
                if K is not None:
                    claim = sympy.Le(x ** 2, K, evaluate=False)
                else:
                    claim = sympy.Le(sympy.expand(a * x ** 2), bound, evaluate=False)
                pid = self.add(f"bound-{x}", claim,
                               f"existence: {x} is bounded on S by {what}: {to_infix(claim)} "
                               f"(the other terms are squares or bounded)")
                self.B[x] = Bound(x, f"{to_infix(claim)} on S, by {what} ({pid})", K)
                return True
        return False

    def by_atoms(self, x) -> bool:
        lo = hi = None
        for a in self.conj:
            op = getattr(a, "rel_op", None)
            if op not in ("<", "<=", ">", ">=", "=="):
                continue
            p = a.lhs
            if p.free_symbols & set(self.state) != {x}:
                continue
            poly = sympy.Poly(p, x)
            if poly.degree() != 1:
                continue
            k, b = (self.value(c) for c in poly.all_coeffs())
            if k.free_symbols or b.free_symbols or k == 0:
                continue
            end = -b / k
            upper = (op in ("<", "<=")) == bool(k > 0) or op == "=="
            lower = (op in (">", ">=")) == bool(k > 0) or op == "=="
            if upper:
                hi = end if hi is None else sympy.Min(hi, end)
            if lower:
                lo = end if lo is None else sympy.Max(lo, end)
        if lo is None or hi is None:
            return False
        K = _rational_above(sympy.Max(lo ** 2, hi ** 2))
        if K is None:
            return False
        claim = sympy.Le(x ** 2, K, evaluate=False)
        pid = self.add(f"bound-{x}", claim,
                       f"existence: {x} lies between two constants on S, so {to_infix(claim)}")
        self.B[x] = Bound(x, f"{to_infix(claim)} on S ({pid})", K)
        return True

    # -- rule: bounded derivatives, linear growth (Groenwall) ---------------------------------
    def by_growth(self) -> bool:
        U = self.unbounded()
        W = list(U)
        changed = True
        while changed:
            changed = False
            for x in list(W):
                rhs = self.field.get(x, sympy.Integer(0))
                outside = rhs.free_symbols & (set(U) - set(W))
                ok = not outside
                if ok and rhs.free_symbols & set(W):
                    ok = sympy.Poly(rhs, *W).total_degree() <= 1
                if not ok:
                    W.remove(x)
                    changed = True
        if not W:
            return False
        block = [x for x in W if self.field.get(x, 0) != 0 and
                 self.field[x].free_symbols & set(W)]
        for x in W:
            rhs = self.field.get(x, sympy.Integer(0))
            if x in block:
                how = (f"{x}' = {to_infix(rhs)} is affine in ({', '.join(map(str, W))}) with "
                       f"bounded coefficients: bounded on finite intervals (Groenwall)")
                self.B[x] = Bound(x, how)
                continue
            M = self.constant_bound(rhs) if rhs != 0 else sympy.Integer(0)
            how = (f"{x}' = {to_infix(rhs)} is a polynomial in bounded variables, so "
                   f"|{x}(t)| <= |{x}0| + t*sup|{x}'|")
            if M is not None and rhs.free_symbols & set(self.state):
                claim = sympy.Le(sympy.expand(rhs ** 2), M ** 2, evaluate=False)
                pid = self.add(f"rate-{x}", claim,
                               f"existence: {x}' = {to_infix(rhs)} is bounded on S: "
                               f"|{x}'| <= {to_infix(M)}, so |{x}(t)| <= |{x}0| + {_times(M)}")
                how = f"|{x}'| <= {to_infix(M)} on S ({pid}), so |{x}(t)| <= |{x}0| + {_times(M)}"
            self.B[x] = Bound(x, how)
        return True

    # -- Darboux candidates -----------------------------------------------------------------
    def build_candidates(self):
        """Darboux polynomials (each identity re-checked modulo the equations of S) and their
        products of up to MAX_PRODUCT factors, whose cofactors add up."""
        if self.candidates is not None:
            return
        base: list = []
        seen: set = set()

        def push(q, c, source):
            q = sympy.expand(q)
            if not q.free_symbols & set(self.state) or q in seen or -q in seen:
                return
            if self.nf(self.lie(q) - c * q) != 0:
                return
            seen.add(q)
            base.append((q, sympy.expand(c), source))

        for q, c in (self.darboux() if self.darboux else []):
            if len(base) < MAX_BASE:
                push(q, c, "Darboux engine")
        seeds = [getattr(a, "lhs", None) for a in self.conj] + list(self.state)
        for lhs in seeds:
            if lhs is None or not lhs.free_symbols & set(self.state) or len(base) >= MAX_BASE:
                continue
            factors = _kept("factors", lhs, lambda: [f for f, _k in sympy.factor_list(lhs)[1]])
            for q in [lhs] + [f for f in factors if f != lhs]:
                dq = self.lie(sympy.expand(q))
                push(q, _kept("cofactor", (dq, q, self.state), lambda: _cofactor(dq, q, self.state)),
                     "atom or variable of S")
        self.base = base
        self.candidates = [
            _Candidate(combo) for total in range(1, MAX_PRODUCT + 1)
            for combo in itertools.combinations_with_replacement(range(len(base)), total)]

    def polynomial(self, cand) -> sympy.Expr:
        if cand.q is None:
            cand.q = _expanded_product([self.base[i][0] for i in cand.combo])
        return cand.q

    def _base_normal_forms(self):
        """The factors' cofactors in normal form for the variables now unbounded (as
        expressions, and as polynomials with rational coefficients when they are)."""
        key = tuple(self.unbounded())
        if self._nf_key != key:
            self._nf_key = key
            self._base_nf = [self.nf(c) for _q, c, _s in self.base]
            self._cofactors = {}
            gens = sorted(set().union(*[c.free_symbols for c in self._base_nf]),
                          key=sympy.default_sort_key)
            self._base_polys = None
            if gens:
                ring = PolyRing(gens, QQ, lex)
                try:
                    self._base_polys = (gens, [ring.from_expr(c) for c in self._base_nf])
                except (ValueError, CoercionFailed):
                    pass

    def cofactor_nf(self, cand) -> sympy.Expr:
        """The cofactor's normal form (linear: the sum of the factors' normal forms)."""
        self._base_normal_forms()
        if cand.combo not in self._cofactors:
            self._cofactors[cand.combo] = sympy.expand(
                sum((self._base_nf[i] for i in cand.combo), sympy.Integer(0)))
        return self._cofactors[cand.combo]

    def cofactor_symbols(self, cand) -> set | None:
        """The symbols of the cofactor's normal form; None when it is 0.  (The sum of the
        factors' normal forms as polynomials: no expression is built.)"""
        self._base_normal_forms()
        if self._base_polys is None or cand.combo in self._cofactors:
            c = self.cofactor_nf(cand)
            return None if c == 0 else c.free_symbols
        gens, polys = self._base_polys
        total = polys[cand.combo[0]]
        for i in cand.combo[1:]:
            total = total + polys[i]
        if not total:
            return None
        return {g for g, k in zip(gens, total.degrees()) if k > 0}

    def usable(self, cand, *, integral=False) -> bool:
        """Cofactor in bounded variables (0 for an integral) and not constant on S."""
        support = self.cofactor_symbols(cand)
        if (integral and support is not None) or (support or set()) & set(self.unbounded()):
            return False
        if cand.constant is None:
            cand.constant = not self.nf(self.polynomial(cand)).free_symbols & set(self.state)
        return not cand.constant

    def integrals(self) -> list:
        if self.candidates is None:
            return []
        key = tuple(self.unbounded())
        if self._integrals_key != key:
            self._integrals_key = key
            self._integrals = [c for c in self.candidates if self.usable(c, integral=True)]
        return self._integrals

    def decide_sign(self, cand) -> int:
        """+1 (q > 0 on S), -1 (q < 0), 2 (q != 0 only), 0 (undecided or q = 0 somewhere)."""
        if cand.sign is None:
            cand.sign = 0
            for rel, sign in ((sympy.Le, 1), (sympy.Ge, -1), (sympy.Eq, 2)):
                if self.sign_checks >= MAX_SIGN_CHECKS:
                    break
                self.sign_checks += 1
                if self.unsat(rel(cand.q, 0, evaluate=False)):
                    cand.sign = sign
                    break
        return cand.sign

    def emit(self, cand) -> str:
        """The premises of a certificate (once): the identity, the cofactor bound."""
        if cand.name is not None:
            return cand.name
        k = 1 + sum(1 for p in self.premises if p.name.startswith(("integral-", "darboux-")))
        dq = self.lie(cand.q)
        c = self.cofactor_nf(cand)
        if c == 0:
            cand.name = self.add(f"integral-{k}", sympy.Eq(dq, 0, evaluate=False),
                                 f"existence: {to_infix(cand.q)} is a first integral of the mode "
                                 f"on S (its derivative {to_infix(dq)} vanishes there), so it "
                                 f"keeps its initial value along the run")
        else:
            cand.name = self.add(f"darboux-{k}", sympy.Eq(dq, sympy.expand(c * cand.q),
                                                          evaluate=False),
                                 f"existence: {to_infix(cand.q)} is a Darboux polynomial of the "
                                 f"mode on S with cofactor {to_infix(c)}: "
                                 f"({to_infix(cand.q)})' = {to_infix(c)}*({to_infix(cand.q)})")
        return cand.name

    def away_from_zero(self, cand) -> str | None:
        """Emit what shows |q| bounded away from 0 on finite intervals; its description."""
        c = self.cofactor_nf(cand)
        sign = self.decide_sign(cand)
        if not sign:
            return None
        ident = self.emit(cand)
        number = ident.rsplit("-", 1)[-1]
        rel, op = {1: (sympy.Gt, ">"), -1: (sympy.Lt, "<"), 2: (sympy.Ne, "!=")}[sign]
        sid = self.add(f"sign-{number}", rel(cand.q, 0, evaluate=False),
                       f"existence: {to_infix(cand.q)} {op} 0 on S, so it is not 0 initially")
        q = to_infix(cand.q)
        if c == 0:
            return f"{q} is a first integral ({ident}) and {q} != 0 on S ({sid})"
        M = self.constant_bound(c)
        if M is not None:
            cid = self.add(f"cofactor-{number}",
                           sympy.Le(sympy.expand(c ** 2), M ** 2, evaluate=False),
                           f"existence: the cofactor {to_infix(c)} of {q} is bounded on S: "
                           f"|{to_infix(c)}| <= {to_infix(M)}, so |{q}|(t) >= |{q}|(0)*"
                           f"exp(-{_times(M)}) (Groenwall)")
            return (f"({q})' = {to_infix(c)}*({q}) ({ident}) with |{to_infix(c)}| <= "
                    f"{to_infix(M)} ({cid}), so |{q}|(t) >= |{q}|(0)*exp(-{_times(M)}) > 0 "
                    f"as {q} != 0 on S ({sid})")
        return (f"({q})' = {to_infix(c)}*({q}) ({ident}) with the cofactor a polynomial in "
                f"bounded variables, so |{q}| stays away from 0 on finite intervals "
                f"(Groenwall) as {q} != 0 on S ({sid})")

    # -- rule: reciprocal bound ----------------------------------------------------------------
    def by_reciprocal(self, x) -> bool:
        ordered = sorted(self.candidates or [], key=lambda c: self.cofactor_symbols(c) is not None)
        for cand in ordered:
            if not self.usable(cand):
                continue
            R = self.nf(x ** 2 * cand.q ** 2, first=(x,))
            if not self.in_bounded(R) or x in R.free_symbols:
                continue
            why = self.away_from_zero(cand)
            if why is None:
                continue
            claim = sympy.Le(sympy.expand(x ** 2 * cand.q ** 2), R, evaluate=False)
            pid = self.add(f"bound-{x}", claim,
                           f"existence: {x} is bounded on S where {to_infix(cand.q)} is away "
                           f"from 0: {to_infix(claim)} with the right-hand side in bounded "
                           f"variables")
            self.B[x] = Bound(x, f"{to_infix(claim)} on S ({pid}), and {why}")
            return True
        return False

    # -- the search --------------------------------------------------------------------------
    def run(self) -> ExistenceProof:
        if self.nf(sympy.Integer(1)) == 0:      # the equations of S have no common zero
            self.add("empty", sympy.false,
                     "existence: S has no state (its equations have no common zero), so "
                     "every run starts in the target")
            return ExistenceProof(True, tuple(self.premises), (), ())
        while self.unbounded():
            progress = False
            for x in self.unbounded():
                if self.by_equation(x) or self.by_atoms(x):
                    progress = True
            if self.by_growth():
                progress = True
            if progress:
                continue
            if self.candidates is None:
                self.build_candidates()
                continue                        # integrals may bound variables directly
            for x in self.unbounded():
                if self.by_reciprocal(x):
                    progress = True
                    break
            if not progress:
                break
        left = tuple(self.unbounded())
        bounds = tuple(self.B.values())          # in the order found
        return ExistenceProof(not left, tuple(self.premises) if not left else (), bounds, left)


def find_existence_proof(field: Mapping, state: Sequence, values: Mapping, S, *,
                         unsat: Callable, darboux: Callable | None = None) -> ExistenceProof:
    """Bounds showing that every solution staying in S on a finite interval is bounded there
    (see the module docstring).  ``field``: the mode's polynomial field (constant symbols
    allowed); ``values``: exact values of the constant symbols; ``S``: the staging set as a
    conjunction of atoms ``p ~ 0`` (coherence and the unit circle included); ``unsat(f)``:
    whether S & f has no state (a decision used to choose premises only); ``darboux()``: pairs
    (polynomial, cofactor) of Darboux polynomials of the field (modulo coherence).  The
    premises are returned only when every variable is bounded; a search that fails inside
    sympy finds nothing (the assumption stays)."""
    from sympy.polys.polyerrors import BasePolynomialError
    try:
        return _Search(field, state, values, S, unsat, darboux).run()
    except (BasePolynomialError, NotImplementedError, ValueError, ArithmeticError, TypeError):
        return ExistenceProof(False, (), (), tuple(state))
