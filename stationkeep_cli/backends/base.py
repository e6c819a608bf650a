"""The Backend interface, verdicts and results.

A backend decides whether an obligation's closed formula (free symbols universally quantified)
is valid: PROVED (valid), REFUTED (a counterexample state is returned, exact), or UNKNOWN
(timeout, unsupported construct, solver gave up).  ERROR marks a backend failure or a
disagreement between backends; it is never a proof.
"""
from __future__ import annotations

import enum
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Mapping

import sympy

from ..errors import Unsupported
from ..maths.truth import truth
from ..obligation import Obligation

__all__ = ["Verdict", "Result", "Raw", "Backend", "format_value", "falsifies",
           "Unsupported", "Stopwatch"]


class Verdict(enum.IntEnum):
    """Ordered: the worst verdict of several wins (max)."""

    PROVED = 0
    UNKNOWN = 1
    REFUTED = 2
    ERROR = 3

    def __str__(self) -> str:
        return self.name.lower()


@dataclass(frozen=True)
class Result:
    obligation_id: str
    backend: str
    verdict: Verdict
    counterexample: Mapping[str, sympy.Expr] | None = None   # name -> exact value
    reason: str = ""
    seconds: float = 0.0
    details: tuple = field(default=(), compare=False)          # e.g. per-backend results
    cached: bool = field(default=False, compare=False)         # the answer came from the cache


@dataclass(frozen=True)
class Raw:
    """A backend's own answer, before the exact re-check: ``kind`` is "proved",
    "counterexample" (``counterexample`` the claimed state, or None when the backend has
    none), "unknown" or "error"."""

    kind: str
    reason: str = ""
    counterexample: Mapping[str, sympy.Expr] | None = None


class Backend:
    """A decision procedure.  Subclasses implement ``decide`` (the raw decision) and
    ``available``; ``check`` times it and re-checks every counterexample exactly, once, for
    all backends: a state that falsifies the obligation is REFUTED, one that does not is an
    ERROR (a solver bug), one that cannot be re-checked -- or a claimed refutation without
    a state -- is UNKNOWN (never a refutation)."""

    name = "?"

    def available(self) -> bool:  # pragma: no cover - overridden
        return False

    def version(self) -> str:  # pragma: no cover - overridden
        return "?"

    def decide(self, ob: Obligation, timeout_s: float) -> Raw:  # pragma: no cover
        raise NotImplementedError

    def check(self, ob: Obligation, timeout_s: float = 30.0) -> Result:
        with Stopwatch() as sw:
            if not self.available():
                raw = Raw("unknown", f"{self.name} is not installed")
            else:
                try:
                    raw = self.decide(ob, timeout_s)
                except Unsupported as exc:
                    raw = Raw("unknown", f"unsupported: {exc}")
            verdict, cex, reason = judge(self.name, ob, raw)
        return Result(ob.id, self.name, verdict, cex, reason, sw.seconds)


def judge(name: str, ob: Obligation, raw: Raw):
    """A raw answer -> (verdict, counterexample, reason), with the exact re-check."""
    if raw.kind == "proved":
        return Verdict.PROVED, None, raw.reason
    if raw.kind == "unknown":
        return Verdict.UNKNOWN, None, raw.reason
    if raw.kind == "error":
        return Verdict.ERROR, None, raw.reason
    cex = raw.counterexample
    if cex is None:
        return Verdict.UNKNOWN, None, (f"{raw.reason}; no exact counterexample, so this is "
                                       "not a refutation" if raw.reason else
                                       f"{name} claims a counterexample but gave none")
    ok = falsifies(ob, cex)
    if ok is False:
        return Verdict.ERROR, cex, (f"{name}'s counterexample does not falsify the obligation "
                                    "when checked exactly: a solver bug, please report")
    if ok is None:
        return Verdict.UNKNOWN, cex, (f"{name} found a counterexample that could not be "
                                      "re-checked exactly")
    return Verdict.REFUTED, cex, (f"{raw.reason} (re-checked exactly)" if raw.reason
                                  else "counterexample (re-checked exactly)")


def format_value(v: sympy.Expr) -> str:
    """Exact printing of a counterexample value: 3/4, -2, or an algebraic number as the root of
    its minimal polynomial with an isolating interval and a decimal approximation."""
    if v.is_Rational:
        return str(v)
    if isinstance(v, sympy.CRootOf):
        x = v.poly.gens[0]
        poly = sympy.Poly(v.poly.as_expr().subs(x, sympy.Symbol("x")), sympy.Symbol("x"))
        lo, hi = v._get_interval().a, v._get_interval().b
        return (f"root of {_poly_text(poly)} in [{sympy.Rational(lo)}, {sympy.Rational(hi)}] "
                f"(~{sympy.N(v, 12)})")
    if v.is_number and v.is_algebraic:
        return f"{v} (~{sympy.N(v, 12)})"
    return str(v)


def _poly_text(poly) -> str:
    from ..spec.formula import to_infix
    return to_infix(poly.as_expr())


def falsifies(ob: Obligation, values: Mapping[str, sympy.Expr],
              symbols=None) -> bool | None:
    """Does the state falsify the obligation?  Exact: substitute and decide each comparison
    on algebraic numbers with sympy (signs of algebraic numbers are decided by isolating
    intervals refined until they exclude zero, or by an exact zero test).  None: could not
    decide (never treated as a refutation).  A state with a single irrational value that is
    not a sum of square roots (a root of a cubic; several symbols may share it) is decided in
    that value's number field:
    a comparison's polynomial in it is reduced by its minimal polynomial (zero iff the
    remainder is), instead of a minimal polynomial per comparison.

    ``symbols``: the closed formula's free symbols, when the caller has them (a caller that
    tries many states on one obligation)."""
    formula = ob.closed_formula
    subs = {}
    for sym in formula.free_symbols if symbols is None else symbols:
        if sym.name not in values:
            return None
        subs[sym] = values[sym.name]
    sign = _sign_at(subs)
    rational = _rational_point(subs)

    def atom(rel):
        s = None
        if rational is not None:
            try:
                s = _sign(_value(rel.lhs, rational) - _value(rel.rhs, rational))
            except (_NotRational, ZeroDivisionError):
                s = None
        if s is None:
            s = sign(rel.lhs - rel.rhs)
        return {"==": s == 0, "!=": s != 0, "<": s < 0, "<=": s <= 0, ">": s > 0,
                ">=": s >= 0}[rel.rel_op]

    try:
        value = truth(formula, atom)
    except (Undecided, ValueError):
        return None
    return value is False


class _NotRational(Exception):
    pass


def _exact(v):
    """A sympy rational as a Python int (an integer) or Fraction."""
    return int(v.p) if v.q == 1 else Fraction(int(v.p), int(v.q))


def _rational_point(subs: dict) -> dict | None:
    """The point in Python ints and fractions when every value is rational, else None."""
    out = {}
    for sym, v in subs.items():
        if not v.is_Rational:
            return None
        out[sym] = _exact(v)
    return out


def _value(e, point: dict):
    """The exact value (int or Fraction) of a polynomial term at a rational point (a tenth of
    the time of sympy's substitution and expansion, which built every intermediate term);
    _NotRational for anything else (a function, an irrational number, a fractional power)."""
    if e.is_Symbol:
        v = point.get(e)
        if v is None:
            raise _NotRational
        return v
    if e.is_Rational:
        return _exact(e)
    if e.is_Add:
        return sum(_value(a, point) for a in e.args)
    if e.is_Mul:
        out = 1
        for a in e.args:
            out *= _value(a, point)
        return out
    if e.is_Pow and e.exp.is_Integer:
        n = int(e.exp)
        base = _value(e.base, point)
        return base ** n if n >= 0 else Fraction(base) ** n     # never a float
    raise _NotRational


def _sign(v) -> int:
    return (v > 0) - (v < 0)


def _sign_at(subs: dict):
    """expression -> its sign at the point ``subs`` (exact; Undecided when it cannot be)."""
    def generic(e) -> int:
        return exact_sign(sympy.expand(e.xreplace(subs)))
    irrational = {v for v in subs.values() if not v.is_Rational}
    if len(irrational) != 1:
        return generic
    alpha = irrational.pop()
    if _independent_square_roots(alpha):
        return generic          # signs of sums of square roots are cheap (exact_sign)
    gen = sympy.Dummy("alpha")
    try:
        field = sympy.Poly(sympy.minimal_polynomial(alpha, gen), gen)
    except Exception:  # noqa: BLE001 - sympy raises several kinds here
        return generic
    if field.degree() < 2 or field.domain not in (sympy.ZZ, sympy.QQ):
        return generic
    in_gen = {s: (gen if v == alpha else v) for s, v in subs.items()}

    def in_field(e) -> int:
        q = sympy.expand(e.xreplace(in_gen))
        if q.is_Rational:
            return int(sympy.sign(q))
        try:
            poly = sympy.Poly(q, gen)
        except sympy.PolynomialError:
            return generic(e)
        if poly.domain not in (sympy.ZZ, sympy.QQ):
            return generic(e)        # another irrational number written in the formula
        rest = poly.rem(field)
        if rest.is_zero:
            return 0
        # nonzero: the field polynomial is irreducible and of higher degree
        return _nonzero_sign(rest.as_expr().xreplace({gen: alpha}))
    return in_field


class Undecided(Exception):
    pass


def exact_sign(expr: sympy.Expr) -> int:
    if expr.is_Rational:
        return int(sympy.sign(expr))
    if _independent_square_roots(expr):
        return _nonzero_sign(expr)
    # exact zero test through the minimal polynomial, then the sign by refinement
    try:
        x = sympy.Dummy("x")
        mp = sympy.minimal_polynomial(expr, x)
    except Exception:  # noqa: BLE001 - sympy raises several kinds here
        raise Undecided from None
    if sympy.Poly(mp, x).degree() == 1:
        root = sympy.solve(mp, x)[0]
        return int(sympy.sign(root))
    if sympy.Poly(mp, x).eval(0) == 0:  # pragma: no cover - irreducible of degree > 1
        raise Undecided
    return _nonzero_sign(expr)


_SQUAREFREE_MAX = 10 ** 12     # larger radicands: not factored here (minimal polynomial)


def _independent_square_roots(expr: sympy.Expr) -> bool:
    """Is ``expr`` a rational plus rational multiples of square roots of distinct squarefree
    integers > 1 (``sqrt(2)/2 - 3*sqrt(6)``), not all zero?  Such a sum is not zero (square
    roots of distinct squarefree integers are linearly independent over Q, Besicovitch 1940),
    so its sign is that of a precise enough value, with no minimal polynomial."""
    from sympy.ntheory.factor_ import core
    radicands = set()
    for term in sympy.Add.make_args(expr):
        c, rest = term.as_coeff_Mul()
        if not c.is_Rational:
            return False
        if rest is sympy.S.One:
            continue
        if not (rest.is_Pow and rest.exp == sympy.S.Half and rest.base.is_Integer):
            return False
        n = int(rest.base)
        if n <= 1 or n > _SQUAREFREE_MAX or n in radicands or core(n) != n:
            return False
        radicands.add(n)
    return bool(radicands)


def _nonzero_sign(expr: sympy.Expr) -> int:
    """The sign of a number known to be nonzero: that of a sufficiently precise value."""
    if expr.is_Rational:
        return int(sympy.sign(expr))
    for prec in (30, 60, 120, 240):
        val = sympy.N(expr, prec)
        if val != 0 and abs(val) > sympy.Float(10) ** (-prec // 2):
            return 1 if val > 0 else -1
    raise Undecided


class Stopwatch:
    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.start
        return False
