"""Parametric verdicts (prove/parameters.py): exact intervals, the reference model, and the
whole analysis on a small spec (the QEPCAD parts are skipped without it)."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.qepcad import QepcadBackend
from stationkeep_cli.prove.parameters import (Interval, analyse, inside, interval_text,
                                              intervals, sample_values, with_values)
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

from cases import DISC_PARAMETRIC

s, k = sympy.symbols("s k", real=True)
needs_qepcad = pytest.mark.skipif(not QepcadBackend().available(),
                                  reason="qepcad is not installed")

DISC = DISC_PARAMETRIC


def test_intervals_are_exact():
    ivs = intervals(sympy.And(s > 0, s**2 - 2 <= 0), s)
    assert ivs == [Interval(0, sympy.sqrt(2), False, True)]
    assert interval_text(s, ivs) == "0 < s & s <= sqrt(2)"
    assert inside(ivs, sympy.sqrt(2)) and not inside(ivs, sympy.Rational(1415, 1000))
    assert interval_text(s, intervals(sympy.Eq(s**2, 2), s)) == "s = -sqrt(2) | s = sqrt(2)"
    assert intervals(sympy.And(s > 1, s < 1), s) == []
    # another parameter at an irrational value: s <= k*sqrt(2)/2 ... at k = sqrt(2): s <= 1
    got = intervals(sympy.And(s > 0, 2 * s - k**2 <= 0), s, {k: sympy.sqrt(2)})
    assert got == [Interval(0, 1, False, True)]


def test_samples_cover_both_sides_of_every_boundary():
    declared = intervals(sympy.And(s > 0, s < 2), s)
    got = sample_values(s, [intervals(sympy.And(s > 0, s**2 <= 2), s)], declared)
    assert sympy.sqrt(2) in got
    assert any(0 < v < sympy.sqrt(2) for v in got) and any(sympy.sqrt(2) < v < 2 for v in got)


def test_reference_values_must_lie_in_the_range():
    model = build_model(load_spec_text(DISC, "disc.yaml"))
    at = with_values(model, {model.symbols["k"]: sympy.Integer(1)})
    assert at.constants[model.symbols["k"]].value == 1 and not at.parameters
    with pytest.raises(ValueError, match="outside its range"):
        with_values(model, {model.symbols["k"]: sympy.Integer(5)})


@pytest.mark.slow
@needs_qepcad
def test_the_disc_holds_exactly_for_a_quarter_to_one(run_plan):
    """init needs k <= 1 (x^2 + k*y^2 <= 1 on the unit disc), the dI step k >= 1/4; every
    sample inside is proved, every one outside refutes a premise exactly."""
    model = build_model(load_spec_text(DISC, "disc.yaml"))
    k = model.symbols["k"]
    a = analyse(model, run_plan, {k: sympy.Integer(1)}, timeout_s=20)
    (r,) = a.ranges
    assert interval_text(k, r.sets[k]) == "1/4 <= k & k <= 1"
    assert not r.uncomputed and r.checks and all(c[4] for c in r.checks)
    outside = [c for c in r.checks if not c[1]]
    assert outside and all(" fails at " in c[3] for c in outside)
    assert any(c[0][k] == sympy.Rational(1, 4) and c[2] == "proved" for c in r.checks)
