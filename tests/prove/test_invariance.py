"""The invariance rules, one by one and as a portfolio: true sets are proved by the rule named,
false ones are never proved (and LZZ names a state where the set is left)."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict, falsifies
from stationkeep_cli.obligation import Provenance
from stationkeep_cli.prove.invariance import ODE, invariance_plan

x, y, z = sympy.symbols("x y z")
PROV = Provenance("test")


def plan(field, inv, domain=sympy.true, method="auto"):
    return invariance_plan(ODE(field, domain), inv, prefix="t", provenance=PROV, method=method)


# (field, domain, invariant, the rule that proves it first)
TRUE = [
    ({x: -x}, sympy.true, x ** 2 <= 1, "dI"),
    ({x: y, y: -x}, sympy.true, x ** 2 + y ** 2 <= 1, "dI"),
    ({x: 1}, x <= 3, x <= 3, "dW"),
    # Lotka-Volterra: not a differential invariant, Darboux in each conjunct (cofactors 1-y, x-1)
    ({x: x * (1 - y), y: y * (x - 1)}, sympy.true, sympy.And(x > 0, y > 0), "dC(dbx, dbx)"),
    # a Darboux equality: x' = x*y vanishes on x = 0 only through the cofactor y
    ({x: x * y, y: 1}, sympy.true, sympy.Eq(x, 0), "dbx"),
    # the second conjunct needs the first in the domain: a differential cut
    ({x: y, y: 0}, sympy.true, sympy.And(y >= 0, x >= 0), "dC(dI, dI)"),
    # Darboux inequality of the corpus ("Dynamics: Darboux inequality"): x+z >= 0 under
    # x' = x^2, z' = z*x + y with y = x^2 in the domain
    ({x: x ** 2, z: z * x + y}, sympy.Eq(y, x ** 2), x + z >= 0, "dbx"),
    # the cofactor (x + 1) divides p' only once the domain's definition y = x^2 is put in
    # (y' keeps y = x^2; the corpus's "Fractional Darboux equality" rescaled has this form)
    ({x: y + x, y: 2 * x * (y + x), z: x * z + z}, sympy.Eq(y, x ** 2), sympy.Eq(x + z, 0),
     "dbx"),
]

FALSE = [
    ({x: y, y: -x}, sympy.true, x <= 1),
    ({x: 1}, sympy.true, x <= 3),
    ({x: x ** 2}, sympy.true, x <= 1),
    ({x: x * (1 - y), y: y * (x - 1)}, sympy.true, sympy.And(x > 0, y > 1)),
    ({x: -y, y: x}, sympy.true, sympy.And(x >= 0, y >= 0)),
    # as above with y = x^2 + 1: p' = (x + 1)*p + 1 on the domain, so x + z = 0 is left
    ({x: y + x, y: 2 * x * (y + x), z: x * z + z}, sympy.Eq(y, x ** 2 + 1), sympy.Eq(x + z, 0)),
]


@pytest.mark.parametrize("field, domain, inv, rule", TRUE)
def test_true_invariants_are_proved_by_the_cheapest_rule(run_plan, field, domain, inv, rule):
    out = run_plan(plan(field, inv, domain))
    assert out.proved, out.failure_text()
    assert out.rule == rule
    used = [a for a in out.attempts if a.used]
    assert used and all(a.result.verdict is Verdict.PROVED for a in used)
    # the proof's obligations carry the rule in their ids: <prefix>[/cutK]/<rule>/<premise>
    assert all(a.obligation.id.startswith("t/") for a in used)


@pytest.mark.parametrize("field, domain, inv", FALSE)
def test_false_invariants_are_never_proved(run_plan, field, domain, inv):
    out = run_plan(plan(field, inv, domain))
    assert not out.proved and not out.unknown
    assert out.left_at is not None           # LZZ is exact: a state where the set is left
    cex = out.left_at.result.counterexample
    assert falsifies(out.left_at.obligation, cex) is True
    assert "lzz" in out.failure_text()


@pytest.mark.parametrize("method, field, inv", [
    ("dI", {x: -x}, x ** 2 <= 1),
    ("darboux", {x: x * y, y: 1}, sympy.Eq(x, 0)),
    ("barrier", {x: -1 - x ** 2}, x <= 0),
    ("lzz", {x: x * (1 - y), y: y * (x - 1)}, sympy.And(x > 0, y > 0)),
    ("dW", {x: 1}, sympy.true),
])
def test_a_forced_method_proves_its_true_case(run_plan, method, field, inv):
    out = run_plan(plan(field, inv, method=method))
    assert out.proved, out.failure_text()
    assert {s.rule for s in out.steps} <= {{"darboux": "dbx"}.get(method, method)}


@pytest.mark.parametrize("method", ["dI", "darboux", "barrier", "lzz", "dW"])
def test_a_forced_method_never_proves_a_false_set(run_plan, method):
    out = run_plan(plan({x: 1}, x <= 3, method=method))
    assert not out.proved


def test_a_forced_method_that_does_not_apply_is_not_a_proof(run_plan):
    # dI cannot show the Lotka-Volterra quadrant: forcing it must not fall back to others
    out = run_plan(plan({x: x * (1 - y), y: y * (x - 1)}, sympy.And(x > 0, y > 0), method="dI"))
    assert not out.proved
    assert all(a.rule == "dI" for a in out.attempts)


def test_unknown_method_is_rejected():
    with pytest.raises(ValueError):
        plan({x: 1}, x <= 1, method="magic")


def test_dbx_premise_has_the_cofactor_and_the_strict_antecedent(run_plan):
    out = run_plan(plan({x: x * (1 - y), y: y * (x - 1)}, x > 0))
    (step,) = out.steps
    assert step.rule == "dbx" and sympy.expand(step.cofactor - (1 - y)) == 0
    ob = next(a.obligation for a in out.attempts if a.rule == "dbx")
    # Q & p > 0 -> p' >= q*p  (KeYmaera X's dbx condition for >)
    assert ob.formula.args[0].has(x > 0)


def test_lzz_answers_the_same_when_its_flow_is_reused(run_plan):
    """The LZZ flow of an ODE is made once per process (its chains kept): a true set and a
    false one under the same field, each twice, in either order."""
    field = {x: x * (1 - y), y: y * (x - 1)}
    for _ in range(2):
        ok = run_plan(plan(field, sympy.And(x > 0, y > 0), method="lzz"))
        bad = run_plan(plan(field, sympy.And(x > 0, y > 1), method="lzz"))
        assert ok.proved and "lzz" in ok.rule
        assert not bad.proved and bad.left_at is not None


def test_lzz_refuting_one_conjunct_is_not_a_state_where_the_whole_set_is_left():
    """Under the rotation x' = -y, y' = x the disc & x <= 2 is invariant (it is the disc), while
    x <= 2 alone is left at x = 2, y < 0.  When the disc's premises and LZZ on the whole set
    are not decided (here: answered unknown), LZZ's refutation of x <= 2 on its own must not be
    reported as a state where the set is left: the outcome is unknown, with no ``left_at``."""
    from stationkeep_cli.backends.base import Result
    from stationkeep_cli.prove.plans import drive

    from .conftest import InProcessZ3

    z3 = InProcessZ3()

    class OnlyTheHalfPlane:     # decides the premises about x <= 2 alone, nothing else
        def decide(self, obligations):
            return [z3.decide([ob])[0] if ob.description.startswith("x - 2 <= 0 ")
                    else Result(ob.id, "-", Verdict.UNKNOWN, None, "held back by the test")
                    for ob in obligations]

    inv = sympy.And(x ** 2 + y ** 2 <= 1, x <= 2)
    out = drive(plan({x: -y, y: x}, inv), OnlyTheHalfPlane())
    refuted = [a for a in out.attempts if a.rule == "lzz" and a.result.verdict is Verdict.REFUTED]
    assert refuted and all("/cut" in a.obligation.id for a in refuted)   # x <= 2 alone: left
    assert not out.proved and out.unknown and out.left_at is None
    # decided for real, the whole set is proved (by cuts or by LZZ on the whole set)
    assert drive(plan({x: -y, y: x}, inv), z3).proved


def test_lzz_over_many_symbols_is_built_in_a_child_and_a_cut_off_build_is_unknown(
        run_plan, monkeypatch):
    """From LZZ_CHILD_SYMBOLS symbols on, LZZ's conditions are built in a contained child with
    a hard limit: the same verdicts as in-process (a true set proved, a false one refuted
    exactly), and a build cut off by the limit is unknown -- never proved, never 'not
    proved' as if every method had been tried."""
    from stationkeep_cli.prove import invariance
    w = sympy.Symbol("w")
    field = {x: x * (1 - y), y: y * (x - 1), z: 0, w: 0}
    assert len(field) >= invariance.LZZ_CHILD_SYMBOLS
    ok = run_plan(plan(field, sympy.And(x > 0, y > 0, z > 0, w > 0), method="lzz"))
    bad = run_plan(plan(field, sympy.And(x > 0, y > 1, z > 0, w > 0), method="lzz"))
    assert ok.proved and "lzz" in ok.rule
    assert not bad.proved and not bad.unknown
    monkeypatch.setattr(invariance, "LZZ_BUILD_SECONDS", 1e-6)
    invariance._FLOWS.clear()       # (the flow built above would answer at once from memory)
    cut = run_plan(plan(field, sympy.And(x > 0, y > 0, z > 0, w > 0), method="lzz"))
    assert not cut.proved and cut.unknown
    assert "not built within" in cut.failure_text()


def test_a_premise_no_solver_decides_does_not_starve_the_barrier():
    """With a deadline and a premise limit, dI's first try gets a third of the time left and
    dbx's half of the rest (their obligations' time_limit), so the barrier premise after them
    is still decided with the whole limit."""
    import time

    from stationkeep_cli.backends.base import Result
    from stationkeep_cli.prove.plans import drive

    from .conftest import InProcessZ3

    z3 = InProcessZ3()
    seen = []

    class SlowDI:       # dI's and dbx's premises "take" their whole limit: unknown
        def decide(self, obligations):
            out = []
            for ob in obligations:
                seen.append((ob.id, ob.time_limit))
                if "/dI/" in ob.id or "/dbx/" in ob.id:
                    out.append(Result(ob.id, "-", Verdict.UNKNOWN, None, "time limit"))
                else:
                    out.append(z3.decide([ob])[0])
            return out

    # x^2 + y^2 <= 1 under a spiral inward: dI holds too, but the test's solver never says so
    field = {x: -x + y, y: -x - y}
    p = invariance_plan(ODE(field), x ** 2 + y ** 2 <= 1, prefix="t", provenance=PROV,
                        deadline=time.monotonic() + 6, premise_seconds=5)
    out = drive(p, SlowDI())
    assert out.proved and out.rule == "barrier"
    di = [limit for i, limit in seen if "/dI/" in i]
    dbx = [limit for i, limit in seen if "/dbx/" in i]
    assert di and di[0] is not None and di[0] <= 2.1          # a third of ~6 s
    assert dbx and dbx[0] is not None and dbx[0] <= 3.1       # half of what is left
    assert all(limit is None for i, limit in seen if "/barrier/" in i)
    # without the deadline nothing is cut: the driver's limit for every premise
    seen.clear()
    out = drive(plan(field, x ** 2 + y ** 2 <= 1), SlowDI())
    assert out.proved and all(limit is None for _, limit in seen)


def test_a_cut_off_premise_is_tried_again_with_the_whole_limit():
    import time

    from stationkeep_cli.backends.base import Result
    from stationkeep_cli.prove.plans import drive

    from .conftest import InProcessZ3

    z3 = InProcessZ3()
    limits = []

    class NeedsTime:    # dI's premise is proved only with 3 s or more, dbx's never
        def decide(self, obligations):
            out = []
            for ob in obligations:
                if "/dbx/" in ob.id or "/barrier/" in ob.id:
                    out.append(Result(ob.id, "-", Verdict.UNKNOWN, None, "held back"))
                    continue
                if "/dI/" in ob.id:
                    limits.append(ob.time_limit)
                    if ob.time_limit is not None and ob.time_limit < 3:
                        out.append(Result(ob.id, "-", Verdict.UNKNOWN, None, "time limit"))
                        continue
                out.append(z3.decide([ob])[0])
            return out

    p = invariance_plan(ODE({x: -x}), x ** 2 <= 1, prefix="t", provenance=PROV,
                        deadline=time.monotonic() + 9, premise_seconds=5)
    out = drive(p, NeedsTime())
    assert out.proved and out.rule == "dI"
    assert len(limits) == 2 and limits[0] < 3 and limits[1] is None


def test_lzz_is_built_only_in_the_time_left(run_plan):
    """With the deadline (almost) reached, LZZ's conditions over 4+ symbols are not built:
    the search ends unknown, not killed and not 'not proved'."""
    import time
    w = sympy.Symbol("w")
    field = {x: x * (1 - y), y: y * (x - 1), z: 0, w: 0}
    p = invariance_plan(ODE(field), sympy.And(x > 0, y > 0, z > 0, w > 0), prefix="t",
                        provenance=PROV, method="lzz", deadline=time.monotonic() + 0.5,
                        premise_seconds=5)
    out = run_plan(p)
    assert not out.proved and out.unknown
    assert "no time left" in out.failure_text()
