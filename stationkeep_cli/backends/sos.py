"""A decision stage that only proves: Positivstellensatz certificates by sum-of-squares
programming, checked exactly (Parrilo 2003; rational certificates: Peyrl & Parrilo 2008).

A simplified part of an obligation (``simplify``: negation normal form, atoms ``p ~ 0``) is a
disjunction; it is valid iff the conjunction of the negations of its atoms is empty (a
conjunction inside the disjunction -- a disjunctive hypothesis -- splits it into clauses, each
proved on its own).  For one clause, with the negated atoms ``g_i >= 0`` / ``g_i > 0`` and
``e_j = 0`` (``!=`` atoms are dropped: a larger set, so emptiness is still shown), the
certificate (``maths.sos``)

    target = sigma_0 + sum sigma_i g_i + sum t_j e_j,   target = -f for an inequality f ~ 0

is searched numerically by the interior-point solver Clarabel (optional: ``pip install
skverify[sos]``; imported only when a part of the right shape comes): the Gram matrix of
``sigma_0`` with the largest least eigenvalue (a point inside the cone, so rounding keeps it
PSD), monomials whose diagonal vanishes dropped and solved again (a simple facial reduction).
Then every number is rounded to a dyadic rational, the other Gram matrices are shifted exactly
onto the PSD cone where rounding left them, the residual is put into ``sigma_0``'s Gram matrix by
the exact projection, and the certificate counts only when ``Certificate.holds``: exact LDL^T
of every Gram matrix and the polynomial identity recomputed in rationals.  Anything else --
no solver, outside the shape or size, infeasible, inaccurate, the deadline -- is *no answer*
(the other backends decide): a failed search is never a counterexample, nor a failed premise.

``proved_by_sos(ob, timeout_s)`` runs the search in a contained child (``procs``) killed at its
time limit; ``sos_suits`` says cheaply whether a formula is of the shape.
"""
from __future__ import annotations

import os
import sys
import time
from fractions import Fraction

import sympy

from ..maths.sos import (Certificate, basis_size, degree, gram_polynomial, is_psd, monomials,
                          plus, project_gram, scaled, substituted, times)
from ..maths.terms import rational_terms

__all__ = ["sos_available", "sos_suits", "proved_by_sos", "part_proved_by_sos",
           "MAX_SYMBOLS", "MAX_DEGREE", "MAX_BASIS", "SOS_SHARE"]

MAX_SYMBOLS = 8          # symbols of a clause at most
MAX_DEGREE = 12          # degree of its certificate at most
MAX_BASIS = 45           # monomials in the basis of sigma_0 at most (Clarabel factors a dense
                         # block of (n(n+1)/2)^2 per PSD cone: 84 monomials took 74 s)
MAX_VARIABLES = 12000    # unknowns of one program at most
MAX_CLAUSES = 4          # clauses of one part (disjunctive hypotheses) at most
MAX_TARGETS = 3          # inequalities tried as the target of one clause
PRODUCT_ATOMS = 8        # products of pairs among the first this many inequalities
SOS_SHARE = 0.5          # of the time left, at most, when it runs before another backend
FIRST_IMPORT_S = 1.0     # the solver's modules not loaded yet: not started with less time left
TAU_NOISE = 1e-8         # a least eigenvalue below -this: no certificate of that shape
_DENOMINATORS = (2 ** 20, 2 ** 30, 2 ** 40)
_REL = sympy.core.relational.Relational


def sos_available() -> bool:
    try:
        import clarabel  # noqa: F401
        import numpy  # noqa: F401
        import scipy.linalg  # noqa: F401  (Clarabel's first solve imports it: 0.4 s)
        import scipy.sparse  # noqa: F401
    except ImportError:
        return False
    return True


# ---------------------------------------------------------------------------------- shape
def _clauses(part) -> list | None:
    """The clauses (lists of atoms, a disjunction each) of a formula in negation normal form;
    None beyond ``MAX_CLAUSES`` or with anything but comparisons and connectives."""
    if isinstance(part, _REL):
        return [[part]]
    if part is sympy.false:
        return [[]]
    if isinstance(part, sympy.And):
        out = []
        for a in part.args:
            sub = _clauses(a)
            if sub is None:
                return None
            out += sub
        return out if len(out) <= MAX_CLAUSES else None
    if isinstance(part, sympy.Or):
        out = [[]]
        for a in part.args:
            sub = _clauses(a)
            if sub is None:
                return None
            out = [c + s for c in out for s in sub]
            if len(out) > MAX_CLAUSES:
                return None
        return out
    return None


_NEGATED = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!=", "!=": "=="}


def _negated_set(clause: list, syms: tuple):
    """The negation of a clause as (inequalities [(terms of g, strict)], equations [terms of
    e]) meaning ``g >= 0`` / ``g > 0`` and ``e = 0``; the conclusion's negation first (the
    last atom of a part); None when an atom is not polynomial with rational coefficients."""
    ineqs, eqs = [], []
    for a in reversed(clause):
        op = _NEGATED[a.rel_op]
        if op == "!=":
            continue
        p = rational_terms(sympy.expand(a.lhs - a.rhs), syms)
        if p is None:
            return None
        if op == "==":
            eqs.append(p)
        elif op in (">", ">="):
            ineqs.append((p, op == ">"))
        else:
            ineqs.append((scaled(p, -1), op == "<"))
    return ineqs, eqs


def _normalised(p: dict) -> dict:
    """``p`` divided by the power of two nearest its largest coefficient (the same sign)."""
    top = max((abs(c) for c in p.values()), default=Fraction(1))
    k = top.numerator.bit_length() - top.denominator.bit_length()
    return scaled(p, Fraction(2) ** (-k))


def _degrees(target: dict, ineqs: list, eqs: list, raised: int = 0) -> tuple:
    """(d0, half-degree of sigma_0, [half-degree of sigma_i], [degree of t_j]): d0 the least
    even degree of them all, plus ``raised``."""
    d0 = max([degree(target)] + [degree(g) for g, _ in ineqs] + [degree(e) for e in eqs])
    d0 += d0 % 2 + raised
    return (d0, d0 // 2, [(d0 - degree(g)) // 2 for g, _ in ineqs],
            [d0 - degree(e) for e in eqs])


def sos_suits(f) -> bool:
    """Is ``f`` (a simplified part) of the shape: a few clauses over at most ``MAX_SYMBOLS``
    symbols whose certificate degree is at most ``MAX_DEGREE``?  (Cheap: reads the atoms.)"""
    return _problems(f) is not None


def _problems(f) -> list | None:
    syms = tuple(sorted(f.free_symbols, key=lambda s: s.name))
    if not syms or len(syms) > MAX_SYMBOLS or f.has(sympy.Float):
        return None
    clauses = _clauses(f)
    if not clauses:
        return None
    out = []
    for clause in clauses:
        neg = _negated_set(clause, syms)
        if neg is None:
            return None
        ineqs, eqs = neg
        if not ineqs:
            return None
        d0 = _degrees({}, ineqs, eqs)[0]
        if d0 > MAX_DEGREE or basis_size(len(syms), d0 // 2) > MAX_BASIS:
            return None
        out.append((syms, ineqs, eqs))
    return out


# ------------------------------------------------------------------------ numeric program
class _Program:
    """The semidefinite program of one certificate shape, for Clarabel: the unknowns are the
    upper triangles of the Gram matrices (sigma_0 first), the coefficients of the t_j and the
    margin ``tau`` (sigma_0's Gram matrix minus ``tau`` I is PSD; maximised, at most 1)."""

    def __init__(self, n: int, target: dict, blocks: list, eqs: list):
        self.n, self.target, self.blocks, self.eqs = n, target, blocks, eqs
        self.index: list = []               # block -> {(i, j): unknown}
        k = 0
        for _g, basis in blocks:
            cells = {}
            for j in range(len(basis)):
                for i in range(j + 1):
                    cells[(i, j)] = k
                    k += 1
            self.index.append(cells)
        self.free: list = []                # equation -> {monomial: unknown}
        for _e, mons in eqs:
            self.free.append({m: k + i for i, m in enumerate(mons)})
            k += len(mons)
        self.tau = k
        self.size = k + 1

    def rows(self) -> tuple:
        """(entries {(monomial, unknown): coefficient}, monomials): the identity's rows."""
        entries: dict = {}
        for (g, basis), cells in zip(self.blocks, self.index):
            for (i, j), u in cells.items():
                w = 1 if i == j else 2
                base = tuple(a + b for a, b in zip(basis[i], basis[j]))
                for m, c in g.items():
                    key = (tuple(a + b for a, b in zip(base, m)), u)
                    entries[key] = entries.get(key, 0) + w * float(c)
        for (e, _mons), free in zip(self.eqs, self.free):
            for mono, u in free.items():
                for m, c in e.items():
                    key = (tuple(a + b for a, b in zip(mono, m)), u)
                    entries[key] = entries.get(key, 0) + float(c)
        monos = sorted({m for m, _ in entries} | set(self.target))
        return entries, monos

    def solve(self, deadline: float):
        """The unknowns' values (numpy array) or None (not solved, or no margin)."""
        import clarabel
        import numpy as np
        import scipy.sparse as sp
        entries, monos = self.rows()
        row_of = {m: r for r, m in enumerate(monos)}
        rows, cols, vals = [], [], []
        for (m, u), c in entries.items():
            if c:
                rows.append(row_of[m])
                cols.append(u)
                vals.append(c)
        b = [float(self.target.get(m, 0)) for m in monos]
        r0 = len(monos)
        cones = [clarabel.ZeroConeT(r0)]
        for bi, ((_g, basis), cells) in enumerate(zip(self.blocks, self.index)):
            for (i, j), u in cells.items():
                rows.append(r0)
                cols.append(u)
                vals.append(-1.0 if i == j else -2 ** 0.5)
                if i == j and bi == 0:
                    rows.append(r0)
                    cols.append(self.tau)
                    vals.append(1.0)
                b.append(0.0)
                r0 += 1
            cones.append(clarabel.PSDTriangleConeT(len(basis)))
        rows.append(r0)
        cols.append(self.tau)
        vals.append(1.0)
        b.append(1.0)
        cones.append(clarabel.NonnegativeConeT(1))
        A = sp.csc_matrix((vals, (rows, cols)), shape=(r0 + 1, self.size))
        q = np.zeros(self.size)
        q[self.tau] = -1.0
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.time_limit = max(0.05, deadline - time.monotonic())
        solver = clarabel.DefaultSolver(sp.csc_matrix((self.size, self.size)), q, A,
                                        np.array(b), cones, settings)
        sol = solver.solve()
        if str(sol.status) not in ("Solved", "AlmostSolved"):
            return None
        return np.array(sol.x)

    def gram(self, x, block: int, denominator: int) -> list:
        """Block ``block``'s Gram matrix from ``x``, rounded to multiples of 1/denominator."""
        n = len(self.blocks[block][1])
        Q = [[Fraction(0)] * n for _ in range(n)]
        for (i, j), u in self.index[block].items():
            Q[i][j] = Q[j][i] = Fraction(round(float(x[u]) * denominator), denominator)
        return Q

    def polynomial(self, x, eq: int, denominator: int) -> dict:
        return {m: Fraction(round(float(x[u]) * denominator), denominator)
                for m, u in self.free[eq].items() if round(float(x[u]) * denominator)}


# --------------------------------------------------------------------------- exact check
def _onto_psd(Q: list) -> list:
    """``Q`` plus the least dyadic multiple of I that is at least ``-lambda_min`` (float
    estimate; the exact test decides)."""
    import numpy as np
    lam = float(np.linalg.eigvalsh(np.array([[float(v) for v in row] for row in Q]))[0])
    if lam >= 0:
        return Q
    shift = Fraction(2) ** (int(np.ceil(np.log2(-lam * 2 + 1e-300))))
    return [[v + (shift if i == j else 0) for j, v in enumerate(row)] for i, row in enumerate(Q)]


def _rounded(prog: _Program, x, denominator: int, positive: bool) -> Certificate | None:
    """The certificate of the solution ``x`` rounded to multiples of 1/denominator: the
    multipliers' Gram matrices shifted onto the PSD cone where rounding left them, sigma_0's
    projected onto the exact identity (None when the residual is out of its reach)."""
    multiplied, rest = [], []
    for k in range(1, len(prog.blocks)):
        g, basis = prog.blocks[k]
        Q = prog.gram(x, k, denominator)
        if not is_psd(Q):
            Q = _onto_psd(Q)
        multiplied.append((g, basis, Q))
        rest.append(times(gram_polynomial(basis, Q), g))
    equations = []
    for j, (e, _mons) in enumerate(prog.eqs):
        t = prog.polynomial(x, j, denominator)
        equations.append((e, t))
        rest.append(times(t, e))
    residual = plus(prog.target, scaled(plus(*rest), -1))
    basis0 = prog.blocks[0][1]
    Q0 = project_gram(basis0, prog.gram(x, 0, denominator), residual)
    if Q0 is None:
        return None
    return Certificate(prog.target, (basis0, Q0), tuple(multiplied), tuple(equations), positive)


def _attempt(n: int, target: dict, positive: bool, ineqs: list, eqs: list,
             deadline: float, products: bool = False, raised: int = 0) -> Certificate | None:
    """One certificate shape (the target and its degrees; with ``products``, the pairwise
    products of the inequalities too, as in Schmuedgen's form), solved, reduced, checked."""
    d0, h0, hs, ds = _degrees(target, ineqs, eqs, raised)
    basis0 = monomials(n, h0)
    blocks = [({(0,) * n: Fraction(1)}, basis0)]
    blocks += [(g, monomials(n, h)) for (g, _s), h in zip(ineqs, hs) if h >= 0]
    if products:
        gs = [g for g, _s in ineqs[:PRODUCT_ATOMS]]
        for i, g in enumerate(gs):
            for h in gs[i + 1:]:
                gh = times(g, h)
                if degree(gh) <= d0:
                    blocks.append((gh, monomials(n, (d0 - degree(gh)) // 2)))
    equations = [(e, monomials(n, d)) for e, d in zip(eqs, ds) if d >= 0]
    for _round in range(3):
        prog = _Program(n, target, blocks, equations)
        if prog.size > MAX_VARIABLES or time.monotonic() >= deadline:
            return None
        x = prog.solve(deadline)
        if x is None or x[prog.tau] < -TAU_NOISE:     # no PSD sigma_0 of this shape
            return None
        for den in _DENOMINATORS:
            cert = _rounded(prog, x, den, positive)
            if cert is not None and cert.holds():
                return cert
        kept = _kept_monomials(prog, x, positive)
        if kept is None or len(kept) == len(blocks[0][1]):
            return None
        blocks[0] = (blocks[0][0], kept)
    return None


def _kept_monomials(prog: _Program, x, positive: bool) -> list | None:
    """sigma_0's basis without the monomials whose diagonal entry is about 0 (None when the
    constant monomial goes and ``positive`` needs it)."""
    basis = prog.blocks[0][1]
    diag = [float(x[prog.index[0][(i, i)]]) for i in range(len(basis))]
    top = max(diag + [0.0])
    if top <= 0:
        return None
    kept = [m for m, d in zip(basis, diag) if d > 1e-7 * top]
    if positive and (not kept or any(kept[-1])):
        return None
    return kept


def _box_scaling(n: int, ineqs: list) -> list | None:
    """``[(c_i, w_i)]`` mapping ``[-1, 1]`` onto the bounds ``lo_i <= x_i <= hi_i`` that the
    inequalities give by form (``a*x_i + b >= 0``), ``w_i`` the power of two at or above half
    the width; ``(0, 1)`` for a symbol without both bounds; None when no symbol has them or
    the box is about the unit one already (widths 1 to 4)."""
    lo: dict = {}
    hi: dict = {}
    for g, _strict in ineqs:
        if len(g) > 2 or degree(g) != 1:
            continue
        lin = [(m, c) for m, c in g.items() if sum(m) == 1]
        if len(lin) != 1:
            continue
        m, a = lin[0]
        i = m.index(1)
        bound = -g.get((0,) * n, Fraction(0)) / a
        if a > 0:
            lo[i] = max(lo.get(i, bound), bound)
        else:
            hi[i] = min(hi.get(i, bound), bound)
    out, scaled_any = [], False
    for i in range(n):
        if i in lo and i in hi and hi[i] > lo[i]:
            half = (hi[i] - lo[i]) / 2
            w = Fraction(1)
            while w / 2 >= half:
                w /= 2
            while w < half:
                w *= 2
            out.append(((lo[i] + hi[i]) / 2, w))
            scaled_any |= not (Fraction(1, 2) <= half <= 2) or abs(lo[i] + hi[i]) > 2
        else:
            out.append((Fraction(0), Fraction(1)))
    return out if scaled_any else None


def _clause_proof(syms: tuple, ineqs: list, eqs: list, deadline: float) -> str | None:
    """Each of the first ``MAX_TARGETS`` inequalities as the target (the conclusion's
    first), in Putinar's form, then with the products of the inequalities; then both at the
    degree two higher when its basis is small enough."""
    n = len(syms)
    affine = _box_scaling(n, ineqs)
    if affine is not None:           # the box onto [-1, 1]^n: a bijection, better numbers
        ineqs = [(substituted(g, affine), s) for g, s in ineqs]
        eqs = [substituted(e, affine) for e in eqs]
    gs = [(_normalised(g), s) for g, s in ineqs]
    es = [_normalised(e) for e in eqs]
    d0 = _degrees({}, gs, es)[0]
    raises = [r for r in (0, 2) if d0 + r <= MAX_DEGREE
              and basis_size(n, (d0 + r) // 2) <= MAX_BASIS]
    for raised in raises:
        for products in (False, True)[:1 + (len(gs) > 1)]:
            for f, strict in gs[:MAX_TARGETS]:
                if time.monotonic() >= deadline:
                    return None
                cert = _attempt(n, scaled(f, -1), not strict, gs, es, deadline, products,
                                raised)
                if cert is not None:
                    return (f"sum-of-squares certificate of degree {d0 + raised} "
                            f"(Positivstellensatz{', with products' if products else ''}; "
                            "rational, checked exactly)")
    return None


def _shapes(parts: list) -> list | None:
    """The clause problems (``_problems``) of every part, or None when a part is not of the
    shape (decided here, in the caller: the child solves them as given)."""
    shapes = [_problems(p) for p in parts if p is not sympy.true]
    return shapes if shapes and all(s is not None for s in shapes) else None


def _suited_parts(formula, simplifier=None) -> list | None:
    """The clause problems of the simplified parts of a formula when every part is of the
    shape (``sos_suits``)."""
    from .simplify import simplified_parts
    try:
        return _shapes(simplified_parts(formula, simplifier))
    except ValueError:
        return None


def _shapes_proof(shapes: list, deadline: float) -> str | None:
    """The reason when every clause of every part has an exact SOS certificate, else None
    (no answer: never a counterexample)."""
    reasons = []
    for problems in shapes:
        for syms, ineqs, eqs in problems:
            r = _clause_proof(syms, ineqs, eqs, deadline)
            if r is None:
                return None
            reasons.append(r)
    return reasons[0] if len(reasons) == 1 else f"{len(reasons)} cases: {reasons[0]}"


def proved_by_sos(ob, timeout_s: float, simplifier=None, share: float = 1.0):
    """A PROVED ``Result`` (backend "sos") when every part of the obligation has an exact SOS
    certificate, found in a contained child within ``share`` of what is left of
    ``timeout_s`` once the solver's modules are loaded; else None."""
    from .base import Result, Verdict
    start = time.monotonic()
    shapes = _suited_parts(ob.closed_formula, simplifier) if timeout_s > 0.05 else None
    if shapes is None:
        return None
    reason = _contained_proof(shapes, start + timeout_s, share)
    if reason is None:
        return None
    return Result(ob.id, "sos", Verdict.PROVED, None, reason, time.monotonic() - start)


def part_proved_by_sos(part, timeout_s: float, share: float = 1.0) -> str | None:
    """The reason when one simplified part (``decide``'s) has an exact SOS certificate, found
    as ``proved_by_sos`` finds one; else None."""
    shapes = _shapes([part]) if timeout_s > 0.05 else None
    if shapes is None:
        return None
    return _contained_proof(shapes, time.monotonic() + timeout_s, share)


def _contained_proof(shapes: list, deadline: float, share: float) -> str | None:
    """``_shapes_proof`` in a contained child killed after ``share`` of the time left before
    ``deadline``.  The solver's modules are imported here first, once per process and only
    for a formula of the shape (the children forked after it start with them); the time
    they take is the obligation's, not the share's."""
    from .procs import contained_call
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if "clarabel" not in sys.modules and deadline - time.monotonic() < FIRST_IMPORT_S:
        return None        # the first import (0.3-0.8 s) could run past the worker's kill
    if not sos_available():
        return None
    left = share * (deadline - time.monotonic())
    if left <= 0.05:
        return None
    answer = contained_call(_shapes_proof, (shapes, time.monotonic() + left), left)
    return answer[1] if answer[0] == "ok" else None
