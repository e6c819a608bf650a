"""Branch and prune with exact interval arithmetic (backends/intervals.py): true implications
over boxes, balls, ellipses and sums of even powers are proved, false ones never (a
counterexample, when one is returned, falsifies the formula exactly), unbounded variables and
passed deadlines give no proof; through the Decider the backend is named "intervals"."""
from __future__ import annotations

import time

import pytest
import sympy
from sympy import Rational as Q

from stationkeep_cli.backends import Decider, Verdict
from stationkeep_cli.backends.base import falsifies
from stationkeep_cli.backends.intervals import bounding_box, decide_on_boxes
from stationkeep_cli.backends.simplify import simplified_parts, simplify
from stationkeep_cli.obligation import Obligation, Provenance

x, y, a = sympy.symbols("x y a", real=True)

BOX = (Q(-1) <= a) & (a <= Q(-1, 2)) & (Q(1) <= y) & (y <= Q(3, 2))
BOX_P = a**8 * y**2 - 2 * a**3 * y**5 + y**8 / 10 - a * y          # in [0.85, 21.5] on BOX
BALL = (1 + x)**2 + (-2 + y)**2 <= Q(4, 25)
BALL_P = x**10 + 3 * x**3 * y**7 - y**10 / 20 + x * y              # max about -59.9 on BALL
WEDGE = (0 <= x) & (x <= 1) & (y >= 0) & (y <= 2 * x)                 # y by projection
DOMAIN = (5 <= x) & (x <= 35) & (5133 + 8 * (x - 40) * x >= 4 * y * (10 + y))  # y by projection

TRUE = {
    "box-degree-10": sympy.Implies(BOX, BOX_P <= 22),
    "box-strict-lower": sympy.Implies(BOX, BOX_P > Q(1, 2)),
    "ball-degree-10": sympy.Implies(BALL, BALL_P <= -50),
    "ellipse-rotated": sympy.Implies(x**2 + x * y + y**2 <= 1, x**8 + y**8 <= 17),
    "power-sum": sympy.Implies((x - 9)**2 + (y - 20)**20 <= 4, y <= Q(211, 10)),
    "ball-decimal-margin": sympy.Implies(x**2 + y**2 <= 1, x + y <= Q(3, 2)),
    "two-conclusions": sympy.Implies(BALL, (BALL_P <= -50) & (x <= Q(-1, 2))),
    "projected": sympy.Implies(DOMAIN, y <= 26),                        # y <= 25.96...
    "projected-linear": sympy.Implies(WEDGE, x**6 + y**6 <= 65),        # 65 at (1, 2)
}
FALSE = {
    "box-degree-10": sympy.Implies(BOX, BOX_P <= 21),
    "ball-degree-10": sympy.Implies(BALL, BALL_P <= -70),
    "power-sum": sympy.Implies((x - 9)**2 + (y - 20)**20 <= 4, y <= Q(2105, 100)),
    "ball-decimal-margin": sympy.Implies(x**2 + y**2 <= 1, x + y <= Q(7, 5)),
    "box-centre": sympy.Implies(BOX, BOX_P < 3),
    "projected": sympy.Implies(DOMAIN, y <= 25),
    "projected-linear": sympy.Implies(WEDGE, x**6 + y**6 <= 63),
}


def _ob(formula, name="t") -> Obligation:
    return Obligation(id=name, formula=formula, description="", provenance=Provenance("t"),
                      kind="implication")


def _decide(formula, seconds=20.0):
    return [decide_on_boxes(p, deadline=time.monotonic() + seconds)
            for p in simplified_parts(formula)]


@pytest.mark.parametrize("name", sorted(TRUE))
def test_true_implications_over_bounded_sets_are_proved(name):
    answers = _decide(TRUE[name])
    assert answers and all(r is not None and r.verdict == "proved" for r in answers), answers


@pytest.mark.parametrize("name", sorted(FALSE))
def test_false_implications_are_never_proved(name):
    ob = _ob(FALSE[name])
    answers = _decide(FALSE[name], seconds=3.0)
    assert not all(r is not None and r.verdict == "proved" for r in answers)
    for r in answers:
        if r is not None and r.verdict == "counterexample":
            assert falsifies(ob, r.point) is True, (name, r.point)


def test_the_centre_of_a_box_is_a_counterexample_when_it_is_one():
    r = _decide(FALSE["box-centre"])[0]                # false at the box's centre itself
    assert r.verdict == "counterexample"
    assert falsifies(_ob(FALSE["box-centre"]), r.point) is True


def test_unbounded_variables_give_no_answer():
    assert _decide(sympy.Implies(x >= 0, x**2 + 1 > 0)) == [None]
    assert _decide(sympy.Implies(x**2 <= 1, x + y <= 3)) == [None]        # y is free
    assert _decide(sympy.Implies(x**2 - y**2 <= 1, x <= 3)) == [None]     # a hyperbola


def test_bounds_from_balls_ellipses_and_even_powers_contain_the_set():
    (lo_x, hi_x), (lo_y, hi_y) = bounding_box(simplify(sympy.Not(BALL)), [x, y])
    assert lo_x <= Q(-7, 5) and hi_x >= Q(-3, 5) and lo_y <= Q(8, 5) and hi_y >= Q(12, 5)
    assert hi_x - lo_x < Q(81, 100)
    f = simplify(sympy.Not((x - 9)**2 + (y - 20)**20 <= 4))
    (_, _), (lo, hi) = bounding_box(f, [x, y])
    assert lo <= 20 <= hi and (hi - 20) ** 20 >= 4 and (20 - lo) ** 20 >= 4


def test_a_passed_deadline_or_no_margin_gives_unknown():
    p = simplified_parts(TRUE["ball-degree-10"])[0]
    assert decide_on_boxes(p, deadline=time.monotonic() - 1).verdict == "unknown"
    # the conclusion touches the hypothesis at x = 1: no box around it ever closes
    touching = simplify(sympy.Implies((-1 <= x) & (x <= 1) & (0 <= y) & (y <= 1), x <= 1 + y))
    r = decide_on_boxes(touching, deadline=time.monotonic() + 20)
    assert r.verdict in ("unknown", "proved")
    false_touch = simplify(sympy.Implies((-1 <= x) & (x <= 1), x < 1))
    r = decide_on_boxes(false_touch, deadline=time.monotonic() + 20)
    assert r.verdict != "proved"


def test_a_wide_box_gets_a_few_boxes_only():
    # 10 variables: halving one at a time closes nothing soon (2^10 boxes to halve them all);
    # the search stops after WIDE_BOXES (z3 proves such parts fast) -- a wide part with a
    # margin on the first box is still proved
    from stationkeep_cli.backends.intervals import WIDE_BOXES
    xs = sympy.symbols("u0:10", real=True)
    box = sympy.And(*[(0 <= u) & (u <= 1) for u in xs])
    tight = simplify(sympy.Implies(box, sum((u - Q(1, 2)) ** 2 for u in xs) <= Q(5, 2)))
    r = decide_on_boxes(tight, deadline=time.monotonic() + 20)
    assert r.verdict != "counterexample" and r.boxes <= WIDE_BOXES
    easy = simplify(sympy.Implies(box, sum(xs) <= 11))
    assert decide_on_boxes(easy, deadline=time.monotonic() + 20).verdict == "proved"


def test_through_the_decider_the_backend_is_intervals(tmp_path):
    obs = [_ob(TRUE["ball-degree-10"], "true"), _ob(FALSE["ball-degree-10"], "false")]
    with Decider("z3", timeout_s=10, jobs=1, cache_dir=tmp_path) as d:
        proved, refuted = d.decide(obs)
    assert proved.verdict is Verdict.PROVED and "intervals" in proved.backend
    assert refuted.verdict in (Verdict.REFUTED, Verdict.UNKNOWN)
    if refuted.verdict is Verdict.REFUTED:
        assert falsifies(obs[1], refuted.counterexample) is True


def test_fixed_symbols_do_not_count_as_wide():
    # 8 symbols, 4 of them pinned by equations (parameters given one value): a 4-dimensional
    # search, not cut off after WIDE_BOXES
    from stationkeep_cli.backends.intervals import WIDE_BOXES
    us = sympy.symbols("u0:4", real=True)
    cs = sympy.symbols("c0:4", real=True)
    box = sympy.And(*[(0 <= u) & (u <= 1) for u in us], *[sympy.Eq(c, 1) for c in cs])
    g = sum(c * u * (1 - u) for c, u in zip(cs, us)) + us[0] * us[1] * us[2] * us[3]
    r = decide_on_boxes(simplify(sympy.Implies(box, g <= Q(111, 100))),
                        deadline=time.monotonic() + 20)
    assert r.verdict == "proved" and r.boxes > WIDE_BOXES
    false = sympy.Implies(box, g <= 1)                  # 17/16 at the centre
    r = decide_on_boxes(simplify(false), deadline=time.monotonic() + 20)
    assert r.verdict == "counterexample" and falsifies(_ob(false), r.point) is True


def test_an_equation_of_the_hypothesis_is_combined_with_the_conclusion():
    # a barrier-like premise: on the circle the conclusion has margin 1/10 but a gradient
    # 2000 times larger, along the circle's normal; s + l e cancels it (a Lagrangian)
    on = sympy.Eq(x**2 + y**2, 1)
    true = sympy.Implies(on, 100 * (x**2 + y**2 - 1) + x / 10 + Q(1, 5) > 0)
    r = decide_on_boxes(simplify(true), deadline=time.monotonic() + 20)
    assert r.verdict == "proved" and r.boxes < 100
    false = sympy.Implies(on, 100 * (x**2 + y**2 - 1) + x / 10 + Q(1, 20) > 0)   # x = -1
    r = decide_on_boxes(simplify(false), deadline=time.monotonic() + 5)
    assert r.verdict != "proved"
    if r.verdict == "counterexample":
        assert falsifies(_ob(false), r.point) is True
    # an inequality of the hypothesis is combined with a multiplier >= 0 only
    inside = sympy.Implies((x**2 + y**2 <= 1) & (x >= 0), Q(31, 10) - x - 2 * (x**2 + y**2) >= 0)
    assert decide_on_boxes(simplify(inside), deadline=time.monotonic() + 20).verdict == "proved"
    wrong = sympy.Implies((x**2 + y**2 <= 1) & (x >= 0), x**2 + y**2 - x / 2 >= 0)  # (1/4, 0)
    r = decide_on_boxes(simplify(wrong), deadline=time.monotonic() + 5)
    assert r.verdict != "proved"


def test_a_parameter_of_degree_one_is_decided_at_its_end_points():
    k = sympy.Symbol("k", real=True)
    square = (-1 <= x) & (x <= 1) & (-1 <= y) & (y <= 1) & (1 <= k) & (k <= 3)
    true = simplify(sympy.Implies(square & sympy.Eq(x**2 + y**2, 1),
                                  k * (x**2 + 1) + y**2 * (3 - k) > Q(1, 2)))
    r = decide_on_boxes(true, deadline=time.monotonic() + 20)
    assert r.verdict == "proved" and "end points of k" in r.reason
    false = sympy.Implies(square, k * x * y + 2 > 0)            # k = 3, x = 1, y = -1
    r = decide_on_boxes(simplify(false), deadline=time.monotonic() + 20)
    assert r.verdict != "proved"
    if r.verdict == "counterexample":
        assert falsifies(_ob(false), r.point) is True


def test_a_positive_definite_leading_form_bounds_the_set():
    # x^4 + x^2 y^2 + y^4 is positive definite: {p <= 0} is bounded, though p mixes x and y
    p = x**4 + x**2 * y**2 + y**4 - 3 * x**3 + x * y - 2
    box = bounding_box(simplify(sympy.Not(p <= 0)), [x, y])
    assert box is not None
    (lo_x, hi_x), (lo_y, hi_y) = box
    assert lo_x <= 0 <= hi_x and hi_x >= 3 and hi_x - lo_x < 10 and hi_y - lo_y < 10
    assert bounding_box(simplify(sympy.Not(x**4 - x**2 * y**2 + y**3 <= 0)), [x, y]) is None
    # a barrier-like premise on the boundary p = 0 of such a set, true and false
    dp = sympy.expand(4 * x**3 + 2 * x * y**2)                  # > 0 where x > 0
    true = sympy.Implies(sympy.Eq(p, 0) & (x >= 3), dp > 100)
    assert all(r is not None and r.verdict == "proved" for r in _decide(true))
    false = sympy.Implies(sympy.Eq(p, 0), dp > 0)
    assert not all(r is not None and r.verdict == "proved" for r in _decide(false, 3.0))


def test_end_points_never_prove_a_claim_false_between_them():
    """The end points show an atom between them only where its set is an interval (not ``!=``)
    and at the closed ends (at an open end the bound's own atom holds, not the other one)."""
    v, w = sympy.symbols("v w", real=True)
    false = [
        sympy.Implies((0 < v) & (v <= 2) & (0 <= w) & (w <= 1), v + w > Q(3, 2)),  # v=1/2, w=0
        sympy.Implies((0 <= v) & (v <= 2) & (-1 <= w) & (w <= 1), sympy.Ne(v * w, Q(1, 2))),
        sympy.Implies((0 <= v) & (v <= 2) & sympy.Eq(w, 0), sympy.Ne(v + w, 1)),   # v = 1
    ]
    for f in false:
        for p in simplified_parts(f):
            r = decide_on_boxes(p, deadline=time.monotonic() + 5)
            assert r is None or r.verdict != "proved", (f, r)
    true = sympy.Implies((0 < v) & (v <= 2) & (0 <= w) & (w <= 1), v + w > -1)
    r = decide_on_boxes(simplify(true), deadline=time.monotonic() + 5)
    assert r.verdict == "proved" and "end points of v" in r.reason
