"""The LZZ decision procedure (stationkeep_cli/lzz.py) on small systems verified by hand.

Every verdict below is the backend's on the exact LZZ conditions; counterexamples are checked
exactly and must be boundary states where the flow leaves the set."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict, falsifies
from stationkeep_cli.backends.z3backend import Z3Backend
from stationkeep_cli.maths.lzz import Flow, exit_conditions, invariance_conditions, is_invariant_ideal
from stationkeep_cli.obligation import Obligation, Provenance
from stationkeep_cli.spec.formula import FormulaContext, parse_formula

x, y, z = sympy.symbols("x y z", real=True)
Z3 = Z3Backend()


def decide(flow, S, H=sympy.true):
    """(verdict, counterexample) of S & H -> [x' = f & H] S, via both LZZ conditions."""
    out = []
    for name, cond in zip(("inward", "closed"), invariance_conditions(flow, S, H)):
        ob = Obligation(f"lzz/{name}", cond, "test", Provenance("test"), "lzz")
        r = Z3.check(ob, 20)
        assert r.verdict in (Verdict.PROVED, Verdict.REFUTED), r.reason
        if r.verdict is Verdict.REFUTED:
            assert falsifies(ob, r.counterexample) is True
        out.append(r)
    refuted = [r for r in out if r.verdict is Verdict.REFUTED]
    return (Verdict.REFUTED, refuted[0].counterexample) if refuted else (Verdict.PROVED, None)


def F(text):
    return parse_formula(text, FormulaContext(symbols={"x": x, "y": y, "z": z}))


# x' = 1, y' = x^2: at the origin y' = y'' = 0 and y''' = 2, so the sign of y near 0+ is only
# decided by the third derivative (y(t) = t^3/3 from the origin).
CUBIC = Flow({x: sympy.Integer(1), y: x ** 2}, [x, y])
# x' = -y, y' = x: rotation, counterclockwise
ROT = Flow({x: -y, y: x}, [x, y])


def test_ideal_chain_of_the_cubic_needs_three_derivatives():
    # y, y', y'', y''' = 2: <y, x^2, 2*x, 2> is the unit ideal, so the chain stops there
    assert CUBIC.chain(y) == (y, x ** 2, 2 * x, 2)
    assert CUBIC.reversed().chain(y) == (y, -x ** 2, 2 * x, -2)
    assert ROT.chain(x ** 2 + y ** 2 - 1) == (x ** 2 + y ** 2 - 1,)   # first integral


@pytest.mark.parametrize("S, expected", [
    ("y >= 0", Verdict.PROVED),            # closed, entered at the origin only at third order
    ("y > 0", Verdict.PROVED),             # open: the origin is reached from y < 0, not from S
    ("y <= 0", Verdict.REFUTED),           # left at the origin (third order) and where x != 0
    ("y < 0", Verdict.REFUTED),            # open and left through y = 0
    ("y = 0", Verdict.REFUTED),
])
def test_higher_order_tangency_closed_and_open(S, expected):
    verdict, cex = decide(CUBIC, F(S))
    assert verdict is expected
    if cex is not None:
        assert cex["y"] == 0                # a boundary state where the flow leaves


def test_leaving_at_third_order_only():
    """S = {y <= 0 & x >= 0} with the domain x >= 0 is left at every state with y = 0: at the
    origin only the third derivative shows it (y' = y'' = 0, y''' = 2 > 0)."""
    verdict, cex = decide(CUBIC, F("y <= 0 & x >= 0"), F("x >= 0"))
    assert verdict is Verdict.REFUTED
    assert cex["y"] == 0 and cex["x"] >= 0
    # the inward condition alone, at the origin: it fails there
    inward, _closed = invariance_conditions(CUBIC, F("y <= 0 & x >= 0"), F("x >= 0"))
    assert inward.subs({x: 0, y: 0}) == sympy.false


def test_a_domain_that_does_not_save_a_false_claim():
    verdict, cex = decide(CUBIC, F("y <= 0"), F("x <= 0"))
    # with the domain x <= 0 the flow can only run until x = 0; y(t) = y0 + (x(t)^3 - x0^3)/3
    # stays <= 0 iff y0 <= x0^3/3, which fails e.g. at (x0, y0) = (-1, -1/10): refuted
    assert verdict is Verdict.REFUTED
    assert cex["y"] == 0 and cex["x"] < 0


def test_rotation_quarter_planes():
    # the upper half plane is left through the negative x-axis
    verdict, cex = decide(ROT, F("y >= 0"))
    assert verdict is Verdict.REFUTED and cex["y"] == 0 and cex["x"] < 0
    # ... unless the domain x >= 0 stops the runs first: a domain that makes a false claim true
    assert decide(ROT, F("y >= 0"), F("x >= 0"))[0] is Verdict.PROVED
    # discs and circles are invariant (first integral)
    assert decide(ROT, F("x^2 + y^2 <= 1"))[0] is Verdict.PROVED
    assert decide(ROT, F("x^2 + y^2 = 1"))[0] is Verdict.PROVED
    assert decide(ROT, F("x^2 + y^2 < 1"))[0] is Verdict.PROVED
    # a closed half disc is not (its flat side is crossed)
    assert decide(ROT, F("x^2 + y^2 <= 1") & F("y >= 0"))[0] is Verdict.REFUTED


def test_rotation_equilibrium_and_its_complement():
    origin = F("x = 0") & F("y = 0")
    assert decide(ROT, origin)[0] is Verdict.PROVED
    assert decide(ROT, ~origin)[0] is Verdict.PROVED       # uniqueness: never reached
    assert decide(ROT, F("x >= 0") & F("y = 0"))[0] is Verdict.REFUTED


def test_growth_boundary_state():
    grow = Flow({x: x}, [x])
    assert decide(grow, F("x > 0"))[0] is Verdict.PROVED       # x = 0 is an equilibrium
    assert decide(grow, F("x >= 0"))[0] is Verdict.PROVED
    verdict, cex = decide(grow, F("x < 1"))
    assert verdict is Verdict.REFUTED and cex["x"] == 1        # the state where it leaves
    # under the domain x <= 1 the set x <= 1 is invariant, x < 1 is not (x = 1 is reached)
    assert decide(grow, F("x <= 1"), F("x <= 1"))[0] is Verdict.PROVED
    assert decide(grow, F("x < 1"), F("x <= 1"))[0] is Verdict.REFUTED


def test_modulo_an_invariant_ideal():
    """x' = -x, z' = z keeps x*z = 1 (z = 1/x): on that curve x > 0 is invariant; the ideal
    must be invariant, or Flow refuses it."""
    field = {x: -x, z: z}
    assert is_invariant_ideal([x * z - 1], field, [x, z])
    flow = Flow(field, [x, z], [x * z - 1])
    assert flow.chain(x) == (x,)                      # <x*z - 1, x> is the unit ideal
    assert decide(flow, F("x > 0") & F("x*z = 1"))[0] is Verdict.PROVED
    with pytest.raises(ValueError):
        Flow({x: sympy.Integer(1), z: z}, [x, z], [x * z - 1])


def test_exit_conditions_catch_a_target_on_the_domain_boundary():
    """x' = 1 from S = {x < 0} to the target x = 0: with the closed domain x <= 0 the run may
    end on the target; with the open domain x < 0 it never can (dL: the last state is in H)."""
    S, XT = F("x < 0"), F("x = 0")
    for H, ok in ((F("x <= 0"), True), (F("x < 0"), False)):
        reached, entered = exit_conditions(Flow({x: sympy.Integer(1)}, [x]), S, XT, H)
        r = Z3.check(Obligation("exit", reached, "", Provenance("test"), "lzz"), 10)
        assert (r.verdict is Verdict.PROVED) is ok
        if not ok:
            assert r.counterexample == {"x": 0}
        r = Z3.check(Obligation("exit", entered, "", Provenance("test"), "lzz"), 10)
        assert r.verdict is Verdict.PROVED     # the target is closed: it is never entered at once


def test_exit_entered_catches_an_open_target():
    """x' = 1 from S = {x <= 0} to the open target x > 0 with domain x <= 0: the first time is
    not attained; at x = 0 the flow enters the target and leaves the domain at once."""
    reached, entered = exit_conditions(Flow({x: sympy.Integer(1)}, [x]), F("x <= 0"), F("x > 0"),
                                       F("x <= 0"))
    assert Z3.check(Obligation("e", reached, "", Provenance("t"), "lzz"), 10).verdict is Verdict.PROVED
    r = Z3.check(Obligation("e", entered, "", Provenance("t"), "lzz"), 10)
    assert r.verdict is Verdict.REFUTED and r.counterexample == {"x": 0}


CHAIN_CASES = [
    # (field, gens, ideal, polynomials): rational fields take the low-level ring route
    ({x: sympy.Integer(1), y: x ** 2}, [x, y], [], [y, x * y - 1, x ** 3 + y]),
    ({x: -y, y: x}, [x, y], [], [x ** 2 + y ** 2 - 1, x, x * y]),
    ({x: x * (1 - y), y: y * (x - 1)}, [x, y], [], [x, y, x + y - 2, x * y - 1]),
    ({x: -y, y: x, z: sympy.Integer(0)}, [x, y, z], [x ** 2 + y ** 2 - 1],
     [x, y - sympy.Rational(1, 2), x * z]),
    ({x: -z * y, y: z * x, z: sympy.Integer(0)}, [x, y, z], [z ** 2 - 2], [x - z, y ** 2 - 1]),
    # irrational coefficients in p: the route through sympy.groebner
    ({x: -y, y: x}, [x, y], [], [x - sympy.sqrt(2) * y, x ** 2 - sympy.sqrt(2)]),
]


@pytest.mark.parametrize("field, gens, ideal, polys", CHAIN_CASES)
def test_ideal_chains_are_the_same_on_both_routes(field, gens, ideal, polys):
    """The chains computed in QQ[gens] with bases extended prefix by prefix are those of
    sympy.groebner on each prefix's generators (and a zero-dimensional or empty prefix ends
    the chain on both)."""
    fast = Flow(field, gens, ideal)
    slow = Flow(field, gens, ideal)
    slow._core.ring = None                       # force the sympy.groebner route
    for p in polys + [-q for q in polys] + [sympy.Integer(0), sympy.Integer(3)]:
        assert fast.chain(p) == slow.chain(p), p
        assert fast.reversed().chain(p) == slow.reversed().chain(p), p
        assert fast.positive(p) == slow.positive(p) and fast.vanishing(p) == slow.vanishing(p)
    assert fast._core.ring is not None
