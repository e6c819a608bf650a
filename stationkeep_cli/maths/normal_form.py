"""Normal forms of polynomials modulo a Groebner basis, exactly.

``NormalForms(ideal, gens, order)`` computes a Groebner basis of ``ideal`` (sympy.groebner)
once; ``normal_form(expr)`` is the remainder of ``expr`` modulo it, expanded: the same
expression as ``sympy.expand(G.reduce(expr)[1])``.  The remainder of the full reduction by a
Groebner basis is unique (it does not depend on the scaling of the basis nor on the order of
the division steps), so it is computed in sympy's low-level ring over QQ when the basis and
the expression have rational coefficients -- much cheaper than ``GroebnerBasis.reduce``,
which converts through ``Poly`` and its options on every call -- and by
``GroebnerBasis.reduce`` otherwise.  Where ``GroebnerBasis.reduce`` fails (a basis over ZZ
cannot take an expression with a coefficient 1/3: CoercionFailed), so does ``normal_form``,
with the same error: the answers, and the failures, are ``reduce``'s.
"""
from __future__ import annotations

from typing import Sequence

import sympy
from sympy.polys.domains import QQ
from sympy.polys.orderings import monomial_key
from sympy.polys.polyerrors import CoercionFailed
from sympy.polys.rings import PolyRing

__all__ = ["NormalForms"]


class NormalForms:
    def __init__(self, ideal: Sequence, gens: Sequence, order: str = "grevlex"):
        self.G = sympy.groebner(list(ideal), *gens, order=order)
        self.whole = self.G.exprs == [1]        # the ideal is the whole ring
        self.ring = None
        polys = self.G.polys
        self.integral = self.G.domain.is_ZZ     # reduce takes integer coefficients only
        if gens and all(P.domain.is_ZZ or P.domain.is_QQ for P in polys):
            self.ring = PolyRing(tuple(gens), QQ, monomial_key(order))
            self.elements = [self.ring.from_dict(dict(P.rep.to_dict()), P.domain)
                             for P in polys]

    def normal_form(self, expr) -> sympy.Expr:
        """The remainder of ``expr`` modulo the basis, expanded (0 when the ideal is the whole
        ring, whatever ``expr`` is)."""
        if self.whole:
            return sympy.Integer(0)
        if self.ring is not None:
            try:
                e = self.ring.from_expr(expr)
            except (ValueError, CoercionFailed):
                e = None
            if e is not None and not (self.integral and any(
                    QQ.denom(c) != 1 for c in e.values())):
                # a ring element's expression is expanded already (a sum of monomials with
                # rational coefficients): sympy.expand of it is the same expression
                return e.rem(self.elements).as_expr()
        return sympy.expand(self.G.reduce(sympy.expand(expr))[1])
