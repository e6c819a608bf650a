"""skverify plot and skverify areas: pictures and areas drawn from the spec's formulas."""
from __future__ import annotations

import io
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from spectext import default_text, mutate
from stationkeep_cli.sim.areas import area, enclosure
from stationkeep_cli.cli import cli
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.sim.phase import plane_of
from stationkeep_cli.spec.loader import load_spec, load_spec_text

PNG = b"\x89PNG\r\n\x1a\n"


def _png_size(data: bytes):
    assert data[:8] == PNG
    w, h = struct.unpack(">II", data[16:24])
    return w, h


def _pixels(data: bytes):
    import matplotlib.image as mpimg
    return mpimg.imread(io.BytesIO(data), format="png")


def _plot(tmp_path, *args, name="out.png"):
    out = tmp_path / name
    r = CliRunner().invoke(cli, ["plot", *args, "-o", str(out), "--grid", "120"])
    assert r.exit_code == 0, r.stdout + r.stderr
    return out.read_bytes(), r


def _blue(img):
    """Pixels of the invariants panel's fill (blue #1f78b4 at alpha 0.55 on white)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return int(np.count_nonzero((b > 0.6) & (r < 0.6) & (b - r > 0.25)))


@pytest.mark.slow
def test_plot_writes_an_image_that_follows_the_spec(tmp_path):
    data, r = _plot(tmp_path, "--what", "invariants")
    assert r.stdout.startswith(f"{tmp_path / 'out.png'}: invariants")
    w, h = _png_size(data)
    assert w > 500 and h > 400
    img = _pixels(data)
    assert img[0, 0, :3].tolist() == [1.0, 1.0, 1.0]          # white page
    base = _blue(img)
    assert base > 1000
    # a smaller invariant (V <= -1/2) covers fewer pixels: the picture comes from the formula
    spec = tmp_path / "small.yaml"
    spec.write_text(mutate(default_text(), "    invariant: d^2 + 2*d*h <= 0",
                           "    invariant: d^2 + 2*d*h <= -1/2"))
    small, _ = _plot(tmp_path, str(spec), "--what", "invariants", name="small.png")
    assert small != data
    assert 0 < _blue(_pixels(small)) < 0.8 * base


@pytest.mark.slow
def test_the_default_panels_depend_on_what_the_spec_provides(tmp_path):
    full, r = _plot(tmp_path, "--what", "invariants,jaulin")
    assert r.stdout.startswith(f"{tmp_path / 'out.png'}: invariants, jaulin (7 x 3.8 in)")
    spec = tmp_path / "bare.yaml"
    text = default_text()
    spec.write_text(text[:text.index("reachability:")])     # no reachability/cartesian/simulation
    bare, r = _plot(tmp_path, str(spec), name="bare.png")
    assert r.stdout.startswith(f"{tmp_path / 'bare.png'}: invariants (7 x 5.6 in)")
    # one page wide (7 in at 150 dpi) whatever the panels; two side by side are shorter
    assert _png_size(bare)[0] == _png_size(full)[0] == 1050
    assert _png_size(bare)[1] > _png_size(full)[1]


@pytest.mark.parametrize("ext, magic", [(".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_vector_formats(tmp_path, ext, magic):
    data, r = _plot(tmp_path, str(_rotation(tmp_path)), name=f"f{ext}")   # a small spec
    assert data.startswith(magic)
    assert r.stdout.startswith(f"{tmp_path / f'f{ext}'}: invariants")


@pytest.mark.parametrize("args, message", [
    (["--what", "nope"], "unknown panel 'nope'"),
    (["-o", "x.gif"], "the extension must be .png, .svg or .pdf"),
])
def test_plot_bad_flags_exit_2(tmp_path, args, message):
    r = CliRunner().invoke(cli, ["plot", *args])
    assert r.exit_code == 2
    assert message in r.stderr
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_regions_panel_runs_the_trajectory_to_the_goal(tmp_path):
    data, r = _plot(tmp_path, "--what", "regions,attractor,trajectories", "--until", "12")
    assert "note" not in r.stdout
    assert _png_size(data)[1] > 900                          # two rows
    _odd_last_panel_is_centred(data)                         # three panels: the third centred


@pytest.mark.slow
def test_areas_bracket_their_values():
    model = build_model(load_spec(None))
    plane = plane_of(model)
    inv = model.safety["station_keeping"].invariant
    v0 = area(plane, "V<=0", "invariant", inv, depth=6)
    # V <= 0 is 0 <= d <= -2 sin(phi) on [pi, 2 pi]: area 4 (the integral of -2 sin)
    assert v0.value == pytest.approx(4.0, abs=1e-9)
    assert v0.lower <= 4.0 <= v0.upper and v0.upper - v0.lower < 0.05
    lo, hi = enclosure(plane, inv, depth=4)
    assert hi - lo > v0.upper - v0.lower                     # deeper is tighter
    from stationkeep_cli.sim.simspec import simulation_spec
    sets = simulation_spec(model).sets
    att = area(plane, "attractor", "set", sets["attractor"], depth=6)
    jau = area(plane, "jaulin", "set", sets["jaulin"], depth=6)
    # Jaulin's region, piecewise linear: 4*pi + (5*pi/12)*5.6 + (5*pi/4)*5.6/2
    assert jau.value == pytest.approx(4 * math.pi + 5.6 * 5 * math.pi / 12 + 3.5 * math.pi,
                                      abs=1e-7)
    assert jau.lower <= jau.value <= jau.upper
    assert att.lower <= att.value <= att.upper
    assert att.upper < v0.lower and v0.upper < jau.lower      # nested and sharper


@pytest.mark.slow
def test_areas_command(tmp_path):
    r = CliRunner().invoke(cli, ["areas", "--depth", "3", "--json"])
    assert r.exit_code == 0, r.stderr
    data = json.loads(r.stdout)
    names = [a["name"] for a in data["areas"]]
    assert names == ["invariant station_keeping", "attractor", "jaulin", "R1", "R2", "R3", "R4"]
    assert data["window"] == {"phi": [0.0, 2 * math.pi], "d": [0.0, 8.0]}
    assert data["window_source"] == "simulation.window"     # the spec gives it: not chosen
    for a in data["areas"]:
        assert a["enclosure"][0] <= a["area"] <= a["enclosure"][1]
    regions = sum(a["area"] for a in data["areas"] if a["name"].startswith("R"))
    assert regions == pytest.approx(data["window_area"], abs=1e-6)    # R1..R4 partition it
    spec = tmp_path / "bare.yaml"
    text = default_text()
    spec.write_text(text[:text.index("reachability:")])
    r = CliRunner().invoke(cli, ["areas", str(spec), "--depth", "4"])
    assert r.exit_code == 0, r.stderr
    assert "rigorous enclosure (depth 4)" in r.stdout
    assert "invariant station_keeping" in r.stdout and "R1" not in r.stdout


# -- issue 11 item 11: plots and areas on the user's own specs ---------------------------------

ROTATION = """name: rotation
title: A rotation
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
    invariant: INVARIANT
    post: x^2 + y^2 <= 1
"""


def _rotation(tmp_path, invariant="x^2 + y^2 <= 1", name="rotation.yaml"):
    spec = tmp_path / name
    spec.write_text(ROTATION.replace("INVARIANT", invariant))
    return spec


def test_areas_window_comes_from_the_sets_not_a_fixed_box(tmp_path):
    """Before: [0, 10] x [0, 10], and the unit disk measured 0.785 (a quarter of it)."""
    r = CliRunner().invoke(cli, ["areas", str(_rotation(tmp_path)), "--depth", "4", "--json"])
    assert r.exit_code == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["window"] == {"x": [-1.2, 1.2], "y": [-1.2, 1.2]}     # [-1, 1] decided + 10%
    assert "decided" in data["window_source"]
    (disk,) = data["areas"]
    assert disk["area"] == pytest.approx(math.pi, abs=1e-8)
    assert disk["enclosure"][0] <= math.pi <= disk["enclosure"][1]
    # an ellipse: its own bounds
    spec = _rotation(tmp_path, "x^2/9 + 4*y^2 <= 1", "ellipse.yaml")
    data = json.loads(CliRunner().invoke(cli, ["areas", str(spec), "--depth", "3",
                                               "--json"]).stdout)
    assert data["window"]["x"] == pytest.approx([-3.6, 3.6])
    assert data["window"]["y"] == pytest.approx([-0.6, 0.6])
    assert data["areas"][0]["area"] == pytest.approx(math.pi * 3 / 2, abs=1e-8)


def test_an_unbounded_invariant_takes_its_bounds_from_init(tmp_path):
    spec = _rotation(tmp_path, "x >= -1/2", "half.yaml")
    data = json.loads(CliRunner().invoke(cli, ["areas", str(spec), "--depth", "2",
                                               "--json"]).stdout)
    # x >= -1/2 (decided) and init's x <= 1/2 (decided); y only from init: [-1/2, 1/2]
    assert data["window"] == {"x": [-0.6, 0.6], "y": [-0.6, 0.6]}
    # (a spec that gives simulation.window: test_areas_command)


def test_plot_draws_a_circle_as_a_circle_and_notes_the_window(tmp_path):
    data, r = _plot(tmp_path, str(_rotation(tmp_path)))
    assert "note: window chosen from the spec's sets: x in [-1.2, 1.2]" in r.stdout
    img = _pixels(data)
    r_, g, b = img[..., 0], img[..., 1], img[..., 2]
    from scipy import ndimage
    blue = ndimage.binary_closing((b > 0.6) & (r_ < 0.6) & (b - r_ > 0.25), iterations=3)
    labels, _ = ndimage.label(blue)
    fill = labels == np.argmax(np.bincount(labels.ravel())[1:]) + 1   # the disk, not the legend
    rows, cols = np.nonzero(fill)
    height, width = rows.max() - rows.min(), cols.max() - cols.min()
    assert abs(height - width) <= 2                      # equal scale: a circle
    # the disk fills pi/4 of its bounding box (no clipped quarter)
    assert fill.sum() / ((height + 1) * (width + 1)) == pytest.approx(math.pi / 4, abs=0.02)


def test_region_boundaries_are_smooth_at_a_coarse_grid(tmp_path):
    """The fill follows the interpolated zero set of the margin: a coarse grid gives almost
    the same picture as a fine one (painting grid cells made a staircase)."""
    spec = str(_rotation(tmp_path))
    runs = {}
    for grid in ("50", "400"):
        out = tmp_path / f"g{grid}.png"
        r = CliRunner().invoke(cli, ["plot", spec, "-o", str(out), "--grid", grid])
        assert r.exit_code == 0, r.stderr
        runs[grid] = _blue(_pixels(out.read_bytes()))
    assert abs(runs["50"] - runs["400"]) < 0.005 * runs["400"]


def test_titles_cite_the_paper_only_for_the_papers_spec(tmp_path):
    from stationkeep_cli.sim.plot import _Painter, is_papers_spec
    default = build_model(load_spec(None))
    paper = build_model(load_spec(Path(__file__).resolve().parents[2] / "models"
                                  / "station_keeping_paper.yaml"))
    assert is_papers_spec(default) and is_papers_spec(paper)
    changed = build_model(load_spec_text(mutate(default_text(), "    invariant: d^2 + 2*d*h <= 0",
                                                "    invariant: d^2 + 2*d*h <= -1/2"), "c.yaml"))
    rotation = build_model(load_spec(_rotation(tmp_path)))
    assert not is_papers_spec(changed) and not is_papers_spec(rotation)
    assert "cf. paper Fig. 3" in _Painter(default, 60).title("invariants")
    for model in (changed, rotation):
        assert _Painter(model, 60).title("invariants") == "Safety invariants"


def test_legends_typeset_whole_formulas_with_mathtext():
    from stationkeep_cli.sim.plot import _mathtext_ok, math_label
    from stationkeep_cli.sim.simspec import simulation_spec
    model = build_model(load_spec(None))
    label = math_label("station_keeping", model.safety["station_keeping"].invariant, model)
    assert label == r"station_keeping: $d^{2} + 2 d h \leq 0$"
    jaulin = simulation_spec(model).sets["jaulin"]
    label = math_label("jaulin", jaulin, model)
    lines = label.split("\n")
    assert len(lines) > 2 and all(_mathtext_ok(ln.split(": ", 1)[-1]) for ln in lines)
    assert "..." not in label                                    # never cut short
    import sympy

    def connectives(f, kind):
        own = len(f.args) - 1 if isinstance(f, kind) else 0
        return own + sum(connectives(a, kind) for a in f.args if isinstance(a, sympy.Basic)
                         and isinstance(a, sympy.logic.boolalg.BooleanFunction))
    assert label.count(r"\vee") == connectives(jaulin, sympy.Or) == 3      # every connective
    assert label.count(r"\wedge") == connectives(jaulin, sympy.And) > 5
    assert r"\varphi" in label and r"\frac" not in label          # pi/6, not a tall fraction


def test_panels_with_nothing_to_draw_are_left_out(tmp_path):
    spec = str(_rotation(tmp_path))
    data, r = _plot(tmp_path, spec, "--what", "invariants,trajectories,jaulin")
    assert r.stdout.startswith(f"{tmp_path / 'out.png'}: invariants (7 x 5.6 in)")
    assert "note: trajectories: left out (the spec has no cartesian block)" in r.stdout
    assert "note: jaulin: left out (the spec has no simulation.sets)" in r.stdout
    r = CliRunner().invoke(cli, ["plot", spec, "--what", "regions", "-o",
                                 str(tmp_path / "none.png")])
    assert r.exit_code == 2
    assert r.stderr == (f"{spec}: error: nothing to draw (regions: the spec has no "
                        f"reachability.regions)\n")
    assert not (tmp_path / "none.png").exists()
    bare = tmp_path / "bare.yaml"
    bare.write_text(ROTATION[:ROTATION.index("safety:")])
    r = CliRunner().invoke(cli, ["plot", str(bare), "-o", str(tmp_path / "none.png")])
    assert r.exit_code == 2
    assert r.stderr == (f"{bare}: error: nothing to draw (the spec has no safety property, "
                        f"reachability.regions, simulation.sets or cartesian block)\n")


def _odd_last_panel_is_centred(data):
    """An odd last panel is centred in its row (asserted on the three panels of
    test_regions_panel_runs_the_trajectory_to_the_goal: one plot run for both)."""
    img = _pixels(data)
    h, w = img.shape[:2]
    bottom = img[int(0.62 * h):, :, :3]
    ink = np.nonzero((bottom < 0.9).any(axis=2).any(axis=0))[0]
    left, right = ink.min(), w - 1 - ink.max()
    assert left > 0.15 * w and abs(left - right) < 0.08 * w   # no empty cell beside it
