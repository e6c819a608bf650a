"""skverify simulate: the hybrid program simulated numerically (floats; never a proof)."""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest
from click.testing import CliRunner

from spectext import default_text, mutate
from stationkeep_cli.cli import cli
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.sim.phase import plane_of, sliding_set
from stationkeep_cli.sim.simspec import watch_sets
from stationkeep_cli.sim.simspec import cartesian_spec, parse_assignments, start_state
from stationkeep_cli.sim.simulate import SimOptions, Simulator
from stationkeep_cli.spec.loader import load_spec, load_spec_text

S2 = 1 / math.sqrt(2)
BANG = """name: bang
variables:
  x: {}
dynamics:
  x: u
modes:
  up:
    control: {u: 1}
    domain: x <= 0
  down:
    control: {u: -1}
    domain: x >= 0
"""

PAPER = Path(__file__).resolve().parents[2] / "models" / "station_keeping_paper.yaml"


@pytest.fixture(scope="module")
def model():
    return build_model(load_spec(None))


@pytest.fixture(scope="module")
def default_simulation():
    """`skverify simulate` and `skverify simulate --json` on the default spec (its own start
    and horizon), run once for the tests that read their output."""
    return CliRunner().invoke(cli, ["simulate"]), CliRunner().invoke(cli, ["simulate", "--json"])


def _start(model, text):
    return start_state(model, parse_assignments(text, model, file="--from"), file="--from")


_RUNS: dict = {}
_SIMULATORS: dict = {}
# one horizon for the runs of this module, so that tests share them: every start below reaches
# R4 by t=12.5 and the attractor by t=18.1 (the spec's own 40 doubles the cost of each run)
UNTIL = 25.0


def _run(model, text, until=UNTIL, coordinates="polar"):
    """One run, kept for the tests that read it; one Simulator per (horizon, coordinates)
    (compiling its terms costs about as much as a run; plot reuses its simulators too)."""
    key = (text, until, coordinates)
    if key in _RUNS:
        return _RUNS[key]
    if (until, coordinates) not in _SIMULATORS:
        watch, goal = watch_sets(model)
        _SIMULATORS[until, coordinates] = goal, Simulator(
            model, coordinates=coordinates, cartesian=cartesian_spec(model), watch=watch,
            options=SimOptions(until=until))
    goal, sim = _SIMULATORS[until, coordinates]
    _RUNS[key] = sim.run(_start(model, text)), goal
    return _RUNS[key]


@pytest.mark.parametrize("start, first_region", [
    ("d=6, phi=1/2", "R1"),        # region (1): 0 < phi < pi/4
    ("d=3, phi=2", "R2"),          # region (2)
    ("d=3, phi=6", "R3"),          # region (3)
])
def test_trajectories_from_the_regions_reach_v_le_0_and_stay(model, start, first_region):
    traj, goal = _run(model, start)
    assert goal == "R4"
    assert traj.visits[first_region][0][0] == 0.0
    t_goal = traj.first_time("R4")
    assert t_goal is not None and 0 < t_goal < 15
    # entered V <= 0 once and never left it (within the tolerance)
    inv = traj.visits["invariant station_keeping"]
    assert len(inv) == 1 and inv[0][1] is None
    d, h = traj.column("d"), traj.column("h")
    after = traj.t >= inv[0][0]
    assert (d[after] ** 2 + 2 * d[after] * h[after]).max() < 1e-6
    assert traj.coherence_drift < 1e-6
    assert traj.status == "until"


def test_the_chain_is_visited_in_order_from_region_1(model):
    traj, _ = _run(model, "d=6, phi=1/2")
    entries = [traj.first_time(r) for r in ("R1", "R2", "R3", "R4")]
    assert entries == sorted(entries)
    switch = [e for e in traj.events if e.kind == "switch"][0]
    assert switch.detail == "proportional -> turn"
    assert switch.state["phi"] == pytest.approx(math.pi / 4, abs=1e-7)


def test_the_sliding_segment_is_detected(model):
    traj, _ = _run(model, "d=1.9, phi=5*pi/4")
    assert len(traj.sliding) == 1
    s = traj.sliding[0]
    assert s["surface"] == "2*g = s"
    assert set(s["modes"]) == {"turn", "proportional"}
    assert S2 < s["from"]["d"] < 1
    assert s["to"]["d"] == pytest.approx(S2, abs=1e-6)           # the attractor's only entry
    assert s["to"]["phi"] == pytest.approx(7 * math.pi / 4, abs=1e-6)
    kinds = [e.kind for e in traj.events]
    assert "sliding-start" in kinds and "sliding-end" in kinds
    # afterwards it circles V = -1/2
    d, h = traj.column("d"), traj.column("h")
    later = traj.t > s["t1"]
    assert (d[later] ** 2 + 2 * d[later] * h[later]) == pytest.approx(-0.5, abs=1e-6)


def test_the_sliding_set_is_computed_from_the_fields(model):
    arcs = sliding_set(plane_of(model), nx=200, ny=400)
    assert len(arcs) == 1
    (arc,) = arcs
    assert arc.surface == "2*g = s"
    assert arc.xlo == pytest.approx(7 * math.pi / 4, abs=1e-9)
    assert arc.ylo == pytest.approx(S2, abs=1e-9)
    assert arc.yhi == pytest.approx(1.0, abs=1e-9)


def test_phi_0_blows_up_in_polar_and_crosses_d_0_in_cartesian(model):
    polar, _ = _run(model, "d=10, phi=0")
    assert polar.status == "blow-up"
    assert polar.t_end == pytest.approx(10.0, abs=1e-4)
    assert "singularity" in polar.message
    cart, _ = _run(model, "d=10, phi=0", coordinates="cartesian")
    assert cart.status == "until"
    jump = [e for e in cart.events if e.kind == "jump"]
    assert len(jump) == 1 and jump[0].t == pytest.approx(10.0, abs=1e-3)
    assert jump[0].state["phi"] == pytest.approx(math.pi, abs=1e-3)      # phi jumps 0 -> pi
    assert cart.first_time("R2") == pytest.approx(10.0, abs=0.1)
    assert cart.first_time("R4") is not None
    x, y = cart.column("x"), cart.column("y")
    assert min(abs(x)) < 1e-3 and max(abs(y[cart.t < 10])) < 1e-6          # through the origin


def test_a_one_dimensional_sliding_equilibrium_ends():
    model = build_model(load_spec_text(BANG, "bang.yaml"))
    traj = Simulator(model, options=SimOptions(until=5)).run({"x": -1.0})
    assert traj.status == "until"
    assert len(traj.sliding) == 1 and traj.sliding[0]["t0"] == pytest.approx(1.0, abs=1e-6)
    assert abs(traj.column("x")[-1]) < 1e-9


# -- the command ---------------------------------------------------------------------------

def test_simulate_command_text_json_csv(tmp_path):
    runner = CliRunner()
    out = tmp_path / "t.csv"
    r = runner.invoke(cli, ["simulate", "--from", "d=3, phi=6", "--until", "12", "--csv", str(out)])
    assert r.exit_code == 0, r.stdout + r.stderr
    assert "goal R4: reached at t=" in r.stdout
    assert "sliding on 2*g = s" in r.stdout
    assert "proves nothing" in r.stdout
    rows = list(csv.reader(io.StringIO(out.read_text())))
    assert rows[0][:4] == ["t", "mode", "d", "phi"]
    assert float(rows[-1][0]) == pytest.approx(12.0)
    r = runner.invoke(cli, ["simulate", "--from", "d=3, phi=6", "--until", "5", "--json"])
    data = json.loads(r.stdout)
    assert data["status"] == "until" and data["goal"] == "R4"
    assert data["visits"]["R4"]["intervals"][0][1] is None
    assert len(data["samples"]["t"]) == len(data["samples"]["d"])


def test_simulate_cartesian_flag():
    r = CliRunner().invoke(cli, ["simulate", "--from", "d=2, phi=0", "--until",
                                                 "4", "--cartesian"])
    assert r.exit_code == 0, r.stderr
    assert "cartesian coordinates" in r.stdout and "jump" in r.stdout


@pytest.mark.parametrize("start, message", [
    ("x=1", "--from: error: unknown variable 'x' in --from (variables: d, phi, g, h, e)"),
    ("d=-1, phi=1", "--from: error: --from is not a coherent state: d > 0 fails"),
    ("d=1, phi=7", "--from: error: phi=7 is outside its range [0, 2*pi) in --from"),
    ("d=1", "--from: error: --from does not determine phi, g, h (give d, phi)"),
    ("d=1, phi=1, g=1/2", "--from: error: --from is not a coherent state: g^2 + h^2 = 1 fails"),
    ("d=1, phi=__import__('os')", "--from: error: unexpected character '_'"),
])
def test_bad_start_is_one_line_exit_2(start, message):
    r = CliRunner().invoke(cli, ["simulate", "--from", start])
    assert r.exit_code == 2
    assert r.stderr.startswith(message)
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr


def test_bad_cartesian_block_is_reported_at_its_line(tmp_path):
    text = mutate(default_text(), "    theta: phi - pi", "    theta: phi")
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    r = CliRunner().invoke(cli, ["simulate", str(spec), "--cartesian"])
    assert r.exit_code == 2
    line = text.splitlines().index("  to_model:                   # polar angle alpha = atan2(y, x); phi = pi + theta - alpha") + 1
    assert r.stderr.startswith(f"{spec}:{line}: error: cartesian.to_model does not invert")


def test_without_sliding_the_run_is_blocked_and_chattering_is_bounded():
    model = build_model(load_spec_text(BANG, "bang.yaml"))

    class NoSliding(Simulator):
        def _sliding(self, A, B, m):
            return None
    traj = NoSliding(model, options=SimOptions(until=5)).run({"x": -1.0})
    assert traj.status == "blocked"                 # each mode leaves its domain at x = 0
    assert "up: its flow leaves its domain" in traj.message

    class Stubborn(NoSliding):                      # ignores its lookahead: zero-length segments
        def _can_continue(self, mode, y):
            return self._inside(mode.name, self.map.to_model(y))
    traj = Stubborn(model, options=SimOptions(until=5)).run({"x": -1.0})
    assert traj.status == "chattering"
    assert traj.t_end == pytest.approx(1.0, abs=1e-6)
    assert "segments shorter than" in traj.message


def test_the_papers_strict_domain_blocks_the_switch():
    """dL semantics: the proportional mode's open domain 2*g > s cannot be entered on the
    switching surface, so the paper's alpha stops there (the default closes the domain)."""
    model = build_model(load_spec(PAPER))
    traj = Simulator(model, options=SimOptions(until=10)).run(_start(model, "d=3, phi=2"))
    assert traj.status == "blocked"
    assert traj.column("phi")[-1] == pytest.approx(7 * math.pi / 4, abs=1e-7)
    assert "proportional: 2*g > s fails" in traj.message


@pytest.mark.parametrize("old, new, message", [
    ("  until: 40", "  untill: 40", "error: unknown key 'untill' in simulation"),
    ("    loop: d=1.9, phi=5*pi/4", "    loop: d=1.9, phi=9",
     "error: phi=9 is outside its range [0, 2*pi) in trajectory 'loop'"),
    ("    attractor: d^2 + 2*d*h <= -1/2", "    attractor: d^2 + 2*d*w <= -1/2",
     "error: undefined symbol 'w'"),
    ("    e: 1/sqrt(x^2 + y^2)", "    e: 2/sqrt(x^2 + y^2)",
     "error: cartesian.to_model does not invert cartesian.from_model"),
    ("    theta: u\n", "    theta: 2*u\n",
     "error: cartesian.dynamics do not match the model's in mode turn"),
])
def test_bad_simulation_and_cartesian_blocks_name_their_line(tmp_path, old, new, message):
    text = mutate(default_text(), old, new)
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    r = CliRunner().invoke(cli, ["simulate", str(spec), "--until", "1"])
    assert r.exit_code == 2
    where, _, rest = r.stderr.partition(": ")
    assert where.startswith(f"{spec}:") and int(where.split(":")[1]) > 40
    assert rest.startswith(message)
    assert r.stderr.count("\n") == 1


# -- issue 11 item 13: coordinates, switch count, membership with a tolerance ------------------

ROTATION = """name: rotation
variables:
  x: {}
  y: {}
dynamics:
  x: -y
  y: x
modes:
  spin:
    domain: true
safety:
  disk:
    init: x^2 + y^2 <= 1/4
    invariant: x^2 + y^2 <= 1
    post: x^2 + y^2 <= 1
simulation:
  from: x=1/2, y=0
"""


def test_the_report_names_the_models_own_coordinates(tmp_path, default_simulation):
    spec = tmp_path / "rotation.yaml"
    spec.write_text(ROTATION)
    r = CliRunner().invoke(cli, ["simulate", str(spec), "--until", "7"])
    assert r.exit_code == 0, r.stderr
    first = r.stdout.splitlines()[0]
    assert "in the model's coordinates (x, y), until t=7" in first and "polar" not in r.stdout
    assert "0 switches, 0 sliding intervals" in r.stdout
    r, _ = default_simulation
    assert "in the model's coordinates (d, phi)" in r.stdout.splitlines()[0]


def test_the_switch_count_is_the_number_of_switch_lines(default_simulation):
    r, as_json = default_simulation                # default start: 4 switches and one sliding
    assert r.exit_code == 0, r.stderr
    lines = r.stdout.splitlines()
    switches = [ln for ln in lines if ln.split()[1:2] == ["switch"]]
    slides = [ln for ln in lines if ln.split()[1:2] == ["sliding-start"]]
    assert len(switches) == 4 and len(slides) == 1
    assert "; 4 switches, 1 sliding interval, " in lines[-2]
    data = json.loads(as_json.stdout)
    assert data["switches"] == sum(e["kind"] == "switch" for e in data["events"])


def test_both_coordinates_enter_a_set_along_its_boundary_at_the_same_time(model):
    """The default start slides into V <= -1/2 and then runs on its boundary V = -1/2 (a level
    set of the turn mode): in it, up to the tolerance, in both coordinates."""
    for start in ("d=6, phi=1/2", "d=1.9, phi=5*pi/4"):
        polar, _ = _run(model, start)
        cart, _ = _run(model, start, coordinates="cartesian")
        p, c = polar.visits["attractor"], cart.visits["attractor"]
        assert len(p) == len(c) == 1 and p[0][1] is None and c[0][1] is None
        assert p[0][0] == pytest.approx(c[0][0], abs=1e-6)
        for name in ("R1", "R2", "R3", "R4"):
            a, b = polar.visits[name], cart.visits[name]
            assert len(a) == len(b)
            assert [x[0] for x in a] == pytest.approx([x[0] for x in b], abs=1e-6)


@pytest.mark.parametrize("coordinates", ["polar", "cartesian"])
@pytest.mark.parametrize("start", ["d=9, phi=3.15", "d=9, phi=4.33", "d=3, phi=2",
                                   "d=6, phi=1/2", "d=1.5, phi=5.9"])
def test_regions_that_share_a_boundary_hand_over_at_one_time(model, start, coordinates):
    """Regions R1..R4 are disjoint: their visits never overlap and leave no gap where the
    trajectory crosses from one to the next (before: R2 [0, 2.55]; R3 [2.535, ...])."""
    traj, _ = _run(model, start, coordinates=coordinates)
    iv = sorted((a, math.inf if b is None else b) for n in ("R1", "R2", "R3", "R4")
                for a, b in traj.visits[n])
    assert iv[0][0] == 0.0 and iv[-1][1] == math.inf
    for (a1, b1), (a2, b2) in zip(iv, iv[1:]):
        assert a2 == b1                      # the same crossing time: no overlap, no gap


def test_membership_is_reported_with_its_tolerance(tmp_path, default_simulation):
    r, _ = default_simulation
    assert "(set membership up to a tolerance of 1e-07 times the size of each comparison" \
        in r.stdout
    text = mutate(default_text(), "  until: 40", "  until: 40\n  tolerance: 1/1000")
    spec = tmp_path / "tol.yaml"
    spec.write_text(text)
    r = CliRunner().invoke(cli, ["simulate", str(spec), "--until", "12", "--json"])
    data = json.loads(r.stdout)
    assert {v["tolerance"] for v in data["visits"].values()} == {0.001}


def test_near_the_origin_a_tolerance_relative_to_the_terms_keeps_r4_exact(model):
    """phi = 0 runs straight at the beacon: V = d^2 > 0 all the way (R4 is not entered
    although |V| < 1e-7 once d < 3e-4: the tolerance scales with the terms d^2, 2*d*h)."""
    polar, _ = _run(model, "d=10, phi=0")
    assert polar.visits["R4"] == []
