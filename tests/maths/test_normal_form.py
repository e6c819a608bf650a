"""Normal forms modulo a Groebner basis (maths/normal_form.py): the same expressions as
sympy's GroebnerBasis.reduce, on the low-level ring route and on the fallback route."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.maths.normal_form import NormalForms

d, e, g, h, s = sympy.symbols("d e g h s", real=True)
COHERENCE = [d * e - 1, g ** 2 + h ** 2 - 1, s ** 2 - 2]
EXPRS = [sympy.Integer(0), sympy.Integer(5), e * d, e ** 2 * d ** 2 * h, g ** 4 - h ** 4,
         (d * h + 1) ** 2 * e ** 2 - 3 * s ** 3, 2 * g * e * d - 2 * g]


@pytest.mark.parametrize("order", ["lex", "grevlex"])
@pytest.mark.parametrize("gens", [(d, e, g, h, s), (e, h, d, g, s)])
def test_normal_forms_are_those_of_groebner_reduce(order, gens):
    nf = NormalForms(COHERENCE, gens, order)
    assert nf.ring is not None
    G = sympy.groebner(COHERENCE, *gens, order=order)
    for expr in EXPRS:
        assert nf.normal_form(expr) == sympy.expand(G.reduce(sympy.expand(expr))[1]), expr
    # a basis over ZZ does not take 1/3 (GroebnerBasis.reduce fails): nor does normal_form
    for expr in (h / 3, sympy.Rational(1, 3) * s ** 3 + d * e):
        with pytest.raises(sympy.polys.polyerrors.CoercionFailed):
            G.reduce(expr)
        with pytest.raises(sympy.polys.polyerrors.CoercionFailed):
            nf.normal_form(expr)
    half = NormalForms([d * e - sympy.Rational(1, 2)], gens, order)    # a basis over QQ
    assert half.normal_form(d * e / 3 + h) == h + sympy.Rational(1, 6)
    assert nf.normal_form(d * e * h - h) == 0                       # in the ideal
    assert nf.normal_form(g ** 2) != g ** 2 or nf.normal_form(h ** 2) != h ** 2


def test_other_symbols_and_irrational_coefficients_take_the_reduce_route():
    nf = NormalForms([2 * d * e - 1], (d, e), "lex")
    # g is not a generator and sqrt(2) is not rational: GroebnerBasis.reduce answers
    G = sympy.groebner([2 * d * e - 1], d, e, order="lex")
    for expr in (g * d * e, sympy.sqrt(2) * d * e + e):
        try:
            want = sympy.expand(G.reduce(expr)[1])
        except sympy.polys.polyerrors.BasePolynomialError as exc:
            with pytest.raises(type(exc)):
                nf.normal_form(expr)
        else:
            assert nf.normal_form(expr) == want
    whole = NormalForms([d, d - 1], (d,), "lex")
    assert whole.normal_form(d ** 2 + 3) == 0                       # no common zero
    assert whole.normal_form(d / 3 + g) == 0                        # whatever the expression
