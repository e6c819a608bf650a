"""Stages "lyapunov" and "equilibria" of invariant generation (invgen.py): sublevel sets of
quadratic Lyapunov functions of the linearisations at equilibria.  Stage "lyapunov" (cheap,
early): the origin with Q = I, its level sets through init.  Stage "equilibria" (late, after
the factors and spaces: queries and an equation solve), as follows.

For an equilibrium e of a mode's field f (f(e) = 0, found exactly: the rational solutions of
the polynomial system, in a contained child with a hard limit) with Jacobian A = Df(e), the
Lyapunov equation A^T P + P A = -Q (Q positive definite: the identity, then weighted
diagonals) is solved exactly over QQ; when A is Hurwitz, P is positive definite and
V = (x - e)^T P (x - e) decreases near e, so small enough sublevel sets ``V <= c`` are
invariant (Lyapunov's indirect method; Khalil, "Nonlinear Systems", 3rd ed., Thm 4.7 and
Sect. 8.2 on estimating the region of attraction by such level sets).  The level must contain
init and avoid the unsafe states (not post): the candidates are ``V <= c`` for c the max of V
over init (suggested), ``V < m`` for m the min of V over the unsafe states (suggested), and a
level between the two -- the tighter levels are invariant more often, the wider ones imply
post more often (as in Lyapunov-based invariant and barrier generation, e.g. Sankaranarayanan,
Chen and Abraham, "Lyapunov function synthesis using Handelman representations", 2013).
Constant parameters are fixed at a model of init to build V (V then mentions none of them; the
proof search proves it for every value init allows).  Everything here is a suggestion only:
invgen.py proves each candidate exactly or drops it.
"""
from __future__ import annotations

import time
from typing import Mapping

import sympy

from ..spec.formula import to_infix
from .invariant_candidates import Guess, Problem, level_guesses, suggested_upper_levels

__all__ = ["lyapunov_quadratic", "lyapunov_guesses", "equilibria_guesses",
           "rational_equilibria", "unsafe_levels", "MAX_EQUILIBRIA"]

# the equilibria per mode whose linearisations are tried (stable ones, nearest init first)
MAX_EQUILIBRIA = 2
# the hard limit of the search for a mode's rational equilibria (a contained child; at most
# half of what is left of the stage)
EQUILIBRIA_SECONDS = 3.0
# the weight of one coordinate in the other choices of Q (diag(1, .., W, .., 1)), tried on
# systems of at most WEIGHTED_VARIABLES variables
WEIGHT = 10
WEIGHTED_VARIABLES = 3
MAX_VARIABLES = 7
# the most seconds the stage spends on its levels' queries (past it: no new quadratic)
STAGE_SECONDS = 6.0


def lyapunov_quadratic(fld: Mapping, variables: tuple, at: Mapping | None = None,
                       weights: tuple | None = None, definite: bool = False):
    """V = (x - e)^T P (x - e) with A^T P + P A = -Q, A the Jacobian of ``fld`` at ``at`` (the
    origin by default; it must be an equilibrium), Q = diag(``weights``) (the identity by
    default), solved exactly over QQ.  None when ``at`` is no equilibrium, A is not rational,
    the equation has no unique symmetric solution or (with ``definite``) P is not positive
    definite."""
    n = len(variables)
    if n == 0 or n > MAX_VARIABLES:
        return None
    point = {x: (at or {}).get(x, sympy.Integer(0)) for x in variables}
    rhs = {x: sympy.sympify(fld.get(x, 0), strict=True) for x in variables}
    if any(sympy.expand(rhs[x].subs(point)) != 0 for x in variables):
        return None
    A = sympy.Matrix(n, n, lambda i, j: sympy.diff(rhs[variables[i]], variables[j]).subs(point))
    if any(not a.is_Rational for a in A):
        return None
    P = _lyapunov_solution(A, sympy.diag(*(weights or (1,) * n)))
    if P is None or (definite and not all(P[:k, :k].det() > 0 for k in range(1, n + 1))):
        return None
    d = sympy.Matrix([x - point[x] for x in variables])
    V = sympy.expand((d.T * P * d)[0, 0])
    return V if V.free_symbols else None


def _lyapunov_solution(A, Q):
    """The symmetric P with A^T P + P A = -Q (exact), or None."""
    n = A.shape[0]
    ps = sympy.symbols(f"_p0:{n * (n + 1) // 2}")
    it = iter(ps)
    P = sympy.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            P[i, j] = P[j, i] = next(it)
    sol = sympy.solve(list(A.T * P + P * A + Q), ps, dict=True)
    if len(sol) != 1 or len(sol[0]) != len(ps):
        return None
    return P.subs(sol[0])


def rational_equilibria(fld: Mapping, variables: tuple, seconds: float = EQUILIBRIA_SECONDS):
    """The rational points where every right-hand side vanishes (finitely many solved for; a
    positive-dimensional set of equilibria gives none), found in a contained child killed
    after ``seconds``; [] when none is found in time."""
    from ..backends import procs
    polys = [sympy.expand(fld.get(x, 0)) for x in variables]
    out = procs.contained_call(_solved, (polys, tuple(variables)), seconds)
    return out[1] if out[0] == "ok" else []


def _solved(polys: list, variables: tuple) -> list:
    """The rational solutions of ``polys = 0`` (runs in the contained child)."""
    try:
        sols = sympy.solve(polys, list(variables), dict=True)
    except (NotImplementedError, sympy.PolynomialError, ValueError):
        return []
    return [s for s in sols if len(s) == len(variables) and all(
        sympy.sympify(v, strict=True).is_Rational for v in s.values())]


def _model(problem: Problem, symbols: tuple, timeout_s: float) -> dict | None:
    """Rational values of ``symbols`` at a model of init (a point to build candidates at)."""
    from ..backends.queries import satisfiable
    if not symbols:
        return {}
    m = satisfiable(sympy.And(problem.context, problem.init), timeout_s, terms=symbols)
    if m.status != "sat":
        return None
    out = {}
    for s, v in zip(symbols, m.terms):
        if not v.is_Rational:
            v = sympy.nsimplify(sympy.N(v, 12), rational=True)
        out[s] = sympy.Rational(v)
    return out


def unsafe_levels(problem: Problem, V, timeout_s: float = 2.0,
                  deadline: float | None = None) -> list:
    """Levels m suggested (by queries, never trusted; none after ``deadline``) with V >= m on
    the unsafe states: those of the post's domain, and of the context, outside post."""
    unsafe = sympy.And(problem.post_domain, sympy.Not(problem.post))
    return [-c for c in suggested_upper_levels(-V, unsafe, problem.context, timeout_s, deadline)
            if c is not None and c.is_real]


def _levels(problem: Problem, V, text: str, timeout_s: float = 2.0,
            deadline: float | None = None) -> list:
    """The candidates of one definite quadratic: ``V <= c`` (c over init), ``V <= (c + m)/2``
    and ``V < m`` (m under the unsafe states); each query of the levels' search within
    ``timeout_s``, none after ``deadline``."""
    through = [g for g in level_guesses(problem, V, text, "equilibria", timeout_s=timeout_s,
                                        deadline=deadline, signs=(1,))
               if isinstance(g.formula, sympy.LessThan)]
    uppers = [g.formula.rhs for g in through if g.formula.rhs.is_Rational]
    between, under = [], []
    for m in unsafe_levels(problem, V, timeout_s, deadline):
        if not m.is_Rational or m <= 0:
            continue
        under.append(Guess(sympy.Lt(V, m, evaluate=False),
                           f"{text}, level under the unsafe states (their min >= "
                           f"{to_infix(m)})", "equilibria"))
        between += [Guess(sympy.Le(V, (c + m) / 2, evaluate=False),
                          f"{text}, level between init's max {to_infix(c)} and the unsafe "
                          f"states' min {to_infix(m)}", "equilibria") for c in uppers if c < m]
    return through + between + under


def _quadratics(fld: Mapping, state: tuple, near: dict | None, seconds: float) -> list:
    """(V, where, Q) for the linearisations at up to MAX_EQUILIBRIA stable rational
    equilibria nearest ``near`` other than the origin (sought for ``seconds`` at most), with
    Q = I and the weighted diagonals, then at the origin (when stable) with the weighted
    diagonals."""
    out = []
    n = len(state)
    weights = [(1,) * n] + ([tuple(WEIGHT if i == k else 1 for i in range(n))
                             for k in range(n)] if n <= WEIGHTED_VARIABLES else [])
    points = [e for e in rational_equilibria(fld, state, seconds)
              if any(e[x] != 0 for x in state)]
    if near:
        points.sort(key=lambda e: sum((e[x] - near.get(x, 0)) ** 2 for x in state))
    used = 0
    for e in points:
        found = [(V, w) for w in weights
                 if (V := lyapunov_quadratic(fld, state, at=e, weights=w, definite=True))]
        if found:
            used += 1
            where = ", ".join(f"{x} = {to_infix(e[x])}" for x in state)
            out += [(V, f"the equilibrium {where}", _q_text(w)) for V, w in found]
        if used >= MAX_EQUILIBRIA:
            break
    out += [(V, "the origin", _q_text(w)) for w in weights
            if (V := lyapunov_quadratic(fld, state, weights=w, definite=True))]
    return out


def _q_text(weights: tuple) -> str:
    return f"diag{weights}" if any(k != 1 for k in weights) else "I"


def lyapunov_guesses(problem: Problem, deadline: float | None = None) -> list:
    """Stage "lyapunov": the level sets through init of each mode's Lyapunov quadratic at the
    origin with Q = I (not necessarily definite; the cheap one, before the factors); their
    level queries none after ``deadline`` (time.monotonic())."""
    out = []
    params = set(problem.parameters)
    for o in problem.odes:
        if params and any(sympy.sympify(v, strict=True).free_symbols & params
                          for v in o.field.values()):
            continue
        V = lyapunov_quadratic(o.field, tuple(problem.state))
        if V is None:
            continue
        where = f"mode {o.mode}" if o.mode else "the ODE"
        out += level_guesses(problem, V, f"Lyapunov quadratic {to_infix(V)} of {where}'s "
                             "linearisation (A^T P + P A = -I over QQ)", "lyapunov",
                             deadline=deadline)
    return out


def equilibria_guesses(problem: Problem, deadline: float | None = None) -> list:
    """Stage "equilibria" (late: dearer, after the factors and the spaces): the level sets
    (``_levels``) of the Lyapunov quadratics at other equilibria and with other Q
    (``_quadratics``); parameters fixed at a model of init to build them.  The stage takes at
    most STAGE_SECONDS (and nothing past ``deadline``, time.monotonic()): no new quadratic's
    levels are sought after that, each query of their search a share of it."""
    out, seen = [], set()
    end = time.monotonic() + STAGE_SECONDS
    end = end if deadline is None else min(end, deadline)
    timeout_s = max(0.2, min(1.0, (end - time.monotonic()) / 12))
    state = tuple(problem.state)
    params = tuple(problem.parameters)
    values = _model(problem, params + state, timeout_s)
    if values is None:
        return out
    fixed = {p: values[p] for p in params}
    near = {x: values[x] for x in state}
    for o in problem.odes:
        fld = {x: sympy.sympify(o.field.get(x, 0), strict=True).subs(fixed) for x in state}
        if any(v.free_symbols - set(state) for v in fld.values()):
            continue
        where = f"mode {o.mode}" if o.mode else "the ODE"
        seconds = min(EQUILIBRIA_SECONDS, max(0.0, end - time.monotonic()) / 2)
        for V, at, Q in _quadratics(fld, state, near, seconds):
            if V in seen or time.monotonic() > end:
                continue
            seen.add(V)
            text = (f"Lyapunov quadratic {to_infix(V)} of {where}'s linearisation at {at} "
                    f"(A^T P + P A = -{Q} over QQ" + (", parameters at a point of init)"
                                                     if fixed else ")"))
            out += _levels(problem, V, text, timeout_s=timeout_s, deadline=end)
    return out
