"""backends/sos.py: exact SOS certificates prove only true claims.  True AND false instances:
a nonnegative polynomial that is not a sum of squares (Motzkin's) is not proved at its degree,
a polynomial negative somewhere is never proved, and no false claim of tests/cases.py is."""
from __future__ import annotations

import time

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.backends.sos import proved_by_sos, sos_suits
from stationkeep_cli.backends.simplify import simplified_parts
from stationkeep_cli.obligation import Obligation, Provenance

from cases import CASES

pytest.importorskip("clarabel")

x, y, a = sympy.symbols("x y a")
R = sympy.Rational
MOTZKIN = x**4*y**2 + x**2*y**4 - 3*x**2*y**2 + 1


def _ob(f) -> Obligation:
    return Obligation("sos", f, "", Provenance("test"), "implication")


def _proved(f, timeout=10.0) -> bool:
    r = proved_by_sos(_ob(f), timeout)
    assert r is None or r.verdict is Verdict.PROVED
    return r is not None


TRUE = [
    x**2 + 1 > 0,
    sympy.Implies(x > 0, x**2 + x > 0),
    sympy.Implies(x**2 + y**2 <= 1, x + y < R(142, 100)),          # sqrt(2) < 1.42
    sympy.Implies(sympy.Eq(x**2 + y**2, 1), x**4 + y**4 >= R(1, 2)),   # tight, on a circle
    sympy.Implies(sympy.And(x >= 0, x <= 1, y >= 0, y <= 1), x*y - x - y + 1 >= 0),
    # a strict barrier: on x^2 + y^2 = 1 the field (-x + y, -x - y) points inward
    sympy.Implies(sympy.Eq(x**2 + y**2 - 1, 0), 2*x*(-x + y) + 2*y*(-x - y) < 0),
    # a box far from the unit one (scaled onto it first): products of its sides
    sympy.Implies(sympy.And(x >= 0, x <= 10, y >= 0, y <= 10), x*y <= 101),
    sympy.Implies(sympy.And(x >= 1000, x <= 1010), x**2 - 2000*x + 1000001 > 0),
    # a disjunctive hypothesis: two cases
    sympy.Implies(sympy.Or(x >= 2, x <= -2), x**2 > 3),
]

FALSE = [
    MOTZKIN - R(1, 1000) >= 0,                                     # -1/1000 at x = y = 1
    MOTZKIN > 0,                                                   # 0 at x = y = 1
    sympy.Implies(x**2 + y**2 <= 1, x + y < R(141, 100)),          # sqrt(2) > 1.41
    sympy.Implies(sympy.Eq(x**2 + y**2, 1), x**4 + y**4 > R(1, 2)),   # = 1/2 at x^2 = 1/2
    sympy.Implies(x >= 0, x**2 - x >= 0),                          # x = 1/2
    sympy.Implies(sympy.Eq(x**2 + y**2 - 1, 0), 2*x*(-x + y) + 2*y*(x - y) < 0),  # x = y
    (x**2 - 2)**2 > 0,                                             # irrational zero
    sympy.Implies(sympy.Or(x >= 1, x <= -2), x**2 >= 4),           # x = 1
    sympy.Implies(sympy.And(x >= 0, x <= 10, y >= 0, y <= 10), x*y < 100),    # x = y = 10
    sympy.Implies(sympy.And(x >= 1000, x <= 1010), x**2 - 2000*x + 999999 > 0),   # x = 1000
]


@pytest.mark.parametrize("f", TRUE, ids=[str(f) for f in TRUE])
def test_true_claims_are_proved(f):
    assert _proved(f)


@pytest.mark.parametrize("f", FALSE, ids=[str(f) for f in FALSE])
def test_false_claims_are_never_proved(f):
    assert not _proved(f)


def test_motzkin_is_not_a_sum_of_squares():
    """Nonnegative, but no SOS of its degree: unknown (None), not proved."""
    assert sos_suits(simplified_parts(MOTZKIN >= 0)[0])
    assert not _proved(MOTZKIN >= 0)


@pytest.mark.parametrize("case", [c for c in CASES if not c.valid], ids=lambda c: c.name)
def test_no_false_case_is_proved(case):
    assert not _proved(case.obligation().closed_formula, 3.0)


def test_outside_the_shape_no_answer_at_once():
    t0 = time.monotonic()
    assert proved_by_sos(_ob(sympy.Implies(x > 0, sympy.exp(x) > 0)), 5.0) is None
    assert proved_by_sos(_ob(x**40 + 1 > 0), 5.0) is None          # degree too high
    assert time.monotonic() - t0 < 5.0


def test_a_quartic_barrier_premise():
    """A strict barrier condition of a quartic level set under a cubic field (2 variables)."""
    p = a**4/8 + a**2*y**2/4 + y**4/2 - 1
    f = {a: -a + y - a**3/3, y: -a - y}
    dp = sympy.expand(sum(sympy.diff(p, v) * f[v] for v in f))
    assert _proved(sympy.Implies(sympy.Eq(p, 0), dp < 0))
    assert not _proved(sympy.Implies(sympy.Eq(p, 0), dp < -100))


def test_the_decider_asks_sos_before_the_race(tmp_path, monkeypatch):
    """With z3's head start and the boxes made to give up, a part of the shape is proved by the SOS stage
    (backend "sos"); a false one is not proved by it (the race refutes it)."""
    from stationkeep_cli.backends import decide
    monkeypatch.setattr(decide, "_head_start", lambda *args: None)
    monkeypatch.setattr(decide, "decide_on_boxes", lambda *args, **kw: None)
    barrier = sympy.Implies(sympy.Eq(x**2 + y**2 - 1, 0), 2*x*(-x + y) + 2*y*(-x - y) < 0)
    wrong = sympy.Implies(sympy.Eq(x**2 + y**2 - 1, 0), 2*x*(-x + y) + 2*y*(x - y) < 0)
    with decide.Decider("auto", timeout_s=20, jobs=1, cache=False) as d:
        good, bad = d.decide([_ob(barrier), _ob(wrong)])
    assert good.verdict is Verdict.PROVED and good.backend == "sos"
    assert bad.verdict is Verdict.REFUTED
