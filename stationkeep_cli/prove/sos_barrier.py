"""Barrier certificates by sum-of-squares programming, as *candidates* (issue 14, stage 4).

Optional: needs ``cvxpy`` with an open-source conic solver (``pip install skverify[sos]``:
cvxpy and Clarabel); without them the stage is skipped.  The program is numeric (floats); its
answer is never trusted: the certificate B is rounded to rationals (``rounded_polynomial``) and
``B <= 0`` becomes a candidate like any other, which invgen.py keeps only when the deciders prove
init -> B <= 0, the proof search proves it invariant in every mode and the conjunction implies
post.  A wrong rounded certificate is discarded there.

For ``init -> [x' = f & Q] post`` with init, post and Q conjunctions of comparisons, B of
degree 2 or 4 with (sigma: sums of squares, t: any polynomials, g >= 0 / e = 0 the atoms):

  init:    -B - sum sigma_i g_i - sum t_j e_j               is SOS   (B <= 0 on init)
  unsafe:  B - 1 - sigma u - sum sigma_k h_k - sum t_l q_l  is SOS   (B >= 1 where u >= 0, u
                                                                        the violation of one
                                                                        atom of post)
  flow:    lambda*B - L_f(B) - sum sigma_k h_k - sum t_l q_l  is SOS (B' <= lambda*B on Q)

for lambda in (0, 1); then B <= 0 is invariant (Gronwall) and implies post.
"""
from __future__ import annotations

import itertools

import sympy

from ..maths.lie import atoms_nnf, lie_derivative
from .invariant_candidates import Guess, Problem, rounded_polynomial

__all__ = ["sos_available", "sos_guesses"]

MAX_VARIABLES = 4


def sos_available() -> bool:
    try:
        import cvxpy  # noqa: F401
    except ImportError:
        return False
    return True


def _monomials(n: int, d: int) -> list:
    return [m for k in range(d + 1) for m in itertools.product(range(k + 1), repeat=n)
            if sum(m) == k]


def _atoms(f) -> tuple | None:
    """(inequalities g >= 0, equations e = 0) of a conjunction of comparisons, else None."""
    if f is sympy.true:
        return [], []
    g = atoms_nnf(f)
    ineq, eqs = [], []
    for a in sympy.And.make_args(g):
        if not isinstance(a, sympy.core.relational.Relational) or a.rel_op == "!=":
            return None
        p = a.lhs
        if a.rel_op == "==":
            eqs.append(p)
        else:
            ineq.append(p if a.rel_op in (">", ">=") else -p)
    return ineq, eqs


class _Program:
    """One SOS feasibility program over polynomials in ``xs`` (coefficient dicts)."""

    def __init__(self, xs: tuple):
        import cvxpy as cp
        self.cp = cp
        self.xs = xs
        self.constraints: list = []

    def known(self, p) -> dict:
        poly = sympy.Poly(sympy.expand(p), *self.xs)
        return {m: float(c) for m, c in poly.as_dict().items()}

    def free(self, d: int) -> dict:
        mons = _monomials(len(self.xs), d)
        v = self.cp.Variable(len(mons))
        return {m: v[i] for i, m in enumerate(mons)}

    def sos(self, d: int) -> dict:
        """A sum of squares of degree <= d (Gram matrix, PSD)."""
        half = _monomials(len(self.xs), d // 2)
        Q = self.cp.Variable((len(half), len(half)), PSD=True)
        out: dict = {}
        for i, a in enumerate(half):
            for j, b in enumerate(half):
                m = tuple(x + y for x, y in zip(a, b))
                out[m] = out.get(m, 0) + Q[i, j]
        return out

    @staticmethod
    def times(known: dict, unknown: dict) -> dict:
        out: dict = {}
        for a, c in known.items():
            for b, v in unknown.items():
                m = tuple(x + y for x, y in zip(a, b))
                out[m] = out.get(m, 0) + c * v
        return out

    @staticmethod
    def add(*polys) -> dict:
        out: dict = {}
        for p in polys:
            for m, v in p.items():
                out[m] = out.get(m, 0) + v
        return out

    def is_sos(self, p: dict, d: int) -> None:
        s = self.sos(d)
        for m in set(p) | set(s):
            self.constraints.append(p.get(m, 0) == s.get(m, 0))

    def multiplied(self, atoms: tuple, d: int) -> dict:
        """sum sigma_i g_i + sum t_j e_j of degree <= d."""
        ineq, eqs = atoms
        parts = []
        for g in ineq:
            k = sympy.Poly(g, *self.xs).total_degree()
            if d - k >= 0:
                parts.append(self.times(self.known(g), self.sos(2 * ((d - k) // 2))))
        for e in eqs:
            k = sympy.Poly(e, *self.xs).total_degree()
            if d - k >= 0:
                parts.append(self.times(self.known(e), self.free(d - k)))
        return self.add(*parts)


def _certificate(problem: Problem, xs: tuple, d: int, lam: int, sets: tuple):
    """B's float coefficients (monomial -> float) or None when the program is infeasible."""
    init, domains, unsafe = sets
    prog = _Program(xs)
    cp = prog.cp
    B = prog.free(d)
    neg = {m: -v for m, v in B.items()}
    dd = d + max(1, max(sympy.Poly(sympy.sympify(v, strict=True), *xs).total_degree()
                        for o in problem.odes for v in o.field.values()) - 1)
    dd += dd % 2
    prog.is_sos(prog.add(neg, {m: -v for m, v in prog.multiplied(init, d).items()}), d)
    for u in unsafe:
        for dom in domains:
            rest = prog.multiplied(([u] + list(dom[0]), dom[1]), d)
            prog.is_sos(prog.add(B, {(0,) * len(xs): -1},
                                 {m: -v for m, v in rest.items()}), d)
    for o, dom in zip(problem.odes, domains):
        lie = {}
        for m, v in B.items():
            mono = sympy.Mul(*[x ** k for x, k in zip(xs, m)])
            for mm, c in prog.known(lie_derivative(mono, o.field)).items() if m != (0,) * len(xs) \
                    else ():
                lie[mm] = lie.get(mm, 0) + c * v
        flow = prog.add({m: lam * v for m, v in B.items()}, {m: -v for m, v in lie.items()},
                        {m: -v for m, v in prog.multiplied(dom, dd).items()})
        prog.is_sos(flow, dd)
    problem_ = cp.Problem(cp.Minimize(0), prog.constraints)
    import warnings
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")       # "inaccurate": the exact check decides
            problem_.solve(solver=cp.CLARABEL)
    except (cp.error.SolverError, ValueError):
        return None
    if problem_.status not in ("optimal", "optimal_inaccurate"):
        return None
    return {m: float(v.value) for m, v in B.items() if abs(float(v.value)) > 1e-7}


def sos_guesses(problem: Problem, degrees: tuple = (2, 4)) -> list:
    """Stage 4: ``B <= 0`` for rounded SOS barrier certificates ([] when cvxpy is missing or
    the problem is outside the shape: polynomial, no parameters, conjunctions of comparisons,
    at most MAX_VARIABLES state variables)."""
    xs = tuple(problem.state)
    if not sos_available() or not xs or len(xs) > MAX_VARIABLES or problem.parameters:
        return []
    init = _atoms(problem.init)
    post = _atoms(problem.post)
    domains = [_atoms(o.domain) for o in problem.odes]
    if init is None or post is None or any(d is None for d in domains) or post[1]:
        return []
    syms = set(xs)
    if any(not (sympy.sympify(p, strict=True).free_symbols <= syms)
           for p in init[0] + init[1] + post[0]):
        return []
    unsafe = [-g for g in post[0]]            # post g >= 0 is violated where -g >= 0 (> 0)
    out = []
    for d in degrees:
        for lam in (0, 1):
            try:
                coeffs = _certificate(problem, xs, d, lam, (init, domains, unsafe))
            except (sympy.PolynomialError, ImportError):
                return out
            if coeffs:
                top = max(abs(c) for c in coeffs.values())
                scaled = {m: c / top for m, c in coeffs.items()}
                for grid in (16, 1024):
                    B = rounded_polynomial(scaled, xs, grid=grid)
                    if B.free_symbols:
                        out.append(Guess(sympy.Le(B, 0, evaluate=False),
                                         f"SOS barrier certificate of degree {d} (B' <= "
                                         f"{lam}*B; numeric, rounded to multiples of "
                                         f"1/{grid})", "sos"))
                return out
    return out
    return out
