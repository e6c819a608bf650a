"""cvc5 backend: nonlinear real arithmetic by cylindrical algebraic coverings, exact models.

The obligation's negation is handed to cvc5 (logic QF_NRA); unsat means PROVED, sat REFUTED with
the model as an exact counterexample, unknown/timeouts UNKNOWN.  An irrational algebraic number
written inline (sqrt(2)/2) becomes a fresh constant with its defining facts (``purify``);
anything else the converter does not know (pi, cos, sqrt of a variable, non-integer powers,
division by a variable) is UNKNOWN, never PROVED.

Options (see ``SOLVER_OPTIONS``):

* ``nl-cov=true``            cylindrical algebraic coverings (complete for QF_NRA);
* ``nl-cov-proj=lazard``     Lazard's projection operator instead of McCallum's.  McCallum's is
  incomplete when a polynomial vanishes identically over a cell (not "well-oriented"), which has
  given wrong unsat answers in cvc5 (cvc5 issues 12926, 12927); Lazard's has no such condition;
* ``produce-models=true``, ``tlimit-per=<ms>`` (the per-check time limit).  cvc5 does not check
  it inside every algebraic computation, so the solver runs in a contained child process
  (``procs.contained_call``) that is killed, with anything it started, at the deadline (a
  timeout is UNKNOWN).

``nl-cov-lift=lazard`` (Lazard's lifting) needs a cvc5 built with CoCoALib; the PyPI wheels are
built without it and only print a warning and fall back to regular lifting, so it is set only
when the environment asks for it (``SKVERIFY_CVC5_LAZARD_LIFT=1``, for a CoCoA build).

Model values are exact: rationals, and real algebraic numbers from cvc5's defining polynomial and
isolating interval (``getRealAlgebraicNumberDefiningPolynomial``/``...LowerBound``/
``...UpperBound``) turned into a sympy ``CRootOf``.  Every counterexample is re-checked exactly
(``falsifies``); a model that does not falsify the obligation is an ERROR (a solver
bug), never a refutation.
"""
from __future__ import annotations

import os
from fractions import Fraction

import sympy

from ..errors import Unsupported
from ..obligation import Obligation
from .base import Backend, Raw
from .procs import contained_call
from .purify import purify

__all__ = ["Cvc5Backend", "to_cvc5", "SOLVER_OPTIONS", "version"]

cvc5 = None          # the bindings, imported on first use (``_load``)
Kind = None
_LOADED = False


def _load() -> bool:
    """Import cvc5's bindings the first time they are needed (30-70 ms: a run that decides
    with z3 alone, as check-kyx's default, never pays it); False when cvc5 is not installed
    (the backend is then simply unavailable)."""
    global cvc5, Kind, _LOADED
    if not _LOADED:
        _LOADED = True
        try:
            import cvc5 as bindings
            from cvc5 import Kind as kinds
        except ImportError:  # pragma: no cover
            return False
        cvc5, Kind = bindings, kinds
    return cvc5 is not None

SOLVER_OPTIONS = {
    "produce-models": "true",
    "nl-cov": "true",
    "nl-cov-proj": "lazard",
}


def _mul(tm, terms):
    return terms[0] if len(terms) == 1 else tm.mkTerm(Kind.MULT, *terms)


def to_cvc5(f, tm, table: dict):
    """sympy term/formula -> cvc5 term of the TermManager ``tm``; ``table`` maps symbols to cvc5
    constants (filled as it goes); the bindings are loaded (a TermManager exists)."""
    conv = lambda x: to_cvc5(x, tm, table)  # noqa: E731
    if f is sympy.true:
        return tm.mkTrue()
    if f is sympy.false:
        return tm.mkFalse()
    if isinstance(f, sympy.Symbol):
        if f not in table:
            table[f] = tm.mkConst(tm.getRealSort(), f.name)
        return table[f]
    if isinstance(f, sympy.Integer):
        return tm.mkReal(str(int(f)))
    if isinstance(f, sympy.Rational):
        return tm.mkReal(f"{int(f.p)}/{int(f.q)}")
    if isinstance(f, sympy.Add):
        return tm.mkTerm(Kind.ADD, *[conv(a) for a in f.args])
    if isinstance(f, sympy.Mul):
        return _mul(tm, [conv(a) for a in f.args])
    if isinstance(f, sympy.Pow):
        base, ex = f.args
        if ex.is_Integer and ex >= 0:
            if int(ex) == 0:
                return tm.mkReal(1)
            b = conv(base)
            return _mul(tm, [b] * int(ex))
        raise Unsupported(f"power {f} (only non-negative integer exponents)")
    if isinstance(f, sympy.And):
        return tm.mkTerm(Kind.AND, *[conv(a) for a in f.args])
    if isinstance(f, sympy.Or):
        return tm.mkTerm(Kind.OR, *[conv(a) for a in f.args])
    if isinstance(f, sympy.Not):
        return tm.mkTerm(Kind.NOT, conv(f.args[0]))
    if isinstance(f, sympy.Implies):
        return tm.mkTerm(Kind.IMPLIES, conv(f.args[0]), conv(f.args[1]))
    if isinstance(f, sympy.Equivalent):
        args = [conv(a) for a in f.args]
        return tm.mkTerm(Kind.AND, *[tm.mkTerm(Kind.EQUAL, a, args[0]) for a in args[1:]]) \
            if len(args) > 2 else tm.mkTerm(Kind.EQUAL, args[0], args[1])
    if isinstance(f, sympy.core.relational.Relational):
        a, b = conv(f.lhs), conv(f.rhs)
        kind = {"==": Kind.EQUAL, "!=": Kind.DISTINCT, "<": Kind.LT, "<=": Kind.LEQ,
                ">": Kind.GT, ">=": Kind.GEQ}[f.rel_op]
        return tm.mkTerm(kind, a, b)
    raise Unsupported(f"{type(f).__name__} {f} is not real arithmetic (cvc5)")


class _NoExactValue(Exception):
    pass


def _rational(term) -> sympy.Rational:
    if term.isRealValue():
        fr = Fraction(term.getRealValue())
        return sympy.Rational(fr.numerator, fr.denominator)
    if term.isIntegerValue():
        return sympy.Integer(int(term.getIntegerValue()))
    raise _NoExactValue(f"not a rational constant: {term}")


def _poly_to_sympy(term, var, x):
    """cvc5 polynomial term over the bound variable ``var`` -> sympy expression in ``x``."""
    if term == var:
        return x
    if term.isRealValue() or term.isIntegerValue():
        return _rational(term)
    kind = term.getKind()
    kids = [_poly_to_sympy(term[i], var, x) for i in range(term.getNumChildren())]
    if kind == Kind.ADD:
        return sympy.Add(*kids)
    if kind == Kind.MULT:
        return sympy.Mul(*kids)
    if kind == Kind.SUB:
        return kids[0] - sympy.Add(*kids[1:])
    if kind == Kind.NEG:
        return -kids[0]
    if kind == Kind.POW and len(kids) == 2 and kids[1].is_Integer:
        return kids[0] ** kids[1]
    raise _NoExactValue(f"unexpected {kind} in a defining polynomial: {term}")


def _value(tm, v) -> sympy.Expr:
    """cvc5 model value -> exact sympy number (raises _NoExactValue if it cannot be had)."""
    if v.isRealValue() or v.isIntegerValue():
        return _rational(v)
    if v.isRealAlgebraicNumber():
        var = tm.mkVar(tm.getRealSort(), "z")
        x = sympy.Symbol("x")
        poly = sympy.Poly(sympy.expand(_poly_to_sympy(
            v.getRealAlgebraicNumberDefiningPolynomial(var), var, x)), x)
        lo = _rational(v.getRealAlgebraicNumberLowerBound())
        hi = _rational(v.getRealAlgebraicNumberUpperBound())
        return _root_in(poly, lo, hi)
    raise _NoExactValue(f"model value {v} is neither rational nor a real algebraic number")


def _root_in(poly: sympy.Poly, lo, hi) -> sympy.Expr:
    """The unique real root of ``poly`` in [lo, hi], exactly (rational or CRootOf)."""
    roots = set()
    for fac, _m in sympy.factor_list(poly)[1]:
        for r in sympy.Poly(fac, poly.gens[0]).real_roots():
            if bool(sympy.Ge(r, lo)) and bool(sympy.Le(r, hi)):
                roots.add(r)
    if len(roots) != 1:
        raise _NoExactValue(f"{len(roots)} roots of {poly.as_expr()} in [{lo}, {hi}]")
    return roots.pop()


def version() -> str:
    return str(getattr(cvc5, "__version__", "?")) if _load() else "absent"


class Cvc5Backend(Backend):
    name = "cvc5"

    def available(self) -> bool:
        # TermManager and the real-algebraic-number accessors: cvc5 >= 1.2
        return _load() and hasattr(cvc5, "TermManager") \
            and hasattr(cvc5.Term, "getRealAlgebraicNumberDefiningPolynomial")

    def version(self) -> str:
        return version()

    def decide(self, ob: Obligation, timeout_s: float = 30.0) -> Raw:
        outcome = _solve_with_hard_limit(ob, timeout_s)
        kind = outcome[0]
        if kind == "unsupported":
            return Raw("unknown", f"unsupported: {outcome[1]}")
        if kind == "unsat":
            return Raw("proved", "negation unsatisfiable (cvc5 coverings, Lazard projection)")
        if kind != "sat":
            return Raw("unknown", outcome[1])
        return Raw("counterexample", "counterexample (cvc5 model)", outcome[1])


# cvc5's own time limit (tlimit-per) is not checked inside every algebraic computation of the
# coverings solver: a hard problem can run far past it (seen: > 60 s with a 1 s limit).  So the
# solver runs in a contained child that is killed at the deadline (plus a grace period).
GRACE_S = 0.5


def _solve_with_hard_limit(ob: Obligation, timeout_s: float):
    out = contained_call(_solve, (ob, timeout_s), timeout_s + GRACE_S)
    if out[0] == "ok":
        return out[1]
    if out[0] == "timeout":
        return ("unknown", f"timeout after {timeout_s:g}s (cvc5 killed)")
    return ("unknown", f"cvc5 failed: {out[1]}")


def _solve(ob: Obligation, timeout_s: float):
    """("unsat",) | ("sat", exact model) | ("unknown"|"unsupported", reason)."""
    _load()
    tm = cvc5.TermManager()
    table: dict = {}
    try:
        formula, _fresh = purify(ob.closed_formula)   # inline sqrt(2): constant + facts
        goal = to_cvc5(formula, tm, table)
    except Unsupported as exc:
        return ("unsupported", str(exc))
    solver = cvc5.Solver(tm)
    solver.setLogic("QF_NRA")
    for key, value in SOLVER_OPTIONS.items():
        solver.setOption(key, value)
    if os.environ.get("SKVERIFY_CVC5_LAZARD_LIFT") == "1":
        solver.setOption("nl-cov-lift", "lazard")
    solver.setOption("tlimit-per", str(max(1, int(timeout_s * 1000))))
    solver.assertFormula(tm.mkTerm(Kind.NOT, goal))
    try:
        answer = solver.checkSat()
    except RuntimeError as exc:  # cvc5's API errors are RuntimeErrors
        return ("unknown", f"cvc5 failed: {exc}")
    if answer.isUnsat():
        return ("unsat",)
    if not answer.isSat():
        return ("unknown", f"cvc5: {answer.getUnknownExplanation()}")
    cex = {}
    try:
        for sym in sorted(ob.closed_formula.free_symbols, key=lambda v: v.name):
            cex[sym.name] = _value(tm, solver.getValue(table[sym]))
    except _NoExactValue as exc:
        return ("unknown", f"cvc5 found a model but no exact value for it: {exc}")
    return ("sat", cex)
