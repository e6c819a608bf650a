"""Division by a constant of the ODE, encoded exactly: a reciprocal symbol and a premise.

In KeYmaera X terms are total: ``p/q`` has *some* unspecified value where ``q = 0``, and an
archive guards its divisors in the precondition (``m > 0``).  An entry of the ODE shape (see
convert.py) whose divisors ``q`` are polynomials in symbols that no ODE changes (parameters:
``m1``, ``lp``, ``r^2`` for a declared constant ``r``, ``k2*m1``) is rewritten:

* every irreducible factor ``f`` of a denominator gets a fresh parameter ``d_f``, shown as
  ``(1/f)``, with the fact ``f*d_f = 1`` joined to the precondition (a parameter fact: the
  spec's coherence);
* ``p/q`` becomes ``p * c**-1 * d_f1**k1 * ...`` for ``q = c * f1**k1 * ...`` (in the right-hand
  sides, the domain, the tests, the pre- and the postcondition);
* the PREMISE ``H -> q != 0`` for every divisor ``q`` as written (sympy cancels ``x/x`` before
  a denominator is seen), ``H`` the conjuncts of the parameter facts and the precondition that
  divide by nothing.  check.py decides it before any candidate; the entry is proved only when
  the premise is, never on the assumed fact.

Why this is sound: take a state ``s`` where the precondition holds (for any values of the
divisions by zero).  ``H`` holds at ``s`` (it is part of the precondition and divides by
nothing), so by the premise every written divisor is non-zero at ``s``; so is each factor ``f``
of a denominator (it divides a product of written divisors), and ``d_f = 1/f(s)`` satisfies the
facts.  The parameters are constant along every run, so the rewritten right-hand sides,
domain, tests and postcondition equal the originals along every run from ``s``: the rewritten
entry, valid, gives the original at ``s``.  A counterexample to the rewritten entry satisfies
``f*d_f = 1``: it divides by nothing that is zero, and is one of the original.

A divisor that an ODE changes (``x' = p/z^2`` with ``z'`` given) is handled by time rescaling
(:func:`rescaled_field`) when its domain shows the common denominator positive (a premise);
anywhere else (pre, post, tests) it is :class:`Unsupported`; so is a division inside a divisor.
"""
from __future__ import annotations

import sympy
from sympy.logic.boolalg import Boolean

from ..errors import Unsupported

__all__ = ["Reciprocals", "has_division", "rescaled_field"]


def has_division(e) -> bool:
    """Does ``e`` (a sympy expression or Boolean) divide by a non-constant term?"""
    return any(p.exp.is_negative and not p.base.is_number for p in e.atoms(sympy.Pow))


def rescaled_field(field: dict, changed: set):
    """A rational vector field whose denominators vary along the ODE -> (the field multiplied
    by ``L``, ``L``), ``L`` the least common multiple of their factors over ``changed``
    (``(field, None)`` when there is none).

    Time rescaling: where ``L > 0`` holds throughout (the caller's premise ``Q -> L > 0`` on
    the domain ``Q``), a solution ``phi`` of ``x' = f`` in ``Q`` is, reparametrised by
    ``s(t) = integral of 1/L(phi)`` (strictly increasing), a solution of ``x' = L*f`` in ``Q``
    through the same states, and conversely: the states reachable in ``Q`` are the same, so
    ``[x' = f & Q]P`` and ``[x' = L*f & Q]P`` agree for every ``P`` (a clock ``t' = 1`` is
    rescaled too: the states, clock included, are the same).  Gradients of Lyapunov-like
    arguments change, the reachable set does not."""
    moving = sympy.Integer(1)
    for e in field.values():
        if not has_division(e):
            continue
        _, den = sympy.fraction(sympy.together(e))
        for f, k in sympy.factor_list(den)[1]:
            if f.free_symbols & changed:
                moving = sympy.lcm(moving, f ** k)
    if moving == 1:
        return field, None
    out = {}
    for x, e in field.items():
        num, den = sympy.fraction(sympy.cancel(sympy.together(e * moving)))
        if den.free_symbols & changed:
            raise Unsupported(f"right-hand side of {x}': no common denominator")
        out[x] = num / den
    return out, sympy.expand(moving)


class Reciprocals:
    """The reciprocal symbols of one entry.  ``table`` is convert's symbol table (dL name ->
    symbol, with ``taken`` spec names); ``changed`` the symbols some ODE changes."""

    def __init__(self, table, changed: set, pinned: dict | None = None):
        self.table = table
        self.changed = set(changed)
        # factor -> its non-zero value where the precondition pins it (m = 5): 1/5 is used
        # for it, no reciprocal (exact wherever the precondition holds: m is constant)
        self.pinned = dict(pinned or {})
        self.of: dict = {}            # irreducible factor -> its reciprocal symbol
        self.divisors: list = []      # the written divisors of the premise

    def symbol(self, factor) -> sympy.Symbol:
        """The reciprocal parameter of ``factor`` (created on first use)."""
        sym = self.of.get(factor)
        if sym is None:
            base = "recip_" + (factor.name if factor.is_Symbol else str(len(self.of) + 1))
            spec, n = base, 2
            while spec in self.table.taken:
                spec, n = f"{base}_{n}", n + 1
            self.table.taken.add(spec)
            sym = self.of[factor] = sympy.Symbol(spec, real=True)
            self.table[f"(1/{factor})"] = sym
        return sym

    def constant_divisor(self, q, where: str):
        """``q`` (a divisor) as it must be: a polynomial in symbols no ODE changes."""
        q = sympy.expand(q)
        if has_division(q):
            raise Unsupported(f"{where}: division by {q}, which divides itself")
        moving = sorted(s.name for s in q.free_symbols & self.changed)
        if moving:
            raise Unsupported(f"{where}: division by the term {q}, which the ODE changes "
                              f"({moving[0]}'; not polynomial)")
        return q

    def term(self, e, where: str):
        """``e`` with every division by a constant of the ODE replaced (see the module)."""
        if not has_division(e):
            return e
        e = sympy.expand(e)
        swap = {}
        for p in e.atoms(sympy.Pow):
            if not (p.exp.is_negative and not p.base.is_number):
                continue
            coeff, factors = sympy.factor_list(self.constant_divisor(p.base, where))
            k = -p.exp
            value = sympy.Integer(1) / coeff ** k
            for f, e_f in factors:
                if f in self.pinned:
                    value /= self.pinned[f] ** (e_f * k)
                else:
                    value *= self.symbol(f) ** (e_f * k)
            swap[p] = value
        out = sympy.expand(e.xreplace(swap))
        if has_division(out):
            raise Unsupported(f"{where}: a division that is not by a product of powers")
        return out

    def formula(self, f, where: str):
        """A Boolean with every comparison's sides rewritten by :meth:`term`."""
        if not isinstance(f, Boolean) or not has_division(f):
            return f
        if isinstance(f, sympy.core.relational.Relational):
            return f.func(self.term(f.lhs, where), self.term(f.rhs, where), evaluate=False)
        return f.func(*[self.formula(a, where) for a in f.args])

    def facts(self) -> list:
        """``f * (1/f) = 1`` for every reciprocal made."""
        return [sympy.Eq(sympy.expand(f * d), 1, evaluate=False) for f, d in self.of.items()]

    def premise(self, divisors, hypotheses) -> Boolean:
        """``H -> q_1 != 0 & ...`` for the written ``divisors``, ``H`` the ``hypotheses`` that
        divide by nothing."""
        qs = self.divisors = list(dict.fromkeys(self.constant_divisor(q, "divisor")
                                                for q in divisors if not q.is_number))
        H = sympy.And(*[h for h in hypotheses if not has_division(h)])
        return sympy.Implies(H, sympy.And(*[sympy.Ne(q, 0, evaluate=False) for q in qs]),
                             evaluate=False)
