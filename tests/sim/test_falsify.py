"""Falsification by simulation: seeded, reproducible; refutes by example, proves nothing."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from spectext import default_text, mutate
from stationkeep_cli.cli import cli
from stationkeep_cli.sim.falsify import claims, falsify
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.spec.loader import load_spec, load_spec_text

V_LE_0 = """    init: d^2 + 2*d*h <= 0
    invariant: d^2 + 2*d*h <= 0
    post: d^2 + 2*d*h <= 0"""
D_LE_2 = """    init: d <= 2
    invariant: d <= 2
    post: d <= 2"""

PAPER = Path(__file__).resolve().parents[2] / "models" / "station_keeping_paper.yaml"


def _model(text, name="m.yaml"):
    return build_model(load_spec_text(text, name))


def _short(text):
    """d leaves [0, 2] within a few seconds: a shorter horizon keeps the tests quick."""
    return mutate(text, "  falsify_until: 20", "  falsify_until: 8")


def _d_le_2_with_turn_control():
    """The false invariant d <= 2, with the turn control u = 1 in both modes."""
    text = mutate(default_text(), V_LE_0, D_LE_2)
    return mutate(text, "    control: {u: -h}", "    control: {u: 1}")


def test_claims_of_the_default_spec():
    ids = [c.id for c in claims(build_model(load_spec(None)))]
    assert ids == ["safety/station_keeping", "reachability/reach1", "reachability/reach2",
                   "reachability/reach3"]
    assert [c.id for c in claims(build_model(load_spec(None)), only=["safety/station_keeping/post"])] \
        == ["safety/station_keeping"]


@pytest.mark.parametrize("text", [
    pytest.param(_short(mutate(default_text(), V_LE_0, D_LE_2)), id="d<=2, the paper's control law"),
    pytest.param(_short(_d_le_2_with_turn_control()), id="d<=2, turn control"),
])
def test_a_false_invariant_is_refuted_by_a_trajectory(text):
    model = _model(text)
    (res,) = falsify(model, 3, seed=0, only=["safety"])
    assert res.status == "violated-in-simulation"
    assert res.counterexamples >= 1
    f = res.first
    assert f.kind == "left-invariant"
    assert f.start["d"] <= 2
    d = f.trajectory.column("d")
    assert d[0] <= 2 and d.max() > 2 + 1e-3              # it really leaves d <= 2
    assert f.trajectory.t[np.argmax(d > 2 + 1e-7)] >= f.t - 1e-9
    # reproducible: the same seed gives the same counterexample
    (again,) = falsify(model, 3, seed=0, only=["safety"])
    assert again.first.start == f.start and again.counterexamples == res.counterexamples


def test_v_le_0_is_not_falsified():
    (res,) = falsify(build_model(load_spec(None)), 3, seed=1, only=["safety"])
    assert res.status == "not-falsified"
    assert res.samples == 3 and res.counterexamples == 0 and res.first is None


def test_lemmas_hold_within_their_time_bound_and_a_false_epsilon_is_refuted():
    model = build_model(load_spec(None))
    (good,) = falsify(model, 6, seed=0, only=["reachability/reach1"])
    assert good.status == "not-falsified"
    assert 0 < good.worst_fraction <= 1
    # epsilon 1 instead of s/2: the bound d0 is shorter than the flow needs from some starts
    bad = _model(mutate(default_text(), "progress: d, epsilon: s/2}", "progress: d, epsilon: 1}"))
    (res,) = falsify(bad, 4, seed=0, only=["reachability/reach1"])
    assert res.status == "violated-in-simulation"
    assert res.first.kind == "missed-target"
    assert "p(x0)/epsilon" in res.first.message


def test_check_falsify_reports_saves_and_exits_1(tmp_path):
    spec = tmp_path / "mut.yaml"
    spec.write_text(_short(_d_le_2_with_turn_control()))
    out = tmp_path / "cex"
    r = CliRunner().invoke(cli, ["check", str(spec), "--falsify", "4", "--only", "safety",
                                 "--falsify-dir", str(out)])
    assert r.exit_code == 1
    first = r.stdout.splitlines()[0]
    assert first.startswith("falsify: 4 seeded samples per claim (seed 0)")
    assert "violated-in-simulation  safety/station_keeping" in r.stdout
    assert r.stdout.index("violated-in-simulation") < r.stdout.index("safety/station_keeping/init")
    data = json.loads((out / "safety-station_keeping.json").read_text())
    assert data["status"] == "violated-in-simulation"
    assert max(data["trajectory"]["samples"]["d"]) > 2
    header = (out / "safety-station_keeping.csv").read_text().splitlines()[0]
    assert header.startswith("t,mode,d,phi")


@pytest.mark.slow
def test_check_falsify_json_and_a_true_claim(tmp_path):
    r = CliRunner().invoke(cli, ["check", "--falsify", "3", "--only", "safety", "--json",
                                 "--falsify-dir", str(tmp_path)])
    assert r.exit_code == 0, r.stdout
    data = json.loads(r.stdout)
    (entry,) = data["falsification"]
    assert entry["claim"] == "safety/station_keeping" and entry["status"] == "not-falsified"
    assert not list(tmp_path.iterdir())               # nothing saved when nothing is refuted


def test_the_papers_open_domain_chain_is_violated_in_simulation():
    """With the paper's strict 2*g > s, lemma 1's target lies on the boundary of its mode's open
    domain and lemma 2's target outside the turn domain: no dL run reaches them."""
    model = build_model(load_spec(PAPER))
    res = {r.claim.id: r for r in falsify(model, 3, seed=0, only=["reachability"])}
    assert res["reachability/reach1"].status == "violated-in-simulation"
    assert res["reachability/reach1"].first.kind == "target-only-on-boundary"
    assert "2*g > s fails" in res["reachability/reach1"].first.message
    assert res["reachability/reach2"].status == "violated-in-simulation"
    assert res["reachability/reach3"].status == "not-falsified"


# -- issue 11 item 17: no evaluation of text in the numerical modules ---------------------------

def test_the_numerical_modules_never_evaluate_text():
    """A string given to the numerical modules is never evaluated (tests/test_hygiene.py
    checks the whole package for non-strict sympify, eval, exec and parse_expr)."""
    import sympy

    from stationkeep_cli.sim.numeric import CompiledTerm
    x = sympy.Symbol("x")
    with pytest.raises(sympy.SympifyError):
        CompiledTerm("__import__('os').getcwd()", [x])
    assert CompiledTerm(x + 1, [x]).scalar(2.0) == 3.0

