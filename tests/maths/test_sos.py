"""maths/sos.py: monomial bases, exact LDL^T, the Gram projection and the certificate check
(true AND false certificates: a wrong identity, an indefinite Gram matrix, a zero pivot with a
non-zero column, a sigma_0 that is not positive where it must be)."""
from __future__ import annotations

from fractions import Fraction as F

from stationkeep_cli.maths.sos import (Certificate, gram_polynomial, is_psd, ldl_pivots,
                                       monomials, project_gram, times)


def test_monomials_highest_degree_first_and_constant_last():
    m = monomials(2, 2)
    assert len(m) == 6 and m[-1] == (0, 0) and sum(m[0]) == 2
    assert monomials(3, 1, 1) == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]


def test_ldl_decides_semidefiniteness_exactly():
    assert ldl_pivots([[2, 1], [1, 1]]) == [2, F(1, 2)]
    assert is_psd([[1, 1], [1, 1]])                 # singular, PSD
    assert not is_psd([[1, 2], [2, 1]])             # eigenvalue -1
    assert not is_psd([[0, 1], [1, 5]])             # zero pivot, non-zero column
    assert not is_psd([[1, F(1, 2) + F(1, 10**12)], [F(1, 2), 1]])   # not symmetric
    eps = F(1, 10**30)                               # PSD only by a hair: still exact
    assert is_psd([[1, 1], [1, 1 + eps]]) and not is_psd([[1, 1], [1, 1 - eps]])


def test_projection_meets_the_target_exactly():
    basis = monomials(1, 1)                          # (x, 1)
    target = {(2,): F(1), (1,): F(-2), (0,): F(1)}   # (x - 1)^2
    Q = project_gram(basis, [[F(99, 100), F(-1)], [F(-1), F(101, 100)]], target)
    assert gram_polynomial(basis, Q) == target
    assert project_gram(basis, [[1, 0], [0, 1]], {(3,): F(1)}) is None   # x^3: out of reach


def test_certificate_holds_only_when_exact():
    x1 = {(1,): F(1)}
    # x^2 + x = x^2 + 1 * x on x >= 0 (sigma_0 = x^2, sigma_1 = 1)
    good = Certificate({(2,): F(1), (1,): F(1)}, ([(1,)], [[F(1)]]), ((x1, [(0,)], [[F(1)]]),))
    assert good.holds()
    wrong = Certificate({(2,): F(1), (1,): F(2)}, ([(1,)], [[F(1)]]), ((x1, [(0,)], [[F(1)]]),))
    assert not wrong.holds()
    negative = Certificate({(2,): F(-1)}, ([(1,)], [[F(-1)]]))
    assert not negative.holds()
    # positive: sigma_0 = x^2 is not positive everywhere (its basis lacks the constant)
    assert not Certificate({(2,): F(1)}, ([(1,)], [[F(1)]]), positive=True).holds()
    assert Certificate({(2,): F(1), (0,): F(1)}, (monomials(1, 1), [[F(1), 0], [0, F(1)]]),
                       positive=True).holds()


def test_equation_multipliers_enter_the_identity():
    # on x^2 = 1: 1 - x^2 ... target 0 = sigma_0 + t*(x^2 - 1) with sigma_0 = 1 - x^2? no:
    # x^4 - 1 = (x^2 + 1)(x^2 - 1): target x^4 - 1 with t = x^2 + 1 and sigma_0 = 0
    e = {(2,): F(1), (0,): F(-1)}
    t = {(2,): F(1), (0,): F(1)}
    cert = Certificate(times(e, t), ([(0,)], [[F(0)]]), (), ((e, t),))
    assert cert.holds()
    assert not Certificate(times(e, t), ([(0,)], [[F(0)]]), (), ((e, t),), positive=True).holds()


def test_substitution_of_an_affine_map_is_exact():
    from stationkeep_cli.maths.sos import substituted
    p = {(2, 1): F(3), (0, 1): F(-1), (0, 0): F(5)}          # 3 x^2 y - y + 5
    q = substituted(p, [(F(1, 2), F(4)), (F(-3), F(2))])     # x -> 1/2 + 4x, y -> -3 + 2y
    # 3 (1/2 + 4x)^2 (-3 + 2y) - (-3 + 2y) + 5, expanded (as sympy.expand has it)
    want = {(2, 1): F(96), (2, 0): F(-144), (1, 1): F(24), (1, 0): F(-36), (0, 1): F(-1, 2),
            (0, 0): F(23, 4)}
    assert q == want
    assert substituted(p, [(0, 1), (0, 1)]) == p


def test_a_certificate_with_a_float_entry_is_not_believed():
    from stationkeep_cli.maths.sos import Certificate
    target = {(2,): F(1), (0,): F(1)}            # x^2 + 1 = (x)^2 + (1)^2
    exact = [[F(1), F(0)], [F(0), F(1)]]
    assert Certificate(target, (((1,), (0,)), exact), positive=True).holds()
    floats = [[1.0, 0], [0, 1]]
    assert not Certificate(target, (((1,), (0,)), floats), positive=True).holds()
