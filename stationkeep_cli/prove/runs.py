"""Counterexample runs of ODE claims ``start -> [x' = f & Q] post``, certified exactly.

A claim of this shape is false when some state of ``start & Q`` has a solution that stays in the
domain ``Q`` on a whole interval ``[0, t]`` and violates ``post`` at time ``t``.  This module
looks for such runs:

* :func:`closed_form` -- the exact solution ``x(t)`` as expressions in a time symbol and the
  initial values (the generators themselves stand for the initial values):

  - *polynomial*: Picard iteration ``x_{k+1}(t) = x0 + int_0^t f(x_k(s)) ds`` on polynomials;
    when an iterate is a fixed point of the Picard operator it is *the* solution (polynomial
    right-hand sides are locally Lipschitz: the solution is unique).  This terminates for
    nilpotent / triangular systems (``x' = 1, y' = x``; ``x' = v, v' = -g``).
  - *linear*: ``x' = A x + b`` with rational ``A``, ``b`` (constants are state variables with
    zero derivative): ``x(t) = exp(A t) x0`` from sympy's exact matrix exponential, made real,
    and accepted only when it is re-verified symbolically (``x'(t) = A x(t)``, ``x(0) = x0``).

* :func:`violating_run` -- sample exact rational initial states of ``start & Q`` (hint points,
  e.g. from a decision procedure; small rationals; equalities solved for a variable), and

  - for a polynomial closed form: every atom of ``Q`` and ``post`` becomes a univariate
    polynomial in ``t`` with rational coefficients; its positive real roots are isolated exactly
    (``Poly.intervals``), signs at irrational roots are decided by refining isolating
    intervals, so the truth of ``Q`` and ``post`` is known exactly on every cell of ``[0, oo)``.
    The first rational time where ``post`` fails while ``Q`` held on all of ``[0, t]`` is a
    *certified* counterexample (the simplest rational of its cell: ``x' = 1`` from ``x = 0``
    against ``x <= 1`` gives ``t = 2``).
  - for a linear (exp / sin / cos) closed form: rigorous interval arithmetic (``mpmath.iv``)
    decides ``post`` false at a rational ``t`` and ``Q`` true on a cover of ``[0, t]`` by
    subintervals; certified only when every enclosure decides.
  - otherwise (no usable closed form): a seeded numerical simulation (scipy ``solve_ivp``).  A
    violation found so is returned with ``certified=False`` and its trajectory: it is evidence
    ("violated in simulation"), never a verdict -- not false, not proved.

Everything is bounded: degrees are capped, ``deadline`` (a ``time.monotonic()`` value) is
checked between steps, and the caller runs this in a worker that is killed at its time limit.

One piece (about 800 lines): closed forms, exact root isolation in t and the interval search decide one question together.
"""
from __future__ import annotations

import math
import random
import time
from dataclasses import dataclass, field as dc_field
from fractions import Fraction
from typing import Mapping, Sequence

import sympy
from sympy.logic.boolalg import Boolean, BooleanFalse, BooleanTrue

from ..maths.truth import truth, truth3

__all__ = ["RunCounterexample", "closed_form", "violating_run", "sample_states", "TIME",
           "simplest_between"]

TIME = sympy.Dummy("t", real=True)

MAX_PICARD_DEGREE = 40          # degree in t of an iterate; beyond it: no polynomial form
MAX_ATOM_DEGREE = 80            # degree in t of an atom after substitution
MAX_LINEAR_DIM = 4              # state dimension for sympy's matrix exponential
MAX_POINTS = 16                 # initial states tried
SIMULATED_POINTS = 4            # of which simulated (when there is no closed form)


@dataclass
class RunCounterexample:
    """A run from ``state`` (name -> exact value) that violates the postcondition at ``time``.

    ``certified``: the violation, and the domain on the whole of ``[0, time]``, were decided
    exactly (then the claim is false).  Otherwise it was seen in a numerical simulation
    (``trajectory``: a list of ``(t, {name: float})``) and proves nothing."""

    state: dict
    time: object                       # sympy Rational when certified, else float
    certified: bool
    trajectory: list | None = None
    reason: str = ""
    method: str = ""                   # polynomial / linear / simulation

    def state_text(self) -> dict:
        return {k: str(v) for k, v in self.state.items()}


# ------------------------------------------------------------------------------ closed forms

def _full_field(field: Mapping, gens: Sequence) -> dict:
    return {x: sympy.sympify(field.get(x, 0), strict=True) for x in gens}


def closed_form(field: Mapping, gens: Sequence, *, t=TIME, deadline: float | None = None,
                polynomial: bool = False) -> dict | None:
    """The exact solution ``{x: x(t)}`` (in ``t`` and the generators as initial values) of
    ``x' = field`` (symbols of ``gens`` without an entry are constant), or None.  With
    ``polynomial``, only a solution polynomial in ``t`` is looked for (a linear field's only
    when its matrix is nilpotent: no matrix exponential otherwise)."""
    gens = tuple(gens)
    f = _full_field(field, gens)
    key = (tuple(f.items()), t, polynomial)
    if key in _SOLVED:
        return dict(_SOLVED[key])
    try:
        polys = {x: sympy.Poly(e, *gens) for x, e in f.items()}
    except sympy.PolynomialError:
        return None
    if any(not p.domain.is_QQ and not p.domain.is_ZZ for p in polys.values()):
        return None
    sol = _picard(f, gens, t, deadline)
    if sol is None:
        if deadline is not None and time.monotonic() > deadline:
            return None
        sol = _linear(polys, gens, t, polynomial)
    if sol is not None:                 # (a None may be a deadline's: not kept)
        if len(_SOLVED) >= 256:
            _SOLVED.clear()
        _SOLVED[key] = dict(sol)
    return sol


_SOLVED: dict = {}   # (field over gens, t, polynomial) -> solution: entries share their ODEs


def _triangular(f: dict, gens: tuple) -> bool:
    """Is the dependency graph of the field acyclic (x' depends only on variables that do not
    depend on x, no self-dependence)?  Then Picard iteration terminates."""
    deps = {x: {y for y in f[x].free_symbols if y in f and f[y] != 0} for x in gens}
    done: set = set()
    active: set = set()

    def acyclic(x) -> bool:
        if x in done:
            return True
        if x in active:
            return False
        active.add(x)
        ok = all(acyclic(y) for y in deps[x])
        active.discard(x)
        done.add(x)
        return ok
    return all(acyclic(x) for x in gens)


def _picard(f: dict, gens: tuple, t, deadline) -> dict | None:
    if not _triangular(f, gens):
        return None          # (a nilpotent linear field is solved exactly by _linear)
    cur = {x: x for x in gens}
    s = sympy.Dummy("s")
    for _ in range(2 * len(gens) + 3):
        if deadline is not None and time.monotonic() > deadline:
            return None
        nxt = {}
        for x in gens:
            if f[x] == 0:
                nxt[x] = x
                continue
            integrand = sympy.expand(f[x].xreplace(cur).xreplace({t: s}))
            try:
                if sympy.Poly(integrand, s).degree() > MAX_PICARD_DEGREE:
                    return None
            except sympy.PolynomialError:
                return None
            prim = sympy.Poly(integrand, s).integrate().as_expr().xreplace({s: t})
            nxt[x] = sympy.expand(x + prim)
        if all(sympy.expand(nxt[x] - cur[x]) == 0 for x in gens):
            return cur
        cur = nxt
    return None


def _linear(polys: dict, gens: tuple, t, polynomial: bool = False) -> dict | None:
    moving = [x for x in gens if not polys[x].is_zero]
    if not moving:
        return {x: x for x in gens}
    # x' = A x + b: every right-hand side of total degree <= 1 in the generators
    if any(p.total_degree() > 1 for p in polys.values()):
        return None
    one = sympy.Dummy("one")
    vars_ = [x for x in gens if any(polys[y].coeff_monomial(x) != 0 for y in moving)
             or x in moving]
    has_const = any(polys[y].coeff_monomial(1) != 0 for y in moving)
    basis = vars_ + ([one] if has_const else [])
    if len([x for x in basis if x in moving]) > MAX_LINEAR_DIM or len(basis) > MAX_LINEAR_DIM + 2:
        return None
    n = len(basis)
    A = sympy.zeros(n, n)
    for i, x in enumerate(basis):
        if x is one or x not in moving:
            continue
        for j, y in enumerate(basis):
            A[i, j] = polys[x].coeff_monomial(1 if y is one else y)
    if polynomial and not (A ** n).is_zero_matrix:
        return None        # exp(A t) is polynomial in t exactly when A is nilpotent
    tp = sympy.Dummy("tp", positive=True)
    try:
        M = (A * tp).exp()
        M = M.applyfunc(_real_form)
    except Exception:  # noqa: BLE001 - sympy gives up in many ways: then there is no form
        return None
    if any(e.has(sympy.I) or e.has(sympy.CRootOf) or e.has(sympy.RootSum) for e in M):
        return None
    # re-verify: M' = A M and M(0) = I, exactly (simplify to 0)
    try:
        if any(not _is_zero(e) for e in (M.diff(tp) - A * M)):
            return None
        if any(not _is_zero(e) for e in (M.subs(tp, 0) - sympy.eye(n))):
            return None
    except Exception:  # noqa: BLE001
        return None
    vec = sympy.Matrix([1 if y is one else y for y in basis])
    X = M * vec
    sol = {x: x for x in gens}
    for i, x in enumerate(basis):
        if x is not one:
            sol[x] = X[i].xreplace({tp: t})
    return sol


def _real_form(e):
    """An entry of the matrix exponential without the imaginary unit where sympy can: as
    ``expand_complex`` leaves it when that has only rational numbers and no ``I``
    (``exp(-t)``, ``exp(t)/2 + exp(-t)/2``: sympy's ``simplify`` cost 0.15 s on ``exp(-t)``,
    its first call importing sympy.physics), else simplified."""
    e = sympy.expand_complex(e)
    if not e.has(sympy.I) and all(a.is_Rational for a in e.atoms(sympy.Number)) and \
            not any(p.exp.is_Number and not p.exp.is_Integer for p in e.atoms(sympy.Pow)):
        return e
    return sympy.simplify(e)


def _is_zero(e) -> bool:
    """``e`` is 0: when its expansion is 0 (then it is), else as sympy's ``simplify`` says."""
    return sympy.expand(e) == 0 or sympy.simplify(e) == 0


def _is_polynomial_form(sol: dict, t) -> bool:
    return all(e.is_polynomial(t) for e in sol.values())


# ---------------------------------------------------------------------------- formula helpers

_REL = (sympy.Eq, sympy.Ne, sympy.Lt, sympy.Le, sympy.Gt, sympy.Ge)


def _atoms(f) -> list:
    out = []

    def go(g):
        if isinstance(g, sympy.core.relational.Relational):
            out.append(g)
        elif isinstance(g, (BooleanTrue, BooleanFalse)):
            return
        else:
            for a in g.args:
                go(a)
    go(f)
    return out


def _holds_sign(rel, sign: int) -> bool:
    """``lhs - rhs`` has ``sign``: is the relation true?"""
    if isinstance(rel, sympy.Eq):
        return sign == 0
    if isinstance(rel, sympy.Ne):
        return sign != 0
    if isinstance(rel, sympy.Lt):
        return sign < 0
    if isinstance(rel, sympy.Le):
        return sign <= 0
    if isinstance(rel, sympy.Gt):
        return sign > 0
    if isinstance(rel, sympy.Ge):
        return sign >= 0
    raise ValueError(f"unsupported relation {rel}")


def _holds_exact(f, values: Mapping) -> bool | None:
    """Exact truth of ``f`` at a rational point (None: not decidable here)."""
    def atom(rel):
        d = sympy.expand((rel.lhs - rel.rhs).xreplace(values))
        if not d.is_Rational:
            raise _Undecided
        return _holds_sign(rel, _sgn(d))
    try:
        return truth(f, atom)
    except (_Undecided, ValueError, TypeError):
        return None


class _Undecided(Exception):
    pass


def _sgn(v) -> int:
    """The sign of an exact rational."""
    v = sympy.Rational(v)
    return (v.p > 0) - (v.p < 0)


# ------------------------------------------------------------------------------ rationals

def simplest_between(lo, hi):
    """The rational with the smallest denominator (then the smallest) in the open interval
    ``(lo, hi)``; ``hi`` may be None for +infinity; ``lo < hi``, ``lo >= 0``."""
    lo = Fraction(lo)
    hi = None if hi is None else Fraction(hi)
    fl = math.floor(lo)
    if hi is None or fl + 1 < hi:
        return Fraction(fl + 1)
    # lo, hi in [fl, fl + 1]
    a, b = lo - fl, hi - fl
    if a == 0:
        # (0, b) with b <= 1: 1/n for the smallest n with 1/n < b
        n = math.floor(1 / b) + 1
        return fl + Fraction(1, n)
    inner = simplest_between(1 / b, 1 / a)
    return fl + 1 / inner


def _rational(v) -> sympy.Rational:
    return sympy.Rational(v.numerator, v.denominator) if isinstance(v, Fraction) else sympy.Rational(v)


# --------------------------------------------------------------------- sampling initial states

_SMALL = [0, 1, -1, Fraction(1, 2), -Fraction(1, 2), 2, -2, 3, -3, Fraction(1, 4), 5, -5, 10,
          -10, Fraction(1, 10)]


def _top_conjuncts(f) -> list:
    if isinstance(f, sympy.And):
        out = []
        for a in f.args:
            out += _top_conjuncts(a)
        return out
    return [f]


def _solve_equalities(eqs: list, point: dict, gens: tuple, rng) -> dict | None:
    point = dict(point)
    fixed: set = set()
    for eq in eqs:
        p = sympy.expand(eq.lhs - eq.rhs)
        free = [x for x in gens if p.has(x) and x not in fixed]
        rng.shuffle(free)
        free.sort(key=lambda x: sympy.degree(p, x))
        for v in free:
            others = {x: point[x] for x in gens if x is not v}
            q = sympy.expand(p.xreplace(others))
            if not q.has(v):
                continue
            try:
                poly = sympy.Poly(q, v)
            except sympy.PolynomialError:
                continue
            if poly.degree() > 8:
                continue
            roots = [r for r in sympy.Poly(q, v).ground_roots() if r.is_Rational] \
                if poly.degree() > 1 else [-poly.nth(0) / poly.nth(1)]
            if roots:
                point[v] = sympy.Rational(rng.choice(sorted(roots)))
                fixed.add(v)
                break
    return point


def sample_states(start, gens: Sequence, *, seed: int = 0, hints: Sequence[Mapping] = (),
                  limit: int = MAX_POINTS, tries: int = 400, deadline: float | None = None
                  ) -> list[dict]:
    """Up to ``limit`` distinct exact rational states (symbol -> Rational) satisfying ``start``
    (checked exactly): the hints first, then small rationals, then seeded random ones, with the
    top-level equalities solved for one of their variables."""
    gens = tuple(gens)
    rng = random.Random(seed)
    eqs = [c for c in _top_conjuncts(start) if isinstance(c, sympy.Eq)]
    out: list[dict] = []
    seen: set = set()

    def consider(point):
        key = tuple(point[x] for x in gens)
        if key in seen:
            return
        seen.add(key)
        if _holds_exact(start, point):
            out.append(point)

    for h in hints:
        by_name = {str(k): v for k, v in h.items()}
        try:
            p = {x: sympy.Rational(h[x] if x in h else by_name.get(x.name, 0)) for x in gens}
        except (TypeError, ValueError):
            continue
        if all(v.is_Rational for v in p.values()):
            consider(p)
    bases = [{x: _rational(Fraction(c)) for x in gens} for c in _SMALL[:7]]
    for i in range(tries):
        if len(out) >= limit or (deadline is not None and time.monotonic() > deadline):
            break
        if i < len(bases):
            point = dict(bases[i])
        else:
            point = {x: _rational(Fraction(rng.choice(_SMALL))) if rng.random() < 0.6 else
                     sympy.Rational(rng.randint(-20, 20), rng.choice([1, 1, 2, 3, 4, 10]))
                     for x in gens}
        if eqs:
            point = _solve_equalities(eqs, point, gens, rng)
        consider(point)
    return out


# --------------------------------------------------------------------- exact search (polynomial)

class _Univariate:
    """The atoms of the domain and the postcondition along a polynomial run, as univariate
    polynomials in ``t`` with rational coefficients; exact signs on every cell of (0, oo)."""

    def __init__(self, atoms: list, subs: dict, t):
        self.t = t
        self.polys = {}
        for a in atoms:
            e = sympy.expand((a.lhs - a.rhs).xreplace(subs))
            p = sympy.Poly(e, t)
            if not (p.domain.is_QQ or p.domain.is_ZZ):
                raise _Undecided
            if p.degree() > MAX_ATOM_DEGREE:
                raise _Undecided
            self.polys[a] = p
        nonconst = [p for p in self.polys.values() if p.degree() > 0]
        R = sympy.Poly(1, t, domain="QQ")
        for p in nonconst:
            R = R.lcm(p.sqf_part())
        self.R = R.sqf_part() if R.degree() > 0 else R
        self.roots = self._positive_roots()

    def _positive_roots(self) -> list:
        if self.R.degree() <= 0:
            return []
        out = []
        for (a, b), _ in self.R.intervals():
            a, b = sympy.Rational(a), sympy.Rational(b)
            if a == b:
                if a > 0:
                    out.append([a, b])
                continue
            for _ in range(200):
                if not (a < 0 < b or (a < b and (self.R.eval(a) == 0 or self.R.eval(b) == 0))):
                    break
                a, b = (sympy.Rational(v) for v in self.R.refine_root(a, b, eps=(b - a) / 4))
            else:
                raise _Undecided
            if a >= 0 and b > 0:
                out.append([a, b])
        out.sort()
        # separate the intervals (strictly) so every open cell has rational points
        for _ in range(60):
            clash = False
            for i in range(len(out) - 1):
                if out[i][1] >= out[i + 1][0]:
                    clash = True
                    for j in (i, i + 1):
                        a, b = out[j]
                        if a != b:
                            out[j] = [sympy.Rational(v) for v in
                                      self.R.refine_root(a, b, eps=(b - a) / 4)]
            if out and out[0][0] == 0 and out[0][1] > 0:
                clash = True
                a, b = out[0]
                out[0] = [sympy.Rational(v) for v in self.R.refine_root(a, b, eps=(b - a) / 4)]
            if not clash:
                break
        else:
            raise _Undecided
        return out

    def sign_at(self, atom, tau) -> int:
        return _sgn(self.polys[atom].eval(tau))

    def sign_at_root(self, atom, iv: list) -> int:
        p = self.polys[atom]
        a, b = iv
        if a == b:
            return self.sign_at(atom, a)
        if p.degree() <= 0:
            return self.sign_at(atom, a)
        g = p.gcd(self.R)
        if g.degree() > 0 and g.count_roots(a, b) > 0:
            return 0
        for _ in range(200):
            if p.count_roots(a, b) == 0:
                return _sgn(p.eval(a))
            a, b = (sympy.Rational(x) for x in self.R.refine_root(a, b, eps=(b - a) / 4))
            iv[0], iv[1] = a, b
        raise _Undecided


def _exact_search(sol: dict, t, point: dict, domain, post, deadline) -> sympy.Rational | None:
    """The first rational time at which post fails with the domain true on [0, t]."""
    subs = {x: sympy.expand(e.xreplace(point)) for x, e in sol.items()}
    U = _Univariate(list(dict.fromkeys(_atoms(domain) + _atoms(post))), subs, t)

    def at(tau):
        return lambda a: _holds_sign(a, U.sign_at(a, tau))

    def at_root(iv):
        return lambda a: _holds_sign(a, U.sign_at_root(a, iv))

    lo = sympy.Integer(0)
    for iv in U.roots + [None]:
        if deadline is not None and time.monotonic() > deadline:
            return None
        hi = None if iv is None else iv[0]
        tau = _rational(simplest_between(Fraction(int(lo.p), int(lo.q)),
                                         None if hi is None else Fraction(int(hi.p), int(hi.q))))
        if not truth(domain, at(tau)):
            return None
        if not truth(post, at(tau)):
            return tau
        if iv is None:
            return None
        if not truth(domain, at_root(iv)):
            return None
        if iv[0] == iv[1] and not truth(post, at_root(iv)):
            return iv[0]
        lo = iv[1]
    return None


# ------------------------------------------------------------- interval search (exp / sin / cos)

def _iv_value(e, tiv):
    from mpmath import iv
    if e.is_Integer:
        return iv.mpf(int(e))
    if e.is_Rational:
        return iv.mpf(int(e.p)) / iv.mpf(int(e.q))
    if e is sympy.pi:
        return iv.pi
    if e is sympy.E:
        return iv.e
    if e.is_Symbol:
        return tiv
    if isinstance(e, sympy.Add):
        acc = iv.mpf(0)
        for a in e.args:
            acc = acc + _iv_value(a, tiv)
        return acc
    if isinstance(e, sympy.Mul):
        acc = iv.mpf(1)
        for a in e.args:
            acc = acc * _iv_value(a, tiv)
        return acc
    if isinstance(e, sympy.Pow):
        base, ex = e.args
        if ex.is_Integer:
            b = _iv_value(base, tiv)
            n = int(ex)
            if n >= 0:
                return b ** n
            if b.a <= 0 <= b.b:
                raise _Undecided
            return iv.mpf(1) / (b ** (-n))
        if ex == sympy.Rational(1, 2):
            b = _iv_value(base, tiv)
            if b.a < 0:
                raise _Undecided
            return iv.sqrt(b)
        if ex == -sympy.Rational(1, 2):
            b = _iv_value(base, tiv)
            if b.a <= 0:
                raise _Undecided
            return iv.mpf(1) / iv.sqrt(b)
        raise _Undecided
    if isinstance(e, sympy.exp):
        return iv.exp(_iv_value(e.args[0], tiv))
    if isinstance(e, sympy.sin):
        return iv.sin(_iv_value(e.args[0], tiv))
    if isinstance(e, sympy.cos):
        return iv.cos(_iv_value(e.args[0], tiv))
    raise _Undecided


def _iv_atom(rel, exprs: dict, tiv):
    try:
        d = _iv_value(exprs[rel], tiv)
    except (_Undecided, ZeroDivisionError, ValueError):
        return None
    lo, hi = d.a, d.b
    if isinstance(rel, sympy.Gt):
        return True if lo > 0 else (False if hi <= 0 else None)
    if isinstance(rel, sympy.Ge):
        return True if lo >= 0 else (False if hi < 0 else None)
    if isinstance(rel, sympy.Lt):
        return True if hi < 0 else (False if lo >= 0 else None)
    if isinstance(rel, sympy.Le):
        return True if hi <= 0 else (False if lo > 0 else None)
    if isinstance(rel, sympy.Eq):
        return False if (lo > 0 or hi < 0) else None
    if isinstance(rel, sympy.Ne):
        return True if (lo > 0 or hi < 0) else None
    return None


# the times tried, in order: sixteenths up to 1 (a violation that lasts only until the run
# leaves its domain, x' = 30 - x from 20 above 21 within x <= 22 on (0.112, 0.223), is missed by
# a coarser grid), then larger steps
_TIMES = [Fraction(k, 16) for k in range(1, 17)] + [
    Fraction(3, 2), Fraction(2), Fraction(3), Fraction(5), Fraction(10), Fraction(20)]


def _near(tk: float) -> list:
    """Rational times at and just after ``tk`` (where a simulation saw the postcondition
    violated): the places to certify that violation on the exact solution."""
    out = []
    for k in (0, 1, 2, 5, 10, 20, 50):
        tau = Fraction(tk * (1 + k / 100)).limit_denominator(10 ** 6)
        if tau > 0 and tau not in out:
            out.append(tau)
    return out


def _interval_search(sol: dict, t, point: dict, domain, post, deadline,
                     times: list | None = None) -> sympy.Rational | None:
    """The first of ``times`` (default ``_TIMES``, increasing) at which the exact solution
    from ``point`` violates ``post``, the domain holding on the whole of [0, that time] --
    both shown by rigorous interval arithmetic (``mpmath.iv``) -- or None."""
    from mpmath import iv
    iv.prec = 80
    atoms = list(dict.fromkeys(_atoms(domain) + _atoms(post)))
    subs = {x: e.xreplace(point) for x, e in sol.items()}
    exprs = {}
    for a in atoms:
        exprs[a] = sympy.expand((a.lhs - a.rhs).xreplace(subs))
        if exprs[a].free_symbols - {t}:
            return None
    dom_atoms = set(_atoms(domain))

    def tiv(lo, hi):
        return iv.mpf([iv.mpf(lo.numerator) / lo.denominator, iv.mpf(hi.numerator) / hi.denominator]) \
            if lo != hi else iv.mpf(lo.numerator) / lo.denominator

    def domain_on(lo, hi, depth=0) -> bool | None:
        v = truth3(domain, lambda a: _iv_atom(a, exprs, tiv(lo, hi)))
        if v is not None or depth > 12:
            return v
        if deadline is not None and time.monotonic() > deadline:
            return None
        mid = (lo + hi) / 2
        a = domain_on(lo, mid, depth + 1)
        if a is not True:
            return a if a is False else None
        return domain_on(mid, hi, depth + 1)

    prev = Fraction(0)
    for tau in (times or _TIMES):
        if deadline is not None and time.monotonic() > deadline:
            return None
        if dom_atoms:
            ok = domain_on(prev, tau)
            if ok is not True:
                return None
        prev = tau
        pv = truth3(post, lambda a: _iv_atom(a, exprs, tiv(tau, tau)))
        if pv is False:
            return _rational(tau)
    return None


# ---------------------------------------------------------------------------- simulation

class _NumPoly:
    def __init__(self, expr, gens):
        p = sympy.Poly(expr, *gens)
        self.terms = [(tuple(m), float(c)) for m, c in p.terms()]

    def __call__(self, x):
        total = 0.0
        for m, c in self.terms:
            v = c
            for xi, e in zip(x, m):
                if e:
                    v *= xi ** e
            total += v
        return total


def _num_holds(f, values: dict, num: dict, tol: float) -> bool | None:
    """Numerical truth with a margin ``tol`` (an atom within tol of its boundary: None)."""
    def atom(rel):
        d = num[rel](values)
        if isinstance(rel, (sympy.Gt, sympy.Ge)):
            return True if d > tol else (False if d < -tol else None)
        if isinstance(rel, (sympy.Lt, sympy.Le)):
            return True if d < -tol else (False if d > tol else None)
        if isinstance(rel, sympy.Eq):
            return False if abs(d) > tol else None
        if isinstance(rel, sympy.Ne):
            return True if abs(d) > tol else None
        return None
    return truth3(f, atom)


def _simulate(field: dict, gens: tuple, point: dict, domain, post, deadline, horizon=10.0):
    import numpy as np
    from scipy.integrate import solve_ivp
    rhs = [_NumPoly(field[x], gens) for x in gens]
    num = {a: _NumPoly(sympy.expand(a.lhs - a.rhs), gens)
           for a in dict.fromkeys(_atoms(domain) + _atoms(post))}

    def f(_t, y):
        return [r(y) for r in rhs]

    y0 = [float(point[x]) for x in gens]

    def blowup(_t, y):
        return 1e8 - max(abs(v) for v in y)
    blowup.terminal = True
    try:
        sol = solve_ivp(f, (0.0, horizon), y0, method="LSODA", rtol=1e-9, atol=1e-11,
                        dense_output=True, events=blowup)
    except Exception:  # noqa: BLE001 - a failed integration is no evidence
        return None
    if sol.t.size == 0:
        return None
    end = float(sol.t[-1])
    grid = np.unique(np.concatenate([sol.t, np.linspace(0.0, end, 200)]))
    traj = []
    for tk in grid:
        if deadline is not None and time.monotonic() > deadline:
            return None
        y = y0 if tk == 0 else sol.sol(tk)
        traj.append((float(tk), [float(v) for v in y]))
        scale = 1e-7 * (1.0 + max(abs(v) for v in y))
        d = _num_holds(domain, y, num, -scale)      # lenient on the domain
        if d is False:
            return None
        p = _num_holds(post, y, num, scale)
        if p is False and tk > 0:
            return float(tk), traj
    return None


# ------------------------------------------------------------------------------ the search

def violating_run(field: Mapping, gens: Sequence, start: Boolean, domain: Boolean,
                  post: Boolean, *, seed: int = 0, deadline: float | None = None,
                  hints: Sequence[Mapping] = (), simulate: bool = True,
                  names: Mapping | None = None) -> RunCounterexample | None:
    """A run from a state of ``start & domain`` that stays in ``domain`` on ``[0, t]`` and
    violates ``post`` at ``t`` (see the module docstring), or None when none was found.

    ``names`` maps generators to the names used in ``state`` (default: ``str(symbol)``)."""
    gens = tuple(gens)
    f = _full_field(field, gens)
    names = dict(names or {})
    name = lambda x: names.get(x, str(x))  # noqa: E731
    for g in (start, domain, post):
        if g.free_symbols - set(gens):
            raise ValueError(f"symbols {g.free_symbols - set(gens)} are not generators")
    points = sample_states(sympy.And(start, domain), gens, seed=seed, hints=hints,
                           deadline=deadline)
    if not points:
        return None
    t = TIME

    def certified(point, tau, how: str) -> RunCounterexample:
        return RunCounterexample(
            {name(x): point[x] for x in gens}, tau, True, None,
            f"the exact solution from this state ({how} closed form) violates the "
            f"postcondition at t = {tau}, staying in the domain on [0, {tau}]", how)

    sol = closed_form(f, gens, t=t, deadline=deadline)
    if sol is not None:
        polynomial = _is_polynomial_form(sol, t)
        for point in points:
            if deadline is not None and time.monotonic() > deadline:
                return None
            try:
                tau = (_exact_search if polynomial else _interval_search)(
                    sol, t, point, domain, post, deadline)
            except (_Undecided, sympy.PolynomialError, ValueError):
                continue
            if tau is not None:
                return certified(point, tau, "polynomial" if polynomial else "linear")
        if polynomial:
            return None          # exact and complete for these starts: nothing to simulate
    if not simulate:
        return None
    began = time.monotonic()
    import scipy.integrate  # noqa: F401 - its first import (~1 s) is not search time
    if deadline is not None:
        deadline += time.monotonic() - began
    for point in points[:SIMULATED_POINTS]:
        if deadline is not None and time.monotonic() > deadline:
            return None
        hit = _simulate(f, gens, point, domain, post, deadline)
        if hit is not None:
            tk, traj = hit
            if sol is not None:      # linear closed form: certify where the simulation saw it
                try:
                    tau = _interval_search(sol, t, point, domain, post, deadline, _near(tk))
                except (_Undecided, sympy.PolynomialError, ValueError):
                    tau = None
                if tau is not None:
                    return certified(point, tau, "linear")
            step = max(1, len(traj) // 60)
            kept = [tr for k, tr in enumerate(traj) if k % step == 0 or tr[0] >= tk]
            kept = [tr for tr in kept if tr[0] <= tk]
            trajectory = [(tt, {name(x): v for x, v in zip(gens, y)}) for tt, y in kept]
            why = "no exact closed-form solution" if sol is None else \
                "the exact solution was not shown to violate it"
            return RunCounterexample(
                {name(x): point[x] for x in gens}, tk, False, trajectory,
                f"violated in simulation (not certified: {why}): from this state the "
                f"numerical solution leaves the postcondition at t ~ {tk:.4g}",
                "simulation")
    return None
