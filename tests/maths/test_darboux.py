"""Darboux polynomials and first integrals (stationkeep_cli.maths.darboux): textbook systems with
known answers, the paper's Table 1 and eq. vcst, and planted Darboux polynomials.

The fields are built here with sympy (independent of the spec loader); the expected values
live only in this file.
"""
from __future__ import annotations

import pytest
import sympy
from hypothesis import HealthCheck, given, settings, strategies as st

from stationkeep_cli.maths.darboux import NotClosedError, darboux_polynomials, in_ideal, polynomial_form, rational_first_integrals, rational_lie_derivative, simplify_under_coherence
from stationkeep_cli.maths.lie import lie_derivative

x, y, z = sympy.symbols("x y z")
g, h, e, d, phi = sympy.symbols("g h e d phi", real=True)
s = sympy.Symbol("s", real=True)
R = sympy.Rational
COHERENCE = [g**2 + h**2 - 1, d * e - 1]


def station_field(u):
    """The paper's polynomial abstraction with the control u substituted."""
    return {g: sympy.expand(-(h * e + u) * h), h: sympy.expand((h * e + u) * g),
            e: g * e**2, d: -g, phi: sympy.expand(h * e + u)}


TURN = station_field(1)
PROPORTIONAL = station_field(-h)


def pairs(result):
    return {(p.polynomial, p.cofactor) for p in result.polynomials}


def same(a, b):
    return sympy.expand(a - b) == 0


def assert_all_darboux(result, field):
    """Independent re-check of everything the search returned."""
    for p in result.polynomials:
        assert sympy.expand(lie_derivative(p.polynomial, field) - p.cofactor * p.polynomial) == 0
    for space in result.spaces:
        for b in space.basis:
            assert sympy.expand(lie_derivative(b, field) - space.cofactor * b) == 0


# ---------------------------------------------------------------------------------------------
# textbook systems

def test_lotka_volterra_gives_exactly_x_and_y():
    a, b, c, dd = R(3, 2), R(1, 3), R(2), R(5, 4)
    field = {x: x * (a - b * y), y: y * (c * x - dd)}
    for degree in (1, 2, 3):
        r = darboux_polynomials(field, (x, y), degree)
        assert r.complete
        assert pairs(r) == {(x, a - b * y), (y, c * x - dd)}, degree
        assert_all_darboux(r, field)
    # the products are there, in the cofactor spaces, but not listed
    r = darboux_polynomials(field, (x, y), 2)
    (space,) = [sp for sp in r.spaces if same(sp.cofactor, a - b * y + c * x - dd)]
    assert space.basis == (x * y,)
    assert rational_first_integrals(r) == []     # the cofactors are independent


def test_lotka_volterra_cofactor_template_is_the_newton_polytope():
    r = darboux_polynomials({x: x * (1 - y), y: y * (x - 1)}, (x, y), 2)
    assert set(r.cofactor_template) == {1, x, y}


def test_diagonal_linear_system():
    field = {x: x, y: -y}
    r = darboux_polynomials(field, (x, y), 3)
    assert pairs(r) == {(x, 1), (y, -1)}
    (fi,) = rational_first_integrals(r)
    assert same(fi.expression, x * y)


def test_linear_eigenvector_forms():
    # x' = 2x + y, y' = x + 2y: left eigenvectors x + y (eigenvalue 3) and x - y (1)
    field = {x: 2 * x + y, y: x + 2 * y}
    r = darboux_polynomials(field, (x, y), 3)
    assert pairs(r) == {(x + y, 3), (x - y, 1)}
    assert r.cofactor_template == (1,)
    (fi,) = rational_first_integrals(r)
    assert same(fi.expression, (x + y) / (x - y) ** 3)
    assert rational_lie_derivative(fi.expression, field) == 0


def test_jordan_block_has_only_its_eigenvector():
    r = darboux_polynomials({x: x + y, y: y}, (x, y), 3)
    assert pairs(r) == {(y, 1)}


def test_three_dimensional_linear_system():
    field = {x: x, y: 2 * y, z: -3 * z}
    r = darboux_polynomials(field, (x, y, z), 3)
    assert pairs(r) == {(x, 1), (y, 2), (z, -3)}
    integrals = rational_first_integrals(r)
    assert len(integrals) == 2          # the relation lattice {k : k_x + 2 k_y - 3 k_z = 0}
    for i in integrals:
        assert rational_lie_derivative(i.expression, field) == 0
    exps = sympy.Matrix([[dict(i.factors).get(v, 0) for v in (x, y, z)] for i in integrals])
    assert exps.rank() == 2
    assert sympy.Matrix.vstack(exps, sympy.Matrix([[-2, 1, 0]])).rank() == 2   # y/x^2


def test_rotation_over_the_rationals():
    # x +- i*y are Darboux over QQ(i) only; over QQ their product is the first integral
    r = darboux_polynomials({x: -y, y: x}, (x, y), 2)
    assert pairs(r) == {(x**2 + y**2, 0)}
    assert r.extension_candidates > 0
    assert any("not over QQ" in n for n in r.notes)


def test_no_darboux_polynomial_below_degree_three():
    # x' = 1, y' = x^2.  The template is empty (the shifts (-1, 0) and (2, -1) span a segment
    # without a point >= 0 of degree <= 1), so every cofactor is 0; the polynomial first
    # integrals are the polynomials in x^3 - 3*y (characteristics): none of degree <= 2.
    field = {x: sympy.Integer(1), y: x**2}
    for degree in (1, 2):
        r = darboux_polynomials(field, (x, y), degree)
        assert r.polynomials == () and r.spaces == ()
        assert r.cofactor_template == () and r.complete
    r = darboux_polynomials(field, (x, y), 3)
    assert pairs(r) == {(x**3 - 3 * y, 0)}


def test_van_der_pol_has_no_invariant_algebraic_curve():
    # Odani (1995): the van der Pol oscillator has no invariant algebraic curves
    field = {x: y, y: -x + y * (1 - x**2)}
    r = darboux_polynomials(field, (x, y), 4)
    assert r.complete and r.polynomials == ()


@pytest.mark.slow
def test_cofactor_isolated_on_a_branch_with_a_spurious_curve():
    # regression: a branch of the elimination ended with free columns on an ideal whose
    # variety is a curve inside V(factors assumed nonzero) plus the one point (-1, 1, 1, -1);
    # the saturation finds the point: x - y + 1 with cofactor -x + y + z - 1
    field = {x: x * y + x * z - y**2 - y * z + y + z, y: x**2 - x * y + 2 * x - y + 1,
             z: -x * y - x - y * z - y - z}
    r = darboux_polynomials(field, (x, y, z), 2)
    assert r.complete
    assert pairs(r) == {(x - y + 1, -x + y + z - 1)}
    assert_all_darboux(r, field)


def test_zero_field_every_variable_is_a_first_integral():
    r = darboux_polynomials({x: sympy.Integer(0), y: sympy.Integer(0)}, (x, y), 2)
    assert pairs(r) == {(x, 0), (y, 0)}


def test_algebraic_coefficients_from_a_constant():
    r = darboux_polynomials({x: s * x, y: -y}, (x, y), 2, constants={s: sympy.sqrt(2)})
    assert r.ground_field == "QQ<sqrt(2)>"
    assert pairs(r) == {(x, sympy.sqrt(2)), (y, -1)}
    # eigenvalues (sqrt(2) +- sqrt(6))/2 are outside QQ(sqrt(2)): only the product is listed
    r = darboux_polynomials({x: s * x + y, y: x}, (x, y), 2, constants={s: sympy.sqrt(2)})
    assert pairs(r) == {(x**2 - sympy.sqrt(2) * x * y - y**2, sympy.sqrt(2))}
    assert_all_darboux(r, {x: sympy.sqrt(2) * x + y, y: x})


def test_constant_objects_with_a_value_attribute():
    class Constant:
        value = sympy.sqrt(2)
    r = darboux_polynomials({x: s * x}, (x,), 1, constants={s: Constant()})
    assert pairs(r) == {(x, sympy.sqrt(2))}


def test_not_closed_names_the_variable():
    with pytest.raises(NotClosedError) as info:
        darboux_polynomials(TURN, (g, h), 2)
    assert info.value.variable == g and info.value.offending == (e,)
    assert "g' mentions e" in str(info.value)
    with pytest.raises(NotClosedError, match="not among them") as info:
        darboux_polynomials(TURN, (d, e), 1)                # d' = -g, e' = g*e^2
    assert info.value.variable == d and info.value.offending == (g,)
    # (g, h, e, phi) is closed: phi' = h*e + 1 mentions only h and e
    assert darboux_polynomials(TURN, (g, h, e, phi), 1).complete
    # an unknown constant is not closed either
    with pytest.raises(NotClosedError, match="s"):
        darboux_polynomials({x: s * x}, (x,), 1)


def test_bad_input():
    with pytest.raises(ValueError, match="at least 1"):
        darboux_polynomials({x: x}, (x,), 0)
    with pytest.raises(ValueError, match="not polynomial"):
        darboux_polynomials({x: 1 / x}, (x,), 1)
    with pytest.raises(ValueError, match="twice"):
        darboux_polynomials({x: x}, (x, x), 1)


# ---------------------------------------------------------------------------------------------
# the paper: Table 1, d*e - 1, eq. vcst

def test_table1_turn_mode():
    r = darboux_polynomials(TURN, (g, h, e), 2)
    assert r.complete and r.ground_field == "QQ"
    got = pairs(r)
    assert (e, g * e) in got
    assert (1 + 2 * e * h, 2 * g * e) in got
    # nothing else but the first integral g^2 + h^2 (cofactor 0, mentioned in the paper)
    assert got == {(e, g * e), (1 + 2 * e * h, 2 * g * e), (g**2 + h**2, 0)}
    assert all(p.irreducible for p in r.polynomials)
    # e^2 has the cofactor of 1 + 2*e*h: that space is 2-dimensional, e^2 is a product
    (space,) = [sp for sp in r.spaces if sp.cofactor == 2 * g * e]
    assert len(space.basis) == 2
    assert_all_darboux(r, TURN)


def test_table1_proportional_mode():
    r = darboux_polynomials(PROPORTIONAL, (g, h, e), 2)
    assert r.complete
    got = pairs(r)
    assert (e, g * e) in got
    assert any(p == h and same(c, (e - 1) * g) for p, c in got)
    assert len(got) == 3 and (g**2 + h**2, 0) in got
    assert_all_darboux(r, PROPORTIONAL)


@pytest.mark.parametrize("field", [TURN, PROPORTIONAL], ids=["turn", "proportional"])
def test_de_minus_1_is_darboux_in_every_mode(field):
    r = darboux_polynomials(field, (g, h, e, d, phi), 2)
    assert (d * e - 1, g * e) in pairs(r)
    assert r.complete


def test_five_variables_degree_three_turn():
    # beyond the paper: the full system at degree 3 finds d^2*e - 2*d - 2*h (cofactor g*e),
    # i.e. e*(-V) + ... : (d^2*e - 2*d - 2*h)/e is a first integral, -(d^2 + 2*d*h) under d*e = 1
    r = darboux_polynomials(TURN, (g, h, e, d, phi), 3)
    assert r.complete
    got = pairs(r)
    assert {(e, g * e), (d * e - 1, g * e), (1 + 2 * e * h, 2 * g * e), (g**2 + h**2, 0),
            (d**2 * e - 2 * d - 2 * h, g * e)} == got
    assert_all_darboux(r, TURN)


def test_five_variables_degree_three_proportional():
    r = darboux_polynomials(PROPORTIONAL, (g, h, e, d, phi), 3)
    assert r.complete
    got = pairs(r)
    assert (d * e - 1, g * e) in got and (e, g * e) in got
    assert any(p == h and same(c, (e - 1) * g) for p, c in got)
    assert len(got) == 4


def test_vcst_first_integral_and_its_polynomial_form():
    r = darboux_polynomials(TURN, (g, h, e), 2)
    integrals = rational_first_integrals(r)
    vcst = [i for i in integrals if same(i.expression, (1 + 2 * e * h) / e**2)]
    assert len(vcst) == 1
    (vcst,) = vcst
    assert dict(vcst.factors) == {e: -2, 1 + 2 * e * h: 1}
    assert rational_lie_derivative(vcst.expression, TURN) == 0
    form = polynomial_form(vcst, COHERENCE, positive=[d])
    assert form.relation == "equal" and form.multiplier == 1 and not form.constant
    assert same(form.expression, d**2 + 2 * d * h)
    # the other integral, g^2 + h^2, is constant on coherent states
    (other,) = [i for i in integrals if i is not vcst]
    assert same(other.expression, g**2 + h**2)
    assert polynomial_form(other, COHERENCE).constant


def test_vcst_derivative_in_the_proportional_mode():
    vcst = (1 + 2 * e * h) / e**2
    deriv = rational_lie_derivative(vcst, PROPORTIONAL)
    assert sympy.simplify(deriv - (-2 * g * (h + 1) / e)) == 0
    simple = simplify_under_coherence(deriv, COHERENCE)
    assert sympy.simplify(simple - (-2 * g * (h + 1) / e)) == 0
    # and of the polynomial form: -2*g*d*(h + 1) modulo d*e = 1
    dv = lie_derivative(d**2 + 2 * d * h, PROPORTIONAL)
    assert in_ideal(dv - (-2 * g * d * (h + 1)), COHERENCE)
    assert not in_ideal(dv, COHERENCE)


def test_five_variable_integrals_include_trivial_ones():
    r = darboux_polynomials(TURN, (g, h, e, d, phi), 2)
    forms = {}
    for i in rational_first_integrals(r):
        forms[sympy.factor(i.expression)] = polynomial_form(i, COHERENCE, positive=[d])
    de = forms[sympy.factor((d * e - 1) / e)]
    assert de.constant and de.expression == 0          # d - 1/e vanishes on coherent states
    vcst = forms[sympy.factor((1 + 2 * e * h) / e**2)]
    assert same(vcst.expression, d**2 + 2 * d * h) and not vcst.constant


def test_polynomial_form_rules():
    # a positive multiple: g^2 is an even power, positive where V is defined
    form = polynomial_form((1 + 2 * e * h) / (e**2 * g**2), COHERENCE, positive=[d])
    assert form.relation == "positive multiple" and form.multiplier == g**2
    assert same(form.expression, d**2 + 2 * d * h)
    # a denominator that is neither inverted nor known positive: no polynomial form
    assert polynomial_form((1 + 2 * e * h) / (e**2 * g), COHERENCE) is None
    assert polynomial_form((1 + 2 * e * h) / (e**2 * (g + h)), COHERENCE) is None
    # a polynomial stays as it is
    form = polynomial_form(d**2 + 2 * d * h, COHERENCE)
    assert form.expression == d**2 + 2 * d * h and form.rule == "already a polynomial"


def test_modulo_coherence_finds_the_factors_of_v():
    # modulo g^2 + h^2 - 1, d*e - 1: V = d^2 + 2*d*h = d*(d + 2*h), with cofactors -g*e, g*e
    r = darboux_polynomials(TURN, (g, h, e, d), 2, modulo=COHERENCE)
    got = pairs(r)
    assert (d, -g * e) in got and (d + 2 * h, g * e) in got and (e, g * e) in got
    assert not r.complete and "template" in r.scope
    assert r.modulo
    for p, c in got:
        assert in_ideal(lie_derivative(p, TURN) - c * p, COHERENCE)


# ---------------------------------------------------------------------------------------------
# planted Darboux polynomials: f = (p_y*H + p*A, -p_x*H + p*B) has L_f(p) = (p_x*A + p_y*B)*p

small = st.integers(min_value=-2, max_value=2)


def poly_from(coeffs, monomials):
    return sum((c * m for c, m in zip(coeffs, monomials)), sympy.Integer(0))


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(small, min_size=6, max_size=6), st.lists(small, min_size=3, max_size=3),
       st.lists(small, min_size=3, max_size=3), st.lists(small, min_size=3, max_size=3))
def test_planted_darboux_polynomial_is_found(pc, hc, ac, bc):
    p = poly_from(pc, [x**2, x * y, y**2, x, y, 1])
    H = poly_from(hc, [x, y, 1])
    A = poly_from(ac, [x, y, 1])
    B = poly_from(bc, [x, y, 1])
    if not p.free_symbols:
        return
    field = {x: sympy.expand(sympy.diff(p, y) * H + p * A),
             y: sympy.expand(-sympy.diff(p, x) * H + p * B)}
    cofactor = sympy.expand(sympy.diff(p, x) * A + sympy.diff(p, y) * B)
    assert sympy.expand(lie_derivative(p, field) - cofactor * p) == 0
    r = darboux_polynomials(field, (x, y), 2)
    assert r.complete
    assert_all_darboux(r, field)
    spaces = [sp for sp in r.spaces if same(sp.cofactor, cofactor)]
    if cofactor == 0:
        basis = [b for sp in spaces for b in sp.basis] + [sympy.Integer(1)]
    else:
        assert spaces, (field, p)
        basis = list(spaces[0].basis)
    monos = [x**2, x * y, y**2, x, y, sympy.Integer(1)]

    def vec(q):
        P = sympy.Poly(q, x, y)
        return [P.coeff_monomial(m) for m in monos]
    M = sympy.Matrix([vec(b) for b in basis])
    assert sympy.Matrix.vstack(M, sympy.Matrix([vec(p)])).rank() == M.rank()


# two routes to the spectrum (splitting off the top-degree cofactor first, or all cofactor
# coefficients at once) must give the same cofactor spaces; quadratic fields keep the route
# without the split fast

@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(small, min_size=6, max_size=6), small, small, small,
       st.lists(small, min_size=3, max_size=3))
def test_both_routes_to_the_spectrum_agree(pc, H, A, B, qc):
    import stationkeep_cli.maths.darboux as darboux
    p = poly_from(pc, [x**2, x * y, y**2, x, y, 1])
    q = poly_from(qc, [x * y, x, 1])
    field = {x: sympy.expand(sympy.diff(p, y) * H + p * A + q),
             y: sympy.expand(-sympy.diff(p, x) * H + p * B)}
    spaces = []
    try:
        for peel in (True, False):
            darboux._PEEL_TOP_DEGREE = peel
            r = darboux_polynomials(field, (x, y), 2)
            assert r.complete
            spaces.append(sorted((str(sp.cofactor), sp.basis) for sp in r.spaces))
    finally:
        darboux._PEEL_TOP_DEGREE = True
    assert spaces[0] == spaces[1]


def test_without_space_bases_the_same_polynomials_and_no_spaces():
    """space_bases=False (the reachability builder's call): the listed polynomials, their
    cofactors and the scope are unchanged; only the bases of the cofactor spaces are left out."""
    a, b, c, dd = R(3, 2), R(1, 3), R(2), R(5, 4)
    for field, gens, modulo in [({x: x * (a - b * y), y: y * (c * x - dd)}, (x, y), None),
                                ({x: -y, y: x}, (x, y), None),
                                ({x: -y * z, y: x * z, z: sympy.Integer(0)}, (x, y, z),
                                 [x ** 2 + y ** 2 - 1])]:
        full = darboux_polynomials(field, gens, 2, modulo=modulo)
        short = darboux_polynomials(field, gens, 2, modulo=modulo, space_bases=False)
        assert short.polynomials == full.polynomials and full.polynomials
        assert (short.complete, short.scope, short.notes) == (full.complete, full.scope,
                                                               full.notes)
        assert short.spaces == () and full.spaces


def test_polynomial_first_integrals_are_the_kernel_of_the_lie_derivative():
    from stationkeep_cli.maths.darboux import polynomial_first_integrals
    x, y = sympy.symbols("x y")
    # a planar Hamiltonian system with a quartic energy (beyond a degree-3 Darboux search)
    fld = {x: y, y: x - x ** 3}
    (W,) = polynomial_first_integrals(fld, (x, y), 4)
    assert sympy.expand(lie_derivative(W, fld)) == 0 and sympy.Poly(W, x, y).total_degree() == 4
    assert polynomial_first_integrals(fld, (x, y), 3) == []
    # damped: no polynomial first integral; a parameter in the field: not over QQ, none sought
    assert polynomial_first_integrals({x: y, y: -x - y}, (x, y), 4) == []
    assert polynomial_first_integrals({x: sympy.Symbol("a") * y, y: -x}, (x, y), 4) == []
    # the rotation: x^2 + y^2 and its square span the kernel up to degree 4
    basis = polynomial_first_integrals({x: -y, y: x}, (x, y), 4)
    assert len(basis) == 2 and all(sympy.expand(lie_derivative(b, {x: -y, y: x})) == 0
                                   for b in basis)
