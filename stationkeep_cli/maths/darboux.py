"""Darboux polynomials and rational first integrals of polynomial vector fields, exactly.

Pure mathematics on sympy objects: no I/O (``darboux_cli.py`` prints what these functions
return).

A polynomial p is *Darboux* for the vector field f, with *cofactor* c, when L_f(p) = c*p
(L_f the Lie derivative); then deg c <= deg f - 1.  Constants (cofactor 0) are never reported.

Method: complete for the degree asked, over the ground field K
--------------------------------------------------------------
K is QQ, or QQ(a) when the field's coefficients contain algebraic numbers (the exact values of
the spec's named constants, such as sqrt(2) for s).

1. Cofactor template.  For a weight w, the w-leading parts of L_f(p) = c*p give
   w-deg(c) <= max_s w.s, where s runs over the field's *shifts* beta - e_i (one for each term
   x^beta of f_i).  So every monomial of a cofactor lies in the convex hull of the shifts (the
   Newton polytope of the derivation) and has degree <= deg f - 1.  Membership is decided
   exactly (rational simplex), so the template contains every possible cofactor's support.
2. Spectrum.  With p = sum a_nu x^nu (deg <= N) and c = sum lambda_gamma x^gamma, the condition
   is A(lambda) a = 0, A(lambda) = M - sum lambda_gamma N_gamma (M the matrix of L_f, N_gamma
   the multiplication by x^gamma): linear in a, affine in lambda.  Darboux polynomials with
   cofactor c exist exactly where A(lambda) loses column rank (the *spectrum*, found by the
   rank condition as in Matringe, Moura and Rebiha's linear-algebraic method).  It is computed
   by a comprehensive Gaussian elimination over K[lambda]: constant pivots are used as they
   come (Markowitz order); when only non-constant entries are left, the computation branches,
   for the smallest entry q, on "q_i = 0" for each irreducible factor q_i (an ideal kept as a
   grevlex Groebner basis, entries reduced modulo it) and on "q != 0" (q becomes a fraction-free
   pivot).  A branch ends when its ideal is zero-dimensional (its K-rational points are
   solved for exactly and each is kept if the branch's matrix loses rank there) or when its
   matrix is eliminated.  No branch is dropped, except those whose ideal has no point over K
   (a univariate polynomial in it without a root in K): a Darboux polynomial over K has its
   cofactor over K (c = L_f(p)/p).  A branch left with free columns on a positive-dimensional
   ideal would be an infinite family of cofactors: it is reported and the result says it is
   incomplete.
   Fewer parameters: the top-degree parts of L_f(p) = c*p read D_m(p_d) = c_top*p_d (D_m the
   field's degree-m part, p_d the top part of p, c_top the degree-(m-1) part of c), so the
   coefficients of c_top are first found from these homogeneous problems for every exact
   degree d <= N (the same elimination, smaller), and each candidate is then fixed while the
   remaining coefficients are found from the full problem.  Without that split, the template
   monomials that are vertices of the hull get finitely many values: lambda_s = sum_i
   alpha_i*a_i(s), alpha the exponent of p leading for a weight in the vertex's normal cone.
3. Spaces.  For each cofactor c of the spectrum, V_c = ker A(c) (exact nullspace over K) is
   the space of all Darboux polynomials of degree <= N with cofactor c.
4. Basis.  Degree by degree, the products of listed polynomials (total degree <= d, cofactors
   adding up to c) span a subspace of V_c; a complement, in reduced echelon form with leading
   monomials first, is listed.  So no listed polynomial is a product or a scalar multiple of
   listed ones, and each is irreducible over K: the irreducible factors of a Darboux
   polynomial are Darboux of lower degree, hence already covered by the products.  Its
   factorisation is still computed and reported.  Completeness: every Darboux polynomial over
   K of degree <= N is a K-linear combination of products of listed polynomials that have the
   same cofactor.
5. Check.  Every listed polynomial and every space's basis is re-checked independently with
   sympy: expand(L_f(p) - c*p) == 0 (modulo the ideal, when searching modulo one).

Modulo an ideal (optional: the coherence equalities g^2 + h^2 - 1, d*e - 1): polynomials in
normal form (grevlex Groebner basis) with L_f(p) - c*p in the ideal.  The cofactor template is
the same Newton-polytope template (standard monomials only); a cofactor modulo the ideal need
not lie in it, so that search is complete relative to the template only, and says so.

Rational first integrals: Darboux polynomials p_i whose cofactors satisfy sum k_i c_i = 0 with
integers k_i give the first integral prod p_i^k_i (Goriely; the paper's (1 + 2*e*h)/e^2).

One piece (about 1400 lines): the template, the cofactor spectrum and the nullspaces are one algorithm and share its exact linear algebra.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field as dc_field
from fractions import Fraction
from typing import Iterable, Mapping, Sequence

import sympy
from sympy.polys.constructor import construct_domain
from sympy.polys.domains import QQ
from sympy.polys.groebnertools import groebner as _groebner
from sympy.polys.matrices import DomainMatrix
from sympy.polys.orderings import ProductOrder, grevlex
from sympy.polys.rings import PolyRing

from .lie import lie_derivative

__all__ = [
    "NotClosedError", "DarbouxPolynomial", "CofactorSpace", "DarbouxResult", "METHOD",
    "darboux_polynomials", "Integral", "rational_first_integrals", "rational_lie_derivative",
    "PolynomialForm", "polynomial_form", "coherence_equalities", "simplify_under_coherence",
    "in_ideal", "polynomial_first_integrals",
]

METHOD = ("cofactor template from the Newton polytope of the field; spectrum of "
          "A(lambda) = L_f - c by comprehensive Gaussian elimination over K[lambda] "
          "(Groebner-basis branches); exact nullspaces per cofactor; products removed")


class NotClosedError(ValueError):
    """The chosen variables are not a sub-system: a right-hand side mentions another symbol."""

    def __init__(self, message: str, variable: sympy.Symbol | None = None,
                 offending: tuple = ()):
        super().__init__(message)
        self.variable = variable
        self.offending = offending


# ------------------------------------------------------------------------------------------
# results

@dataclass(frozen=True)
class DarbouxPolynomial:
    polynomial: sympy.Expr
    cofactor: sympy.Expr
    degree: int
    factors: tuple            # ((irreducible factor over K, multiplicity), ...)

    @property
    def irreducible(self) -> bool:
        return len(self.factors) == 1 and self.factors[0][1] == 1

    @property
    def is_first_integral(self) -> bool:
        return self.cofactor == 0


@dataclass(frozen=True)
class CofactorSpace:
    """All Darboux polynomials of degree <= N with this cofactor: the span of ``basis`` (and
    of the constants when the cofactor is 0)."""

    cofactor: sympy.Expr
    basis: tuple


@dataclass(frozen=True)
class DarbouxResult:
    field: Mapping            # the field used (constants replaced by their exact values)
    variables: tuple
    degree: int
    ground_field: str         # "QQ", "QQ<sqrt(2)>"
    polynomials: tuple        # DarbouxPolynomial, by degree
    spaces: tuple             # CofactorSpace per cofactor with a non-constant Darboux polynomial
    cofactor_template: tuple  # the monomials a cofactor may have
    complete: bool            # every Darboux polynomial over K of degree <= N is covered
    scope: str                # one sentence: what the search covers
    notes: tuple
    modulo: tuple = ()        # generators (Groebner basis) of the ideal searched modulo
    seconds: float = 0.0
    branches: int = 0
    extension_candidates: int = 0   # spectrum components without a point over K
    domain: object = dc_field(default=None, compare=False, repr=False)   # K itself


# ------------------------------------------------------------------------------------------
# monomials, rings, ground field

def _monomials(n: int, d: int) -> list:
    """Exponent tuples of total degree <= d, in descending graded reverse lexicographic order
    (so the pivot of a row echelon form is a polynomial's leading monomial)."""
    out = []
    for tot in range(d + 1):
        for combo in itertools.combinations_with_replacement(range(n), tot):
            e = [0] * n
            for i in combo:
                e[i] += 1
            out.append(tuple(e))
    out.sort(key=lambda a: (-sum(a), tuple(reversed(a))))
    return out


def _divides(a: tuple, b: tuple) -> bool:
    return all(x <= y for x, y in zip(a, b))


def _constant_values(constants) -> dict:
    return {sym: getattr(val, "value", val) for sym, val in (constants or {}).items()}


def _prepare(field: Mapping, variables: Sequence, constants, *, extra: Iterable = ()):
    """Check that ``variables`` are closed under ``field`` and that it is polynomial; replace
    constants by their values; choose the ground field K."""
    variables = tuple(variables)
    if not variables:
        raise ValueError("no variables given")
    if len(set(variables)) != len(variables):
        raise ValueError("a variable is listed twice")
    values = _constant_values(constants)
    varset = set(variables)
    chosen = ", ".join(v.name for v in variables)
    exprs = {}
    for x in variables:
        if x not in field:
            raise NotClosedError(f"{x.name} has no right-hand side in the vector field", x)
        rhs = sympy.sympify(field[x], strict=True)
        free = rhs.free_symbols - varset
        unknown = tuple(sorted((s for s in free if s not in values), key=lambda s: s.name))
        if unknown:
            names = ", ".join(s.name for s in unknown)
            raise NotClosedError(
                f"the variables ({chosen}) are not closed under the dynamics: {x.name}' "
                f"mentions {names}, which {'is' if len(unknown) == 1 else 'are'} not among them",
                x, unknown)
        rhs = sympy.expand(rhs.xreplace({s: values[s] for s in free}))
        try:
            sympy.Poly(rhs, *variables)
        except sympy.PolynomialError:
            raise ValueError(f"{x.name}' = {rhs} is not polynomial in ({chosen})") from None
        exprs[x] = rhs
    extra = [sympy.expand(sympy.sympify(e, strict=True).xreplace(values)) for e in extra]
    for e in extra:
        if e.free_symbols - varset:
            raise ValueError(f"{e} mentions symbols outside ({chosen})")
    coeffs = []
    for e in list(exprs.values()) + extra:
        coeffs.extend(sympy.Poly(e, *variables).coeffs())
    if all(c.is_Rational for c in coeffs):
        K = QQ
    else:
        K, _ = construct_domain(coeffs, extension=True)
        if not (K.is_QQ or K.is_AlgebraicField):
            raise ValueError("the field's coefficients are not algebraic numbers")
    return variables, exprs, extra, K


class _Ring:
    """K[X] (a sympy PolyRing, grevlex) with conversions to and from sympy expressions."""

    def __init__(self, variables, K):
        self.variables = variables
        self.K = K
        self.R = PolyRing([v.name for v in variables], K, grevlex)

    def from_expr(self, expr):
        poly = sympy.Poly(expr, *self.variables, domain=self.K)
        return self.R.from_dict(dict(poly.as_dict()))

    def to_expr(self, p) -> sympy.Expr:
        out = sympy.Integer(0)
        for monom, coeff in p.terms():
            term = self.K.to_sympy(coeff)
            for v, k in zip(self.variables, monom):
                if k:
                    term = term * v ** k
            out += term
        return out

    def monomial(self, exps):
        return self.R.from_dict({tuple(exps): self.K.one})

    def lie(self, p, f):
        out = self.R.zero
        for i, gen in enumerate(self.R.gens):
            dp = p.diff(gen)
            if dp:
                out += dp * f[i]
        return out


def _exact_quotient(v, h):
    """v / h when h divides v (the quotient ``v.div(h)`` gives with remainder 0), else None.
    A monomial h over a field divides term by term; otherwise h's leading monomial must
    divide v's (in any monomial order) before the division is worth running."""
    if len(h) == 1 and v.ring.domain.is_Field:
        (mon, c), = h.items()
        if any(any(a < b for a, b in zip(m, mon)) for m in v):
            return None
        quo = v.ring.domain.quo
        return v.ring.from_dict({tuple(a - b for a, b in zip(m, mon)): quo(k, c)
                                 for m, k in v.items()})
    if any(a < b for a, b in zip(v.LM, h.LM)):
        return None
    q, r = v.div(h)
    return None if r else q


def _total_degree(p) -> int:
    return max((sum(m) for m in p.keys()), default=-1)


# ------------------------------------------------------------------------------------------
# step 1: the cofactor template (Newton polytope of the derivation)

def _shifts(f: Sequence) -> list:
    out = set()
    for i, fi in enumerate(f):
        for monom in fi.keys():
            s = list(monom)
            s[i] -= 1
            out.add(tuple(s))
    return sorted(out)


def _outside_hull(point: tuple, shifts: Sequence) -> bool:
    """Is ``point`` outside the convex hull of ``shifts``?  Exact: a coordinate bound, else a
    phase-one simplex for  mu >= 0, sum mu = 1, sum mu_s s = point."""
    if not shifts:
        return True
    for i in range(len(point)):
        if point[i] > max(s[i] for s in shifts) or point[i] < min(s[i] for s in shifts):
            return True
    A = [[Fraction(s[i]) for s in shifts] for i in range(len(point))]
    A.append([Fraction(1)] * len(shifts))
    return not _feasible(A, [Fraction(x) for x in point] + [Fraction(1)])


def _feasible(A: list, b: list) -> bool:
    """Is {mu >= 0 : A mu = b} non-empty?  Phase-one simplex, rational arithmetic, Bland's
    rule (terminates)."""
    m, k = len(A), len(A[0])
    A = [row[:] for row in A]
    b = b[:]
    for i in range(m):
        if b[i] < 0:
            A[i] = [-x for x in A[i]]
            b[i] = -b[i]
    # tableau [A | I | b], basis = the artificial variables; minimise their sum
    T = [A[i] + [Fraction(int(j == i)) for j in range(m)] + [b[i]] for i in range(m)]
    basis = list(range(k, k + m))
    width = k + m
    while True:
        enter = None
        for j in range(width):
            if j in basis:
                continue
            cost = Fraction(int(j >= k)) - sum((T[i][j] for i in range(m) if basis[i] >= k),
                                               Fraction(0))
            if cost < 0:
                enter = j
                break
        if enter is None:
            break
        ratios = [(T[i][-1] / T[i][enter], basis[i], i) for i in range(m) if T[i][enter] > 0]
        if not ratios:  # pragma: no cover - phase one is bounded below by 0
            break
        leave = min(ratios)[2]
        piv = T[leave][enter]
        T[leave] = [x / piv for x in T[leave]]
        for i in range(m):
            if i != leave and T[i][enter]:
                a = T[i][enter]
                T[i] = [x - a * y for x, y in zip(T[i], T[leave])]
        basis[leave] = enter
    return sum((T[i][-1] for i in range(m) if basis[i] >= k), Fraction(0)) == 0


def _cofactor_template(f: Sequence, n: int, m: int) -> list:
    if m <= 0:
        return []
    shifts = _shifts(f)
    return [g for g in _monomials(n, m - 1) if not _outside_hull(g, shifts)]


def _vertex_values(f: Sequence, template: Sequence, N: int, K) -> dict:
    """For each template monomial s that is a vertex of the shifts' hull: the finite set of
    values its cofactor coefficient can take.  Take a generic weight w in the normal cone of
    s and alpha the w-largest exponent of p: the w-leading terms of L_f(p) = c*p give
    lambda_s = sum_i alpha_i * a_i, with a_i the coefficient of x^(s + e_i) in f_i; and
    |alpha| <= N."""
    shifts = _shifts(f)
    n = len(f)
    out = {}
    for k, s in enumerate(template):
        if s not in shifts or not _outside_hull(s, [t for t in shifts if t != s]):
            continue
        a = []
        for i in range(n):
            monom = tuple(s[j] + (1 if j == i else 0) for j in range(n))
            a.append(f[i].get(monom, K.zero) if min(monom) >= 0 else K.zero)
        values = set()
        for alpha in _monomials(n, N):
            v = K.zero
            for ai, al in zip(a, alpha):
                if al and ai:
                    v += ai * al
            values.add(v)
        out[k] = values
    return out


# ------------------------------------------------------------------------------------------
# step 2: the spectrum, by comprehensive Gaussian elimination over K[lambda]

class _Budget(Exception):
    pass


class _Spectrum:
    """The lambda (cofactor coefficients) at which A(lambda) loses column rank."""

    def __init__(self, P, ncols: int, max_branches: int, deadline: float | None = None):
        self.P = P
        self.deadline = deadline
        self.ncols = ncols
        self.points: list = []          # K-rational candidate points
        self.extension: list = []       # (irreducible factor, ideal): no point over K
        self._extension_keys: set = set()
        self.families: list = []        # (ideal, nonzero factors): infinite families
        self.branches = 0
        self.max_branches = max_branches
        self._Psat = None
        self._factor_cache: dict = {}

    # -- ideals -------------------------------------------------------------------------
    def _factors(self, g) -> list:
        """The distinct monic irreducible non-constant factors of g (cached; the products of
        known linear factors given to ``run`` are not factored again)."""
        key = g.monic()
        if key not in self._factor_cache:
            self._factor_cache[key] = [fac.monic() for fac, _m in g.factor_list()[1]
                                       if not fac.is_ground]
        return self._factor_cache[key]

    def _gb(self, gens):
        return [g.monic() for g in _groebner([g for g in gens if g], self.P)]

    def _zero_dimensional(self, G) -> bool:
        pure = set()
        for g in G:
            nz = [i for i, k in enumerate(g.LM) if k]
            if len(nz) == 1:
                pure.add(nz[0])
        return len(pure) == self.P.ngens

    @staticmethod
    def _variables_of(g) -> set:
        return {i for monom in g.keys() for i, k in enumerate(monom) if k}

    def _nonlinear_univariate(self, G):
        for g in G:
            if len(self._variables_of(g)) == 1 and _total_degree(g) > 1:
                return g
        return None

    def _record_extension(self, fac, ideal):
        key = (fac, tuple(ideal))
        if key not in self._extension_keys:
            self._extension_keys.add(key)
            self.extension.append((fac, list(ideal)))

    def _has_kernel(self, rows: dict, point: tuple, nonzero, pivoted: int) -> bool:
        """Does the branch's matrix lose rank at ``point``?  (A point where a factor assumed
        nonzero vanishes belongs to a sibling branch.)"""
        subs = list(zip(self.P.gens, point))
        if any(not h.evaluate(subs) for h in nonzero):
            return False
        K = self.P.domain
        cols = sorted({j for row in rows.values() for j in row})
        index = {j: i for i, j in enumerate(cols)}
        dense = []
        for row in rows.values():
            vec = [K.zero] * len(cols)
            for j, v in row.items():
                vec[index[j]] = v.evaluate(subs) if not v.is_ground else v.LC
            if any(vec):
                dense.append(vec)
        rank = DomainMatrix(dense, (len(dense), len(cols)), K).rank() if dense else 0
        return rank < self.ncols - pivoted

    def _minimal_polynomial(self, G, k: int):
        """The minimal polynomial of lambda_k in K[lambda]/(G), G a Groebner basis of a
        zero-dimensional ideal: the first linear dependence among the normal forms of
        lambda_k^0, lambda_k^1, ... (exact linear algebra over K)."""
        K = self.P.domain
        x = self.P.gens[k]
        forms = [self.P.one.rem(G)]
        power = self.P.one
        while True:
            power = (power * x).rem(G)
            forms.append(power)
            monoms = sorted({mo for fm in forms for mo in fm.keys()})
            mat = [[fm.get(mo, K.zero) for fm in forms] for mo in monoms]
            ns = DomainMatrix(mat, (len(monoms), len(forms)), K).nullspace()
            if ns.shape[0]:
                coeffs = ns.to_list()[0]
                return sum((self.P.from_dict({tuple(int(i == k) * j for i in range(
                    self.P.ngens)): c}) for j, c in enumerate(coeffs) if c), self.P.zero)

    def _solve(self, G, found: list):
        """The K-rational points of the zero-dimensional ideal with Groebner basis G, into
        ``found``: the rational roots of each variable's minimal polynomial, combined and
        checked against G."""
        G = [g for g in G if g]
        if any(g.is_ground for g in G):
            return
        n = self.P.ngens
        K = self.P.domain
        roots = []
        for k in range(n):
            mp = self._minimal_polynomial(G, k)
            one = tuple(int(i == k) for i in range(n))
            zero = tuple([0] * n)
            rk = []
            for fac in self._factors(mp):
                if _total_degree(fac) == 1:
                    rk.append(-K.quo(fac.get(zero, K.zero), fac[one]))
                else:
                    self._record_extension(fac, G)
            if not rk:
                return
            roots.append(rk)
        for point in itertools.product(*roots):
            subs = list(zip(self.P.gens, point))
            if all(not g.evaluate(subs) for g in G) and point not in found:
                found.append(tuple(point))

    # -- elimination --------------------------------------------------------------------
    def run(self, rows: dict, constraints: Sequence = ()):
        """Explore from the start.  ``constraints``: lists of distinct linear factors whose
        product vanishes at every point of the spectrum (the vertex values)."""
        polys = []
        for factors in constraints:
            poly = self.P.one
            for fac in factors:
                poly = poly * fac
            self._factor_cache[poly.monic()] = [fac.monic() for fac in factors]
            polys.append(poly)
        ideal = self._gb(polys) if polys else []
        self._explore(rows, ideal, [], 0)

    def _tick(self):
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise _Budget("time")

    def _explore(self, rows: dict, ideal: list, nonzero: list, pivoted: int):
        self.branches += 1
        if self.branches > self.max_branches:
            raise _Budget("branches")
        self._tick()
        if ideal:
            if any(not h.rem(ideal) for h in nonzero):
                return                      # a factor assumed nonzero vanishes: empty
            uni = self._nonlinear_univariate(ideal)
            if uni is not None:
                # only K-rational cofactors matter: follow the linear factors; the roots of
                # the others are not in K
                for fac in self._factors(uni):
                    if _total_degree(fac) == 1:
                        G = self._gb(ideal + [fac])
                        if G != [self.P.one]:
                            self._explore(rows, G, nonzero, pivoted)
                    else:
                        self._record_extension(fac, ideal)
                return
            if self._zero_dimensional(ideal):
                found: list = []
                self._solve(ideal, found)
                for point in found:
                    if point not in self.points and self._has_kernel(rows, point, nonzero,
                                                                     pivoted):
                        self.points.append(point)
                return
        rows = self._reduced_copy(rows, ideal)
        colrows: dict = {}
        for rid, row in rows.items():
            for j in row:
                colrows.setdefault(j, set()).add(rid)
        nonzero = list(nonzero)
        while rows:
            piv = self._unit_pivot(rows, colrows, nonzero)
            if piv is None:
                rid, j, q = self._smallest_entry(rows)
                new = self._factors(q)
                new = [fac for fac in new if fac not in nonzero]
                for k, fac in enumerate(new):       # branches q_k = 0 (q_1..q_k-1 != 0)
                    G = self._gb(ideal + [fac])
                    if G == [self.P.one] or any(not h.rem(G) for h in nonzero + new[:k]):
                        continue
                    self._explore(rows, G, nonzero + new[:k], pivoted)
                nonzero.extend(new)                 # this branch: q != 0, a pivot
                piv = (rid, j)
            self._eliminate(rows, colrows, piv[0], piv[1], ideal, nonzero)
            pivoted += 1
            self._tick()
        if pivoted < self.ncols:
            # free columns for every lambda in V(ideal) outside V(prod nonzero)
            prod = self.P.one
            for h in nonzero:
                prod = prod * h
            self._free_region(self._saturate(ideal, prod), prod, nonzero)

    def _free_region(self, S, prod, nonzero):
        """The branch's matrix has a kernel on V(S) outside V(prod), S the saturation: its
        K-rational points if that set is finite, else an infinite family."""
        if any(g.is_ground for g in S):
            return
        if S and self._zero_dimensional(S):
            found: list = []
            self._solve(S, found)
            for point in found:
                if prod.evaluate(list(zip(self.P.gens, point))) and point not in self.points:
                    self.points.append(point)
            return
        uni = self._nonlinear_univariate(S)
        if uni is not None:
            for fac in self._factors(uni):
                if _total_degree(fac) == 1:
                    self._free_region(self._gb(S + [fac]), prod, nonzero)
                else:
                    self._record_extension(fac, S)
            return
        self.families.append((list(S), list(nonzero)))

    def _saturate(self, ideal, h):
        """A Groebner basis of ideal : h^infinity (the closure of V(ideal) minus V(h)):
        eliminate y from ideal + (1 - y*h) with a block order."""
        if h.is_ground:
            return list(ideal)
        if self._Psat is None:
            order = ProductOrder((grevlex, lambda m: m[:1]), (grevlex, lambda m: m[1:]))
            self._Psat = PolyRing(["saturation_"] + [s.name for s in self.P.symbols],
                                  self.P.domain, order)
        E = self._Psat

        def lift(p):
            return E.from_dict({(0,) + m: c for m, c in p.items()})

        G = _groebner([lift(g) for g in ideal] + [E.one - E.gens[0] * lift(h)], E)
        kept = [self.P.from_dict({m[1:]: c for m, c in g.items()}) for g in G if g.degree(0) == 0]
        return self._gb(kept) if kept else []

    @staticmethod
    def _reduced_copy(rows: dict, G) -> dict:
        out = {}
        for rid, row in rows.items():
            new = {}
            for j, v in row.items():
                r = v.rem(G) if G else v
                if r:
                    new[j] = r
            if new:
                out[rid] = new
        return out

    @staticmethod
    def _divide_out(v, nonzero):
        """(v / d, d) with d the largest product of ``nonzero`` factors dividing v."""
        rest, divisor = v, None
        for h in nonzero:
            while not rest.is_ground:
                q = _exact_quotient(rest, h)
                if q is None:
                    break
                rest = q
                divisor = h if divisor is None else divisor * h
        return rest, divisor

    def _unit_pivot(self, rows, colrows, nonzero):
        """A constant pivot (fewest fill-ins first), else an entry that is a product of
        factors assumed nonzero in this branch, else None."""
        best = None
        for rid, row in rows.items():
            lr = len(row) - 1
            for j, v in row.items():
                if v.is_ground:
                    score = lr * (len(colrows[j]) - 1)
                    if best is None or score < best[0]:
                        best = (score, rid, j)
                        if score == 0:
                            return rid, j
        if best is not None:
            return best[1], best[2]
        if nonzero:
            # try the smallest entries only: an overlooked unit merely costs a branch
            cands = sorted(((_total_degree(v), len(v), rid, j) for rid, row in rows.items()
                            for j, v in row.items()), key=lambda t: t[:2])[:24]
            for _deg, _len, rid, j in cands:
                rest, _ = self._divide_out(rows[rid][j], nonzero)
                if rest.is_ground:
                    return rid, j
        return None

    @staticmethod
    def _smallest_entry(rows):
        best = None
        for rid, row in rows.items():
            for j, v in row.items():
                key = (_total_degree(v), len(v), len(row))
                if best is None or key < best[0]:
                    best = (key, rid, j, v)
        return best[1], best[2], best[3]

    def _divide_content(self, row: dict, nonzero) -> dict:
        """Divide a row by the part of its content made of factors assumed nonzero (then
        content * rest = 0 is equivalent to rest = 0)."""
        vals = sorted(row.values(), key=len)
        g = vals[0]
        for v in vals[1:]:
            if g.is_ground:
                return row
            g = g.gcd(v)
        if g.is_ground:
            return row
        _, divisor = self._divide_out(g, nonzero)
        if divisor is None:
            return row
        return {col: v.exquo(divisor) for col, v in row.items()}

    def _eliminate(self, rows, colrows, rid, j, ideal, nonzero):
        prow = rows.pop(rid)
        for col in prow:
            colrows[col].discard(rid)
        q = prow[j]
        ground = q.is_ground
        if ground:
            inv = self.P.domain.quo(self.P.domain.one, q.LC)
            prow = {col: v * inv for col, v in prow.items()}
        zero = self.P.zero
        for other in list(colrows.get(j, ())):
            row = rows.pop(other)
            for col in row:
                colrows[col].discard(other)
            a = row[j]
            new = {}
            for col in set(row) | set(prow):
                if col == j:
                    continue
                v = row.get(col, zero)
                w = prow.get(col, zero)
                val = (v - a * w) if ground else (q * v - a * w)
                if ideal and val:
                    val = val.rem(ideal)
                if val:
                    new[col] = val
            if new and not ground:
                new = self._divide_content(new, nonzero)
            if new:
                rows[other] = new
                for col in new:
                    colrows.setdefault(col, set()).add(other)
        colrows.pop(j, None)


# ------------------------------------------------------------------------------------------
# the linear system

@dataclass
class _System:
    ring: _Ring
    cols: list            # exponent tuples of p's monomials (degree <= N), descending grevlex
    col_index: dict
    template: list        # exponent tuples of the cofactor template
    lie_cols: list        # L_f(x^nu) per column (normal forms when searching modulo)
    modulo: list          # grevlex Groebner basis of the ideal, or []


def _normal_form(p, G):
    return p.rem(G) if G else p


def _build_system(ring: _Ring, f, N: int, modulo_gb: list) -> _System:
    n = len(ring.variables)
    m = max((_total_degree(fi) for fi in f), default=0)
    cols = _monomials(n, N)
    template = _cofactor_template(f, n, m)
    if modulo_gb:
        lead = [g.LM for g in modulo_gb]
        cols = [a for a in cols if not any(_divides(l, a) for l in lead)]
        template = [g for g in template if not any(_divides(l, g) for l in lead)]
    lie_cols = [_normal_form(ring.lie(ring.monomial(a), f), modulo_gb) for a in cols]
    return _System(ring, cols, {a: i for i, a in enumerate(cols)}, template, lie_cols,
                   modulo_gb)


def _rows(system: _System, P, free: Sequence | None = None, fixed: Mapping | None = None) -> dict:
    """A(lambda) as sparse rows {column: entry of K[lambda]}, one per monomial.  ``free``
    lists the template indices that are parameters (P's generators, in order; default all),
    ``fixed`` gives the others a value."""
    K, R = system.ring.K, system.ring.R
    free = list(range(len(system.template))) if free is None else list(free)
    fixed = fixed or {}
    rows: dict = {}

    def add(monom, col, val):
        row = rows.setdefault(monom, {})
        val = row[col] + val if col in row else val
        if val:
            row[col] = val
        else:
            row.pop(col, None)

    coef = {k: -P.gens[i] for i, k in enumerate(free)}
    coef.update({k: P.ground_new(-v) for k, v in fixed.items() if v})
    for j, lp in enumerate(system.lie_cols):
        for monom, c in lp.terms():
            add(monom, j, P.ground_new(c))
    for j, a in enumerate(system.cols):
        for k, gamma in enumerate(system.template):
            if k not in coef:
                continue
            product = tuple(x + y for x, y in zip(a, gamma))
            if system.modulo:
                nf = _normal_form(R.from_dict({product: K.one}), system.modulo)
                for monom, c in nf.terms():
                    add(monom, j, coef[k] * c)
            else:
                add(product, j, coef[k])
    return {i: row for i, (_m, row) in enumerate(sorted(rows.items())) if row}


def _top_system(system: _System, f, d: int, top: list) -> _System:
    """The homogeneous top-degree problem at exact degree d: D_m(p_d) = c_top * p_d, with D_m
    the field's top-degree part and c_top the cofactor's degree-(m-1) part."""
    ring = system.ring
    m = max(_total_degree(fi) for fi in f)
    n = len(ring.variables)
    cols = [a for a in _monomials(n, d) if sum(a) == d]
    lie_cols = []
    for a in cols:
        lp = ring.lie(ring.monomial(a), f)
        lie_cols.append(ring.R.from_dict({mo: c for mo, c in lp.items()
                                          if sum(mo) == d + m - 1}))
    return _System(ring, cols, {a: i for i, a in enumerate(cols)},
                   [system.template[k] for k in top], lie_cols, [])


_PEEL_TOP_DEGREE = True      # the tests turn it off to compare two routes to the spectrum


@dataclass
class _SpectrumOutcome:
    points: list
    branches: int = 0
    extension: int = 0
    families: list = dc_field(default_factory=list)   # descriptions
    stopped: str | None = None


def _run_spectrum(system, K, free, fixed, constraints_of, ncols, budget):
    """One comprehensive elimination with the template indices ``free`` as parameters."""
    P = PolyRing([f"lambda{k}" for k in free], K, grevlex)
    spectrum = _Spectrum(P, ncols, budget["branches"], budget["deadline"])
    constraints = []
    for pos, k in enumerate(free):
        if k in constraints_of:
            constraints.append([P.gens[pos] - v for v in constraints_of[k]])
    stopped = None
    try:
        spectrum.run(_rows(system, P, free, fixed), constraints)
    except _Budget as exc:
        stopped = str(exc)
    budget["branches"] -= spectrum.branches
    return spectrum, stopped


def _spectrum_points(system: _System, f, degree: int, K, *, max_branches: int,
                     deadline: float | None) -> _SpectrumOutcome:
    """The K-rational cofactors (as template coefficient tuples) with a non-trivial kernel.

    When the template has monomials of the top degree m-1, their coefficients are found first
    from the homogeneous top-degree problem at each exact degree d <= N (necessary: the
    top-degree parts of L_f(p) = c*p read D_m(p_d) = c_top*p_d); each candidate is then fixed
    and the remaining coefficients found from the full problem.  Falls back to all
    coefficients at once when the top problem has an infinite family."""
    template = system.template
    r = len(template)
    m = max(_total_degree(fi) for fi in f)
    # necessary vertex values: used only when there is no top-degree peeling (with peeling
    # they cost more branches than they save)
    top = [k for k, g in enumerate(template) if sum(g) == m - 1]
    rest = [k for k in range(r) if k not in top]
    peel = _PEEL_TOP_DEGREE and not system.modulo and top and rest
    vertex = {} if system.modulo or peel else _vertex_values(f, template, degree, K)
    budget = {"branches": max_branches, "deadline": deadline}
    out = _SpectrumOutcome(points=[])
    if not peel:
        out.stopped = _full_spectrum(system, K, list(range(r)), {}, vertex, budget, out)
        return out
    candidates, stopped = _top_candidates(system, f, degree, K, top, budget, out)
    if stopped:
        out.stopped = stopped
        return out
    if candidates is None:          # the top problem alone does not pin c_top down
        out.stopped = _full_spectrum(system, K, list(range(r)), {}, vertex, budget, out)
        return out
    for pt in candidates:
        stopped = _full_spectrum(system, K, rest, dict(zip(top, pt)), vertex, budget, out)
        if stopped:
            out.stopped = stopped
            return out
    return out


def _top_candidates(system: _System, f, degree: int, K, top: list, budget: dict,
                    out: _SpectrumOutcome) -> tuple:
    """(candidate values of the ``top`` coefficients, or None when the top-degree problem has
    an infinite family; why the search stopped, or None), counted in ``out``."""
    # the zero candidate too: constants (degree 0) have cofactor 0, and finding that point
    # again in the full problem is a self-check of the elimination
    candidates: list = [tuple([K.zero] * len(top))]
    for d in range(1, degree + 1):
        tsys = _top_system(system, f, d, top)
        spectrum, stopped = _run_spectrum(tsys, K, list(range(len(top))), {}, {},
                                          len(tsys.cols), budget)
        out.branches += spectrum.branches
        out.extension += len(spectrum.extension)
        if stopped:
            return None, stopped
        if spectrum.families:
            return None, None
        for pt in spectrum.points:
            if pt not in candidates:
                candidates.append(pt)
    return candidates, None


def _full_spectrum(system: _System, K, free: list, fixed: dict, vertex: dict, budget: dict,
                   out: _SpectrumOutcome):
    """The full problem with the template indices ``fixed`` set: its points, families and
    counts go to ``out``; -> why it stopped, or None."""
    r = len(system.template)
    spectrum, stopped = _run_spectrum(system, K, free, fixed, vertex, len(system.cols), budget)
    out.branches += spectrum.branches
    out.extension += len(spectrum.extension)
    out.families.extend(_family_descriptions(system, spectrum, free))
    for pt in spectrum.points:
        point = dict(fixed)
        point.update(zip(free, pt))
        tup = tuple(point[k] for k in range(r))
        if tup not in out.points:
            out.points.append(tup)
    return stopped


def _family_descriptions(system: _System, spectrum, free: list) -> list:
    """One line per infinite family of cofactors the elimination left."""
    ring, template = system.ring, system.template
    out = []
    for ideal, _nz in spectrum.families:
        gens = ", ".join(str(g.as_expr()) for g in ideal) or "none"
        names = ", ".join(f"lambda{k} = coefficient of "
                          f"{ring.to_expr(ring.monomial(template[k]))}" for k in free)
        out.append(f"lambda on the variety of {gens} ({names})")
    return out


def _cofactor(system: _System, point: tuple):
    R = system.ring.R
    c = R.zero
    for lam, gamma in zip(point, system.template):
        if lam:
            c += R.from_dict({gamma: lam})
    return c


def _kernel(system: _System, point: tuple):
    """(cofactor, [(row, pivot), ...]): a reduced row echelon basis of ker A(point) without
    the constants."""
    K = system.ring.K
    c = _cofactor(system, point)
    rowmap: dict = {}
    entries: dict = {}
    for j, a in enumerate(system.cols):
        col = system.lie_cols[j] - _normal_form(c * system.ring.monomial(a), system.modulo)
        for monom, coeff in col.terms():
            entries[(rowmap.setdefault(monom, len(rowmap)), j)] = coeff
    nrows = max(len(rowmap), 1)
    dense = [[K.zero] * len(system.cols) for _ in range(nrows)]
    for (i, j), v in entries.items():
        dense[i][j] = v
    ns = DomainMatrix(dense, (nrows, len(system.cols)), K).nullspace()
    vecs = [list(r) for r in ns.to_list()] if ns.shape[0] else []
    rows, pivots = _rref_rows(vecs, len(system.cols), K)
    const = system.col_index.get(tuple([0] * len(system.ring.variables)))
    return c, [(r, p) for r, p in zip(rows, pivots) if p != const]


def _rref_rows(vectors: list, ncols: int, K) -> tuple:
    if not vectors:
        return [], []
    rref, pivots = DomainMatrix([list(v) for v in vectors], (len(vectors), ncols), K).rref()
    return [list(r) for r in rref.to_list()][:len(pivots)], list(pivots)


def _vector_to_poly(ring: _Ring, cols, vec):
    return ring.R.from_dict({cols[i]: v for i, v in enumerate(vec) if v})


def _poly_to_vector(p, col_index, ncols, K):
    vec = [K.zero] * ncols
    for monom, coeff in p.terms():
        vec[col_index[monom]] = coeff
    return vec


def _normalise(ring: _Ring, p):
    """The canonical scalar multiple: coprime integer coefficients and a positive leading
    coefficient when all coefficients are rational, else monic."""
    K = ring.K
    lead = p[max(p.keys(), key=lambda a: (sum(a), tuple(-x for x in reversed(a))))]
    coeffs = [K.to_sympy(c) for c in p.values()]
    if all(c.is_Rational for c in coeffs):
        den = math.lcm(*[int(c.q) for c in coeffs])
        num = math.gcd(*[int(c * den) for c in coeffs])
        scale = sympy.Rational(den, num) * (-1 if K.to_sympy(lead) < 0 else 1)
        return p * K.from_sympy(scale)
    return p * K.quo(K.one, lead)


# ------------------------------------------------------------------------------------------
# the public search

def darboux_polynomials(field: Mapping, variables: Sequence, degree: int, *,
                        constants: Mapping | None = None, modulo: Sequence | None = None,
                        max_branches: int = 20000, time_limit: float | None = None,
                        check: bool = True, space_bases: bool = True) -> DarbouxResult:
    """A basis of the Darboux polynomials of ``field`` on ``variables`` up to total degree
    ``degree`` (see the module docstring for the method and why it is complete).

    ``field`` maps symbols to polynomial right-hand sides; ``variables`` must be closed under
    it (their right-hand sides mention only ``variables`` and ``constants``), else
    NotClosedError.  ``constants`` maps constant symbols to exact values (or to objects with
    a ``value``).  ``modulo``: polynomials or equations generating an ideal to search modulo.
    ``max_branches`` and ``time_limit`` (seconds, checked between elimination steps) bound the
    spectrum search; when either is reached the result says it is incomplete.
    ``space_bases=False``: the result lists the polynomials only (its ``spaces`` is empty; the
    bases of the cofactor spaces are neither written out nor re-checked).
    """
    t0 = time.perf_counter()
    if degree < 1:
        raise ValueError("the degree must be at least 1")
    variables, exprs, ring, f, modulo_gb = _search_ring(field, variables, constants, modulo)
    K = ring.K
    system = _build_system(ring, f, degree, modulo_gb)
    notes: list = []
    deadline = None if time_limit is None else t0 + time_limit
    points, complete, branches, extension = _cofactor_points(
        system, f, degree, max_branches, deadline, time_limit, notes)
    spaces = _cofactor_spaces(system, points)
    field_exprs = {x: exprs[x] for x in variables}
    modulo_sym = tuple(ring.to_expr(g) for g in modulo_gb)
    recheck = ((lambda p, c: _check(p, c, field_exprs, variables, modulo_sym, K)) if check
               else None)
    out_polys = _listed_polynomials(system, spaces, degree, recheck, notes)
    out_spaces = _space_bases(system, spaces, recheck) if space_bases else []
    template = tuple(ring.to_expr(ring.monomial(g)) for g in system.template)
    scope = _scope(K, degree, modulo_sym, complete, extension, notes)
    return DarbouxResult(field=field_exprs, variables=variables, degree=degree,
                         ground_field=str(K), polynomials=tuple(out_polys),
                         spaces=tuple(out_spaces), cofactor_template=template,
                         complete=complete and not modulo_sym, scope=scope,
                         notes=tuple(notes), modulo=modulo_sym,
                         seconds=time.perf_counter() - t0, branches=branches,
                         extension_candidates=extension, domain=K)


def _search_ring(field: Mapping, variables: Sequence, constants, modulo) -> tuple:
    """(variables, right-hand sides, ring K[X], field in it, monic Groebner basis of the ideal
    to search modulo) for the search."""
    modulo = [(e.lhs - e.rhs) if isinstance(e, sympy.Equality) else sympy.sympify(e, strict=True)
              for e in (modulo or [])]
    variables, exprs, modulo_exprs, K = _prepare(field, variables, constants, extra=modulo)
    ring = _Ring(variables, K)
    f = [ring.from_expr(exprs[x]) for x in variables]
    modulo_gb = []
    if modulo_exprs:
        modulo_gb = [g.monic() for g in _groebner([ring.from_expr(e) for e in modulo_exprs],
                                                   ring.R)]
        if any(g.is_ground for g in modulo_gb):
            raise ValueError("the ideal to search modulo is the whole ring")
    return variables, exprs, ring, f, modulo_gb


def _cofactor_points(system: _System, f, degree: int, max_branches: int,
                     deadline: float | None, time_limit: float | None, notes: list) -> tuple:
    """(cofactor points, complete?, branches, extension candidates) of the spectrum search,
    the cofactor 0 included; what limits it goes to ``notes``."""
    K = system.ring.K
    zero = tuple([K.zero] * len(system.template))
    if not system.template:
        return [zero], True, 0, 0          # the only possible cofactor is 0
    complete = True
    outcome = _spectrum_points(system, f, degree, K, max_branches=max_branches,
                               deadline=deadline)
    points = list(outcome.points)
    if outcome.stopped:
        complete = False
        why = (f"after {max_branches} branches" if outcome.stopped == "branches"
               else f"at the time limit ({time_limit:g} s)")
        notes.append(f"the spectrum search stopped {why}: cofactors may be missing")
    elif zero not in points:  # pragma: no cover - the constants always qualify
        raise RuntimeError("internal error: the cofactor 0 is missing from the spectrum")
    if zero not in points:
        points.append(zero)
    for fam in outcome.families:
        complete = False
        notes.append(f"an infinite family of cofactors has Darboux polynomials ({fam}): "
                     "only isolated cofactors are listed")
    return points, complete, outcome.branches, outcome.extension


def _cofactor_spaces(system: _System, points: list) -> list:
    """[(point, cofactor, kernel rows)] of the points with Darboux polynomials, in order of
    their lowest degree, then of the cofactor."""
    ring = system.ring
    spaces = []
    for point in points:
        c, rows = _kernel(system, point)
        if rows:
            spaces.append((point, c, rows))
    spaces.sort(key=lambda s: (min(sum(system.cols[p]) for _r, p in s[2]),
                               str(ring.to_expr(s[1]))))
    return spaces


def _listed_polynomials(system: _System, spaces: list, degree: int, recheck,
                        notes: list) -> list:
    """The listed DarbouxPolynomials (each re-checked by ``recheck`` unless None); a
    reducible one is named in ``notes``."""
    ring = system.ring
    K, variables = ring.K, ring.variables
    out_polys = []
    for p, c, d in _basis(system, spaces, degree):
        pe, ce = ring.to_expr(p), ring.to_expr(c)
        if recheck is not None:
            recheck(pe, ce)
        item = DarbouxPolynomial(pe, ce, d, _factor(pe, variables, K))
        if not item.irreducible:
            notes.append(f"{pe} is not irreducible over {K}: its factors are reported")
        out_polys.append(item)
    return out_polys


def _space_bases(system: _System, spaces: list, recheck) -> list:
    """A CofactorSpace per cofactor: its kernel's basis, normalised (each re-checked by
    ``recheck`` unless None)."""
    ring = system.ring
    out_spaces = []
    for _point, c, rows in spaces:
        ce = ring.to_expr(c)
        basis = []
        for r, _piv in rows:
            be = ring.to_expr(_normalise(ring, _vector_to_poly(ring, system.cols, r)))
            if recheck is not None:
                recheck(be, ce)
            basis.append(be)
        out_spaces.append(CofactorSpace(ce, tuple(basis)))
    return out_spaces


def _scope(K, degree: int, modulo_sym: tuple, complete: bool, extension: int,
           notes: list) -> str:
    """What the result is complete for; the notes on the ideal and on cofactors outside K go
    to ``notes``."""
    if modulo_sym:
        scope = (f"complete over {K} up to degree {degree} for cofactors in the template, "
                 f"modulo the ideal ({', '.join(str(g) for g in modulo_sym)})")
        notes.append("searched modulo the ideal generated by "
                     + ", ".join(str(g) for g in modulo_sym)
                     + ": polynomials are normal forms, L_f(p) - c*p lies in the ideal, and a "
                     "cofactor outside the template is not searched")
    elif complete:
        scope = (f"complete over {K} up to degree {degree}: every Darboux polynomial is a "
                 "linear combination of products of the listed ones with the same cofactor")
    else:
        scope = f"incomplete over {K} up to degree {degree} (see the notes)"
    if extension:
        notes.append(f"{extension} cofactor candidate{' is' if extension == 1 else 's are'} "
                     f"not over {K} (roots of "
                     f"polynomials irreducible over {K}): Darboux polynomials with such "
                     f"cofactors, if any, have coefficients outside {K}, and products of "
                     "conjugates are covered above")
    return scope


def _check(p, c, field, variables, modulo, K):
    """Independent re-check with sympy expressions: L_f(p) - c*p is 0 (or in the ideal)."""
    diff = sympy.expand(lie_derivative(p, field) - c * p)
    if modulo and diff != 0:
        G = sympy.groebner(list(modulo), *variables, order="grevlex",
                           **({"field": True} if K.is_QQ else {"domain": K}))
        diff = G.reduce(diff)[1]
    if sympy.expand(diff) != 0:  # pragma: no cover - would be a bug in the search
        raise RuntimeError(f"internal error: {p} is not Darboux with cofactor {c}")


def _factor(expr, variables, K) -> tuple:
    kw = {} if K.is_QQ else {"domain": K}
    _coeff, facs = sympy.factor_list(expr, *variables, **kw)
    return tuple((sympy.expand(fa), int(k)) for fa, k in facs)


def _basis(system: _System, spaces: list, N: int) -> list:
    """Degree by degree and cofactor by cofactor: a complement of the products of listed
    polynomials in V_c.  Returns [(poly, cofactor, degree)]."""
    ring = system.ring
    K, R = ring.K, ring.R
    ncols = len(system.cols)
    const = system.col_index.get(tuple([0] * len(ring.variables)))
    zero = tuple([K.zero] * len(system.template))
    gens: list = []          # (poly, cofactor, point, degree)
    for d in range(1, N + 1):
        found = []
        for point, c, rows in spaces:
            vd = [r for r, p in rows if sum(system.cols[p]) <= d]   # V_c at degree <= d
            if not vd:
                continue
            prods = [_normal_form(p, system.modulo) for p in _products(gens, point, d, R, zero)]
            prod_rows, prod_piv = _rref_rows(
                [_poly_to_vector(p, system.col_index, ncols, K) for p in prods], ncols, K)
            reduced = []
            for v in vd:
                v = list(v)
                for pr, pc in zip(prod_rows, prod_piv):
                    if v[pc]:
                        a = v[pc]
                        v = [x - a * y for x, y in zip(v, pr)]
                if any(v):
                    reduced.append(v)
            for r, p in zip(*_rref_rows(reduced, ncols, K)):
                if p == const:
                    continue
                poly = _normalise(ring, _vector_to_poly(ring, system.cols, r))
                found.append((poly, c, point, _total_degree(poly)))
        gens.extend(found)
    return [(g[0], g[1], g[3]) for g in gens]


def _products(gens, point, d, R, zero) -> list:
    """Products (with repetition) of listed polynomials of total degree <= d whose cofactors
    add up to ``point``; with the empty product 1 when ``point`` is 0."""
    out = [R.one] if point == zero else []

    def rec(start, deg, cof, poly, count):
        if count and cof == point:
            out.append(poly)
        for k in range(start, len(gens)):
            g, _c, gp, gd = gens[k]
            if deg + gd <= d:
                rec(k, deg + gd, tuple(a + b for a, b in zip(cof, gp)), poly * g, count + 1)

    rec(0, 0, zero, R.one, 0)
    return out


# ------------------------------------------------------------------------------------------
# rational first integrals

@dataclass(frozen=True)
class Integral:
    """prod p_i^k_i with sum k_i c_i = 0: a rational first integral."""

    factors: tuple            # ((Darboux polynomial, non-zero integer exponent), ...)
    numerator: sympy.Expr
    denominator: sympy.Expr

    @property
    def expression(self) -> sympy.Expr:
        return self.numerator / self.denominator

    @property
    def is_polynomial(self) -> bool:
        return self.denominator == 1


# the most coefficients polynomial_first_integrals solves for (monomials of degree 1..N)
MAX_INTEGRAL_UNKNOWNS = 220


def polynomial_first_integrals(field: Mapping, variables: Sequence, degree: int) -> list:
    """A basis (in reduced echelon form) of the polynomials W over QQ of degree 1..``degree``
    in ``variables`` with L_f W = 0: the kernel of the linear map W -> L_f W on the
    coefficients, solved exactly.  Only the cofactor-0 part of the Darboux search, so it goes
    to degrees that search cannot afford (a planar Hamiltonian system's quartic energy).  []
    when the field is not polynomial over QQ in ``variables`` or there are more than
    MAX_INTEGRAL_UNKNOWNS monomials."""
    variables = tuple(variables)
    n = len(variables)
    monos = [m for m in _monomials(n, degree) if any(m)]
    if not n or len(monos) > MAX_INTEGRAL_UNKNOWNS:
        return []
    try:
        f = [sympy.Poly(field.get(x, 0), *variables, domain=QQ) for x in variables]
    except (sympy.PolynomialError, sympy.polys.polyerrors.CoercionFailed, TypeError):
        return []
    columns = []
    for m in monos:
        image: dict = {}
        for i in range(n):
            if m[i]:
                lower = tuple(k - (j == i) for j, k in enumerate(m))
                for mono, c in f[i].terms():
                    key = tuple(a + b for a, b in zip(lower, mono))
                    image[key] = image.get(key, QQ.zero) + QQ(m[i]) * c
        columns.append({k: v for k, v in image.items() if v})
    rows = sorted({k for col in columns for k in col})
    if not rows:
        return [sympy.Mul(*[x ** k for x, k in zip(variables, m)]) for m in monos]
    mat = [[col.get(r, QQ.zero) for col in columns] for r in rows]
    kernel = DomainMatrix(mat, (len(rows), len(monos)), QQ).nullspace().to_list()
    return [sympy.Add(*[QQ.to_sympy(c) * sympy.Mul(*[x ** k for x, k in zip(variables, m)])
                        for c, m in zip(vec, monos) if c]) for vec in kernel]


def rational_lie_derivative(expr, field: Mapping) -> sympy.Expr:
    """L_f of a rational function, as one cancelled fraction."""
    num, den = sympy.fraction(sympy.together(expr))
    if den == 1:
        return lie_derivative(num, field)
    d = lie_derivative(num, field) * den - num * lie_derivative(den, field)
    return sympy.cancel(sympy.expand(d) / den ** 2)


def _rational_coordinates(value, K) -> list:
    """The coordinates of an element of K over QQ (the power basis of K's generator)."""
    if K is None or K.is_QQ:
        return [sympy.Rational(value)]
    rep = K.from_sympy(sympy.sympify(value, strict=True)).to_list()
    deg = len(K.mod.to_list()) - 1
    rep = [sympy.Rational(QQ.to_sympy(c)) for c in rep]
    return [sympy.Integer(0)] * (deg - len(rep)) + rep


def rational_first_integrals(result: DarbouxResult, field: Mapping | None = None, *,
                             check: bool = True) -> list:
    """Rational first integrals prod p_i^k_i from the listed Darboux polynomials whose
    cofactors are linearly dependent over the integers: one per basis vector of the relation
    space {k : sum k_i c_i = 0}, taken in reduced echelon form over QQ with the polynomials in
    the listed order (so earlier, lower-degree ones become the denominators: (1 + 2*e*h)/e^2),
    scaled to coprime integers, the last exponent positive.  Each is checked: the cofactors
    cancel and L_f(numerator)*denominator - numerator*L_f(denominator) expands to 0."""
    field = result.field if field is None else field
    polys = list(result.polynomials)
    if not polys:
        return []
    K = result.domain
    cof_polys = [sympy.Poly(p.cofactor, *result.variables) for p in polys]
    monoms = sorted({m for cp in cof_polys for m in cp.monoms()})
    rows = []
    for mono in monoms:
        comps = [_rational_coordinates(cp.coeff_monomial(mono), K) for cp in cof_polys]
        width = max(len(x) for x in comps)
        for k in range(width):
            rows.append([x[k] if k < len(x) else 0 for x in comps])
    if rows:
        M = sympy.Matrix(rows)
        rref, pivots = M.rref()
        free = [j for j in range(len(polys)) if j not in pivots]
        null = []
        for j in free:
            vec = [sympy.Integer(0)] * len(polys)
            vec[j] = sympy.Integer(1)
            for i, pc in enumerate(pivots):
                vec[pc] = -rref[i, j]
            null.append(vec)
    else:
        null = [[sympy.Integer(int(i == j)) for i in range(len(polys))] for j in range(len(polys))]
    out = []
    for vec in null:
        den = math.lcm(*[int(sympy.Rational(x).q) for x in vec])
        ints = [int(sympy.Rational(x) * den) for x in vec]
        g = math.gcd(*ints)
        ints = [x // g for x in ints]
        last = max(i for i, x in enumerate(ints) if x)
        if ints[last] < 0:
            ints = [-x for x in ints]
        factors = tuple((polys[i].polynomial, k) for i, k in enumerate(ints) if k)
        num = sympy.Mul(*[p ** k for p, k in factors if k > 0])
        den_ = sympy.Mul(*[p ** (-k) for p, k in factors if k < 0])
        integral = Integral(factors, num, den_)
        if check:
            total = sympy.expand(sum(k * polys[i].cofactor for i, k in enumerate(ints)))
            deriv = sympy.expand(lie_derivative(sympy.expand(num), field) * den_
                                 - num * lie_derivative(sympy.expand(den_), field))
            if total != 0 or deriv != 0:  # pragma: no cover - would be a bug
                raise RuntimeError(f"internal error: {integral.expression} is not a first "
                                   "integral")
        out.append(integral)
    return out


# ------------------------------------------------------------------------------------------
# coherence: polynomial forms and simplification

def coherence_equalities(formula) -> tuple:
    """(equalities, positive symbols) of a conjunction: each equation a = b as the
    polynomial a - b, and each symbol x with an atom x > 0 (or 0 < x).  Other atoms are
    ignored."""
    eqs, positive = [], []
    atoms = formula.args if isinstance(formula, sympy.And) else (formula,)
    for a in atoms:
        if isinstance(a, sympy.Equality):
            eqs.append(sympy.expand(a.lhs - a.rhs))
        elif isinstance(a, (sympy.StrictGreaterThan, sympy.StrictLessThan)):
            if isinstance(a, sympy.StrictGreaterThan):
                big, small = a.lhs, a.rhs
            else:
                big, small = a.rhs, a.lhs
            if small == 0 and isinstance(big, sympy.Symbol):
                positive.append(big)
    return tuple(eqs), tuple(positive)


def _as_polys(equalities) -> list:
    return [sympy.expand(e.lhs - e.rhs) if isinstance(e, sympy.Equality) else sympy.expand(e)
            for e in equalities]


def _groebner_for(exprs, equalities, order="grevlex"):
    gens = sorted(set().union(*[sympy.sympify(e, strict=True).free_symbols for e in exprs],
                              *[e.free_symbols for e in equalities]), key=lambda s: s.name)
    # field=True: over QQ, not ZZ (a basis over ZZ cannot reduce x/2: CoercionFailed)
    return sympy.groebner(list(equalities), *gens, order=order, field=True), gens


def in_ideal(expr, equalities) -> bool:
    """Is ``expr`` in the ideal generated by the equalities (exact: Groebner reduction)?"""
    expr = sympy.expand(expr)
    if expr == 0:
        return True
    eqs = _as_polys(equalities)
    if not eqs:
        return False
    G, _ = _groebner_for([expr], eqs)
    return G.reduce(expr)[1] == 0


def _inverse_pairs(equalities, symbols) -> list:
    """Pairs (x, y) of symbols with x*y - 1 in the ideal (x*y = 1 on coherent states)."""
    if not equalities:
        return []
    G, gens = _groebner_for(list(symbols), equalities)
    return [(x, y) for x, y in itertools.combinations(gens, 2)
            if G.reduce(x * y - 1)[1] == 0]


def _cancel_inverses(expr, pairs) -> sympy.Expr:
    """x^a*y^b -> x^(a-k)*y^(b-k), k = min(a, b), for each inverse pair."""
    expr = sympy.expand(expr)
    out = []
    for term in sympy.Add.make_args(expr):
        powers = term.as_powers_dict()
        for x, y in pairs:
            k = min(int(powers.get(x, 0)), int(powers.get(y, 0)))
            if k > 0:
                term = term / (x * y) ** k
                powers = term.as_powers_dict()
        out.append(term)
    return sympy.expand(sympy.Add(*out))


@dataclass(frozen=True)
class PolynomialForm:
    """A polynomial W with W = multiplier * V on every coherent state where V is defined.
    ``relation`` is "equal" (multiplier 1) or "positive multiple" (a product of positive
    variables: V and W have the same sign)."""

    expression: sympy.Expr
    relation: str
    multiplier: sympy.Expr
    rule: str
    constant: bool            # W is constant on coherent states: the integral says nothing
    value: sympy.Expr | None = None   # that constant


def polynomial_form(integral, coherence_equalities: Sequence, *,
                    positive: Iterable = ()) -> PolynomialForm | None:
    """Rewrite a rational integral V = P/Q as a polynomial on the coherent states.

    The rule: (1) for every inverse pair of the coherence ideal (x*y - 1 in it, e.g. d*e = 1)
    and every factor x^k of Q, replace 1/x^k by y^k: exact wherever x*y = 1; (2) cancel
    x^a*y^b to x^(a-k)*y^(b-k) in the numerator (k = min(a, b)); (3) if what is left of Q is a
    constant, W = V exactly; if it is a monomial in variables that are positive on coherent
    states (``positive``, e.g. d from d > 0) or in even powers, W = that monomial times V
    ("positive multiple": same sign, same zero set); otherwise None.  Checked exactly: W*Q -
    multiplier*P lies in the ideal of the equalities.
    """
    if isinstance(integral, Integral):
        P, Q = sympy.expand(integral.numerator), sympy.expand(integral.denominator)
    else:
        P, Q = sympy.fraction(sympy.together(sympy.sympify(integral, strict=True)))
        P, Q = sympy.expand(P), sympy.expand(Q)
    eqs = _as_polys(coherence_equalities)
    positive = set(positive)
    pairs = _inverse_pairs(eqs, P.free_symbols | Q.free_symbols)
    partner: dict = {}
    for x, y in pairs:
        partner.setdefault(x, y)
        partner.setdefault(y, x)
    coeff, facs = sympy.factor_list(Q)
    num, rest, used = P, sympy.Integer(coeff), []
    for fac, k in facs:
        if isinstance(fac, sympy.Symbol) and fac in partner:
            num = num * partner[fac] ** k
            used.append(f"1/{fac}^{k} by {partner[fac]}^{k}" if k > 1
                        else f"1/{fac} by {partner[fac]}")
        else:
            rest = rest * fac ** k
    num = _cancel_inverses(num, pairs)
    rule = []
    if used:
        rule.append("replaced " + ", ".join(used) + " (coherence: "
                    + ", ".join(f"{x}*{y} = 1" for x, y in pairs) + ")")
        rule.append("cancelled " + ", ".join(f"{x}*{y}" for x, y in pairs) + " in the numerator")
    const, monomial = rest.as_coeff_Mul()
    if not rest.free_symbols:
        W, multiplier, relation = sympy.expand(num / rest), sympy.Integer(1), "equal"
    else:
        for fac, k in sympy.factor_list(monomial)[1]:
            if not (isinstance(fac, sympy.Symbol) and (fac in positive or k % 2 == 0)):
                return None
        W = sympy.expand(num / const)
        multiplier = monomial
        relation = "positive multiple"
        rule.append(f"multiplied by {monomial} > 0 (same sign, same zero set)")
    if not in_ideal(W * Q - multiplier * P, eqs):  # pragma: no cover - the rule is exact
        raise RuntimeError(f"internal error: {W} is not a polynomial form of {P}/{Q}")
    constant = _constant_modulo(W, eqs)
    return PolynomialForm(W, relation, multiplier, "; ".join(rule) or "already a polynomial",
                          constant is not None, constant)


def _constant_modulo(expr, eqs):
    expr = sympy.expand(expr)
    if not expr.free_symbols:
        return expr
    if not eqs:
        return None
    G, _ = _groebner_for([expr], eqs)
    r = sympy.sympify(G.reduce(expr)[1], strict=True)
    return r if not r.free_symbols else None


def simplify_under_coherence(expr, coherence_equalities: Sequence) -> sympy.Expr:
    """An expression equal to ``expr`` on the coherent states (where defined), as short as
    the candidates allow: the cancelled numerator, and its remainders modulo Groebner bases of
    the equalities (grevlex and lex, both variable orders); the shortest is factored.  Exact:
    the change lies in the ideal."""
    eqs = _as_polys(coherence_equalities)
    num, den = sympy.fraction(sympy.cancel(sympy.together(expr)))
    num = sympy.expand(num)
    candidates = [num]
    if eqs and num != 0:
        _, gens = _groebner_for([num], eqs)
        for order in ("grevlex", "lex"):
            for perm in (gens, list(reversed(gens))):
                G = sympy.groebner(eqs, *perm, order=order, field=True)
                candidates.append(sympy.expand(G.reduce(num)[1]))
    best = min(candidates, key=lambda c: (len(sympy.Add.make_args(c)), sympy.count_ops(c)))
    if not in_ideal(best - num, eqs):  # pragma: no cover
        raise RuntimeError("internal error: the simplification changed the value")
    return sympy.factor(best) / sympy.factor(den)
