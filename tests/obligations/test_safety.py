"""Obligations of the spec's claims: the default's are the paper's; what each forced method
proves; false claims are never proved (the claims' verdicts: prove/spec_claims.py)."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict, falsifies
from stationkeep_cli.backends.z3backend import Z3Backend
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.obligations import build_obligations
from stationkeep_cli.prove.claims import ClaimVerdict
from stationkeep_cli.prove.plans import drive
from stationkeep_cli.prove.spec_claims import model_plan
from stationkeep_cli.spec.loader import load_spec, load_spec_text

from spectext import default_text, mutate

Z3 = Z3Backend()


class _Z3:
    def __init__(self, timeout_s: float = 20.0):
        self.timeout_s = timeout_s

    def decide(self, obligations):
        return [Z3.check(ob, min(self.timeout_s, ob.time_limit or self.timeout_s))
                for ob in obligations]


def check(text: str, prefix: str = ""):
    model = build_model(load_spec_text(text, "m.yaml"))
    obs = build_obligations(model, only=(prefix,) if prefix else ())
    return model, {ob.id: (ob, Z3.check(ob, 20)) for ob in obs}


def claims(text: str, only=(), timeout_s: float = 20.0):
    model = build_model(load_spec_text(text, "m.yaml"))
    return {c.id: c for c in drive(model_plan(model, only), _Z3(timeout_s))}


def test_default_safety_obligations_are_the_papers():
    model = build_model(load_spec())
    ids = [ob.id for ob in build_obligations(model, only=("safety/", "abstraction/"))]
    for expected in ["safety/station_keeping/init", "safety/station_keeping/post",
                     "abstraction/g", "abstraction/h", "abstraction/e"]:
        assert expected in ids


def test_proportional_step_is_the_papers_derivative():
    model = build_model(load_spec())
    c = claims(default_text(), ("safety/",))["safety/station_keeping"]
    ob = next(a.obligation for a in c.used
              if a.obligation.id == "safety/station_keeping/proportional/dI/step")
    d, g, h, e = (model.symbols[n] for n in "dghe")
    lhs = ob.formula.args[1].lhs
    # V' = -2*g*d*(h+1) once d*e = 1 (CLAIMS.md)
    assert sympy.expand(lhs.subs(e, 1 / d) - (-2 * g * d * (h + 1))) == 0


def test_paper_strict_domain_safety_also_proves():
    text = mutate(default_text(), "domain: d > 0 & 2*g >= s", "domain: d > 0 & 2*g > s")
    assert claims(text, ("safety/",))["safety/station_keeping"].verdict is ClaimVerdict.PROVED


def _refuted(res, oid):
    ob, r = res[oid]
    assert r.verdict is Verdict.REFUTED, (oid, r)
    assert r.counterexample
    assert falsifies(ob, r.counterexample) is True
    return r.counterexample


def test_wrong_abstraction_is_refuted():
    text = mutate(default_text(), "  e: g*e^2", "  e: g*e")
    _, res = check(text, "abstraction/")
    _refuted(res, "abstraction/e")
    assert res["abstraction/g"][1].verdict is Verdict.PROVED


def test_init_outside_invariant_is_refuted():
    text = mutate(default_text(), "init: d^2 + 2*d*h <= 0", "init: d^2 + 2*d*h <= 1")
    _, res = check(text, "safety/")
    cex = _refuted(res, "safety/station_keeping/init")
    d, h = cex["d"], cex["h"]
    assert 0 < d ** 2 + 2 * d * h <= 1


def test_boundary_strictness_matters():
    # V < 0 is not implied by V <= 0: refuted exactly on the boundary V = 0
    text = mutate(default_text(), "post: d^2 + 2*d*h <= 0", "post: d^2 + 2*d*h < 0")
    _, res = check(text, "safety/")
    cex = _refuted(res, "safety/station_keeping/post")
    assert cex["d"] ** 2 + 2 * cex["d"] * cex["h"] == 0


@pytest.mark.parametrize("formula, valid", [
    ("s > 1.414", True), ("s < 1.415", True), ("s^2 = 2", True), ("s > 1.4143", False),
])
def test_algebraic_constant_is_exact(formula, valid):
    text = mutate(default_text(), "post: d^2 + 2*d*h <= 0", f"post: {formula}")
    _, res = check(text, "safety/station_keeping/post")
    (ob, r), = res.values()
    assert r.verdict is (Verdict.PROVED if valid else Verdict.REFUTED)


LZZ_SPEC = """
name: growth
variables:
  x: {}
dynamics:
  x: x
modes:
  only:
    domain: true
safety:
  zero:
    init: x = 0
    invariant: x^2 <= 0
    post: x = 0
    method: METHOD
"""


def test_each_method_on_a_set_that_is_not_a_differential_invariant():
    # x^2 <= 0 (that is x = 0) is invariant for x' = x, but its derivative 2*x^2 is not <= 0:
    # forced dI fails; LZZ proves it; auto finds Darboux first (cofactor 2)
    got = {m: claims(LZZ_SPEC.replace("METHOD", m))["safety/zero"] for m in ("dI", "lzz", "auto")}
    assert got["dI"].verdict is ClaimVerdict.NOT_PROVED
    assert "safety/zero/only/dI/step fails at" in got["dI"].reason
    assert got["lzz"].verdict is ClaimVerdict.PROVED
    assert got["lzz"].obligation_ids == ["safety/zero/init", "safety/zero/post",
                                         "safety/zero/only/lzz/inward",
                                         "safety/zero/only/lzz/closed"]
    assert got["auto"].verdict is ClaimVerdict.PROVED
    assert got["auto"].proofs["only"].rule == "dbx"


def test_lzz_method_on_a_false_invariant_names_a_leaving_state():
    text = mutate(default_text(), "    post: d^2 + 2*d*h <= 0", "    post: d^2 + 2*d*h <= 0\n    method: lzz")
    text = mutate(text, "control: {u: 1}", "control: {u: 2}")
    # (LZZ's inward condition in the proportional mode takes z3 longer than 20 s: unknown there,
    # which does not matter -- the turn mode shows the claim false; every other obligation
    # takes z3 under 0.1 s, so a 1 s limit only cuts the one the test does not need)
    c = claims(text, ("safety/",), timeout_s=1)["safety/station_keeping"]
    assert c.verdict is ClaimVerdict.FALSE      # and the claim itself is false (see test_check)
    left = c.proofs["turn"].left_at
    assert left.obligation.id == "safety/station_keeping/turn/lzz/inward"
    cex = left.result.counterexample
    d, h = cex["d"], cex["h"]
    assert d ** 2 + 2 * d * h <= 0          # a state of the invariant where the flow leaves it


def test_unknown_method_is_a_spec_error():
    from stationkeep_cli.errors import SpecError
    with pytest.raises(SpecError, match="method of 'zero' must be one of auto, dW, dI, darboux"):
        check(LZZ_SPEC.replace("METHOD", "magic"), "safety/")


def test_coherence_equation_guaranteed_by_the_domain():
    spec = """
name: pinned
variables:
  x: {}
  y: {}
coherence: y = 1
dynamics:
  x: 1
  y: x
modes:
  only:
    domain: y = 1 & x >= 0
safety:
  ok: {init: x >= 0, invariant: x >= 0, post: x >= 0}
"""
    c = claims(spec)["coherence"]
    assert c.verdict is ClaimVerdict.PROVED and c.proofs["only"].rule == "dW"


# -- transitions (issue 13) ---------------------------------------------------------------------

BALL = """\
name: ball
constants:
  g: {assume: g > 0}
  c: {assume: 0 <= c & c <= 1}
  H: {assume: H >= 0}
variables: {h: {}, v: {}}
dynamics: {h: v, v: -g}
modes:
  fall:
    domain: h >= 0
    transitions:
      - {to: fall, guard: h = 0 & v <= 0, reset: {v: -c*v}}
initial_mode: fall
safety:
  low:
    init: h = H & v = 0
    invariant: 2*g*h <= 2*g*H - v^2 & h >= 0
    post: h <= H
"""


def test_a_transition_gives_a_jump_obligation_with_the_reset_substituted():
    model, res = check(BALL)
    assert list(res) == ["safety/low/init", "safety/low/fall->fall/jump", "safety/low/post"]
    ob, r = res["safety/low/fall->fall/jump"]
    g, c, H, h, v = (model.symbols[n] for n in "gcHhv")
    assert ob.formula.args[0] == sympy.And(h >= 0, 2 * g * h <= 2 * g * H - v ** 2,
                                           sympy.Eq(h, 0), v <= 0)
    assert ob.formula.args[1] == sympy.And(2 * g * h <= 2 * g * H - c ** 2 * v ** 2, h >= 0)
    assert ob.context == model.constant_facts and r.verdict is Verdict.PROVED
    assert ob.provenance.line == 12          # the transition's line
    # with c up to 2 the same premise fails, at a state the counterexample names exactly
    model, res = check(mutate(BALL, "c <= 1", "c <= 2"))
    _refuted(res, "safety/low/fall->fall/jump")


def test_the_statement_is_the_dl_encoding_with_the_mode_variable():
    from stationkeep_cli.obligations import build_theorems
    model = build_model(load_spec_text(BALL, "ball.yaml"))
    (theorem,) = build_theorems(model)
    # the constants' assumptions first: the claim is stated (and proved) under them
    assert theorem.statement.startswith("g > 0 & 0 <= c & c <= 1 & H >= 0 & h = H & v = 0 & "
                                        "q = fall -> [")
    assert "{?q = fall; {h' = v, v' = -g & h >= 0}}" in theorem.statement
    assert "{?q = fall & h = 0 & v <= 0; v := -c*v; q := fall} ++ ?true" in theorem.statement


NONDET = """\
name: nondet
variables: {x: {}, y: {discrete: true}}
dynamics: {x: -x}
modes:
  a:
    domain: "true"
    transitions:
      - {to: b, guard: x <= 1, reset: {y: '*'}}
      - {to: b, guard: x >= 2, reset: {y: 0}}
  b: {domain: "true"}
safety:
  p:
    init: x = 0 & y = 0
    invariant: {a: y = 0, b: y <= 1}
    post: y <= 1
"""


def test_a_nondeterministic_reset_is_for_all_values_and_ids_count_repeated_jumps():
    model, res = check(NONDET)
    assert "safety/p/a->b/jump" in res and "safety/p/a->b/jump2" in res
    ob, r = res["safety/p/a->b/jump"]
    any_y = sympy.Symbol("y_any", real=True)
    assert ob.formula.args[1] == (any_y <= 1)     # free: universally quantified
    assert r.verdict is Verdict.REFUTED             # y := '*' may exceed 1
    assert res["safety/p/a->b/jump2"][1].verdict is Verdict.PROVED
    # init goes to the invariant of every initial mode (no initial_mode: a and b)
    init, _ = res["safety/p/init"]
    y = model.symbols["y"]
    assert init.formula.args[1] == sympy.And(sympy.Eq(y, 0), y <= 1)
    # post from the disjunction of the modes' invariants
    assert res["safety/p/post"][0].formula.args[0] == sympy.Or(sympy.Eq(y, 0), y <= 1)


def test_per_mode_invariants_without_transitions_check_every_switch():
    text = mutate(NONDET, "    transitions:\n      - {to: b, guard: x <= 1, reset: {y: '*'}}\n"
                  "      - {to: b, guard: x >= 2, reset: {y: 0}}\n", "")
    model, res = check(text)
    assert not model.has_transitions
    assert {"safety/p/a->b/jump", "safety/p/b->a/jump"} <= set(res)
    assert res["safety/p/a->b/jump"][1].verdict is Verdict.PROVED     # y = 0 -> y <= 1
    assert res["safety/p/b->a/jump"][1].verdict is Verdict.REFUTED    # y <= 1 -/-> y = 0


def test_a_spec_without_an_invariant_has_no_premises_and_an_unknown_claim():
    text = mutate(BALL, "    invariant: 2*g*h <= 2*g*H - v^2 & h >= 0\n", "")
    model, res = check(text)
    assert not any(k.startswith("safety/") for k in res)
    c = claims(text)["safety/low"]
    assert c.verdict is ClaimVerdict.UNKNOWN and c.reason.startswith("no invariant given")


def test_a_variable_named_q_moves_the_mode_variable_aside():
    """The statement's mode variable is q unless the spec uses q (then q_mode): `q = 0 & ...
    & q = fall` was printed for a ball whose height is q."""
    import re
    from stationkeep_cli.obligations import build_theorems
    text = re.sub(r"\bh\b", "q", BALL)
    (theorem,) = build_theorems(build_model(load_spec_text(text, "ball.yaml")))
    assert "q_mode = fall -> [" in theorem.statement and "?q_mode = fall;" in theorem.statement
    assert "q := fall" not in theorem.statement and "q_mode := fall" in theorem.statement
