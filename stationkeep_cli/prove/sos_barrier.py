"""Barrier certificates by sum-of-squares programming, as *candidates* (issue 14, stage sos).

Optional: needs ``cvxpy`` with an open-source conic solver (``pip install skverify[sos]``:
cvxpy and Clarabel); without them the stage is skipped.  The program is numeric (floats); its
answer is never trusted: the certificate B is rounded to rationals (``rounded_polynomial``) and
``B <= 0`` becomes a candidate like any other, which invgen.py keeps only when the deciders prove
init -> B <= 0, the proof search proves it invariant in every mode and the conjunction implies
post.  A wrong rounded certificate is discarded there.

For ``init -> [x' = f & Q] post`` with init, post and Q conjunctions of comparisons, B of
degree 2 or 4 with (sigma: sums of squares, t: any polynomials, g >= 0 / e = 0 the atoms):

  init:    -B - sum sigma_i g_i - sum t_j e_j               is SOS   (B <= 0 on init)
  unsafe:  B - 1 - sum sigma_u u - sum sigma_k h_k - sum t_l q_l   is SOS  (B >= 1 on each
                                                      unsafe set u >= 0, a disjunct of the
                                                      negated post, inside the domain)
  flow:    lambda*B - L_f(B) - sum sigma_k h_k - sum t_l q_l  is SOS (B' <= lambda*B on Q)

for lambda in (0, 1); then B <= 0 is invariant (Gronwall) and implies post (Prajna and
Jadbabaie 2004; the convex condition B' <= lambda*B: Kong et al. 2013).

Parameters: where each lies in a box given by the context and enters the fields affinely, the
flow condition is imposed at the box's vertices for a B of the state alone (``vertex_problem``);
otherwise they are variables with zero derivative and their facts multipliers.  The programs
are one sparse linear system over the Gram matrices (``_Program``), solved by Clarabel; a
program whose cones exceed MAX_CONES unknowns is not solved.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import replace
from math import comb

import sympy

from ..maths.lie import atoms_nnf, lie_derivative
from ..maths.sos import monomials
from .invariant_candidates import Guess, Problem, rounded_polynomial

__all__ = ["sos_available", "sos_sets", "sos_target", "vertex_problem", "sos_guesses",
           "contained_sos_guesses"]

# state variables and parameters together (the parameters: variables with zero derivative)
MAX_VARIABLES = 9
# the largest Gram matrix (rows) of a program: a degree whose flow condition needs more is
# skipped (84: degree 6 in 6 variables; 8 variables at degree 4: 45)
MAX_GRAM = 90
# the unknowns in PSD cones of one program (the triangles of its Gram matrices): a larger one is
# not solved (Clarabel, measured on 2 loaded cores: 900 about 1 s; 1900 at 8 variables and 2300
# over 12 s, no certificate; 8500, minutes)
MAX_CONES = 1500
# the unsafe sets (disjuncts of the negated post) one program separates from init
MAX_UNSAFE_SETS = 8
# parameters in a box, affine in the fields: at most this many vertices (one flow condition each)
MAX_VERTICES = 16


def sos_available() -> bool:
    try:
        import cvxpy  # noqa: F401
    except ImportError:
        return False
    return True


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


_ONE = None      # the key of the constant part of a linear form


def _plus(out: dict, m: tuple, form: dict, scale: float = 1.0) -> None:
    """``out[m] += scale * form`` (linear forms: column -> coefficient, _ONE the constant)."""
    row = out.setdefault(m, {})
    for k, v in form.items():
        row[k] = row.get(k, 0.0) + scale * v


class _Program:
    """One SOS feasibility program over polynomials in ``xs``.  A polynomial is a dict
    monomial -> linear form over the program's unknowns (column -> float, ``_ONE`` the
    constant); the unknowns are the coefficients of free polynomials and the entries of Gram
    matrices (PSD).  The equations are assembled into one sparse system ``A z = b`` (cvxpy
    builds it in milliseconds; one scalar expression per coefficient took minutes at 6
    variables)."""

    def __init__(self, xs: tuple):
        self.xs = xs
        self.columns = 0
        self.blocks: list = []           # ("free", first column, size) | ("gram", first, side)
        self.rows: list = []             # linear forms that must vanish

    def known(self, p) -> dict:
        poly = sympy.Poly(sympy.expand(p), *self.xs)
        return {m: float(c) for m, c in poly.as_dict().items()}

    def free(self, d: int) -> dict:
        mons = monomials(len(self.xs), d)
        first = self.columns
        self.columns += len(mons)
        self.blocks.append(("free", first, len(mons)))
        return {m: {first + i: 1.0} for i, m in enumerate(mons)}

    def sos(self, d: int) -> dict:
        """A sum of squares of degree <= d (Gram matrix, PSD)."""
        half = monomials(len(self.xs), d // 2)
        k = len(half)
        first = self.columns
        self.columns += k * k
        self.blocks.append(("gram", first, k))
        out: dict = {}
        for i, a in enumerate(half):
            for j, b in enumerate(half):
                m = tuple(x + y for x, y in zip(a, b))
                _plus(out, m, {first + i + j * k: 1.0})       # column-major, as cp.vec
        return out

    @staticmethod
    def times(known: dict, unknown: dict) -> dict:
        out: dict = {}
        for a, c in known.items():
            for b, form in unknown.items():
                _plus(out, tuple(x + y for x, y in zip(a, b)), form, c)
        return out

    @staticmethod
    def add(*polys, scales: tuple = ()) -> dict:
        out: dict = {}
        for n, p in enumerate(polys):
            c = scales[n] if n < len(scales) else 1.0
            for m, form in p.items():
                _plus(out, m, form, c)
        return out

    @staticmethod
    def constant(m: tuple, c: float) -> dict:
        return {m: {_ONE: c}}

    def is_sos(self, p: dict, d: int) -> None:
        s = self.sos(d)
        diff = self.add(p, s, scales=(1.0, -1.0))
        self.rows += [form for form in diff.values() if form]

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

    @property
    def size(self) -> int:
        """The unknowns of the Gram matrices' triangles (the solver's PSD cones)."""
        return sum(side * (side + 1) // 2 for kind, _, side in self.blocks if kind == "gram")

    def solve(self):
        """The value of every column (a numpy vector) or None when infeasible (or larger than
        MAX_CONES: an interior-point solve of 8500 unknowns in cones took minutes)."""
        if self.size > MAX_CONES:
            return None
        import warnings

        import cvxpy as cp
        import numpy as np
        from scipy.sparse import coo_matrix
        parts, grams = [], []
        for kind, first, size in self.blocks:
            if kind == "free":
                parts.append(cp.Variable(size))
            else:
                Q = cp.Variable((size, size), PSD=True)
                grams.append(Q)
                parts.append(cp.vec(Q, order="F"))
        z = cp.hstack(parts)
        r, c, v, b = [], [], [], np.zeros(len(self.rows))
        for n, form in enumerate(self.rows):
            for k, x in form.items():
                if k is _ONE:
                    b[n] -= x
                elif x:
                    r.append(n)
                    c.append(k)
                    v.append(x)
        A = coo_matrix((v, (r, c)), shape=(len(self.rows), self.columns)).tocsr()
        problem = cp.Problem(cp.Minimize(0), [A @ z == b])
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")       # "inaccurate": the exact check decides
                problem.solve(solver=cp.CLARABEL)
        except (cp.error.SolverError, ValueError):
            return None
        if problem.status not in ("optimal", "optimal_inaccurate") or z.value is None:
            return None
        return z.value


def _certificate(problem: Problem, xs: tuple, d: int, dd: int, lam: int, sets: tuple):
    """B's float coefficients (monomial -> float) or None when the program is infeasible
    (``dd``: the degree of the flow condition, ``_flow_degree``)."""
    init, domains, unsafe = sets
    prog = _Program(xs)
    B = prog.free(d)
    zero = (0,) * len(xs)
    prog.is_sos(prog.add(B, prog.multiplied(init, d), scales=(-1.0, -1.0)), d)
    for bad in unsafe:
        for dom in domains:
            rest = prog.multiplied((list(bad[0]) + list(dom[0]), list(bad[1]) + list(dom[1])), d)
            prog.is_sos(prog.add(B, prog.constant(zero, -1.0), rest, scales=(1, 1, -1)), d)
    for o, dom in zip(problem.odes, domains):
        lie: dict = {}
        for m, form in B.items():
            if m == zero:
                continue
            mono = sympy.Mul(*[x ** k for x, k in zip(xs, m)])
            for mm, c in prog.known(lie_derivative(mono, o.field)).items():
                _plus(lie, mm, form, c)
        flow = prog.add(B, lie, prog.multiplied(dom, dd), scales=(lam, -1.0, -1.0))
        prog.is_sos(flow, dd)
    z = prog.solve()
    if z is None:
        return None
    out = {}
    for m, form in B.items():
        (k,) = form
        if abs(float(z[k])) > 1e-7:
            out[m] = float(z[k])
    return out


def _gram_size(n: int, d: int) -> int:
    """The side of the Gram matrix of an SOS of degree ``d`` in ``n`` variables."""
    return comb(n + d // 2, d // 2)


def _flow_degree(problem: Problem, xs: tuple, d: int) -> int:
    """The (even) degree of the flow condition for B of degree ``d``."""
    dd = d + max(1, max(sympy.Poly(sympy.sympify(v, strict=True), *xs).total_degree()
                        for o in problem.odes for v in o.field.values()) - 1)
    return dd + dd % 2


def _with_context(dom: tuple, context: tuple) -> tuple:
    return (list(dom[0]) + [g for g in context[0] if g not in dom[0]],
            list(dom[1]) + [e for e in context[1] if e not in dom[1]])


def sos_sets(problem: Problem) -> tuple | None:
    """(variables, init, domains, unsafe) of a problem in the shape of the programs -- state
    and parameters together at most MAX_VARIABLES, polynomial, conjunctions of comparisons,
    post without equations -- else None.  Cheap (no cvxpy): whether to start the stage."""
    xs = tuple(problem.state) + tuple(problem.parameters)
    if not problem.state or len(xs) > MAX_VARIABLES:
        return None
    try:
        init = _atoms(problem.init)
        unsafe = _unsafe_sets(problem.post)
        context = _atoms(problem.context)
        domains = [_atoms(o.domain) for o in problem.odes]
    except ValueError:
        return None
    if init is None or unsafe is None or context is None or any(d is None for d in domains):
        return None
    syms = set(xs)
    if any(not (sympy.sympify(p, strict=True).free_symbols <= syms)
           for p in init[0] + init[1] + context[0] + context[1]
           + [q for bad in unsafe for q in bad[0] + bad[1]]):
        return None
    if any(not (sympy.sympify(v, strict=True).free_symbols <= syms
                and o.domain.free_symbols <= syms) for o in problem.odes for v in o.field.values()):
        return None
    try:
        _flow_degree(problem, xs, 2)
    except sympy.PolynomialError:          # a field that is not polynomial
        return None
    domains = [_with_context(d, context) for d in domains]
    return xs, init, domains, unsafe


def _unsafe_sets(post) -> list | None:
    """The states outside ``post`` as a union of closed sets, each (inequalities g >= 0,
    equations e = 0): the disjuncts of the negation's DNF, their strict atoms closed (a
    barrier B >= 1 on the closure is one on the set).  None when that is not a few
    conjunctions of comparisons (a disjunct with !=, more than MAX_UNSAFE_SETS)."""
    bad = atoms_nnf(sympy.Not(post))
    if bad is sympy.false:
        return None
    if len(bad.atoms(sympy.core.relational.Relational)) > 2 * MAX_UNSAFE_SETS:
        return None
    dnf = sympy.to_dnf(bad, simplify=False)
    terms = sympy.Or.make_args(dnf)
    if len(terms) > MAX_UNSAFE_SETS:
        return None
    out = []
    for t in terms:
        sets = _atoms(t)
        if sets is None:
            return None
        out.append(sets)
    return out


def vertex_problem(problem: Problem) -> Problem | None:
    """The problem with its parameters at the vertices of their box, one ODE per vertex, or
    None: when every parameter has a lower and an upper bound in the context, occurs nowhere
    but in the fields and there affinely (total degree <= 1 in the parameters), and there are at
    most MAX_VERTICES vertices.  Then for a B(x) of the state alone, L_f(B) is affine in the
    parameters at each x, so ``L_f(B) <= lambda*B`` on the box holds iff it holds at every
    vertex: a robust barrier over the box from programs in the state alone (a candidate,
    still proved with the parameters' facts as context)."""
    ps = tuple(problem.parameters)
    if not ps or 2 ** len(ps) > MAX_VERTICES:
        return None
    bounds = _parameter_box(problem.context, ps)
    if bounds is None:
        return None
    pset = set(ps)
    if (problem.post.free_symbols | set().union(*[o.domain.free_symbols for o in problem.odes])) \
            & pset:
        return None
    try:
        if any(sympy.Poly(v, *ps).total_degree() > 1 for o in problem.odes
               for v in o.field.values()):
            return None
    except sympy.PolynomialError:
        return None
    args = sympy.And.make_args(problem.init)
    if any(a.free_symbols & pset and not a.free_symbols <= pset for a in args):
        return None                        # an atom of init mixes state and parameters
    init = [a for a in args if not (a.free_symbols & pset)]
    odes = tuple(replace(o, field={x: sympy.expand(v.xreplace(dict(zip(ps, corner))))
                                   for x, v in o.field.items()}, context=sympy.true)
                 for o in problem.odes
                 for corner in itertools.product(*[bounds[p] for p in ps]))
    return replace(problem, odes=odes, init=sympy.And(*init), context=sympy.true,
                   parameters=())


def _parameter_box(context, ps: tuple) -> dict | None:
    """p -> (lower, upper) rationals from the context's atoms ``c*p + d >= 0``, or None when
    some parameter lacks a bound (or an atom over parameters is not such a bound)."""
    atoms = _atoms(context)
    if atoms is None or atoms[1]:
        return None
    lo: dict = {}
    hi: dict = {}
    for g in atoms[0]:
        fs = g.free_symbols
        if len(fs) != 1 or not (fs <= set(ps)):
            return None
        (p,) = fs
        poly = sympy.Poly(g, p)
        if poly.degree() != 1:
            return None
        c, d = poly.all_coeffs()
        if not (c.is_Rational and d.is_Rational):
            return None
        bound = -d / c
        if c > 0:
            lo[p] = max(lo.get(p, bound), bound)
        else:
            hi[p] = min(hi.get(p, bound), bound)
    if any(p not in lo or p not in hi or lo[p] > hi[p] for p in ps):
        return None
    return {p: (lo[p], hi[p]) if lo[p] != hi[p] else (lo[p],) for p in ps}


def sos_target(problem: Problem) -> tuple | None:
    """(the problem the programs are written for, its sos_sets): the vertex problem where
    there is one (smaller: B in the state alone), else the problem itself; None outside the
    shape."""
    vertices = vertex_problem(problem)
    if vertices is not None:
        sets = sos_sets(vertices)
        if sets is not None:
            return vertices, sets
    sets = sos_sets(problem)
    return None if sets is None else (problem, sets)


def sos_guesses(problem: Problem, degrees: tuple = (2, 4), deadline: float | None = None,
                target: tuple | None = None) -> list:
    """Stage sos: ``B <= 0`` for rounded SOS barrier certificates ([] when cvxpy is missing or
    the problem is outside the shape, ``sos_target``).  Parameters in a box that enter the
    fields affinely: the box's vertices (``vertex_problem``); other parameters are variables
    with zero derivative (a robust barrier B(x, p): Prajna and Jadbabaie 2004), their facts
    (the context) multipliers of every condition.  A degree whose largest Gram matrix has more
    than MAX_GRAM rows is skipped; no new program after ``deadline`` (time.monotonic()).
    ``target``: ``sos_target(problem)`` when the caller has it."""
    target = target or sos_target(problem)
    if target is None or not sos_available():
        return []
    problem, (xs, init, domains, unsafe) = target
    for d in degrees:
        dd = _flow_degree(problem, xs, d)
        if _gram_size(len(xs), dd) > MAX_GRAM:
            return []
        for lam in (0, 1):
            if deadline is not None and time.monotonic() > deadline:
                return []
            try:
                coeffs = _certificate(problem, xs, d, dd, lam, (init, domains, unsafe))
            except (sympy.PolynomialError, ImportError):
                return []
            if coeffs:
                return _rounded_guesses(coeffs, xs, d, lam)
    return []


def _rounded_guesses(coeffs: dict, xs: tuple, d: int, lam: int) -> list:
    top = max(abs(c) for c in coeffs.values())
    scaled = {m: c / top for m, c in coeffs.items()}
    out = []
    for grid in (1024, 16):          # the finer first: the coarse one fails more often
        B = rounded_polynomial(scaled, xs, grid=grid)
        if B.free_symbols:
            out.append(Guess(sympy.Le(B, 0, evaluate=False),
                             f"SOS barrier certificate of degree {d} (B' <= {lam}*B; numeric, "
                             f"rounded to multiples of 1/{grid})", "sos"))
    return out


def contained_sos_guesses(problem: Problem, seconds: float,
                          target: tuple | None = None) -> tuple:
    """(guesses, note): :func:`sos_guesses` in a contained child killed after ``seconds``
    (a conic solve cannot be stopped from inside; the note says when it was cut off);
    ``target``: ``sos_target(problem)`` when the caller has it."""
    from ..backends import procs
    out = procs.contained_call(sos_guesses, (problem, (2, 4), time.monotonic() + seconds,
                                             target), seconds)
    if out[0] == "ok":
        return out[1], ""
    if out[0] == "timeout":
        return [], f"stage sos: no certificate within {seconds:.1f} s"
    return [], f"stage sos: {out[1]}"
