"""Simulation of specs with transitions (sim/jumps.py, Simulator's automaton): guards as events,
resets, '*' resets kept, Zeno runs cut, symbolic constants given values (sim/constants.py)."""
from __future__ import annotations

import functools
import json

import numpy as np
import pytest
import sympy
from click.testing import CliRunner

from stationkeep_cli.cli import cli
from stationkeep_cli.errors import SpecError
from stationkeep_cli.sim.constants import simulation_model
from stationkeep_cli.sim.falsify import falsify
from stationkeep_cli.sim.jumps import zeno_message
from stationkeep_cli.sim.simulate import SimOptions, Simulator
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

BALL = """name: ball
constants:
  g: {assume: g > 0}
  c: {assume: 0 <= c & c <= LIMIT}
  H: {assume: H >= 0}
variables:
  h: {}
  v: {}
dynamics:
  h: v
  v: -g
modes:
  fall:
    domain: h >= 0
    transitions:
      - to: fall
        guard: h = 0 & v <= 0
        reset: {v: -c*v}
initial_mode: fall
safety:
  below_start:
    init: h = H & v = 0
    invariant: 2*g*h <= 2*g*H - v^2 & h >= 0
    post: h <= H
simulation:
  constants: {g: 10, c: 4/5, H: 5}
  from: h=5, v=0
  until: 12
"""

THERMO = """name: thermo
variables:
  x: {}
  t: {}
  u: {discrete: true}
dynamics:
  x: -x + u
  t: 1
modes:
  heat:
    domain: x <= 22
    transitions:
      - {to: cool, guard: x >= 21, reset: {t: 0, u: 0}}
  cool:
    domain: x >= 18
    transitions:
      - {to: heat, guard: x = 19, reset: {t: 0, u: "*"}}
initial_mode: heat
safety:
  band:
    init: x = 20 & u = 30
    invariant: x <= 30
    post: x <= 30
"""


def model_of(text, limit="1"):
    return build_model(load_spec_text(text.replace("LIMIT", limit), "ball.yaml"))


@functools.lru_cache(maxsize=None)          # one run for the tests that read it
def ball_run(c="4/5", until=12.0):
    m = simulation_model(model_of(BALL), f"c={c}")
    return Simulator(m, options=SimOptions(until=until)).run({"h": 5.0, "v": 0.0})


def test_bouncing_ball_bounces_lose_c_squared_of_their_height():
    tr = ball_run()
    jumps = [e for e in tr.events if e.kind == "jump"]
    assert tr.jumps == len(jumps) == len(tr.jump_points) > 20
    # first bounce at t = sqrt(2*H/g) = 1, the ground, velocity -10 -> 8
    assert jumps[0].t == pytest.approx(1.0, abs=1e-6)
    first = tr.jump_points[0]
    assert first["before"]["v"] == pytest.approx(-10.0, abs=1e-5)
    assert first["after"]["v"] == pytest.approx(8.0, abs=1e-5)
    assert abs(first["before"]["h"]) < 1e-6
    times = [p["t"] for p in tr.jump_points]
    h, t = tr.column("h"), tr.t
    apex = [h[(t > a) & (t < b)].max() for a, b in zip(times[:5], times[1:6])]
    for a, b in zip(apex, apex[1:]):
        assert b / a == pytest.approx(0.64, rel=1e-3)          # c^2 = 0.64
    assert apex[0] == pytest.approx(5 * 0.64, rel=1e-3)
    # the next bounce comes after 2*v/g: 1.6 time units for v = 8
    assert times[1] - times[0] == pytest.approx(1.6, abs=1e-5)


def test_bouncing_ball_with_c_below_one_is_a_zeno_run_cut_near_its_limit():
    tr = ball_run()
    assert tr.status == "zeno"
    assert "Zeno run" in tr.message
    # the bounce times accumulate at 1 + 2*8/10/(1 - 0.8) = 9
    assert 8.9 < tr.t_end < 9.05
    assert tr.t_end < 12


def test_elastic_ball_keeps_its_height_and_is_not_zeno():
    tr = ball_run("1", until=10.0)
    assert tr.status == "until"
    assert tr.jumps == 5                          # t = 1, 3, 5, 7, 9
    assert tr.column("h").max() == pytest.approx(5.0, abs=1e-6)


def test_jump_lines_and_count_in_the_report(tmp_path):
    path = tmp_path / "ball.yaml"
    path.write_text(BALL.replace("LIMIT", "1"))
    r = CliRunner().invoke(cli, ["simulate", str(path), "--constants", "c=1", "--until", "4"])
    assert r.exit_code == 0, r.output
    lines = [ln for ln in r.output.splitlines() if " jump " in ln]
    assert len(lines) == 2
    assert "v := -c*v (v -10 -> 10)" in lines[0]
    assert "; 2 jumps, " in r.output
    j = CliRunner().invoke(cli, ["simulate", str(path), "--constants", "c=1", "--until", "4",
                               "--json"])
    data = json.loads(j.output)
    assert data["jumps"] == len(data["jump_points"]) == 2


def test_symbolic_constants_need_values_that_meet_their_assumptions(tmp_path):
    m = model_of(BALL.replace("  constants: {g: 10, c: 4/5, H: 5}\n", ""))
    with pytest.raises(SpecError, match="constant 'g' is symbolic"):
        simulation_model(m)
    with pytest.raises(SpecError, match="c=2 does not satisfy the assumption"):
        simulation_model(model_of(BALL), "c=2")
    with pytest.raises(SpecError, match="unknown constant 'x'"):
        simulation_model(model_of(BALL), "x=2")


def test_guard_equation_inside_the_domain_and_a_star_reset_kept():
    m = build_model(load_spec_text(THERMO, "thermo.yaml"))
    tr = Simulator(m, options=SimOptions(until=1.0)).run({"x": 20.0, "t": 0.0, "u": 30.0})
    jumps = [e for e in tr.events if e.kind == "jump"]
    assert [p["to"] for p in tr.jump_points] == ["cool", "heat"]
    assert tr.jump_points[0]["before"]["x"] == pytest.approx(21.0, abs=1e-6)
    assert tr.jump_points[1]["before"]["x"] == pytest.approx(19.0, abs=1e-6)   # x = 19 found
    assert tr.jump_points[1]["after"]["t"] == 0.0
    assert tr.jump_points[1]["after"]["u"] == tr.jump_points[1]["before"]["u"]   # '*' kept
    assert "u := * keeps" in jumps[1].detail
    assert tr.mode[-1] == "heat"


def test_blocked_when_the_domain_ends_and_no_guard_holds():
    text = BALL.replace("guard: h = 0 & v <= 0", "guard: h = 0 & v > 1000")
    m = simulation_model(model_of(text))
    tr = Simulator(m, options=SimOptions(until=5.0)).run({"h": 5.0, "v": 0.0})
    assert tr.status == "blocked" and tr.jumps == 0
    assert "no transition is enabled" in tr.message
    assert tr.t_end == pytest.approx(1.0, abs=1e-6)


def test_zeno_message_only_for_accumulating_jumps():
    assert zeno_message([0.1 * i for i in range(60)], 50, 1e-3) is None
    times = list(np.cumsum([0.5 ** k for k in range(30)]))
    msg = zeno_message(times, 10, 1e-2)
    assert msg is not None and "accumulate near t=2" in msg


def test_falsify_samples_constants_and_finds_a_jumping_run():
    # a start set of positive measure (rejection sampling never hits h = H & v = 0)
    text = BALL.replace("  constants: {g: 10, c: 4/5, H: 5}\n", "").replace(
        "init: h = H & v = 0", "init: 0 <= h & h <= H - 1 & v^2 <= 2*g")
    wrong = model_of(text, limit="2")
    (res,) = falsify(wrong, 4, seed=1)
    assert res.counterexamples > 0
    assert res.first.trajectory.jumps >= 1
    right = model_of(text, limit="1")
    (ok,) = falsify(right, 4, seed=1)
    assert ok.samples > 0 and ok.counterexamples == 0
    assert sympy.Symbol("c", real=True) in right.constants


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_plot_marks_each_jump_of_the_run(tmp_path):
    from stationkeep_cli.sim.plot import render
    m = simulation_model(model_of(BALL), "c=1")
    r = render(m, ["invariants"], "png", grid=80, until=4.0)
    assert r.panels == ["invariants"] and r.data[:4] == b"\x89PNG"
    assert [round(j["t"], 4) for j in r.jumps] == [1.0, 3.0]
    for j in r.jumps:
        (h0, v0), (h1, v1) = j["before"], j["after"]
        assert abs(h0) < 1e-6 and h1 == h0                 # the height does not jump
        assert v0 == pytest.approx(-10, abs=1e-4) and v1 == pytest.approx(10, abs=1e-4)
    # the command writes the image and reports the panel
    path = tmp_path / "ball.yaml"
    path.write_text(BALL.replace("LIMIT", "1"))
    out = tmp_path / "ball.png"
    res = CliRunner().invoke(cli, ["plot", str(path), "-o", str(out), "--grid", "80",
                                   "--constants", "c=1/2", "--until", "4"])
    assert res.exit_code == 0, res.output
    assert out.stat().st_size > 1000 and "invariants" in res.output
    assert "Zeno run" in res.output                 # c = 1/2: the bounces accumulate at t = 3


TWO_MODES = """name: twomodes
variables:
  x: {}
dynamics:
  x: 1
modes:
  low:
    domain: x <= 1
    transitions:
      - {to: high, guard: x = 1, reset: {x: X0}}
  high:
    domain: x <= 3
initial_mode: low
safety:
  own:
    init: x = 0
    invariant: {low: x <= 1, high: x >= 1}
    post: x <= 3
simulation:
  sample: {x: "[-1, 1]"}
  falsify_until: 5
"""


@pytest.mark.parametrize("reset, refuted", [("2", False), ("1/2", True)])
def test_falsify_checks_each_mode_against_its_own_invariant(reset, refuted):
    # after the jump to high, x = 1/2 satisfies low's invariant (the disjunction) but not
    # high's own: only the per-mode reading refutes it
    m = build_model(load_spec_text(TWO_MODES.replace("X0", reset).replace(
        "init: x = 0", "init: -1 <= x & x <= 0"), "two.yaml"))
    (res,) = falsify(m, 5, seed=0)
    assert res.samples == 5
    assert (res.counterexamples > 0) == refuted
    if refuted:
        assert "of mode high" in res.first.message and res.first.trajectory.jumps == 1
