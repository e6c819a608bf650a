"""Formulas over bounded sets decided by branch and prune with exact interval arithmetic.

A part of a decision (``decide``) is a formula ``F`` in negation normal form, atoms ``p ~ 0``
with ``p`` an expanded polynomial with rational coefficients -- typically ``!H1 | ... | C``,
from ``H1 & ... -> C``.  Its counterexamples lie in the set where every top-level disjunct of
``F`` is false.  When those negated disjuncts bound every variable -- a bound ``x >= a``,
``x <= b`` (an affine atom in one variable), an ellipsoid ``(x-c)^T A (x-c) <= r`` with ``A``
positive definite (a quadratic atom: ``|x_i - c_i| <= sqrt(r (A^-1)_ii)``, rounded up to a
rational), or a sum of positive multiples of even powers of affine terms in one variable
each, read off the formula as written (``(x-9)^2 + (y-20)^20 <= 4``: each power is at most the
bound minus the others' least values), and projections of such atoms through the bounds of
the other symbols (``5 <= x <= 35 & 4 y^2 + 40 y <= 8 x^2 - 320 x + 5133`` bounds y; hull
consistency as in Benhamou, Goualard, Granvilliers & Puget, "Revising hull and box
consistency", ICLP 1999) -- ``F`` holds everywhere iff it holds on that box, which
is decided by the method of Moore, Kearfott & Cloud, *Introduction to Interval Analysis* (SIAM,
2009), ch. 5 and 8 (branch and bound; the centred form, their sec. 6.4):

- each atom's polynomial is kept in the box's normalised coordinates, ``q(u) = p(c + r u)`` on
  ``u in [-1, 1]^n`` (times a positive integer: only signs matter, so the coefficients stay
  integers), whose range lies in ``q(0) + sum of [-|a|, |a|]`` over its other terms ``a u^e``
  (``[min(0, a), max(0, a)]`` when every exponent of ``e`` is even) -- a Taylor form around the
  centre, exact in integers, whose overestimation shrinks with the square of the width;
- a box where the formula is certainly true (Kleene's three-valued logic over the atoms'
  ranges: a hypothesis certainly false, or the conclusion certainly true) is closed; atoms
  decided on a box are dropped from its sub-boxes; otherwise the box is halved in the variable
  that carries most of the undecided atoms' uncertainty (a float guide only), the halves
  computed from the parent's polynomials by the substitution ``u_i -> (+-1 + u_i)/2``;
- PROVED when every box is closed; never refuted from ranges: a counterexample is a box's
  centre where the formula is exactly false (its value there is the constant term, so this
  check is free), returned for the caller's exact re-check; UNKNOWN at the box budget or the
  deadline, and when a box ``MAX_DEPTH`` halvings small is still undecided (no margin there:
  the search goes on as long again for a counterexample only, then stops).

Also bounded: ``p <= 0`` with ``p``'s leading form positive definite although ``p`` mixes its
variables (``_leading_form_bounds``: a degree-6 or -10 certificate from an SOS tool).  Two
reductions before and inside the search: a parameter of degree 1 in the one atom it shares
with others is decided at the end points of its interval (``_end_points``: 2^k searches of k
dimensions fewer); and a box is closed by a Lagrangian (S-procedure) combination ``s + l e >
0`` of a conclusion and an equation (or, with ``l >= 0``, an inequality) of the hypothesis
(``_combination_closes``: on a boundary ``p = 0`` the enclosure is then of second order).

Not applicable (``None``) when some variable is not bounded, or an atom is not a polynomial
with rational coefficients.  Exact arithmetic only: Python integers and fractions.

One piece (about 880 lines): the bounding box, the polynomials in box coordinates and the
search are the stages of one decision and share its representation (integer polynomials).
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from fractions import Fraction

import sympy

from ..maths.terms import rational_terms

__all__ = ["IntervalAnswer", "decide_on_boxes", "proved_on_boxes", "bounding_box", "MAX_BOXES",
           "MAX_DEPTH", "INTERVAL_SHARE"]

MAX_BOXES = 20000          # boxes examined at most, then UNKNOWN
WIDE = 6                   # above this many variables halving one at a time rarely closes a
WIDE_BOXES = 64            # box (2^n boxes to halve them all): a few boxes only, then UNKNOWN
INTERVAL_SHARE = 0.5       # of an obligation's time limit, at most, in ``proved_on_boxes``
MAX_DEPTH = 24             # halvings of one variable at most (a box that small undecided:
                           # no margin there, e.g. the conclusion touches the hypothesis)
_SQRT_BITS = 24            # rational upper bounds of square roots: to 2^-24 (relative)
_REL = sympy.core.relational.Relational
_NEGATED = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!=", "!=": "=="}


@dataclass(frozen=True)
class IntervalAnswer:
    """``verdict``: "proved", "counterexample" (``point``: name -> sympy Rational, to be
    re-checked exactly by the caller) or "unknown"; ``boxes``: the boxes examined."""

    verdict: str
    reason: str
    point: dict | None = None
    boxes: int = 0


# ---------------------------------------------------------------------------------------
# polynomials: {exponents: int}, integers only (a positive factor is irrelevant to signs)
# ---------------------------------------------------------------------------------------

def _integer_poly(p, syms) -> dict | None:
    """p (expanded, rational coefficients) -> integer coefficients times a positive number."""
    t = rational_terms(p, syms)
    if t is None:
        return None
    terms = list(t.items())
    den = 1
    for _, c in terms:
        den = den * c.denominator // math.gcd(den, c.denominator)
    return _reduced({m: int(c * den) for m, c in terms if c})


def _reduced(q: dict) -> dict:
    """q divided by the gcd of its coefficients (a positive factor)."""
    g = 0
    for c in q.values():
        g = math.gcd(g, c)
        if g == 1:
            return q
    return {m: c // g for m, c in q.items()} if g > 1 else q


def _substituted(q: dict, i: int, a: int, b: int, d: int) -> dict:
    """q with ``u_i -> (a + b u_i) / d`` (d > 0), times ``d ** deg_i(q)``."""
    top = max((m[i] for m in q), default=0)
    if top == 0:
        return q
    out: dict = {}
    for m, c in q.items():
        k = m[i]
        scale = c * d ** (top - k)
        binom = 1
        for j in range(k + 1):               # (a + b u)^k = sum C(k,j) a^(k-j) b^j u^j
            t = scale * binom * a ** (k - j) * b ** j
            if t:
                e = m[:i] + (j,) + m[i + 1:]
                out[e] = out.get(e, 0) + t
            binom = binom * (k - j) // (j + 1)
    return _reduced({m: c for m, c in out.items() if c})


def _range(q: dict, zero: tuple) -> tuple:
    """An enclosure [lo, hi] of q on [-1, 1]^n (scaled like q)."""
    c0 = q.get(zero, 0)
    lo = hi = c0
    for m, c in q.items():
        if m == zero:
            continue
        if all(k % 2 == 0 for k in m):
            if c > 0:
                hi += c
            else:
                lo += c
        else:
            hi += abs(c)
            lo -= abs(c)
    return lo, hi


_SURE = {"<=": lambda lo, hi: (hi <= 0, lo > 0), "<": lambda lo, hi: (hi < 0, lo >= 0),
         ">=": lambda lo, hi: (lo >= 0, hi < 0), ">": lambda lo, hi: (lo > 0, hi <= 0),
         "==": lambda lo, hi: (lo == hi == 0, lo > 0 or hi < 0),
         "!=": lambda lo, hi: (lo > 0 or hi < 0, lo == hi == 0)}
_HOLDS = {"<=": lambda v: v <= 0, "<": lambda v: v < 0, ">=": lambda v: v >= 0,
          ">": lambda v: v > 0, "==": lambda v: v == 0, "!=": lambda v: v != 0}


# ---------------------------------------------------------------------------------------
# the bounding box of the counterexamples: from the negated top-level disjuncts
# ---------------------------------------------------------------------------------------

def _root_up(v: Fraction, k: int) -> Fraction:
    """A rational upper bound of ``v ** (1/k)`` (v >= 0), to about 2^-_SQRT_BITS relative."""
    if v <= 0:
        return Fraction(0)
    scale = 1 << _SQRT_BITS
    n = v.numerator * v.denominator ** (k - 1) * scale ** k     # root(n) / (den * scale)
    s = 1 << ((n.bit_length() + k - 1) // k)                    # s^k >= n
    while True:                                                 # Newton, from above
        t = ((k - 1) * s + n // s ** (k - 1)) // k
        if t >= s:
            break
        s = t
    while s ** k < n:
        s += 1
    return Fraction(s, v.denominator * scale)


def _affine_bounds(t: dict, op: str, n: int) -> dict:
    """``a x_i + k op 0`` -> {i: (lo, hi)} (None: no bound on that side)."""
    lin = [m for m in t if sum(m) == 1]
    if len(lin) != 1 or any(sum(m) > 1 for m in t):
        return {}
    m = lin[0]
    i, a = m.index(1), t[m]
    x = -t.get((0,) * n, Fraction(0)) / a
    below = op in ("<", "<=") if a > 0 else op in (">", ">=")     # a x <= -k: x <= x0
    if op == "==":
        return {i: (x, x)}
    if op == "!=":
        return {}
    return {i: (None, x) if below else (x, None)}


def _upper_forms(t: dict, op: str) -> list:
    """The polynomials ``s`` with ``s <= 0`` on the set ``p op 0``."""
    neg = {m: -c for m, c in t.items()}
    return {"<": [t], "<=": [t], ">": [neg], ">=": [neg], "==": [t, neg]}.get(op, [])


def _ellipsoid_bounds(s: dict, n: int) -> dict:
    """``s <= 0`` with ``s`` quadratic, its form positive definite: {i: (lo, hi)}."""
    if any(sum(m) > 2 for m in s):
        return {}
    vs = sorted({i for m in s for i in range(n) if m[i]})
    if not vs or any(sum(m) == 2 and not all(i in vs for i in range(n) if m[i]) for m in s):
        return {}
    k = len(vs)
    a = [[Fraction(0)] * k for _ in range(k)]
    b = [Fraction(0)] * k
    for m, c in s.items():
        idx = [j for j, v in enumerate(vs) for _ in range(m[v])]
        if len(idx) == 2:
            p, q = idx
            if p == q:
                a[p][p] += c
            else:
                a[p][q] += c / 2
                a[q][p] += c / 2
        elif len(idx) == 1:
            b[idx[0]] += c
    inv = _inverse_if_positive_definite(a)
    if inv is None:
        return {}
    centre = [-sum(inv[r][j] * b[j] for j in range(k)) / 2 for r in range(k)]
    point = [Fraction(0)] * n
    for j, v in enumerate(vs):
        point[v] = centre[j]
    room = -_value(s, point)                     # (x-c)^T A (x-c) <= room
    out = {}
    for j, v in enumerate(vs):
        r = _root_up(max(room, Fraction(0)) * inv[j][j], 2)
        out[v] = (centre[j] - r, centre[j] + r)
    return out


def _inverse_if_positive_definite(a: list) -> list | None:
    """The inverse of the symmetric matrix ``a`` when it is positive definite (Gauss-Jordan
    without row exchanges: every pivot positive), else None."""
    k = len(a)
    m = [row[:] + [Fraction(int(r == c)) for c in range(k)] for r, row in enumerate(a)]
    for c in range(k):
        if m[c][c] <= 0:
            return None
        piv = m[c][c]
        m[c] = [v / piv for v in m[c]]
        for r in range(k):
            if r != c and m[r][c]:
                f = m[r][c]
                m[r] = [v - f * w for v, w in zip(m[r], m[c])]
    return [row[k:] for row in m]


def _power_sum_bounds(s: dict, n: int) -> dict:
    """``s <= 0`` with ``s = K + sum_i a_i (x_i - c_i)^(2 m_i)``, ``a_i > 0`` (expanded or not):
    ``|x_i - c_i| <= ((-K) / a_i)^(1 / 2 m_i)``."""
    groups: dict = {}
    const = Fraction(0)
    for m, c in s.items():
        vs = [i for i in range(n) if m[i]]
        if len(vs) > 1:
            return {}
        if not vs:
            const += c
        else:
            groups.setdefault(vs[0], {})[m[vs[0]]] = c
    shape = {}
    for i, g in groups.items():
        d = max(g)
        lead = g[d]
        if d % 2 or lead <= 0:
            return {}
        c = -g.get(d - 1, Fraction(0)) / (d * lead)
        binom = 1
        for j in range(d, 0, -1):            # lead * (x - c)^d, coefficient of x^j
            if g.get(j, Fraction(0)) != lead * binom * (-c) ** (d - j):
                return {}
            binom = binom * j // (d - j + 1)
        const += g.get(0, Fraction(0)) - lead * (-c) ** d
        shape[i] = (c, lead, d)
    out = {}
    for i, (c, lead, d) in shape.items():
        r = _root_up(max(-const / lead, Fraction(0)), d)
        out[i] = (c - r, c + r)
    return out


LEADING_BOXES = 400        # boxes at most to bound a leading form from below on the cube
LEADING_VARIABLES = 4      # ... of at most this many variables
CONTRACTION_HALVES = 300   # halves computed at most to contract the box found from it


def _leading_form_bounds(s: dict, n: int) -> dict:
    """``s <= 0`` with ``s``'s leading form ``h`` (degree d, even) positive definite: where
    ``|x|_inf = r``, ``h(x) = r^d h(x/r) >= mu r^d`` with ``mu > 0`` a lower bound of ``h`` on the
    faces ``x_i = 1`` of the unit cube (``h(-x) = h(x)``: those faces suffice; found by exact
    branch and bound), and the other terms are at least ``-C_k r^k`` (``C_k``: the sum of the
    absolute values of the coefficients of degree k); so ``s > 0`` beyond the ``R`` where
    ``mu - sum C_k R^(k-d)`` (increasing in R) turns positive: ``|x_i| <= R``."""
    d = max(sum(m) for m in s)
    vs = sorted({i for m in s for i in range(n) if m[i]})
    if d % 2 or d < 2 or len(vs) > LEADING_VARIABLES:
        return {}
    h = {tuple(m[i] for i in vs): c for m, c in s.items() if sum(m) == d}
    k = len(vs)
    mu = None
    for i in range(k):                 # the face u_i = 1, the others in [-1, 1]
        face: dict = {}
        for m, c in h.items():
            e = m[:i] + (0,) + m[i + 1:]
            face[e] = face.get(e, 0) + c
        least = _least_on_cube(face, k)
        if least is None:
            return {}
        mu = least if mu is None else min(mu, least)
    rest = {}
    for m, c in s.items():
        if sum(m) < d:
            rest[sum(m)] = rest.get(sum(m), Fraction(0)) + abs(c)

    def positive(r: Fraction) -> bool:
        return mu * r ** d > sum(c * r ** j for j, c in rest.items())

    hi = Fraction(1)
    while not positive(hi):
        hi *= 2
    lo = Fraction(0)
    for _ in range(12):                # to 2^-12 of the bound
        mid = (lo + hi) / 2
        if positive(mid):
            hi = mid
        else:
            lo = mid
    sub = {tuple(m[i] for i in vs): c for m, c in s.items()}
    return {v: span for v, span in zip(vs, _contracted(sub, k, hi))}


def _contracted(s: dict, k: int, r: Fraction) -> list:
    """The hull of the boxes of ``[-r, r]^k`` where ``s <= 0`` is possible, after halving
    each of them in turn (breadth first, ``CONTRACTION_HALVES`` halves at most): a tighter box
    for the set ``s <= 0`` than the cube."""
    den = 1
    for c in s.values():
        den = den * c.denominator // math.gcd(den, c.denominator)
    q = {m: int(c * den) for m, c in s.items()}
    for i in range(k):
        q = _substituted(q, i, 0, r.numerator, r.denominator)
    zero = (0,) * k
    level = [([Fraction(0)] * k, [r] * k, q)]
    spent = 0
    for depth in range(2 * k * 6):
        i = depth % k
        spent += 2 * len(level)
        if spent > CONTRACTION_HALVES:
            break
        nxt = []
        for centre, radius, p in level:
            for sign in (1, -1):
                half = _substituted(p, i, sign, 1, 2)
                if _range(half, zero)[0] <= 0:
                    c = list(centre)
                    c[i] += sign * radius[i] / 2
                    rr = list(radius)
                    rr[i] = radius[i] / 2
                    nxt.append((c, rr, half))
        if not nxt:
            break
        level = nxt
    return [(min(c[i] - rr[i] for c, rr, _ in level), max(c[i] + rr[i] for c, rr, _ in level))
            for i in range(k)]


def _least_on_cube(q: dict, k: int) -> Fraction | None:
    """A positive lower bound of ``q`` (exponents -> Fraction) on ``[-1, 1]^k``, by exact
    branch and bound (``_range`` on halves), or None when none is found in LEADING_BOXES."""
    zero = (0,) * k
    stack = [{m: Fraction(c) for m, c in q.items() if c}]
    least = None
    count = 0
    while stack:
        count += 1
        if count > LEADING_BOXES:
            return None
        p = stack.pop()
        lo, _ = _range(p, zero)
        if lo > 0:
            least = lo if least is None or lo < least else least
            continue
        if p.get(zero, 0) <= 0:
            return None                # not positive at this box's centre
        weight = [sum(abs(c) * m[i] for m, c in p.items()) for i in range(k)]
        i = max(range(k), key=lambda j: weight[j])
        for sign in (1, -1):
            stack.append(_halved(p, i, sign))
    return least


def _halved(p: dict, i: int, sign: int) -> dict:
    """``p`` with ``u_i -> (sign + u_i) / 2`` (exact, Fractions: the values are kept)."""
    out: dict = {}
    for m, c in p.items():
        kk = m[i]
        binom = 1
        for j in range(kk + 1):
            t = c * binom * sign ** (kk - j) / Fraction(2) ** kk
            e = m[:i] + (j,) + m[i + 1:]
            out[e] = out.get(e, 0) + t
            binom = binom * (kk - j) // (j + 1)
    return {m: c for m, c in out.items() if c}


def _value(t: dict, point: list) -> Fraction:
    total = Fraction(0)
    for m, c in t.items():
        v = c
        for x, k in zip(point, m):
            if k:
                v *= x ** k
        total += v
    return total


def _intersect(box: dict, bounds: dict) -> None:
    for i, (lo, hi) in bounds.items():
        old_lo, old_hi = box.get(i, (None, None))
        if lo is not None and (old_lo is None or lo > old_lo):
            old_lo = lo
        if hi is not None and (old_hi is None or hi < old_hi):
            old_hi = hi
        box[i] = (old_lo, old_hi)


_BOUNDS: dict = {}          # (atom, symbols) -> its bounds (atoms recur across parts)
_BOUNDS_MAX = 20000


_TERMS: dict = {}           # (atom, symbols) -> its terms


def _atom_terms(a, syms: tuple) -> dict | None:
    key = (a, syms)
    out = _TERMS.get(key, _TERMS)
    if out is _TERMS:
        if len(_TERMS) > _BOUNDS_MAX:
            _TERMS.clear()
        out = _TERMS[key] = rational_terms(a.lhs - a.rhs, list(syms))
    return out


def _atom_bounds(a, syms: tuple) -> dict:
    """The bounds on the set where the atom ``a`` is false: {i: (lo, hi)}."""
    key = (a, syms)
    out = _BOUNDS.get(key)
    if out is None:
        out = {}
        n = len(syms)
        t = _atom_terms(a, syms)
        if t:
            op = _NEGATED[a.rel_op]
            _intersect(out, _affine_bounds(t, op, n))
            mixed = any(sum(1 for k in m if k) > 1 for m in t)
            if not mixed or max(sum(m) for m in t) == 2:
                for s in _upper_forms(t, op):
                    _intersect(out, _power_sum_bounds(s, n))
                    _intersect(out, _ellipsoid_bounds(s, n))
            else:
                for s in _upper_forms(t, op):
                    _intersect(out, _leading_form_bounds(s, n))
        if len(_BOUNDS) > _BOUNDS_MAX:
            _BOUNDS.clear()
        _BOUNDS[key] = out
    return out


def bounding_box(f, syms: list) -> list | None:
    """[(lo, hi)] per symbol (Fractions): a box that holds every point where ``f`` (NNF) is
    false, read off its negated top-level disjuncts; None when some symbol is not bounded."""
    n = len(syms)
    box: dict = {}
    atoms = [a for a in (f.args if isinstance(f, sympy.Or) else (f,)) if isinstance(a, _REL)]
    if set().union(*(a.free_symbols for a in atoms)) != set(syms):
        return None                                 # some symbol in no negated disjunct
    for a in atoms:
        _intersect(box, _atom_bounds(a, tuple(syms)))
    for _ in range(n):                      # bounds through the bounds of other symbols
        if not any(_bounded(box, i) for i in range(n)) or all(_bounded(box, i)
                                                             for i in range(n)):
            break
        if not _projected(atoms, syms, box):
            break
    out = []
    for i in range(n):
        lo, hi = box.get(i, (None, None))
        if lo is None or hi is None:
            return None
        out.append((lo, max(lo, hi)))
    return out


def _bounded(box: dict, i: int) -> bool:
    lo, hi = box.get(i, (None, None))
    return lo is not None and hi is not None


def _projected(atoms: list, syms: list, box: dict) -> bool:
    """One round of projection (hull consistency, as in HC4): an atom ``s <= 0`` on the set
    with ``s = a (x_v - c)^(2m) + h`` or ``s = a x_v + h`` (no term mixing ``x_v`` with
    others), ``h`` over symbols already bounded: ``a (x_v - c)^(2m) <= -min h`` (``a x_v <=
    -min h``) over their box.  -> whether a bound was found."""
    n = len(syms)
    grew = False
    for a in atoms:
        t = _atom_terms(a, tuple(syms))
        if not t:
            continue
        for s in _upper_forms(t, _NEGATED[a.rel_op]):
            for v in range(n):
                if _bounded(box, v) or not any(m[v] for m in s):
                    continue
                own = {m: c for m, c in s.items() if m[v]}
                rest = {m: c for m, c in s.items() if not m[v]}
                if any(sum(1 for k in m if k) > 1 for m in own):
                    continue
                others = {i for m in rest for i in range(n) if m[i]}
                if not all(_bounded(box, i) for i in others):
                    continue
                low = _lower_bound(rest, box)
                if len(own) == 1 and sum(next(iter(own))) == 1:      # a x_v + h <= 0
                    coef = next(iter(own.values()))
                    end = -low / coef
                    found = {v: (None, end) if coef > 0 else (end, None)}
                else:
                    own[(0,) * n] = low
                    found = _power_sum_bounds(own, n)
                if v in found:
                    _intersect(box, {v: found[v]})
                    grew = True
    return grew


def _lower_bound(t: dict, box: dict) -> Fraction:
    """A lower bound of the polynomial ``t`` on the box (monomial by monomial, exact)."""
    total = Fraction(0)
    for m, c in t.items():
        lo = hi = Fraction(1)
        for i, k in enumerate(m):
            if k:
                a, b = box[i]
                ends = [a ** k, b ** k]
                p_lo, p_hi = min(ends), max(ends)
                if k % 2 == 0 and a < 0 < b:
                    p_lo = Fraction(0)
                prods = [lo * p_lo, lo * p_hi, hi * p_lo, hi * p_hi]
                lo, hi = min(prods), max(prods)
        total += c * lo if c > 0 else c * hi
    return total


def _dyadic_outward(lo: Fraction, hi: Fraction) -> tuple:
    """[lo, hi] widened to end points on a dyadic grid (smaller numbers in the search)."""
    w = hi - lo
    if w == 0:
        return lo, hi
    e = w.numerator.bit_length() - w.denominator.bit_length() - 20
    g = Fraction(2) ** e
    return math.floor(lo / g) * g, math.ceil(hi / g) * g


# ---------------------------------------------------------------------------------------
# the formula over the atoms, and the search
# ---------------------------------------------------------------------------------------

class _NotPolynomial(Exception):
    pass


def _tree(f, syms, atoms: list, index: dict):
    """f (NNF) -> True / False / ("atom", i) / ("and" | "or", children); atoms: [(op, q)]."""
    if f is sympy.true or f is sympy.false:
        return f is sympy.true
    if isinstance(f, _REL):
        i = index.get(f)
        if i is None:
            q = _integer_poly(f.lhs - f.rhs, syms)
            if q is None:
                raise _NotPolynomial
            i = index[f] = len(atoms)
            atoms.append((f.rel_op, q))
        return ("atom", i)
    if isinstance(f, (sympy.And, sympy.Or)):
        return ("and" if isinstance(f, sympy.And) else "or",
                tuple(_tree(a, syms, atoms, index) for a in f.args))
    raise _NotPolynomial


def _residual(node, verdicts: dict):
    """The node with the atoms decided on a box (``verdicts``) replaced by their values."""
    if node is True or node is False:
        return node
    if node[0] == "atom":
        v = verdicts.get(node[1])
        return node if v is None else v
    conj = node[0] == "and"
    kept = []
    for s in node[1]:
        r = _residual(s, verdicts)
        if r is (not conj):
            return r
        if r is not conj:
            kept.append(r)
    if not kept:
        return conj
    return kept[0] if len(kept) == 1 else (node[0], tuple(kept))


def _atoms_of(node, out: set) -> set:
    if node[0] == "atom":
        out.add(node[1])
    else:
        for s in node[1]:
            _atoms_of(s, out)
    return out


def _at_centre(node, polys: dict, ops: list, zero: tuple) -> bool:
    """The node's exact value at the box's centre (u = 0: each atom's constant term)."""
    if node[0] == "atom":
        return _HOLDS[ops[node[1]]](polys[node[1]].get(zero, 0))
    values = (_at_centre(s, polys, ops, zero) for s in node[1])
    return all(values) if node[0] == "and" else any(values)


_SIGN = {">": 1, ">=": 1, "<": -1, "<=": -1}


def _combination_closes(node, polys: dict, ops: list, zero: tuple) -> bool:
    """Is the disjunction ``node`` certainly true on the box by a combination of two of its
    atoms (a Lagrangian, or S-procedure, relaxation)?  Its atoms written ``s > 0`` (or ``s >=
    0``) and ``e != 0`` (an equation of the hypothesis): if ``c = s + l t > 0`` on the box with
    ``t`` an ``e`` (``l`` of any sign) or another ``s`` (``l >= 0``), the disjunction holds
    there (were every atom false, ``c = s + l t <= 0``).  ``l`` is chosen from the linear terms
    in box coordinates, ``l = -(a.b)/(b.b)`` (exact, rational): it cancels the part of ``s``'s
    gradient at the centre along ``t``'s, so that near a point of ``t = 0`` where ``s`` is least
    (``grad s = -l grad t``, the Lagrange condition) the enclosure of ``c`` is of second order
    in the box's width where those of ``s`` and ``t`` are of first."""
    if node is False or node[0] != "or":
        return False
    atoms = [s[1] for s in node[1] if s[0] == "atom" and (ops[s[1]] in _SIGN
                                                            or ops[s[1]] == "!=")]
    if len(atoms) < 2 or all(ops[j] == "!=" for j in atoms):
        return False
    signed = {j: ({m: _SIGN[ops[j]] * c for m, c in polys[j].items()} if ops[j] in _SIGN
                  else polys[j]) for j in atoms}
    linear = {j: {m: c for m, c in q.items() if sum(m) == 1} for j, q in signed.items()}
    for j in atoms:
        if ops[j] == "!=":
            continue
        a = linear[j]
        for k in atoms:
            b = linear[k]
            ab = sum(c * b.get(m, 0) for m, c in a.items())
            bb = sum(c * c for c in b.values())
            if k == j or not ab or (ops[k] != "!=" and ab > 0):   # l >= 0 for an inequality
                continue
            comb = {m: bb * c for m, c in signed[j].items()}        # bb (s + l t), bb > 0
            for m, c in signed[k].items():
                comb[m] = comb.get(m, 0) - ab * c
            if _range(comb, zero)[0] > 0:
                return True
    return False


def _split_variable(polys: dict, radius: list, zero: tuple, least: list) -> int | None:
    """The variable that carries most of the undecided atoms' uncertainty (floats: a guide),
    among those whose radius is still above ``least``; None when there is none."""
    weight = [0.0] * len(radius)
    for q in polys.values():
        total = sum(abs(c) for m, c in q.items() if m != zero)
        if not total:
            continue
        for i in range(len(radius)):
            part = sum(abs(c) * m[i] for m, c in q.items() if m[i])
            weight[i] += part / total
    choices = [i for i in range(len(radius)) if radius[i] > least[i]]
    return max(choices, key=lambda i: (weight[i], radius[i])) if choices else None


def _normalised(atoms: list, box: list) -> tuple:
    """(centre, radius, {atom: q(u)}) of the box in coordinates u in [-1, 1]^n."""
    centre = [(lo + hi) / 2 for lo, hi in box]
    radius = [(hi - lo) / 2 for lo, hi in box]
    polys = {}
    for j, (_, q) in enumerate(atoms):
        for i, (c, r) in enumerate(zip(centre, radius)):   # x_i = c_i + r_i u_i
            q = _substituted(q, i, c.numerator * r.denominator, r.numerator * c.denominator,
                             c.denominator * r.denominator)
        polys[j] = q
    return centre, radius, polys


MAX_VERTICES = 16           # end points of affine symbols (2^k formulas) at most


def _interval_of(v, atoms: list):
    """[lo, hi] of ``v`` from its one-symbol affine atoms (negated: the set where they are
    false), None when a side is open or an atom is not of that kind."""
    lo = hi = None
    for a in atoms:
        t = _atom_terms(a, (v,))
        b = _affine_bounds(t, _NEGATED[a.rel_op], 1) if t else {}
        if 0 not in b:
            return None
        l, h = b[0]
        lo = l if l is not None and (lo is None or l > lo) else lo
        hi = h if h is not None and (hi is None or h < hi) else hi
    return None if lo is None or hi is None or hi < lo else (lo, hi)


def _end_points(f) -> dict:
    """Symbols ``v`` of the disjunction ``f`` that occur, besides one-symbol affine bounds
    ``lo <= v <= hi``, in one atom only, of degree 1 in ``v`` (a parameter of a field linear in
    it): ``f`` holds for every ``v`` in ``[lo, hi]`` iff it holds at ``lo`` and at ``hi`` (the
    other atoms do not depend on ``v``, and an affine function positive at both ends of an
    interval is positive on it) -> {v: (lo, hi)}."""
    disjuncts = list(f.args) if isinstance(f, sympy.Or) else [f]
    if not all(isinstance(a, _REL) for a in disjuncts):
        return {}
    out = {}
    for v in sorted(f.free_symbols, key=lambda s: s.name):
        own = [a for a in disjuncts if v in a.free_symbols]
        bounds = [a for a in own if a.free_symbols == {v}]
        rest = [a for a in own if a.free_symbols != {v}]
        # the atom's set in v must be an interval (affine: a half-line, a point or all);
        # ``a v + b != 0`` holds at both ends of [-1, 1] (v, b = 0) and fails between
        if len(rest) != 1 or not bounds or rest[0].rel_op == "!=":
            continue
        t = _atom_terms(rest[0], (v,) + tuple(sorted(rest[0].free_symbols - {v},
                                                         key=lambda s: s.name)))
        if not t or max(m[0] for m in t) != 1:
            continue
        span = _interval_of(v, bounds)
        if span is not None:
            out[v] = span
    return out


def decide_on_boxes(f, *, deadline: float, max_boxes: int = MAX_BOXES) -> IntervalAnswer | None:
    """Is ``f`` (NNF, polynomial atoms ``p ~ 0``) true everywhere?  Branch and prune on the
    box that bounds its counterexamples (see the module docstring); None when that box is
    not bounded or an atom is not a polynomial with rational coefficients.  A symbol of
    degree 1 in the one atom it shares with others (``_end_points``) is replaced by the end
    points of its interval: 2^k searches of k dimensions fewer."""
    if not f.free_symbols:
        return None
    ends = _end_points(f)
    while len(ends) > 1 and 2 ** sum(lo < hi for lo, hi in ends.values()) > MAX_VERTICES:
        ends.pop(max((v for v, (lo, hi) in ends.items() if lo < hi), key=lambda s: s.name))
    if not ends:
        return _decide_on_box(f, deadline, max_boxes)
    boxes = 0
    # the rest at the CLOSED end points, without the bounds' own atoms: at an open end (the
    # bound 0 < v) the bound's atom v <= 0 holds and would say nothing of the other atom
    disjuncts = f.args if isinstance(f, sympy.Or) else (f,)
    rest = sympy.Or(*[a for a in disjuncts if not (len(a.free_symbols) == 1
                                                   and a.free_symbols <= set(ends))])
    for corner in itertools.product(*[[(v, lo), (v, hi)] if lo < hi else [(v, lo)]
                                      for v, (lo, hi) in ends.items()]):   # v = lo: once
        values = {v: sympy.Rational(c.numerator, c.denominator) for v, c in corner}
        g = rest.xreplace(values)
        a = (IntervalAnswer("counterexample", "intervals: false at end points", {}) if g is
             sympy.false else _decide_on_box(g, deadline, max_boxes - boxes))
        if a is None or a.verdict != "proved":
            if a is not None and a.verdict == "counterexample":
                a = IntervalAnswer(a.verdict, a.reason, {**a.point, **{v.name: c for v, c in
                                                                      values.items()}},
                                   boxes + a.boxes)
            return a
        boxes += a.boxes
    return IntervalAnswer("proved", f"valid on a bounded set: every one of {boxes} boxes closed "
                          f"by exact interval arithmetic (at both end points of "
                          f"{', '.join(v.name for v in ends)}, affine there)", boxes=boxes)


def _decide_on_box(f, deadline: float, max_boxes: int) -> IntervalAnswer | None:
    if f is sympy.true:
        return IntervalAnswer("proved", "true at these end points", boxes=0)
    syms = sorted(f.free_symbols, key=lambda s: s.name)
    if not syms:
        return None
    box = bounding_box(f, syms)
    if box is None:
        return None
    atoms: list = []
    try:
        tree = _tree(f, syms, atoms, {})
    except _NotPolynomial:
        return None
    box = [_dyadic_outward(lo, hi) for lo, hi in box]
    if sum(1 for lo, hi in box if hi > lo) > WIDE:      # fixed symbols (x = c) cost nothing
        # a 14-variable box cost 2.5 s of every premise (half its limit) before z3, which
        # proves such parts in milliseconds: a margin on the first boxes, or the solvers
        max_boxes = min(max_boxes, WIDE_BOXES)
    ops = [op for op, _ in atoms]
    zero = (0,) * len(syms)
    centre, radius, polys = _normalised(atoms, box)
    least = [r / 2 ** MAX_DEPTH for r in radius]
    stack = [(centre, radius, tree, polys)]
    count, stuck = 0, 0           # stuck: boxes examined when the first one got too small
    while stack:
        if stuck and count >= 2 * stuck:        # no proof now: a while for a counterexample
            break
        if count >= max_boxes or time.monotonic() > deadline:
            why = "box budget" if count >= max_boxes else "time limit"
            return IntervalAnswer("unknown", f"intervals: {why} ({count} boxes, "
                                  f"{len(stack)} open)", boxes=count)
        centre, radius, node, polys = stack.pop()
        count += 1
        verdicts = {}
        for j, q in polys.items():
            sure, never = _SURE[ops[j]](*_range(q, zero))
            if sure or never:
                verdicts[j] = bool(sure)
        node = _residual(node, verdicts)
        if node is True or _combination_closes(node, polys, ops, zero):
            continue
        if node is False or not _at_centre(node, polys, ops, zero):
            point = {s.name: sympy.Rational(c.numerator, c.denominator)
                     for s, c in zip(syms, centre)}
            return IntervalAnswer("counterexample", "intervals: the centre of a box falsifies "
                                  "the formula exactly", point, count)
        polys = {j: polys[j] for j in _atoms_of(node, set())}
        i = _split_variable(polys, radius, zero, least)
        if i is None:             # left open: never closed, so never a proof
            stuck = stuck or count
            continue
        half = radius[i] / 2
        for sign in (1, -1):
            c = list(centre)
            c[i] += sign * half
            r = list(radius)
            r[i] = half
            stack.append((c, r, node, {j: _substituted(q, i, sign, 1, 2)
                                       for j, q in polys.items()}))
    if stuck:
        return IntervalAnswer("unknown", f"intervals: a box {MAX_DEPTH} halvings small still "
                              f"undecided (no margin there; {count} boxes)", boxes=count)
    return IntervalAnswer("proved", f"valid on a bounded set: every one of {count} boxes "
                          "closed by exact interval arithmetic", boxes=count)


def proved_on_boxes(ob, timeout_s: float, simplifier=None):
    """A PROVED ``Result`` (backend "intervals") when every part of the obligation
    (``simplify.simplified_parts``) is proved by ``decide_on_boxes`` within ``INTERVAL_SHARE``
    of ``timeout_s`` in all; else None (the caller's backends decide, from the start: an
    unbounded part stops this at once).  For callers that ask one solver directly."""
    from .base import Result, Verdict
    from .simplify import simplified_parts
    start = time.monotonic()
    deadline = start + INTERVAL_SHARE * timeout_s
    try:
        parts = [p for p in simplified_parts(ob.closed_formula, simplifier)
                 if p is not sympy.true]
    except ValueError:
        return None
    if not parts:
        return None
    boxes = 0
    for p in parts:
        try:
            a = decide_on_boxes(p, deadline=deadline)
        except (ValueError, TypeError, ZeroDivisionError, RecursionError):
            return None
        if a is None or a.verdict != "proved":
            return None
        boxes += a.boxes
    reason = (f"valid on a bounded set: {len(parts)} part(s), every one of {boxes} boxes closed "
              "by exact interval arithmetic")
    return Result(ob.id, "intervals", Verdict.PROVED, None, reason, time.monotonic() - start)
