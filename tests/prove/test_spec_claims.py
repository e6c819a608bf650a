"""Claims of specs: verdicts (proved / false / not proved / unknown / conditional) from proof
search; false only with a real counterexample; a failed premise is never 'false'."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import falsifies
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.prove.claims import ClaimVerdict
from stationkeep_cli.prove.spec_claims import model_plan, select
from stationkeep_cli.spec.loader import load_spec_text

from spectext import default_text, mutate

LV = """
name: lv
variables: {x: {}, y: {}}
dynamics: {x: x*(1 - y), y: y*(x - 1)}
modes: {only: {control: {}, domain: "true"}}
safety:
  pos: {init: x > 0 & y > 0, invariant: x > 0 & y > 0, post: x > 0 & y > 0}
"""

LINE = """
name: line
variables: {x: {}}
dynamics: {x: 1}
modes: {only: {control: {}, domain: "true"}}
safety:
  bounded: {init: x = 0, invariant: x <= 1, post: x <= 1}
"""


def claims_of(run_plan, text, only=()):
    model = build_model(load_spec_text(text, "m.yaml"))
    return model, {c.id: c for c in run_plan(model_plan(model, only))}


def test_default_spine_is_proved_with_the_papers_rules(default_safety_claims):
    model, claims = default_safety_claims
    assert set(claims) == {"abstraction", "coherence", "safety/station_keeping"}
    assert all(c.verdict is ClaimVerdict.PROVED for c in claims.values())
    safety = claims["safety/station_keeping"]
    # V <= 0 is a differential invariant of both modes (the paper's Theorem 1)
    assert {m: o.rule for m, o in safety.proofs.items()} == {"turn": "dI", "proportional": "dI"}
    assert "safety/station_keeping/proportional/dI/step" in safety.obligation_ids
    # d*e = 1 is Darboux with cofactor e*g in both modes (CLAIMS.md)
    for outcome in claims["coherence"].proofs.values():
        cof = [s.cofactor for s in outcome.steps if s.rule == "dbx"]
        e, g = model.symbols["e"], model.symbols["g"]
        assert any(sympy.expand(c - e * g) == 0 for c in cof)


# The default spec's whole plan (every claim proved, none with an assumption: the report would
# say "assumes:") runs once, as the README's first example (tests/test_readme.py).


def test_lotka_volterra_is_proved_without_a_method(run_plan):
    _, claims = claims_of(run_plan, LV)
    c = claims["safety/pos"]
    assert c.verdict is ClaimVerdict.PROVED
    assert c.proofs["only"].rule == "dC(dbx, dbx)"


def test_a_false_claim_is_false_with_the_run(run_plan):
    _, claims = claims_of(run_plan, LINE)
    c = claims["safety/bounded"]
    assert c.verdict is ClaimVerdict.FALSE
    assert c.counterexample == {"x": 0}
    assert c.counterexample_time > 1          # x(t) = t leaves x <= 1 after t = 1


THERMOSTAT = """
name: thermostat
variables: {x: {}}
dynamics: {x: u - x}
modes:
  heat: {control: {u: 30}, domain: x <= 22, transitions: [{to: cool, guard: x >= 22}]}
  cool: {control: {u: 0}, domain: x >= 18, transitions: [{to: heat, guard: x <= 18}]}
initial_mode: heat
safety:
  band: {init: x = 20, invariant: 18 <= x & x <= 22, post: 18 <= x & x <= 22}
  tight: {init: x = 20, invariant: 18 <= x & x <= 21, post: x <= 21}
"""


def test_a_switched_thermostat_band_is_proved_and_a_tighter_band_false(run_plan):
    # heating x' = 30 - x from 20: x(t) = 30 - 10 exp(-t) passes 21 at t ~ 0.112, before the
    # switch at 22 (t ~ 0.223): the tighter claim is false by an exactly certified run
    _, claims = claims_of(run_plan, THERMOSTAT)
    assert claims["safety/band"].verdict is ClaimVerdict.PROVED
    c = claims["safety/tight"]
    assert c.verdict is ClaimVerdict.FALSE
    assert c.counterexample == {"x": 20}
    tau = sympy.Rational(c.counterexample_time)
    assert 21 < 30 - 10 * sympy.exp(-tau) <= 22


def test_turn_rate_2_is_false_with_a_run_that_leaves_at_once(run_plan):
    # turn rate 2: from d = 2, h = -1 (V = 0) the turn flow makes V > 0 at once -- found
    # exactly (the first non-vanishing Lie derivative), after the rules fail in mode turn
    text = mutate(default_text(), "control: {u: 1}", "control: {u: 2}")
    _, claims = claims_of(run_plan, text, ("safety/",))
    c = claims["safety/station_keeping"]
    assert c.verdict is ClaimVerdict.FALSE
    cex = c.counterexample
    d, g, h, e = (cex[k] for k in "dghe")
    assert d * e == 1 and g ** 2 + h ** 2 == 1 and d > 0 and d ** 2 + 2 * d * h <= 0
    assert "mode turn" in c.reason
    assert c.proofs["proportional"].proved and not c.proofs["turn"].proved


NOT_INDUCTIVE = """
name: duffing
variables: {x: {}, y: {}}
dynamics: {x: y, y: -x + x^3}
modes: {only: {control: {}, domain: "true"}}
safety:
  bounded: {init: x = 1/2 & y = 1/2, invariant: x^2 + y^2 <= 1, post: x^2 + y^2 <= 1}
"""


def test_a_failed_premise_is_not_proved_never_false(run_plan):
    # the claim is true (the energy level through (1/2, 1/2) stays inside the unit disk), but
    # the unit disk is not invariant: every rule fails, and no counterexample exists
    _, claims = claims_of(run_plan, NOT_INDUCTIVE)
    c = claims["safety/bounded"]
    assert c.verdict is ClaimVerdict.NOT_PROVED
    for rule in ("dW", "dI", "barrier", "lzz"):
        assert f"{rule}: safety/bounded/only/{rule}/" in c.reason


def test_post_not_implied_is_false_at_an_initial_state(run_plan):
    # post V < 0 while init allows V = 0: the run of zero iterations is a counterexample
    text = mutate(default_text(), "post: d^2 + 2*d*h <= 0", "post: d^2 + 2*d*h < 0")
    model, claims = claims_of(run_plan, text, ("safety/",))
    c = claims["safety/station_keeping"]
    assert c.verdict is ClaimVerdict.FALSE
    refute = next(a for a in c.attempts if a.used and a.obligation.kind == "refutation")
    assert falsifies(refute.obligation, c.counterexample) is True
    d, h = c.counterexample["d"], c.counterexample["h"]
    assert sympy.simplify(d ** 2 + 2 * d * h) == 0


# A weak invariant (d <= 2) is not proved, naming its failing post premise:
# tests/commands/test_check.py::test_not_proved_is_exit_1_and_names_the_failing_premise.


def test_wrong_abstraction_is_not_proved_and_safety_rests_on_it(run_plan):
    text = mutate(default_text(), "  e: g*e^2", "  e: g*e")
    _, claims = claims_of(run_plan, text, ("safety/",))
    # not 'false': the failing state satisfies coherence, which need not make it a state the
    # links (e = 1/d, ...) can take
    assert claims["abstraction"].verdict is ClaimVerdict.NOT_PROVED
    assert "abstraction/e" in claims["abstraction"].reason and "fails at" in claims["abstraction"].reason
    assert claims["safety/station_keeping"].verdict is not ClaimVerdict.PROVED
    assert "abstraction" in claims["safety/station_keeping"].reason


def test_non_invariant_coherence_is_not_proved(run_plan):
    text = mutate(default_text(), "coherence: g^2 + h^2 = 1 & e*d = 1 & d > 0",
                  "coherence: g^2 + h^2 = 1 & e*d = 2 & d > 0")
    _, claims = claims_of(run_plan, text, ("safety/",))
    assert claims["coherence"].verdict in (ClaimVerdict.FALSE, ClaimVerdict.NOT_PROVED)
    assert claims["safety/station_keeping"].verdict is not ClaimVerdict.PROVED


def test_only_selects_claims_and_what_they_rest_on(default_model):
    model = default_model             # listing the reachability claims builds their obligations
    assert select(model, ("safety/",)) == ["safety/station_keeping"]
    assert select(model, ("reachability/reach1",)) == ["reachability/reach1"]
    assert select(model, ("nothing",)) == []


def test_an_inductive_invariant_too_weak_for_post_is_not_called_non_inductive(tmp_path):
    """x^2 + y^2 <= 4 is invariant under the rotation but does not imply x <= 3/2: the reason
    says its post premise fails (not "not shown inductive") and offers a generated one."""
    from spectext import run, write
    spec = write(tmp_path, "name: rot\nvariables: {x: {}, y: {}}\ndynamics: {x: -y, y: x}\n"
                           "modes: {m: {control: {}, domain: \"true\"}}\nsafety:\n"
                           "  p: {init: x = 1 & y = 0, invariant: x^2 + y^2 <= 4, "
                           "post: x <= 3/2}\n")
    r = run("check", str(spec))
    assert r.exit_code == 1 and "NOT PROVED  safety/p" in r.output
    assert "is invariant in every mode but its init or post premise fails" in r.output
    assert "not shown inductive" not in r.output and "x^2 + y^2 <= 1" in r.output


def test_reachability_over_symbolic_constants_is_one_unknown_claim(run_plan):
    """The shipped parametric model: its lemmas' epsilons are parameters, which the
    reachability builder cannot use (it needs exact numbers): the block is one claim, unknown,
    saying why (it used to be a traceback); nothing about it is proved."""
    from stationkeep_cli.resources import data_dir
    text = data_dir("models").joinpath("station_keeping_parametric.yaml").read_text()
    model = build_model(load_spec_text(text, "p.yaml"))
    assert [c for c in select(model, ()) if c.startswith("reachability")] == ["reachability"]
    claims = {c.id: c for c in run_plan(model_plan(model, ("reachability",)))}
    assert list(claims) == ["reachability"]
    reach = claims["reachability"]
    assert reach.verdict is ClaimVerdict.UNKNOWN
    assert "e1, e2, e3, s are symbolic" in reach.reason


def test_the_reachability_build_in_a_thread_gives_the_claims_of_the_build_before(run_plan):
    """A whole-spec plan builds the reachability obligations in a thread while the other
    claims are decided: the same claims, verdicts and obligations as when they are built
    first (``select`` builds them, as ``--only`` does)."""
    from cases import BLOWUP

    def verdicts(claims):
        return [(c.id, c.verdict, sorted(a.obligation.id for a in c.attempts)) for c in claims]

    threaded = build_model(load_spec_text(BLOWUP, "blowup.yaml"))
    first = build_model(load_spec_text(BLOWUP, "blowup.yaml"))
    select(first, ())
    assert verdicts(run_plan(model_plan(threaded))) == verdicts(run_plan(model_plan(first)))


@pytest.mark.slow   # about 4 s: the default spec's build, the other claims beside it
def test_a_spec_error_found_by_the_build_in_a_thread_is_raised():
    """A reachability block whose error shows only while it is built (an angle condition that
    cannot be translated): the thread's SpecError comes out of the plan, as without it."""
    from stationkeep_cli.backends.base import Result, Verdict
    from stationkeep_cli.errors import SpecError
    from stationkeep_cli.prove.plans import drive

    class Unknown:
        def decide(self, obligations):
            return [Result(o.id, "none", Verdict.UNKNOWN, None, "not decided") for o in obligations]

    text = mutate(default_text(), "R1: 0 < phi & phi < pi/4", "R1: 0 < phi^2 & phi < pi/4")
    model = build_model(load_spec_text(text, "m.yaml"))
    with pytest.raises(SpecError) as err:
        drive(model_plan(model), Unknown())
    assert "a*phi + b" in str(err.value)
