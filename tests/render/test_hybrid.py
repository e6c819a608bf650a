"""skverify generate for specs with transitions: the automaton with its mode variable q, the
tactic (loop, per mode the proving rule, per transition its assignments), the jump lemmas; our
own parser re-reads it and the self-check compares it with the model."""
from __future__ import annotations

import pytest
from click.testing import CliRunner

import stationkeep_cli.render as render
from stationkeep_cli.cli import cli
from stationkeep_cli.errors import InternalCheckError
from stationkeep_cli.kyx import ast as A
from stationkeep_cli.kyx import parse_archive
from stationkeep_cli.obligations import build_obligations
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

BALL = """name: ball
constants:
  g: {assume: g > 0}
  c: {assume: 0 <= c & c <= 1}
  H: {assume: H >= 0}
variables:
  h: {}
  v: {}
  n: {discrete: true}
dynamics:
  h: v
  v: -g
modes:
  fall:
    domain: h >= 0
    transitions:
      - to: fall
        guard: h = 0 & v <= 0
        reset: {v: -c*v, n: "*"}
initial_mode: fall
safety:
  below_start:
    init: h = H & v = 0
    invariant: 2*g*h <= 2*g*H - v^2 & h >= 0
    post: h <= H
"""


def generate(tmp_path, text):
    spec = tmp_path / "ball.yaml"
    spec.write_text(text)
    r = CliRunner().invoke(cli, ["generate", str(spec), "-o", str(tmp_path / "out"),
                                 "--no-cache", "-j", "1"])
    return r, tmp_path / "out" / "ball.kyx"


@pytest.mark.slow
def test_generate_renders_the_automaton_and_its_jump_lemma(tmp_path):
    r, path = generate(tmp_path, BALL)
    assert r.exit_code == 0, r.output + (r.stderr or "")
    assert "program {{{?q = fall; {h' = v, v' = -g & h >= 0}}};" in r.output
    text = path.read_text()
    archive = parse_archive(text)
    main = archive.entries[0]
    assert "Real h, v, n, q;" in text
    assert "Real c;  /* symbolic: assumed 0 <= c & c <= 1 */" in text
    assert "& q = 1\n" in text
    assert "{?h = 0 & q = 1 & v <= 0; v := -c*v; n := *; q := 1;}" in text
    assert "{?true;}" in text
    assert "n'" not in text                      # a discrete variable has no ODE
    loop = main.problem.right.program
    assert isinstance(loop, A.Loop) and isinstance(loop.body, A.Seq)
    tactic = main.tactics[0].text
    assert 'loop("q = 1 & (q = 1 -> ' in tactic
    assert "randomb(1); allR(1)" in tactic and "assignb(1)" in tactic and "dI(1)" in tactic
    names = {e.name for e in archive.entries}
    assert "safety/below_start/fall->fall/jump" in names


def test_a_renderer_that_drops_a_reset_never_ships():
    model = build_model(load_spec_text(BALL, "ball.yaml"))
    obligations = build_obligations(model)
    (text,) = render.render_archives(model, obligations).values()
    render.self_check("ball.kyx", text, model, obligations)           # the true rendering
    broken = text.replace("v := -c*v; ", "", 1)
    with pytest.raises(InternalCheckError, match="resets differ|reset of"):
        render.self_check("ball.kyx", broken, model, obligations)
    wrong_guard = text.replace("?h = 0 & q = 1 & v <= 0;", "?h = 0 & q = 1;", 1)
    with pytest.raises(InternalCheckError, match="test differs"):
        render.self_check("ball.kyx", wrong_guard, model, obligations)


SAMPLED = """name: sampled
constants:
  T: {assume: T > 0}
variables:
  x: {}
  t: {}
  u: {discrete: true}
dynamics:
  x: u
  t: 1
modes:
  run:
    domain: t <= T
    transitions:
      - {to: run, guard: t = T & x >= 1, reset: {t: 0, u: -1}}
      - {to: stop, guard: t = T & x < 1, reset: {t: 0, u: "*"}}
  stop:
    transitions: []
initial_mode: run
safety:
  bounded:
    init: x = 0 & t = 0 & u = 0
    invariant: {run: x <= 1 & t >= 0 & (u = 0 | u = -1), stop: "u <= 1 | u >= 1"}
    post: "true"
"""


def test_two_modes_per_mode_invariants_and_a_star_reset_render_and_check():
    model = build_model(load_spec_text(SAMPLED, "sampled.yaml"))
    obligations = build_obligations(model)
    (text,) = render.render_archives(model, obligations).values()
    render.self_check("sampled.kyx", text, model, obligations)
    assert "{?q = 1; { x' = u, t' = 1 & t <= T }}" in text
    assert "++ {?q = 2; { x' = u, t' = 1 & true }}" in text
    assert "{?q = 1 & t = T & x < 1; t := 0; u := *; q := 2;}" in text
    loop = next(ln for ln in text.splitlines() if "loop(" in ln)
    assert "(q = 1 -> t >= 0 & x <= 1 & (u = -1 | u = 0))" in loop
    assert "(q = 2 -> u" in loop and "(q = 1 | q = 2)" in loop
    # the '*' value of u is a fresh variable of the jump's Lemma, named for KeYmaera X
    archive = parse_archive(text)
    jump = next(e for e in archive.entries if e.name == "safety/bounded/run->stop/jump")
    assert "uany" in text and "u_any" not in text
    assert jump.kind == "Lemma"


def test_a_property_without_an_invariant_gets_no_entry_but_its_lemmas():
    text = BALL.replace("    invariant: 2*g*h <= 2*g*H - v^2 & h >= 0\n", "")
    model = build_model(load_spec_text(text, "ball.yaml"))
    assert render.render_archives(model, build_obligations(model)) == {}
    lv = build_model(load_spec_text(
        "name: lv\nvariables: {x: {}, y: {}}\ndynamics: {x: x - x*y, y: x*y - y}\n"
        "modes: {only: {}}\nsafety:\n  positive: {init: x > 0 & y > 0, invariant: x > 0, "
        "post: x > 0}\n  open: {init: x > 0, post: x > -1}\n", "lv.yaml"))
    obligations = build_obligations(lv)
    (text,) = render.render_archives(lv, obligations).values()
    render.self_check("lv.kyx", text, lv, obligations)
    assert "safety positive" in text and "safety open" not in text
