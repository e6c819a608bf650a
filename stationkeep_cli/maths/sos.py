"""Sums of squares, exactly: monomial bases, Gram matrices, the rational LDL^T test of positive
semidefiniteness, and the check of a Positivstellensatz certificate (Parrilo, "Semidefinite
programming relaxations for semialgebraic problems", Math. Program. 2003; the rational
certificates of Peyrl & Parrilo, "Computing sum of squares decompositions with rational
coefficients", Theor. Comput. Sci. 2008).

A polynomial is a dict ``{exponents: Fraction}`` over a fixed tuple of symbols (``maths.terms``).
A sum of squares is ``m^T Q m`` for a basis ``m`` of monomials and a symmetric PSD *Gram matrix*
``Q``.  A numeric solver only proposes: ``project_gram`` moves a rounded Gram matrix onto the
affine set of exact Gram matrices of a target polynomial (the orthogonal projection: the residual
of each monomial spread evenly over the entries that make it), and :class:`Certificate` is
believed only after ``Certificate.holds``: every Gram matrix PSD by exact LDL^T, and the
polynomial identity recomputed exactly.

The certificate of the emptiness of ``{g_i >= 0, s_k > 0, e_j = 0}`` (every atom of the
negation of a claim) is ``target = sigma_0 + sum sigma_i g_i + sum t_j e_j`` with ``target`` =
``-f`` for one of the inequalities ``f ~ 0`` (or ``-1``): at a point of the set the right side
is ``>= sigma_0(x) >= 0`` and the left side ``-f(x)`` is ``< 0`` (``f > 0``), or ``<= 0``
(``f >= 0``: then ``sigma_0`` must be positive everywhere -- its basis ends with the constant
monomial and the last pivot of its LDL^T is positive, so ``sigma_0 >= that pivot > 0``).
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from fractions import Fraction

__all__ = ["monomials", "basis_size", "substituted", "times", "plus", "scaled", "degree",
           "gram_polynomial", "ldl_pivots", "is_psd", "project_gram", "Certificate"]


def monomials(n: int, max_degree: int, min_degree: int = 0) -> list:
    """The exponent tuples of the monomials in ``n`` symbols of degree ``min_degree`` to
    ``max_degree``, highest degree first (within a degree: lexicographically descending), the
    constant monomial (if any) last."""
    out = []
    for d in range(max_degree, min_degree - 1, -1):
        out += _of_degree(n, d)
    return out


def _of_degree(n: int, d: int) -> list:
    if n == 0:
        return [()] if d == 0 else []
    return [(k,) + rest for k in range(d, -1, -1) for rest in _of_degree(n - 1, d - k)]


def basis_size(n: int, max_degree: int) -> int:
    """``len(monomials(n, max_degree))``, counted, not listed."""
    return math.comb(n + max_degree, n) if max_degree >= 0 else 0


def _add_exp(a: tuple, b: tuple) -> tuple:
    return tuple(map(operator.add, a, b))


def times(p: dict, q: dict) -> dict:
    out: dict = {}
    for a, c in p.items():
        for b, d in q.items():
            m = _add_exp(a, b)
            out[m] = out.get(m, 0) + c * d
    return {m: c for m, c in out.items() if c}


def plus(*polys: dict) -> dict:
    out: dict = {}
    for p in polys:
        for m, c in p.items():
            out[m] = out.get(m, 0) + c
    return {m: c for m, c in out.items() if c}


def scaled(p: dict, c) -> dict:
    return {m: v * c for m, v in p.items() if v * c}


def degree(p: dict) -> int:
    return max((sum(m) for m in p), default=0)


def substituted(p: dict, affine: list) -> dict:
    """``p`` with each symbol ``x_i`` replaced by ``c_i + w_i x_i`` (``affine[i] = (c_i,
    w_i)``), expanded exactly."""
    out: dict = {}
    n = len(affine)
    for m, coeff in p.items():
        factors = []
        for i, k in enumerate(m):
            c, w = affine[i]
            factors.append([(j, math.comb(k, j) * Fraction(c) ** (k - j) * Fraction(w) ** j)
                            for j in range(k + 1) if c or j == k])
        terms = [((0,) * n, Fraction(coeff))]
        for i, choices in enumerate(factors):
            terms = [(e[:i] + (j,) + e[i + 1:], v * a) for e, v in terms for j, a in choices
                     if a]
        for e, v in terms:
            out[e] = out.get(e, 0) + v
    return {m: c for m, c in out.items() if c}


def gram_polynomial(basis: list, Q: list) -> dict:
    """``m^T Q m`` for the monomial basis ``m``."""
    out: dict = {}
    for i, a in enumerate(basis):
        for j, b in enumerate(basis):
            if Q[i][j]:
                m = _add_exp(a, b)
                out[m] = out.get(m, 0) + Q[i][j]
    return {m: c for m, c in out.items() if c}


def ldl_pivots(Q: list) -> list | None:
    """The pivots ``D`` of ``Q = L D L^T`` (L unit lower triangular, no reordering), exactly;
    None when ``Q`` is not symmetric positive semidefinite (a negative pivot, or a zero pivot
    whose column below it is not zero)."""
    n = len(Q)
    if any(len(row) != n for row in Q):
        return None
    a = [[Fraction(v) for v in row] for row in Q]
    if any(a[i][j] != a[j][i] for i in range(n) for j in range(i)):
        return None
    pivots = []
    for k in range(n):
        d = a[k][k]
        if d < 0:
            return None
        if d == 0:
            if any(a[i][k] for i in range(k + 1, n)):
                return None
            pivots.append(d)
            continue
        pivots.append(d)
        col = [a[i][k] for i in range(k + 1, n)]
        for i in range(k + 1, n):
            f = col[i - k - 1]
            if not f:
                continue
            l = f / d
            row = a[i]
            for j in range(k + 1, i + 1):
                if col[j - k - 1]:
                    row[j] -= l * col[j - k - 1]
                    a[j][i] = row[j]
    return pivots


def is_psd(Q: list) -> bool:
    return ldl_pivots(Q) is not None


def project_gram(basis: list, Q: list, target: dict) -> list | None:
    """The Gram matrix nearest to ``Q`` (Frobenius norm) among those with ``m^T Q' m =
    target``: each monomial's residual spread evenly over the entries ``(i, j)`` with
    ``m_i m_j`` equal to it (symmetric, exact); None when ``target`` has a monomial that no
    product of the basis makes."""
    pairs: dict = {}
    for i, a in enumerate(basis):
        for j, b in enumerate(basis):
            pairs.setdefault(_add_exp(a, b), []).append((i, j))
    if any(m not in pairs for m, c in target.items() if c):
        return None
    out = [[Fraction(v) for v in row] for row in Q]
    for m, cells in pairs.items():
        have = sum((out[i][j] for i, j in cells), Fraction(0))
        r = Fraction(target.get(m, 0)) - have
        if r:
            share = r / len(cells)
            for i, j in cells:
                out[i][j] += share
    return out


@dataclass(frozen=True)
class Certificate:
    """``target = m0^T Q0 m0 + sum (m_i^T Q_i m_i) g_i + sum t_j e_j`` (see the module
    docstring); ``positive``: sigma_0 must be positive everywhere (the basis ``m0`` ends with
    the constant monomial and Q0's last LDL^T pivot is positive)."""

    target: dict
    sigma0: tuple                    # (basis, Gram matrix)
    multiplied: tuple = ()           # ((g, basis, Gram matrix), ...): sigma_i * g_i
    equations: tuple = ()            # ((e, t), ...): t_j * e_j, t_j any polynomial
    positive: bool = False

    def holds(self) -> bool:
        """Every Gram matrix PSD (exact LDL^T) and the identity exact, recomputed here; an
        entry that is not an exact rational (a float) makes it fail."""
        if not all(_exact(v) for v in self._numbers()):
            return False
        basis0, Q0 = self.sigma0
        pivots = ldl_pivots(Q0)
        if pivots is None:
            return False
        if self.positive:
            if not basis0 or any(basis0[-1]) or not pivots[-1] > 0:
                return False
        total = [gram_polynomial(basis0, Q0)]
        for g, basis, Q in self.multiplied:
            if ldl_pivots(Q) is None:
                return False
            total.append(times(gram_polynomial(basis, Q), g))
        for e, t in self.equations:
            total.append(times(t, e))
        return plus(*total, scaled(self.target, -1)) == {}

    def _numbers(self):
        yield from self.target.values()
        for row in self.sigma0[1]:
            yield from row
        for g, _basis, Q in self.multiplied:
            yield from g.values()
            for row in Q:
                yield from row
        for e, tj in self.equations:
            yield from e.values()
            yield from tj.values()


def _exact(v) -> bool:
    return isinstance(v, (int, Fraction)) and not isinstance(v, bool)
