"""Deciding positive invariance of semialgebraic sets under polynomial flows, exactly.

This is the criterion of Liu, Zhan and Zhao (EMSOFT 2011), in the cleaner form of Ghorbal and
Sogokon ("Characterizing positively invariant sets", 2020): for ``x' = f`` polynomial, a
semialgebraic set S and an evolution domain H,

    S & H -> [x' = f & H] S      is valid   iff   the universal closures of

    (fwd)  S & H & In_f(H)                  -> In_f(S)
    (bwd)  H & In_{-f}(H) & In_{-f}(S)      -> S

are valid.  ``In_f(A)`` is the semialgebraic set of states from which the solution lies in A for
all times in some interval (0, delta): a formula built from higher-order Lie derivatives.  For
one polynomial p, the solution's p(x(t)) is analytic, so near t = 0+ its sign is the sign of its
first non-vanishing derivative; the derivatives that can be the first non-vanishing one are
bounded by the ideal chain  <p> c <p, p'> c ... : the first N with p^(N) in <p, ..., p^(N-1)>
(it exists because polynomial rings are Noetherian, and then every later derivative lies in the
same ideal, so p = ... = p^(N-1) = 0 makes all derivatives vanish and p(x(t)) = 0 near 0).
Because solutions are analytic, the truth value of any atom along x(t) is constant on some
(0, delta), so In_f distributes over & and |, and In_f(!A) = !In_f(A).

(fwd) says that from every state of S in the domain where the flow stays in H, the flow stays in
S for a while; (bwd) that a state in H reached from inside S, through H, is in S.  Soundness is
real induction over [0, T]; completeness follows by running the flow forward from S (fwd) and
backward from the state in question (bwd).  Both directions are exact: a counterexample to
(fwd) is a state of S where the flow leaves S at once, to (bwd) a state outside S that the flow
reaches from inside S, i.e. a boundary state where the flow leaves.

Lie derivatives may be computed modulo an *invariant ideal* J (polynomials that vanish at every
state considered and whose Lie derivatives lie in J again: the spec's coherence equations,
s^2 - 2 for constants).  This is exact on the variety of J; the conditions therefore carry J's
equations in their antecedent, and decide the invariance of S restricted to J's variety (which
is S itself when S includes J's equations, as the staging sets do: they include coherence).

Nothing here samples or approximates: the output is a quantifier-free formula that a decision
procedure for real arithmetic (z3's nlsat, cvc5, QEPCAD) decides.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import sympy
from sympy.logic.boolalg import Boolean
from sympy.polys.domains import QQ
from sympy.polys.groebnertools import groebner as _groebner
from sympy.polys.orderings import grevlex
from sympy.polys.rings import PolyRing

from .lie import atoms_nnf, lie_derivative

__all__ = ["Flow", "LieChainTooLong", "integral_field", "leaves_at_once", "invariance_conditions",
           "invariance_formula", "exit_conditions", "is_invariant_ideal", "darboux_cofactor_in"]




class LieChainTooLong(RuntimeError):
    """The ideal chain did not stabilise within the cap (never a verdict)."""


def _rel(op: str, lhs: sympy.Expr, expanded: bool = False) -> Boolean:
    """``lhs op 0``, decided at once when lhs is a rational number (``expanded``: lhs is
    expanded already, e.g. a polynomial ring element's expression)."""
    if not expanded:
        lhs = sympy.expand(lhs)
    if lhs.is_Rational:
        holds = {"==": lhs == 0, "!=": lhs != 0, ">": lhs > 0, ">=": lhs >= 0, "<": lhs < 0,
                 "<=": lhs <= 0}[op]
        return sympy.true if holds else sympy.false
    cls = {"==": sympy.Eq, "!=": sympy.Ne, ">": sympy.Gt, ">=": sympy.Ge, "<": sympy.Lt,
           "<=": sympy.Le}[op]
    return cls(lhs, 0, evaluate=False)


class _ChainCore:
    """What a flow and its reverse share: the field as polynomials, the invariant ideal, and
    the ideal chains (those of -f are those of f with alternating signs).

    When the field, the ideal and p have rational coefficients, a chain is computed in
    sympy's low-level polynomial ring over QQ, and the Groebner basis of each prefix extends
    the one before it (the reduced basis of an ideal is unique, so every membership answer,
    hence every chain, is the one ``sympy.groebner`` gives from the generators); otherwise
    through ``sympy.groebner`` on the generators."""

    def __init__(self, field, gens, ideal, max_order):
        self.gens = tuple(gens)
        self.field = {x: sympy.Poly(fx, *self.gens) for x, fx in field.items()}
        self.ideal = tuple(sympy.expand(q) for q in ideal if sympy.expand(q) != 0)
        self.ideal_polys = [sympy.Poly(q, *self.gens) for q in self.ideal]
        self.max_order = max_order
        self.chains: dict = {}
        self.bases: dict = {}
        self.signs: dict = {}          # (sign of the flow, kind, p) -> formula (memo)
        self.reversed_chains: dict = {}   # p -> the chain of p under -f (memo)
        self.rels: dict = {}           # (op, q) -> _rel(op, q) (memo)
        self.elements: dict = {}       # a chain's expression -> its element of QQ[gens]
        self.ring = None               # the low-level ring QQ[gens], when it applies
        if self.gens and all(_rational(P) for P in (*self.field.values(), *self.ideal_polys)):
            self.ring = PolyRing(self.gens, QQ, grevlex)
            self.ring_field = [(self.ring.gens[self.gens.index(x)], self._element(fx))
                               for x, fx in self.field.items() if x in self.gens]
            self.rational_field = len(self.ring_field) == len(self.field)

    def lie(self, p: sympy.Poly) -> sympy.Poly:
        out = sympy.Poly(0, *self.gens)
        for x, fx in self.field.items():
            dpx = p.diff(x)
            if not dpx.is_zero:
                out = out + dpx * fx
        return out

    def basis(self, polys: tuple):
        if polys not in self.bases:
            # field=True: over QQ, not ZZ (a basis over ZZ cannot reduce 2*h/3: CoercionFailed)
            self.bases[polys] = sympy.groebner(list(polys), *self.gens, order="grevlex",
                                               field=True)
        return self.bases[polys]

    def chain(self, p: sympy.Expr) -> tuple:
        p = sympy.expand(p)
        if p in self.chains:
            return self.chains[p]
        if -p in self.chains:
            return tuple(self.negated(q) for q in self.chains[-p])
        first = sympy.Poly(p, *self.gens)
        if self.ring is not None and self.rational_field and _rational(first):
            self.chains[p] = self._ring_chain(first, p)
            return self.chains[p]
        out = [first]
        while True:
            basis = self.basis(tuple(self.ideal_polys) + tuple(out))
            if len(basis.exprs) == 1 and basis.exprs[0].is_number:
                break                      # no state satisfies them all: nothing more to say
            nxt = self.lie(out[-1])
            if nxt.is_zero or basis.contains(nxt):
                break
            out.append(nxt)
            self._check_length(out, p)
        self.chains[p] = tuple(q.as_expr() for q in out)
        return self.chains[p]

    def _check_length(self, out, p):
        if len(out) > self.max_order:
            raise LieChainTooLong(f"the ideal chain of {p} did not stabilise within "
                                  f"{self.max_order} Lie derivatives")

    # -- the same chain in QQ[gens] ----------------------------------------------------------
    def _element(self, P: sympy.Poly):
        return self.ring.from_dict(dict(P.rep.to_dict()), P.domain)

    def _ring_lie(self, e):
        out = self.ring.zero
        for x, fx in self.ring_field:
            dex = e.diff(x)
            if dex:
                out += dex * fx
        return out

    def _ring_basis(self, key: tuple):
        """The reduced Groebner basis of the ideal and ``key[1:]`` (a prefix of a chain, as
        ring elements), from the basis of key[:-1]."""
        if key not in self.bases:
            if len(key) > 1:
                start = self._ring_basis(key[:-1]) + [key[-1]]
            else:
                start = [self._element(P) for P in self.ideal_polys]
            self.bases[key] = _groebner([e for e in start if e], self.ring)
        return self.bases[key]

    def _ring_chain(self, first: sympy.Poly, p: sympy.Expr) -> tuple:
        out = [self._element(first)]
        while True:
            basis = self._ring_basis(("ring",) + tuple(out))
            if len(basis) == 1 and basis[0].is_ground:
                break                      # no state satisfies them all: nothing more to say
            nxt = self._ring_lie(out[-1])
            if not nxt or not nxt.rem(basis):
                break
            out.append(nxt)
            self._check_length(out, p)
        exprs = tuple(e.as_expr() for e in out)
        self.elements.update(zip(exprs, out))
        return exprs

    def rel(self, op: str, q: sympy.Expr) -> Boolean:
        """``_rel(op, q)``, kept per (op, q): the sign conditions of a chain repeat its
        members' equations."""
        if (op, q) not in self.rels:
            self.rels[(op, q)] = _rel(op, q, expanded=q in self.elements)
        return self.rels[(op, q)]

    def negated(self, q: sympy.Expr) -> sympy.Expr:
        """``sympy.expand(-q)``; for a chain's member, the same expression from its ring element
        (an expanded polynomial has one expression: the terms' canonical sum)."""
        e = self.elements.get(q)
        if e is None:
            return sympy.expand(-q)
        out = (-e).as_expr()
        self.elements.setdefault(out, -e)
        return out

    def reversed_chain(self, p: sympy.Expr) -> tuple:
        """The chain of p under -f: the derivatives of odd order change sign (kept per p)."""
        if p not in self.reversed_chains:
            self.reversed_chains[p] = tuple(q if k % 2 == 0 else self.negated(q)
                                            for k, q in enumerate(self.chain(p)))
        return self.reversed_chains[p]


def _rational(P: sympy.Poly) -> bool:
    return P.domain.is_ZZ or P.domain.is_QQ


class Flow:
    """``x' = field`` over the generators ``gens`` (state variables and constant symbols), with
    Lie derivatives reduced modulo the invariant ideal ``ideal`` (checked on construction)."""

    def __init__(self, field: Mapping[sympy.Symbol, sympy.Expr], gens: Sequence[sympy.Symbol],
                 ideal: Sequence[sympy.Expr] = (), max_order: int = 40, *, _core=None,
                 _sign: int = 1):
        if _core is None:
            _core = _ChainCore(field, gens, ideal, max_order)
            if not is_invariant_ideal(_core.ideal, field, _core.gens):
                raise ValueError("the ideal given to Flow is not invariant under the flow")
        self._core = _core
        self._sign = _sign
        self.field = {x: sympy.expand(_sign * fx.as_expr()) for x, fx in _core.field.items()}
        self.gens = _core.gens
        self.ideal = _core.ideal
        self._reversed = None

    def chain(self, p: sympy.Expr) -> tuple:
        """(p, p', ..., p^(N-1)) with N the ideal-chain bound (modulo the invariant ideal)."""
        if self._sign == 1:
            return self._core.chain(p)
        return self._core.reversed_chain(p)

    def reversed(self) -> "Flow":
        """The backward flow x' = -f (same ideal: J invariant under f is invariant under -f);
        made once per flow."""
        if self._reversed is None:
            self._reversed = Flow(None, (), _core=self._core, _sign=-self._sign)
            self._reversed._reversed = self
        return self._reversed

    # -- signs near 0+ ---------------------------------------------------------------------
    def positive(self, p: sympy.Expr) -> Boolean:
        """p(x(t)) > 0 for all t in some (0, delta): the first non-zero derivative is > 0."""
        key = (self._sign, ">", p)
        if key not in self._core.signs:
            c = self.chain(p)
            zero = [self._core.rel("==", q) for q in c]
            cases = []
            for k in range(len(c)):
                cases.append(sympy.And(*zero[:k], self._core.rel(">", c[k])))
            self._core.signs[key] = sympy.Or(*cases)
        return self._core.signs[key]

    def vanishing(self, p: sympy.Expr) -> Boolean:
        """p(x(t)) = 0 near 0+: every derivative up to the chain bound vanishes."""
        key = (self._sign, "==", p)
        if key not in self._core.signs:
            self._core.signs[key] = sympy.And(*[self._core.rel("==", q) for q in self.chain(p)])
        return self._core.signs[key]

    def inward(self, formula: Boolean, known=frozenset()) -> Boolean:
        """In_f(formula): the solution satisfies ``formula`` throughout some (0, delta).

        ``known``: keys (``strict_key``) of strict comparisons that hold wherever the result is
        used (conjuncts of the same implication's antecedent); a strict comparison holds on a
        whole interval (0, delta) by continuity, so its In_f is ``true`` there (exact)."""
        return self._inward(atoms_nnf(formula), known)

    def _inward(self, f, known=frozenset()):
        if f in (sympy.true, sympy.false):
            return f
        if isinstance(f, sympy.And):
            return sympy.And(*[self._inward(a, known) for a in f.args])
        if isinstance(f, sympy.Or):
            return sympy.Or(*[self._inward(a, known) for a in f.args])
        if known and strict_key(f) in known:
            return sympy.true
        if known and strict_key(_negate(f)) in known:
            return sympy.false               # In_f(!a) = !In_f(a)
        p, op = f.lhs, f.rel_op
        if op == ">":
            return self.positive(p)
        if op == "<":
            return self.positive(-p)
        if op == ">=":
            return sympy.Or(self.positive(p), self.vanishing(p))
        if op == "<=":
            return sympy.Or(self.positive(-p), self.vanishing(p))
        if op == "==":
            return self.vanishing(p)
        if op == "!=":
            return sympy.Or(self.positive(p), self.positive(-p))
        raise ValueError(f"not a comparison with 0: {f}")  # pragma: no cover

    def ideal_facts(self) -> Boolean:
        return sympy.And(*[sympy.Eq(q, 0, evaluate=False) for q in self.ideal])


def strict_key(atom):
    """A sign-normalised key of a strict comparison (p > 0 and -p < 0 alike), else None."""
    if not isinstance(atom, sympy.core.relational.Relational):
        return None
    p, op = sympy.expand(atom.lhs - atom.rhs), atom.rel_op
    if op == ">":
        return (">", p)
    if op == "<":
        return (">", sympy.expand(-p))
    if op == "!=":
        return ("!=", min(p, sympy.expand(-p), key=sympy.default_sort_key))
    return None


def _negate(atom):
    flip = {"<": sympy.Ge, "<=": sympy.Gt, ">": sympy.Le, ">=": sympy.Lt, "==": sympy.Ne,
            "!=": sympy.Eq}
    return flip[atom.rel_op](atom.lhs, atom.rhs, evaluate=False)


def _closed_key(atom):
    """A sign-normalised key of a closed comparison (p >= 0 and -p <= 0 alike), else None."""
    if not isinstance(atom, sympy.core.relational.Relational):
        return None
    p, op = sympy.expand(atom.lhs - atom.rhs), atom.rel_op
    if op == ">=":
        return (">=", p)
    if op == "<=":
        return (">=", sympy.expand(-p))
    if op == "==":
        return ("==", min(p, sympy.expand(-p), key=sympy.default_sort_key))
    return None


def _known(*formulas) -> frozenset:
    """Keys of the strict top-level conjuncts of the formulas."""
    out = set()
    for f in formulas:
        for a in _conjuncts(f):
            k = strict_key(a)
            if k is not None:
                out.add(k)
    return frozenset(out)


def is_invariant_ideal(polys: Sequence[sympy.Expr], field, gens) -> bool:
    """Is L_f(q) in <polys> for every q in polys (so the variety is invariant)?  Kept per
    (polys, field, gens): a pure function of them, asked again by ``Flow`` for the ideal that
    ``flows.mode_ideal`` has just found invariant."""
    polys = tuple(sympy.expand(q) for q in polys if sympy.expand(q) != 0)
    if not polys:
        return True
    key = (polys, tuple(field.items()), tuple(gens))
    if key not in _INVARIANT_IDEALS:
        if len(_INVARIANT_IDEALS) > 1024:
            _INVARIANT_IDEALS.clear()
        basis = sympy.groebner(polys, *gens, order="grevlex", field=True)   # QQ, not ZZ
        _INVARIANT_IDEALS[key] = all(basis.contains(lie_derivative(q, field)) for q in polys)
    return _INVARIANT_IDEALS[key]


_INVARIANT_IDEALS: dict = {}    # (polys, field items, gens) -> is_invariant_ideal's answer


def darboux_cofactor_in(p, field, gens):
    """c with L_f(p) = c*p, or None."""
    dp = lie_derivative(p, field)
    if dp == 0:
        return sympy.Integer(0)
    q, r = sympy.div(sympy.Poly(dp, *gens), sympy.Poly(p, *gens))
    return sympy.expand(q.as_expr()) if r.is_zero else None


def _conjuncts(f) -> list:
    f = atoms_nnf(f)
    if f is sympy.true:
        return []
    return list(f.args) if isinstance(f, sympy.And) else [f]


def invariance_conditions(flow: Flow, S: Boolean, domain: Boolean = sympy.true):
    """(fwd, bwd): the two LZZ conditions for  S & H -> [x' = f & H] S  (see the module doc),
    each an implication whose universal closure must be valid.

    Exact simplifications only: in (fwd) a strict conjunct p > 0 (p < 0, p != 0) of S implies
    its own In_f, so it is dropped from the consequent; in (bwd) a closed conjunct (p >= 0,
    p <= 0, p = 0) of S is implied by its own In_{-f} (the first non-zero derivative has the
    sign), so it is dropped from the consequent; and In_{+-f} of a strict comparison that is a
    conjunct of the same antecedent is ``true`` (continuity)."""
    back = flow.reversed()
    W = flow.ideal_facts()
    S_nnf = atoms_nnf(S)
    H = atoms_nnf(domain)
    conj = _conjuncts(S_nnf)
    if conj and all(isinstance(a, sympy.core.relational.Relational) for a in conj):
        open_part = [a for a in conj if a.rel_op in (">", "<", "!=")]
        closed_part = [a for a in conj if a.rel_op not in (">", "<", "!=")]
        fwd_goal = sympy.And(*[flow.inward(a) for a in closed_part])
        bwd_goal = sympy.And(*open_part)
    else:
        fwd_goal = flow.inward(S_nnf)
        bwd_goal = S_nnf
    k_fwd = _known(S_nnf, H)
    fwd = sympy.Implies(sympy.And(W, S_nnf, H, flow.inward(H, k_fwd)), fwd_goal)
    k_bwd = _known(H)
    bwd = sympy.Implies(sympy.And(W, H, back.inward(H, k_bwd), back.inward(S_nnf, k_bwd)),
                        bwd_goal)
    return fwd, bwd


def invariance_formula(flow: Flow, S: Boolean, domain: Boolean = sympy.true) -> Boolean:
    """(fwd) & (bwd) as one formula (valid iff S is invariant under the domain)."""
    fwd, bwd = invariance_conditions(flow, S, domain)
    return sympy.And(fwd, bwd)


def exit_conditions(flow: Flow, S: Boolean, target: Boolean, domain: Boolean):
    """(reached, entered): where a solution that starts in S first meets ``target`` it is in
    ``domain``.

    reached:  target & In_{-f}(S) -> domain         the first state of the target is attained
                                                    (the backward flow from it lies in S)
    entered:  S & !target & In_f(target) -> In_f(domain)
                                                    the first time is not attained: the state
                                                    is still in S and the flow enters the
                                                    target at once; the domain must hold on
                                                    that first stretch
    Both carry the invariant ideal's equations in the antecedent (see the module doc)."""
    back = flow.reversed()
    W = flow.ideal_facts()
    S_nnf = atoms_nnf(S)
    XT = atoms_nnf(target)
    H = atoms_nnf(domain)
    # a closed conjunct of H that is a closed conjunct of S follows from In_{-f}(S)
    closed_S = {_closed_key(a) for a in _conjuncts(S_nnf)} - {None}
    H_rest = sympy.And(*[a for a in _conjuncts(H) if _closed_key(a) not in closed_S]) \
        if _conjuncts(H) else H
    reached = sympy.Implies(sympy.And(W, XT, back.inward(S_nnf, _known(XT))), H_rest)
    not_XT = atoms_nnf(sympy.Not(XT))
    k = _known(S_nnf, not_XT)
    entered = sympy.Implies(sympy.And(W, S_nnf, not_XT, flow.inward(XT, k)), flow.inward(H, k))
    return reached, entered


def integral_field(field_: Mapping, gens) -> dict:
    """The field times the positive least common denominator of its coefficients: invariance
    does not change when time is rescaled by a positive constant, and LZZ's ideal chains stay
    over the integers."""
    den = 1
    for rhs in field_.values():
        if rhs == 0:
            continue
        try:
            for c in sympy.Poly(rhs, *gens).coeffs():
                if c.is_Rational:
                    den = sympy.ilcm(den, sympy.Rational(c).q)
        except sympy.PolynomialError:
            return dict(field_)
    if den == 1:
        return dict(field_)
    return {x: sympy.expand(den * fx) for x, fx in field_.items()}


def leaves_at_once(flow: Flow, start: Boolean, domain: Boolean, post: Boolean,
                   also: Boolean = sympy.true) -> Boolean:
    """The states of ``start`` and ``domain`` from which the flow stays in ``domain`` and
    ``also`` and violates ``post`` throughout some (0, delta).  Exact: the solution of a
    polynomial ODE is analytic, so the sign of p(x(t)) near 0+ is that of its first
    non-vanishing Lie derivative; a state of this set is a real counterexample run."""
    return sympy.And(start, domain, flow.inward(domain), flow.inward(also),
                     flow.inward(sympy.Not(post)))
