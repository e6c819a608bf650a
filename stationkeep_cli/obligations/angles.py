"""Conditions on an angle variable, translated exactly into polynomial conditions on its cosine
and sine variables.

An angle variable phi has a range [lo, lo + 2*pi) and two variables abstract cos(phi) and
sin(phi) (g and h in the station-keeping spec).  Under the abstraction link
``g = cos(phi) & h = sin(phi)`` with phi in its range, the map phi -> (g, h) is a bijection from
the range onto the unit circle, so every comparison ``a*phi + b ~ 0`` whose threshold
``c = -b/a`` is a rational multiple of pi is equivalent, on the circle, to a polynomial
condition on (g, h).  With psi = phi - lo in [0, 2*pi), G = cos(psi), H = sin(psi) (G = g,
H = h when lo = 0) and c' = c - lo in (0, 2*pi):

  psi < c'  <->   (H > 0 & G > cos(c'))      on the open upper half circle psi = arccos(G),
                                             arccos decreasing  (just H > 0 when c' >= pi)
               |  (H < 0 & G < cos(c'))      on the open lower half, psi = 2*pi - arccos(G),
                                             only when c' > pi  (never when c' <= pi)
               |  (H = 0 & G > 0)            psi = 0
               |  (H = 0 & G < 0)            psi = pi, only when c' > pi
  psi = c'  <->   G = cos(c') & H = sin(c')
  and <=, >, >=, != from these by | and !  (! commutes with the translation on the circle).

Thresholds c' <= 0 and c' >= 2*pi make the comparison constant.  cos(c') and sin(c') are
algebraic; they are written with the spec's constants when they lie in the field one constant
generates (sqrt(2)/2 = s/2), and otherwise as fresh named constants with exact defining facts
(their minimal polynomial and an isolating interval), which the obligation's context carries.

The translation is valid for states on the link; the callers conjoin the circle g^2 + h^2 = 1 to
the antecedent and separately make sure the angle cannot wrap around inside the sets it is used
on (see ``cut``).  Nothing is sampled: every step is a symbolic identity.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy
from sympy.logic.boolalg import Boolean

from ..maths.lie import atoms_nnf

__all__ = ["AngleError", "Angle", "AngleTranslator"]


class AngleError(ValueError):
    """A condition on an angle that has no exact polynomial translation."""


@dataclass(frozen=True)
class Angle:
    symbol: sympy.Symbol
    cos: sympy.Symbol               # the variable that abstracts cos(phi)
    sin: sympy.Symbol               # ... and sin(phi)
    lo: sympy.Expr                  # the range is [lo, lo + 2*pi)


class AngleTranslator:
    def __init__(self, model):
        self.model = model
        self.angles: dict = {}
        self.fresh: dict = {}          # value -> (symbol, facts, value)
        self._constants: dict = {}     # value -> term (memo)
        self._translated: dict = {}    # formula -> its translation (memo)
        self._circle = None            # circle(), once built
        abstracts = {v.abstracts: v.symbol for v in model.variables if v.abstracts is not None}
        for v in model.variables:
            if v.range is None:
                continue
            lo, hi, lo_closed, hi_closed = v.range
            c = abstracts.get(sympy.cos(v.symbol))
            s = abstracts.get(sympy.sin(v.symbol))
            if c is None or s is None:
                continue               # an angle without cos/sin variables: not translatable
            if sympy.simplify(hi - lo - 2 * sympy.pi) != 0 or not lo_closed or hi_closed:
                continue
            if not (lo / sympy.pi).is_Rational:
                continue
            self.angles[v.symbol] = Angle(v.symbol, c, s, sympy.expand(lo))

    # -- constants ---------------------------------------------------------------------------
    def constant(self, value: sympy.Expr, name: str | None = None) -> sympy.Expr:
        """An exact algebraic number as a term over the spec's constants or a fresh constant
        (called ``name`` when given and free)."""
        if value.has(sympy.Float):
            raise AngleError(f"{value} is not exact")
        if value.is_Rational:
            return value
        if value in self._constants:
            return self._constants[value]
        self._constants[value] = out = self._constant(value, name)
        return out

    def _constant(self, value, name):
        for const in self.model.constants.values():
            if const.is_rational:
                continue
            ratio = value / const.value
            if ratio.is_Rational and ratio != 0:
                # value = r*alpha: to_number_field's answer (the coordinates of value in the
                # basis 1, alpha, ... of Q(alpha), alpha irrational, are unique) without its
                # primitive-element search (~10 ms a constant)
                coeffs = [ratio, 0]
            else:
                try:
                    from sympy.polys.numberfields.subfield import to_number_field
                    an = to_number_field(value, const.value)
                except Exception:  # noqa: BLE001 - IsomorphismFailed, NotImplementedError
                    continue
                coeffs = an.coeffs()      # highest power first, in the generator const.value
            n = len(coeffs) - 1
            expr = sum((sympy.Rational(c) * const.symbol ** (n - i) for i, c in enumerate(coeffs)),
                       sympy.Integer(0))
            check = sympy.expand(expr.subs(const.symbol, const.value) - value)
            if check == 0 or sympy.simplify(check) == 0:
                return sympy.expand(expr)
        if -value in self.fresh:
            return -self.fresh[-value][0]
        return self._fresh(value, name)

    def _fresh(self, value: sympy.Expr, hint: str | None) -> sympy.Symbol:
        key = value
        if key in self.fresh:
            return self.fresh[key][0]
        x = sympy.Dummy("x")
        try:
            mp = sympy.Poly(sympy.minimal_polynomial(value, x, domain=sympy.QQ), x)
        except (NotImplementedError, ValueError, sympy.PolynomialError) as exc:
            raise AngleError(f"cannot find the minimal polynomial of {value}: {exc}") from None
        approx = sympy.N(value, 60)
        chosen = None
        for (lo, hi), _m in mp.intervals():
            lo, hi = sympy.Rational(lo), sympy.Rational(hi)
            if lo == hi:
                continue
            # isolating intervals of an irreducible polynomial have rational ends that are not
            # roots; the 60-digit value decides membership with a margin far above its error
            if lo + sympy.Rational(1, 10 ** 40) < approx < hi - sympy.Rational(1, 10 ** 40):
                chosen = (lo, hi)
        if chosen is None:
            raise AngleError(f"cannot isolate the value {value}")
        name = self._name(value, hint)
        sym = sympy.Symbol(name, real=True)
        mp_sym = sympy.expand(mp.as_expr().subs(x, sym))
        (deg,), lc = sympy.Poly(mp_sym, sym).LT()
        lead = lc * sym ** deg
        facts = sympy.And(sympy.Eq(lead, sympy.expand(lead - mp_sym), evaluate=False),
                          sympy.Lt(chosen[0], sym, evaluate=False),
                          sympy.Lt(sym, chosen[1], evaluate=False))
        self.fresh[key] = (sym, facts, value)
        return sym

    def _name(self, value, hint) -> str:
        txt = "".join(ch for ch in str(value) if ch.isalnum())   # sqrt(3)/2 -> sqrt32
        base = hint or txt[:20] or "alg"
        taken = {s.name for s in self.model.symbols.values()} | {v[0].name for v in self.fresh.values()}
        name, k = base, 1
        while name in taken or not name[0].isalpha():
            name = f"c{base}{k}"
            k += 1
        return name

    def facts_for(self, formula) -> Boolean:
        """The defining facts of the fresh constants that ``formula`` uses."""
        if not self.fresh:             # (the free symbols of a large formula are not cheap)
            return sympy.true
        used = formula.free_symbols if formula is not None else set()
        return sympy.And(*[facts for (sym, facts, _v) in self.fresh.values() if sym in used])

    def fresh_constants(self, formula) -> list:
        if not self.fresh:
            return []
        used = formula.free_symbols
        return [(sym, value) for (sym, _f, value) in self.fresh.values() if sym in used]

    # -- which formulas need it ----------------------------------------------------------
    def mentions(self, expr) -> bool:
        """Does ``expr`` mention an angle variable or pi?"""
        return self._mentions(expr)

    def _mentions(self, expr) -> bool:
        angle_syms = {self.model.symbols[n] for n in self.model.angles}
        return bool(expr.free_symbols & angle_syms) or expr.has(sympy.pi)

    def circle(self) -> Boolean:
        """g^2 + h^2 = 1 for every angle: implied by the link, conjoined where we translate."""
        if self._circle is None:
            self._circle = sympy.And(*[sympy.Eq(a.cos ** 2 + a.sin ** 2, 1, evaluate=False)
                                       for a in self.angles.values()])
        return self._circle

    def cut(self, angle: Angle) -> Boolean:
        """The state on the circle where phi would wrap around: (cos lo, sin lo)."""
        return sympy.And(sympy.Eq(angle.cos - self.constant(sympy.cos(angle.lo)), 0, evaluate=False),
                         sympy.Eq(angle.sin - self.constant(sympy.sin(angle.lo)), 0, evaluate=False))

    # -- the translation ---------------------------------------------------------------------
    def translate(self, formula: Boolean) -> Boolean:
        """The formula with every angle comparison replaced by its polynomial equivalent
        (kept per formula: a translation only adds constants the first time)."""
        if formula in self._translated:
            return self._translated[formula]
        out = atoms_nnf(self._tr(atoms_nnf(formula))) if self._mentions(formula) else formula
        self._translated[formula] = out
        return out

    def _tr(self, f):
        if f in (sympy.true, sympy.false):
            return f
        if isinstance(f, sympy.And):
            return sympy.And(*[self._tr(a) for a in f.args])
        if isinstance(f, sympy.Or):
            return sympy.Or(*[self._tr(a) for a in f.args])
        return self._atom(f)

    def _atom(self, atom):
        p, op = sympy.expand(atom.lhs), atom.rel_op
        angle_syms = [s for s in p.free_symbols if s in self.angles]
        if not angle_syms:
            if not p.has(sympy.pi):
                return atom
            if p.free_symbols:
                raise AngleError(f"{atom}: pi mixed with the state outside an angle comparison "
                                 f"has no polynomial translation")
            value = _decide_number(p, op)
            return sympy.true if value else sympy.false
        if len(angle_syms) > 1:
            raise AngleError(f"{atom}: compares several angles")
        (phi,) = angle_syms
        a = sympy.expand(p).coeff(phi, 1)
        b = sympy.expand(p - a * phi)
        if not a.is_Rational or a == 0 or b.free_symbols or sympy.expand(p - a * phi - b) != 0:
            raise AngleError(f"{atom}: only comparisons a*{phi} + b ~ 0 with rational a and "
                             f"constant b have an exact translation")
        c = sympy.expand(-b / a)
        if a < 0:
            op = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}[op]
        return self.compare(self.angles[phi], op, c)

    def compare(self, angle: Angle, op: str, c: sympy.Expr) -> Boolean:
        """phi op c, for phi in [lo, lo + 2*pi) on the link, as a polynomial condition."""
        q = sympy.expand((c - angle.lo) / sympy.pi)
        if not q.is_Rational:
            raise AngleError(f"the threshold {c} is not a rational multiple of pi: its cosine "
                             f"is not algebraic")
        lt = self._lt(angle, q)
        eq = self._eq(angle, q)
        le = sympy.Or(lt, eq)
        return {"<": lt, "<=": le, ">": sympy.Not(le), ">=": sympy.Not(lt), "==": eq,
                "!=": sympy.Not(eq)}[op]

    def _rotated(self, angle: Angle):
        """(G, H) = (cos(phi - lo), sin(phi - lo)) as polynomials in (g, h)."""
        if angle.lo == 0:
            return angle.cos, angle.sin
        cl, sl = self.constant(sympy.cos(angle.lo)), self.constant(sympy.sin(angle.lo))
        g, h = angle.cos, angle.sin
        return sympy.expand(g * cl + h * sl), sympy.expand(h * cl - g * sl)

    def _lt(self, angle, q):
        """psi < q*pi."""
        if q <= 0:
            return sympy.false
        if q >= 2:
            return sympy.true
        G, H = self._rotated(angle)
        cq = self.constant(sympy.cos(q * sympy.pi), _hint("cos", q))
        gt0 = lambda e: sympy.Gt(sympy.expand(e), 0, evaluate=False)  # noqa: E731
        lt0 = lambda e: sympy.Lt(sympy.expand(e), 0, evaluate=False)  # noqa: E731
        eq0 = lambda e: sympy.Eq(sympy.expand(e), 0, evaluate=False)  # noqa: E731
        upper = sympy.And(gt0(H), gt0(G - cq)) if q < 1 else gt0(H)
        lower = sympy.And(lt0(H), lt0(G - cq)) if q > 1 else sympy.false
        at0 = sympy.And(eq0(H), gt0(G))
        atpi = sympy.And(eq0(H), lt0(G)) if q > 1 else sympy.false
        return sympy.Or(upper, lower, at0, atpi)

    def _eq(self, angle, q):
        """psi = q*pi."""
        if q < 0 or q >= 2:
            return sympy.false
        G, H = self._rotated(angle)
        cq = self.constant(sympy.cos(q * sympy.pi), _hint("cos", q))
        sq = self.constant(sympy.sin(q * sympy.pi), _hint("sin", q))
        return sympy.And(sympy.Eq(sympy.expand(G - cq), 0, evaluate=False),
                         sympy.Eq(sympy.expand(H - sq), 0, evaluate=False))


def _hint(fn: str, q: sympy.Rational) -> str:
    """cos(7*pi/6) -> cos7pi6 (a KeYmaera X identifier)."""
    num, den = q.p, q.q
    return f"{fn}{'' if num == 1 else num}pi{'' if den == 1 else den}"


def _decide_number(p: sympy.Expr, op: str) -> bool:
    """Sign of a closed number such as 7*pi/4 - 2 (pi is transcendental: a number a + b*pi with
    rational a, b is zero only when a = b = 0; otherwise its sign follows from pi's decimals)."""
    p = sympy.expand(p)
    b = p.coeff(sympy.pi, 1)
    a = sympy.expand(p - b * sympy.pi)
    if not (a.is_Rational and b.is_Rational):
        raise AngleError(f"cannot decide the sign of {p}")
    if b == 0:
        sign = sympy.sign(a)
    else:
        # 3.14159265358979 < pi < 3.14159265358980
        lo_pi, hi_pi = sympy.Rational(314159265358979, 10 ** 14), sympy.Rational(314159265358980, 10 ** 14)
        lo, hi = sorted([a + b * lo_pi, a + b * hi_pi])
        if lo > 0:
            sign = 1
        elif hi < 0:
            sign = -1
        else:
            raise AngleError(f"cannot decide the sign of {p}")
    return {"==": sign == 0, "!=": sign != 0, "<": sign < 0, "<=": sign <= 0, ">": sign > 0,
            ">=": sign >= 0}[op]
