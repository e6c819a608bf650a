"""The candidates of invariant generation (invgen.py), cheap first: atoms of init, post and the
domains with both signs; level sets of first integrals through init; Darboux polynomials;
(Lyapunov quadratics: lyapunov_candidates.py); numeric certificates rounded to
rationals.  Nothing here is trusted: each candidate is a formula that invgen.py proves (init
implies it, it is invariant) or discards.  The levels ``max over init`` are exact where init fixes
the polynomial's value, else suggested by in-process queries (backends/queries).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Mapping

import sympy
from sympy.logic.boolalg import Boolean

from ..maths.lie import atoms_nnf
from ..spec.formula import to_infix

__all__ = ["Problem", "Guess", "atom_guesses", "factor_guesses", "space_guesses", "level_guesses", "init_bound_levels",
           "darboux_results", "integral_polynomials", "darboux_guesses", "suggested_upper_levels",
           "rounded_polynomial", "normal_form", "known_atoms"]


@dataclass(frozen=True)
class Problem:
    """``init -> [{ODE_1 ++ ... ++ ODE_n}*] post``.  Each ODE (invariance.ODE) carries its domain
    (with what holds throughout, e.g. coherence), the constant facts as context, its ring and
    invariant ideal.  ``post_domain``: what holds with the invariant where post is checked (one
    ODE: its domain; a loop: true).  ``state``: the symbols some ODE changes; ``constants``:
    exact values of named constants (Darboux search); ``parameters``: the other constant symbols;
    ``equalities``/``positive``: coherence equations and positive symbols (polynomial forms of
    rational integrals)."""

    odes: tuple
    init: Boolean
    post: Boolean
    context: Boolean = sympy.true
    post_domain: Boolean = sympy.true
    state: tuple = ()
    constants: Mapping = field(default_factory=dict)
    parameters: tuple = ()
    equalities: tuple = ()
    positive: tuple = ()


@dataclass(frozen=True)
class Guess:
    """A candidate conjunct and how it was found."""

    formula: Boolean
    found_by: str
    stage: str


def _atoms(f) -> list:
    """The comparisons of a formula in normal form ``p ~ 0``."""
    if f is sympy.true or f is sympy.false:
        return []
    try:
        g = atoms_nnf(f)
    except ValueError:
        return []
    return sorted(g.atoms(sympy.core.relational.Relational), key=sympy.default_sort_key)


def normal_form(f):
    """A formula's normal form (``p ~ 0``, p expanded), to compare candidates."""
    try:
        return atoms_nnf(f)
    except ValueError:
        return f


def known_atoms(domain) -> set:
    """The atoms a domain gives at once: its conjuncts, the signs of its equations, the weak
    forms of its strict comparisons (all in normal form)."""
    out = set()
    for a in sympy.And.make_args(normal_form(domain)):
        if not isinstance(a, sympy.core.relational.Relational):
            continue
        out.add(a)
        p = a.lhs
        if a.rel_op == "==":
            out |= {sympy.Le(p, 0, evaluate=False), sympy.Ge(p, 0, evaluate=False)}
        elif a.rel_op == ">":
            out.add(sympy.Ge(p, 0, evaluate=False))
        elif a.rel_op == "<":
            out.add(sympy.Le(p, 0, evaluate=False))
    return out


def _both_signs(p) -> list:
    p = sympy.expand(p)
    if not p.free_symbols:
        return []
    return [sympy.Le(p, 0, evaluate=False), sympy.Ge(p, 0, evaluate=False)]


def atom_guesses(problem: Problem) -> list:
    """Stage 1: post and init as they are, the atoms of init, post and the domains, and both
    signs of their polynomials."""
    out = []
    sources = [("postcondition", problem.post), ("precondition", problem.init)]
    sources += [(f"domain of {o.mode or 'the ODE'}", o.domain) for o in problem.odes]
    for what, f in sources[:2]:            # the whole formula (a disjunction, say) first
        if f not in (sympy.true, sympy.false) and len(_atoms(f)) > 1:
            out.append(Guess(f, f"the {what} itself", "atoms"))
    for what, f in sources:
        for a in _atoms(f):
            out.append(Guess(a, f"an atom of the {what}", "atoms"))
            for s in _both_signs(a.lhs):
                out.append(Guess(s, f"a sign of an atom's polynomial of the {what}", "atoms"))
    return out


# the factors that stage "factors" turns into candidates (smallest first)
MAX_FACTORS = 12


def _factors(p, state: set) -> list:
    """The irreducible factors over QQ of a polynomial that mention the state (none when p is
    not a polynomial)."""
    p = sympy.expand(p)
    if not p.free_symbols & state:
        return []
    try:
        _, factors = sympy.factor_list(p)
    except (sympy.PolynomialError, NotImplementedError):
        return []
    return [sympy.expand(f) for f, _ in factors if f.free_symbols & state]


def factor_guesses(problem: Problem) -> list:
    """Stage "factors" (after Pegasus: Sogokon, Mitsch, Tan, Cordwell & Platzer, "Pegasus:
    sound continuous invariant generation", FMSD 2021): the sign conditions ``p >= 0``,
    ``p <= 0``, ``p > 0``, ``p < 0`` of the irreducible factors p of the right-hand sides and
    of the Lie derivatives of the atoms of post, init and the domains -- where the flow of a
    variable or of an atom changes direction; at most MAX_FACTORS polynomials, lowest degree
    first."""
    from ..maths.lie import lie_derivative
    state = set(problem.state)
    found: dict = {}
    sources = [(f"the right-hand side of {x}'", rhs, o) for o in problem.odes
               for x, rhs in o.field.items() if x in state]
    atoms = [a for f in (problem.post, problem.init) for a in _atoms(f)]
    atoms += [a for o in problem.odes for a in _atoms(o.domain)]
    for a in dict.fromkeys(atoms):
        for o in problem.odes:
            sources.append((f"the Lie derivative of {to_infix(a.lhs)}",
                            lie_derivative(a.lhs, o.field), o))
    for what, p, _ in sources:
        for f in _factors(p, state):
            lead = sympy.Poly(f, *sorted(f.free_symbols, key=str)).LC()
            found.setdefault(f if lead > 0 else sympy.expand(-f), what)
    known = {sympy.expand(a.lhs) for a in atoms}
    polys = [p for p in found if p not in known and -p not in known]
    polys.sort(key=lambda p: (sympy.Poly(p, *sorted(p.free_symbols, key=str)).total_degree(),
                              len(sympy.Add.make_args(p)), sympy.default_sort_key(p)))
    out = []
    for p in polys[:MAX_FACTORS]:
        how = f"a factor {to_infix(p)} of {found[p]}"
        out += [Guess(rel(p, 0, evaluate=False), how, "factors")
                for rel in (sympy.Ge, sympy.Le, sympy.Gt, sympy.Lt)]
    return out


def _equalities(init) -> dict:
    """The equations ``x = t`` of init's top-level conjuncts (x a symbol, t free of x)."""
    subs: dict = {}
    for a in sympy.And.make_args(init):
        if isinstance(a, sympy.Eq):
            for x, t in ((a.lhs, a.rhs), (a.rhs, a.lhs)):
                if isinstance(x, sympy.Symbol) and x not in subs and x not in t.free_symbols:
                    subs[x] = t
                    break
    for _ in range(len(subs)):
        subs = {x: sympy.expand(t.subs(subs)) for x, t in subs.items()}
    return subs


def init_bound_levels(W, init) -> list:
    """Exact levels c with init -> W <= c suggested by init's own comparisons: W = a*e + k with
    a > 0 a number and e <= 0 (or e < 0) a conjunct of init gives k."""
    out = []
    for atom in sympy.And.make_args(init):
        if isinstance(atom, (sympy.StrictLessThan, sympy.LessThan)):
            e = sympy.expand(atom.lhs - atom.rhs)
        elif isinstance(atom, (sympy.StrictGreaterThan, sympy.GreaterThan)):
            e = sympy.expand(atom.rhs - atom.lhs)
        else:
            continue
        lead = next((t for t in sympy.Add.make_args(e) if not t.is_number), None)
        if lead is None:
            continue
        coeff, mono = lead.as_coeff_Mul()
        a = sympy.expand(W).coeff(mono) / coeff if coeff != 0 else 0
        if a.is_number and a > 0:
            k = sympy.expand(W - a * e)
            if k.is_number and k.is_real:
                out.append(k)
    return out


def _rational_above(v, den: int = 1000) -> sympy.Rational | None:
    """A rational >= v with denominator ``den`` (v an exact real number)."""
    try:
        return sympy.Rational(sympy.ceiling(sympy.nsimplify(v) * den), den) \
            if not v.is_Rational else v
    except (TypeError, ValueError):
        return None


def suggested_upper_levels(W, start, context, timeout_s: float,
                           deadline: float | None = None) -> list:
    """Upper levels of W over ``start`` suggested by queries (never trusted): the value at a
    model, climbing while a model with a larger value exists, then an upper bound by
    doubling and bisection.  [] when no model is found.  With ``deadline``
    (time.monotonic()): no query after it (the best level so far, if any)."""
    from ..backends.queries import satisfiable
    hyp = sympy.And(context, start)

    def ask(f, terms=()):
        left = timeout_s if deadline is None else min(timeout_s, deadline - time.monotonic())
        return satisfiable(f, left, terms=terms) if left > 0.05 else None

    m = ask(hyp, (W,))
    if m is None or m.status != "sat":
        return []
    low = m.terms[0]
    for _ in range(4):
        m = ask(sympy.And(hyp, W > low), (W,))
        if m is not None and m.status == "unsat":
            return [low]                              # the maximum, attained
        if m is None or m.status != "sat":
            return [_rational_above(low)] if low.is_real else []
        low = m.terms[0]
    low = _rational_above(low) or sympy.Integer(0)
    gap = max(sympy.Integer(1), abs(low))
    for _ in range(6):
        m = ask(sympy.And(hyp, W > low + gap), (W,))
        if m is None:
            return []
        if m.status != "unsat":
            gap *= 4
            continue
        high = low + gap
        for _ in range(6):                            # bisection
            mid = _rational_above((low + high) / 2, 64)
            r = ask(sympy.And(hyp, W > mid))
            if r is None:
                break
            if r.status == "unsat":
                high = mid
            else:
                low = mid
        return [high]
    return []


def level_guesses(problem: Problem, W, found_by: str, stage: str, *,
                  timeout_s: float = 2.0, deadline: float | None = None,
                  signs: tuple = (1, -1)) -> list:
    """The level sets of W through init: ``W = c`` and ``W <= c``, ``W >= c`` where init fixes
    W's value c (evaluation, c may mention parameters); else ``W <= max`` and ``W >= min``
    (``signs``: 1 for the first, -1 for the second) over init with the levels suggested by
    init's comparisons and by queries (none after ``deadline``)."""
    W = sympy.expand(W)
    subs = _equalities(problem.init)
    value = sympy.expand(W.subs(subs))
    if not (value.free_symbols & set(problem.state)):
        how = f"{found_by}, level through init (init fixes its value {to_infix(value)})"
        return [Guess(rel(W, value, evaluate=False), how, stage)
                for rel in (sympy.Le, sympy.Ge, sympy.Eq)]
    if value.free_symbols - set(problem.state):
        return []                         # a parametric init that does not fix W
    out = []
    for sign, rel in ((1, sympy.Le), (-1, sympy.Ge)):
        if sign not in signs:
            continue
        levels = init_bound_levels(sign * W, problem.init)
        levels += suggested_upper_levels(sign * W, problem.init, problem.context, timeout_s,
                                         deadline)
        for c in dict.fromkeys(levels):
            if c is None or not c.is_real:
                continue
            how = (f"{found_by}, level set through init ({'max' if sign > 0 else 'min'} over "
                   f"init <= {to_infix(sign * c)})")
            out.append(Guess(rel(W, sign * c, evaluate=False), how, stage))
    return out


# the share of a contained Darboux search's hard limit given to the search itself as its soft
# limit (darboux_polynomials checks it between elimination steps only; one Groebner basis may
# run far past it): the rest lets it finish the step it is in and send its answer
DARBOUX_SOFT_SHARE = 0.8


def _contained_darboux(fld: dict, variables: tuple, degree: int, constants, seconds: float):
    """maths/darboux.darboux_polynomials in a contained child (backends/procs) killed after
    ``seconds``: the DarbouxResult, or None (time out, not closed, not polynomial)."""
    from ..backends import procs
    if seconds <= 0.05:
        return None
    args = (fld, variables, degree)
    kwargs = {"constants": constants, "time_limit": DARBOUX_SOFT_SHARE * seconds}
    out = procs.contained_call(_darboux_call, (args, kwargs), seconds)
    return out[1] if out[0] == "ok" else None


def _darboux_call(args: tuple, kwargs: dict):
    """darboux_polynomials(*args, **kwargs), None where it raises NotClosedError or says the
    field is not polynomial (runs in the contained child)."""
    from ..maths.darboux import darboux_polynomials
    try:
        return darboux_polynomials(*args, **kwargs)
    except (ValueError, sympy.PolynomialError):
        return None


# the share of a mode's Darboux limit given to the search at the full degree (the rest: degree
# 1, when the full degree did not finish)
FULL_DEGREE_SHARE = 0.8


def darboux_results(problem: Problem, degree: int, time_limit: float,
                    deadline: float | None = None) -> list:
    """(ODE, DarbouxResult) for each mode whose field is polynomial (parameters as variables
    with derivative 0).  Each mode's search keeps ``time_limit`` (seconds, hard), and with a
    ``deadline`` (time.monotonic()) at most an equal share of what is left before it (so the
    modes together end by it): ``degree`` in a contained child killed after
    FULL_DEGREE_SHARE of its limit; when that does not finish,
    degree 1 (the invariant lines and planes: cheap, and often all a proof needs) with what
    is left."""
    out = []
    variables = tuple(problem.state) + tuple(problem.parameters)
    for i, o in enumerate(problem.odes):
        fld = {x: o.field.get(x, sympy.Integer(0)) for x in variables}
        mode_limit = time_limit
        if deadline is not None:
            mode_limit = min(time_limit, (deadline - time.monotonic()) / (len(problem.odes) - i))
        if mode_limit <= 0:
            break
        end = time.monotonic() + mode_limit
        share = FULL_DEGREE_SHARE if degree > 1 else 1.0
        r = _contained_darboux(fld, variables, degree, problem.constants, share * mode_limit)
        if r is None and degree > 1:
            r = _contained_darboux(fld, variables, 1, problem.constants,
                                   end - time.monotonic())
        if r is not None:
            out.append((o, r))
    return out


# the degree of the polynomial first integrals solved for directly (beyond the Darboux search's)
INTEGRAL_DEGREE = 4


def _kernel_integrals(problem: Problem) -> list:
    """(W, text) for the polynomial first integrals of the least degree (<= INTEGRAL_DEGREE)
    that has any, of each mode (maths/darboux.polynomial_first_integrals: the kernel of L_f;
    the higher degrees would add their products), powers left out."""
    from ..maths.darboux import polynomial_first_integrals
    out = []
    for o in problem.odes:
        where = f"mode {o.mode}" if o.mode else "the ODE"
        found = []
        for d in range(1, INTEGRAL_DEGREE + 1):
            found = polynomial_first_integrals(o.field, tuple(problem.state), d)
            if found:
                break
        for W in found:
            _, factors = sympy.factor_list(W)
            if len(factors) == 1 and factors[0][1] > 1:
                continue
            out.append((W, f"first integral {to_infix(W)} of {where} (kernel of its Lie "
                        f"derivative, degree <= {INTEGRAL_DEGREE})"))
    return out


def integral_polynomials(problem: Problem, results: list) -> list:
    """(W, text) for each first integral: Darboux polynomials with cofactor 0 and polynomial
    forms of rational first integrals (not constant on the coherent states); when there is
    none, the polynomial first integrals of the least degree up to INTEGRAL_DEGREE (the
    kernel of L_f: beyond the Darboux search's degree, and its level queries are dear)."""
    from ..maths.darboux import polynomial_form, rational_first_integrals
    out = []
    for o, r in results:
        where = f"mode {o.mode}" if o.mode else "the ODE"
        for p in r.polynomials:
            form = polynomial_form(p.polynomial, problem.equalities, positive=problem.positive)
            if p.cofactor == 0 and form is not None and not form.constant:
                out.append((p.polynomial, f"first integral {to_infix(p.polynomial)} of {where}"))
        for integral in rational_first_integrals(r):
            form = polynomial_form(integral, problem.equalities, positive=problem.positive)
            if form is None or form.constant or form.relation != "equal":
                continue
            out.append((form.expression, f"first integral {to_infix(integral.expression)} of "
                        f"{where} (polynomial form {to_infix(form.expression)})"))
    if not out:           # none from the Darboux search (its degree, its time): the kernel's
        out = _kernel_integrals(problem)
    seen, unique = set(), []
    for W, text in out:
        key = sympy.expand(W)
        if key.free_symbols and key not in seen and -key not in seen:
            seen.add(key)
            unique.append((key, text))
    return unique


# the basis polynomials of the cofactor spaces (beyond the listed Darboux polynomials) that
# stage 3 turns into candidates, per mode
MAX_SPACE_POLYNOMIALS = 8


def _space_polynomials(r, listed: set) -> list:
    """(p, cofactor) for the basis polynomials of the cofactor spaces of a Darboux result that
    are not listed already, not constant multiples of a power of one polynomial (a power's
    signs are its base's or trivial), smallest degree first, at most MAX_SPACE_POLYNOMIALS: a
    cofactor space holds every Darboux polynomial with its cofactor (e.g. products of listed
    ones, or a second basis element: 2*x^2 - 1 beside 4*x*y + 2*y^2 + 1, both with cofactor
    4*x*y), and each gives sign conditions that no listed one gives."""
    out = []
    for space in r.spaces:
        if space.cofactor == 0:
            continue
        for p in space.basis:
            q = sympy.expand(p)
            if not q.free_symbols or q in listed or -q in listed:
                continue
            _, factors = sympy.factor_list(q)
            if len(factors) == 1 and factors[0][1] > 1:
                continue
            listed.add(q)
            out.append((q, space.cofactor))
    out.sort(key=lambda pc: (sympy.Poly(pc[0], *sorted(pc[0].free_symbols, key=str))
                             .total_degree(), len(sympy.Add.make_args(pc[0]))))
    return out[:MAX_SPACE_POLYNOMIALS]


_SIGNS = (sympy.Ge, sympy.Le, sympy.Eq, sympy.Gt, sympy.Lt)


def darboux_guesses(results: list) -> list:
    """Stage 3: p ~ 0 for every listed Darboux polynomial p with a non-zero cofactor."""
    out = []
    for o, r in results:
        where = f"mode {o.mode}" if o.mode else "the ODE"
        for p in r.polynomials:
            if p.cofactor == 0:
                continue
            how = (f"Darboux polynomial {to_infix(p.polynomial)} of {where} (cofactor "
                   f"{to_infix(p.cofactor)})")
            q = sympy.expand(p.polynomial)
            out += [Guess(rel(q, 0, evaluate=False), how, "darboux") for rel in _SIGNS]
    return out


def space_guesses(results: list) -> list:
    """Stage "spaces": p ~ 0 for the other basis polynomials p of the cofactor spaces of the
    Darboux polynomials (``_space_polynomials``), a later stage than the listed ones."""
    out = []
    for o, r in results:
        where = f"mode {o.mode}" if o.mode else "the ODE"
        listed = {sympy.expand(p.polynomial) for p in r.polynomials}
        for q, cofactor in _space_polynomials(r, listed):
            how = (f"Darboux polynomial {to_infix(q)} of {where} (a basis polynomial of the "
                   f"space of cofactor {to_infix(cofactor)})")
            out += [Guess(rel(q, 0, evaluate=False), how, "spaces") for rel in _SIGNS]
    return out


def rounded_polynomial(coefficients: Mapping, gens: tuple, den: int = 1000, *,
                       grid: int | None = None):
    """A numeric certificate's polynomial (monomial exponent tuple -> float coefficient) with
    each coefficient rounded to a rational of denominator <= ``den`` (or, with ``grid``, to
    the nearest multiple of 1/grid): a candidate only, to be proved exactly like any other (a
    wrong one is discarded by the proof search)."""
    terms = []
    for mono, c in coefficients.items():
        if grid:
            q = Fraction(round(c * grid), grid)
        else:
            q = Fraction(c).limit_denominator(den)
        if q:
            terms.append(sympy.Rational(q.numerator, q.denominator)
                         * sympy.Mul(*[g ** k for g, k in zip(gens, mono)]))
    return sympy.expand(sympy.Add(*terms))
