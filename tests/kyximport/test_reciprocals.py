"""Division by a constant of the ODE (kyximport/reciprocals.py): a reciprocal parameter with
its fact, proved only with the premise that the divisors are non-zero."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.kyximport.check import check_imported
from stationkeep_cli.kyximport.convert import BoxProblem, Imported, Skipped, convert_archive

ARCHIVE = r"""
ArchiveEntry "true: a spring of mass m"
Definitions Real m; Real k; End.
ProgramVariables Real x; Real v; End.
Problem m >= 1 & k >= 1 & x = 1 & v = 0 ->
  [{x' = v, v' = -k/m*x}@invariant(k*x^2 + m*v^2 <= k)] k*x^2 + m*v^2 <= k
End.
End.

ArchiveEntry "false: the spring swings past 1/2"
Definitions Real m; End.
ProgramVariables Real x; Real v; End.
Problem m >= 1 & x = 0 & v = 1 -> [{x' = v, v' = -x/m}] x <= 1/2
End.
End.

ArchiveEntry "not proved: the divisor may be 0"
Definitions Real m; End.
ProgramVariables Real x; End.
Problem m >= 0 & x = 0 -> [{x' = 1/m}] x >= 0
End.
End.

ArchiveEntry "not proved: c/c is 1 only where c is not 0"
Definitions Real c; End.
ProgramVariables Real x; End.
Problem c^2 <= 1 & x = 0 -> [{x' = 1}] x*c/c >= 0
End.
End.

ArchiveEntry "not proved: m^2/m = 1 (read m = 1) holds at m = 0 when 0/0 is 1"
Definitions Real m; End.
ProgramVariables Real x; End.
Problem m^2/m = 1 & x = m - 1 -> [{x' = 0}] x >= 0
End.
End.

ArchiveEntry "true: a division in the precondition, a square divisor"
Definitions Real r; End.
ProgramVariables Real x; Real a; End.
Problem r = 2 & a = 8/r^2 & x = 0 -> [{x' = a/r^2 & x <= 1}] (x >= 0 & a = 2)
End.
End.

ArchiveEntry "unsupported: the ODE changes the divisor"
ProgramVariables Real x; Real z; End.
Problem x = 1 & z = 1 -> [{x' = 1, z' = 1}] x/z > 0
End.
End.

ArchiveEntry "true: max in the precondition and the postcondition"
Definitions import kyx.math.max; import kyx.math.abs; End.
ProgramVariables Real x; Real m; End.
Problem m = max(3, 5) & x = m -> [{x' = -x}] (abs(x) <= 5 & max(x, 0) >= 0)
End.
End.

ArchiveEntry "false: max in the postcondition"
Definitions import kyx.math.max; End.
ProgramVariables Real x; End.
Problem x = 0 -> [{x' = 1 & x <= 2}] max(x, 1) <= 3/2
End.
End.
"""


def _items():
    return {it.entry: it for it in convert_archive(ARCHIVE, "r.kyx")}


def test_conversion_makes_reciprocals_with_facts_and_a_premise():
    items = _items()
    spring = items["true: a spring of mass m"]
    assert isinstance(spring, Imported)
    (name, premise, _), = spring.premises
    m = next(s for s in spring.params if s.name == "m")
    d = next(s for s in spring.params if s.name == "recip_m")
    assert sympy.Eq(m * d, 1) in spring.pre.args and sympy.Eq(m * d, 1) in spring.facts.args
    assert premise.args[1] == sympy.Ne(m, 0)
    assert all(e.is_polynomial() for e in spring.modes[0].field.values())
    assert spring.dl_names[d] == "(1/m)"
    assert isinstance(items["unsupported: the ODE changes the divisor"], Skipped)
    assert "whose sign the precondition does not fix" in items[
        "unsupported: the ODE changes the divisor"].reason
    # a divisor whose sign the precondition fixes (B > 0) stays a box problem, as before
    box = convert_archive(r"""ArchiveEntry "b"
Definitions Real B; End. ProgramVariables Real x, v; End.
Problem v >= 0 & B > 0 & x + v^2/(2*B) <= 10 -> [{x' = v, v' = -B & v >= 0}] x <= 10 End.
End.""", "b.kyx")
    assert isinstance(box[0], BoxProblem)


@pytest.mark.slow
def test_verdicts_never_rest_on_an_assumed_divisor():
    out, interrupted = check_imported(convert_archive(ARCHIVE, "r.kyx"), jobs=1, timeout=5)
    assert not interrupted
    v = {o.entry: o for o in out}
    for name in ["true: a spring of mass m",
                 "true: a division in the precondition, a square divisor",
                 "true: max in the precondition and the postcondition"]:
        assert v[name].verdict == "proved", (name, v[name].reason)
    assert v["false: the spring swings past 1/2"].verdict in ("false", "not_proved", "unknown")
    assert v["false: max in the postcondition"].verdict in ("false", "not_proved", "unknown")
    for name in ["not proved: the divisor may be 0",
                 "not proved: c/c is 1 only where c is not 0",
                 "not proved: m^2/m = 1 (read m = 1) holds at m = 0 when 0/0 is 1"]:
        assert v[name].verdict == "not_proved", (name, v[name].reason)
        assert "divisor non-zero" in v[name].reason
        assert sympy.Rational(v[name].counterexample["c" if "c/c" in name else "m"]) == 0
    assert v["unsupported: the ODE changes the divisor"].verdict == "unsupported"


BOX = r"""
ArchiveEntry "true: x := 1/y after a test y > 1"
ProgramVariables Real x; Real y; End.
Problem y = 0 -> [y := y + 2; x := 1/y;] x*y = 1
End.
End.

ArchiveEntry "not proved: x := 1/y where y may be 0"
ProgramVariables Real x; Real y; End.
Problem y >= 0 -> [x := 1/y;] x*y = 1
End.
End.

ArchiveEntry "true: a divisor positive by its form, changed by the program"
ProgramVariables Real c; Real w; End.
Problem c >= 0 -> [w := w + 1; c := c*(w^2 + 3)/(w^2 + 1);] c >= 0
End.
End.

ArchiveEntry "false: a divisor positive by its form"
ProgramVariables Real c; Real w; End.
Problem c = 1 & w = 0 -> [c := c/(w^2 + 2);] c >= 1
End.
End.

ArchiveEntry "true (not proved): y stays 0 whatever 1/0 is"
Definitions Real m; End.
ProgramVariables Real x; Real y; End.
Problem m >= 0 & x = 0 & y = 0 -> [x := x; {x' = 1/m, y' = 0}] y = 0
End.
End.

ArchiveEntry "true: min and abs in assignments"
Definitions import kyx.math.min; import kyx.math.abs; End.
ProgramVariables Real x; Real y; End.
Problem x >= 0 & x <= 7 -> [{y := min(x, 5); x := abs(y - 7);}*@invariant(x >= 0 & x <= 7)] (x >= 0 & x <= 7)
End.
End.

ArchiveEntry "false: min in an assignment"
Definitions import kyx.math.min; End.
ProgramVariables Real x; End.
Problem x = 9 -> [x := min(x, 5);] x >= 6
End.
End.
"""


@pytest.mark.slow
def test_box_assignments_with_divisions_and_min_max_abs():
    items = {it.entry: it for it in convert_archive(BOX, "x.kyx")}
    assert all(isinstance(it, BoxProblem) for it in items.values()), \
        {k: getattr(v, "reason", "") for k, v in items.items()}
    out, interrupted = check_imported(list(items.values()), jobs=1, timeout=5)
    assert not interrupted
    v = {o.entry: o for o in out}
    for name in ["true: x := 1/y after a test y > 1",
                 "true: a divisor positive by its form, changed by the program",
                 "true: min and abs in assignments"]:
        assert v[name].verdict == "proved", (name, v[name].reason)
    for name in ["not proved: x := 1/y where y may be 0", "false: a divisor positive by its form",
                 "false: min in an assignment"]:
        assert v[name].verdict != "proved", (name, v[name].reason)
    # the runs where 1/m has no value are over-approximated (y := *) for the proof only
    assert v["true (not proved): y stays 0 whatever 1/0 is"].verdict == "not_proved"
    assert v["false: min in an assignment"].verdict == "false"
    assert v["false: a divisor positive by its form"].verdict == "false"


RESCALED = r"""
ArchiveEntry "true: rescaled"
ProgramVariables Real x; Real z; End.
Problem x + z = 0 & z > 0 -> [{x' = -x/z^2, z' = -z/z^2 & z^2 > 0}] x + z = 0
End.
End.

ArchiveEntry "not proved: rescaled, the denominator may vanish"
ProgramVariables Real x; Real z; End.
Problem x = 1 & z = 1 -> [{x' = 1/z, z' = -1}] x >= 1
End.
End.

ArchiveEntry "false: m may be 0 in a loop state that never reaches the rescaled mode"
Definitions Real m; End.
ProgramVariables Real x; Real z; End.
Problem m >= 0 & z = 1 & x = m ->
  [{{?x > 5; {x' = 1/(m*z), z' = 0 & z > 0}} ++ {?x <= 5; {x' = 1}}}*] x != 0
End.
End.

ArchiveEntry "true: a rational field, its denominators positive everywhere"
ProgramVariables Real x; Real y; End.
Problem x^2 + y^2 <= 1 -> [{x' = -x/(1 + x^2), y' = -y/(1 + x^2 + y^2)}] x^2 + y^2 <= 1
End.
End.

ArchiveEntry "false: rescaled"
ProgramVariables Real x; Real z; End.
Problem x = 0 & z = 1 -> [{x' = -1/z, z' = 0 & z > 0}] x >= -1
End.
End.
"""


@pytest.mark.slow
def test_a_denominator_the_ode_changes_is_rescaled_only_where_the_domain_shows_it_positive():
    items = convert_archive(RESCALED, "t.kyx")
    first = items[0]
    assert isinstance(first, Imported) and first.premises[0][0] == "rescaled/flow"
    assert all(e.is_polynomial() for e in first.modes[0].field.values())
    out, interrupted = check_imported(items, jobs=1, timeout=5)
    assert not interrupted
    v = {o.entry: o for o in out}
    assert v["true: rescaled"].verdict == "proved", v["true: rescaled"].reason
    rational = v["true: a rational field, its denominators positive everywhere"]
    assert rational.verdict == "proved", rational.reason
    assert v["not proved: rescaled, the denominator may vanish"].verdict == "not_proved"
    assert v["false: rescaled"].verdict in ("false", "not_proved")
    loop = v["false: m may be 0 in a loop state that never reaches the rescaled mode"]
    assert loop.verdict in ("false", "not_proved"), loop.reason


def test_a_divisor_that_may_be_0_is_never_assumed_non_zero():
    items = [it for it in convert_archive(ARCHIVE, "r.kyx") if it.entry.startswith("not proved")]
    out, interrupted = check_imported(items, jobs=1, timeout=5)
    assert not interrupted and len(out) == 3
    for o in out:
        assert o.verdict == "not_proved" and o.premise == "premise/divisors", (o.entry, o.reason)


NESTED = r"""
ArchiveEntry "a divisor the ODE changes that divides itself"
ProgramVariables Real x; End.
Problem x = 1 -> [{x' = -1/(1 + 1/x) & x > 0}] x >= 1
End.
End.

ArchiveEntry "the next entry is still read"
ProgramVariables Real x; End.
Problem x = 1 -> [{x' = 1}] x >= 1
End.
End.
"""


def test_a_varying_divisor_with_a_division_inside_is_unsupported_not_a_crash():
    items = convert_archive(NESTED, "n.kyx")
    assert isinstance(items[0], Skipped) and items[0].verdict == "unsupported", items[0]
    assert isinstance(items[1], Imported)


CLOCK = r"""
ArchiveEntry "false: a clock under a rescaled field"
ProgramVariables Real x; Real t; End.
Problem x = 1 & t = 0 -> [{x' = -1/x, t' = 1 & x > 0}] t <= 1/4
End.
End.

ArchiveEntry "true: the same clock bounded"
ProgramVariables Real x; Real t; End.
Problem x = 1 & t = 0 -> [{x' = -1/x, t' = 1 & x > 0}] t < 1/2
End.
End.
"""


def test_a_counterexample_run_of_a_rescaled_field_says_its_time_is_rescaled():
    # x' = -1/x rescaled by x: x' = -1, t' = x; x = sqrt(1 - 2t) reaches 0 at t = 1/2, so
    # t <= 1/4 is false (a real initial state) and t < 1/2 true; the run found is the
    # rescaled one, whose times are not the original run's
    out, interrupted = check_imported(convert_archive(CLOCK, "c.kyx"), jobs=1, timeout=5)
    assert not interrupted
    v = {o.entry: o for o in out}
    bad = v["false: a clock under a rescaled field"]
    assert bad.verdict == "false", bad.reason
    assert bad.counterexample == {"x": "1", "t": "0"}
    assert "rescaled time" in bad.time and "rescaled time" in bad.reason
    assert v["true: the same clock bounded"].verdict == "proved"
