"""``skverify darboux``, ``skverify integrals`` and ``skverify invariant`` through click's test runner (the command
objects directly, so the tests do not depend on their registration)."""
from __future__ import annotations

import json

import pytest
import sympy
from click.testing import CliRunner

from stationkeep_cli.commands.support import load_model
from stationkeep_cli.commands.invariants import (darboux_command, integrals_command,
                                                 invariant_command)
from stationkeep_cli.spec.formula import FormulaContext, parse_term

from spectext import default_text, mutate, write


def run(cmd, *args):
    return CliRunner().invoke(cmd, list(args), catch_exceptions=False)



@pytest.fixture(scope="module")
def model():
    return load_model(None)


def term(model, text):
    """Parse printed output back with the spec's own parser: it must paste back."""
    return parse_term(text, FormulaContext(symbols=model.symbols))


def sym(model, name):
    return model.symbols[name]


# ---------------------------------------------------------------------------------------------
# darboux

def test_darboux_turn_table(model):
    r = run(darboux_command, "--mode", "turn", "--vars", "g,h,e")
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].startswith("Darboux polynomials of mode turn on (g, h, e), total degree <= 2")
    rows = [line.split() for line in lines[2:5]]
    assert ["e", "e*g"] in rows
    assert ["2*e*h", "+", "1", "2*e*g"] in rows
    assert "complete over QQ up to degree 2" in r.stdout
    assert r.stderr == ""


def test_darboux_json_shape_and_round_trip(model):
    r = run(darboux_command, "--mode", "proportional", "--vars", "g,h,e", "--json")
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    assert set(data) == {"mode", "degree", "vars", "polynomials"}
    assert data["mode"] == "proportional" and data["degree"] == 2
    assert data["vars"] == ["g", "h", "e"]
    assert all(set(p) == {"polynomial", "cofactor"} for p in data["polynomials"])
    g, h, e = (sym(model, n) for n in "ghe")
    got = {(term(model, p["polynomial"]), sympy.expand(term(model, p["cofactor"])))
           for p in data["polynomials"]}
    assert (e, g * e) in got
    assert (h, sympy.expand((e - 1) * g)) in got
    assert {"polynomial": "h", "cofactor": "g*(e - 1)"} in data["polynomials"]


@pytest.mark.parametrize("mode", ["turn", "proportional"])
def test_darboux_default_variables_and_degree(mode):
    r = run(darboux_command, "--mode", mode, "--json")
    data = json.loads(r.stdout)
    assert data["vars"] == ["d", "phi", "g", "h", "e"] and data["degree"] == 2
    assert {"polynomial": "d*e - 1", "cofactor": "e*g"} in data["polynomials"]


def test_darboux_degree_three_five_variables():
    r = run(darboux_command, "--mode", "turn", "--degree", "3", "--json")
    assert r.exit_code == 0
    polys = {p["polynomial"] for p in json.loads(r.stdout)["polynomials"]}
    assert "d^2*e - 2*d - 2*h" in polys and "2*e*h + 1" in polys


def test_darboux_verbose_lists_the_spaces():
    r = run(darboux_command, "--mode", "turn", "--vars", "g,h,e", "-v")
    assert "cofactor 2*e*g: " in r.stdout
    (line,) = [ln for ln in r.stdout.splitlines() if ln.startswith("  cofactor 2*e*g:")]
    assert "e^2" in line and "2*e*h + 1" in line


def test_darboux_modulo_coherence():
    r = run(darboux_command, "--mode", "turn", "--vars", "g,h,e,d", "--modulo-coherence")
    assert r.exit_code == 0, r.output
    assert "modulo the coherence equations" in r.stdout
    rows = [line.split() for line in r.stdout.splitlines()]
    assert ["d", "+", "2*h", "e*g"] in rows and ["d", "-e*g"] in rows
    assert "relative" not in r.stdout or "template" in r.stdout
    assert "for cofactors in the template" in r.stdout


def test_vars_not_closed_is_a_clear_error():
    r = run(darboux_command, "--mode", "turn", "--vars", "g,h")
    assert r.exit_code == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "not closed under the dynamics" in lines[0] and "add e to --vars" in lines[0]


@pytest.mark.parametrize("args, message", [
    (["--mode", "nope"], "unknown mode 'nope' (the spec has: turn, proportional)"),
    (["--mode", "turn", "--vars", "g,x"], "'x' is not a state variable"),
    (["--mode", "turn", "--vars", "g,g,h,e"], "'g' is listed twice"),
    (["--mode", "turn", "--vars", ","], "--vars needs"),
])
def test_bad_flags_exit_2_with_one_line(args, message):
    for cmd in (darboux_command, integrals_command):
        r = run(cmd, *args)
        assert r.exit_code == 2, (cmd.name, r.output)
        assert r.stdout == ""
        assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr


def test_missing_mode_is_a_usage_error():
    r = run(darboux_command)
    assert r.exit_code == 2 and "--mode" in r.stderr


def test_bad_spec_is_one_line_exit_2(tmp_path):
    spec = write(tmp_path, mutate(default_text(), "e: g*e^2", "e: g*e^^2"))
    r = run(darboux_command, str(spec), "--mode", "turn")
    assert r.exit_code == 2 and r.stdout == ""
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith(str(spec)) and "error" in line


def test_algebraic_coefficients_from_the_spec(tmp_path, model):
    spec = write(tmp_path, mutate(default_text(), "control: {u: -h}", "control: {u: -s*h}"))
    r = run(darboux_command, str(spec), "--mode", "proportional", "--vars", "g,h,e", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    assert {"polynomial": "h", "cofactor": "g*(e - sqrt(2))"} in data["polynomials"]
    r = run(darboux_command, str(spec), "--mode", "proportional", "--vars", "g,h,e")
    assert "over QQ<sqrt(2)>" in r.stdout


# ---------------------------------------------------------------------------------------------
# integrals

@pytest.fixture(scope="module")
def integrals_turn():
    """`skverify integrals --mode turn --vars g,h,e` on the default spec, run once for the
    tests that read its text."""
    return run(integrals_command, "--mode", "turn", "--vars", "g,h,e")


def test_integrals_turn(integrals_turn):
    r = integrals_turn
    assert r.exit_code == 0, r.output
    out = r.stdout
    assert "V = (2*e*h + 1)/e^2" in out
    assert "polynomial form: d^2 + 2*d*h (equal to V on coherent states" in out
    (prop,) = [ln for ln in out.splitlines() if "proportional:" in ln and "-2*g*(h + 1)/e" in ln]
    assert "<= 0" in prop
    assert "best candidate: d^2 + 2*d*h <= 0" in out
    assert "constant on coherent states (= 1)" in out          # g^2 + h^2


def test_integrals_json_shape(model):
    r = run(integrals_command, "--mode", "turn", "--vars", "g,h,e", "--json")
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    assert set(data) == {"mode", "degree", "vars", "polynomials", "integrals"}
    for item in data["integrals"]:
        assert set(item) == {"integral", "polynomial_form", "derivatives"}
        assert set(item["derivatives"]) == {"turn", "proportional"}
        for dv in item["derivatives"].values():
            assert set(dv) == {"expression", "sign"}
            assert dv["sign"] in ("<= 0", ">= 0", "= 0", "indefinite", "unknown")
    (vcst,) = [i for i in data["integrals"] if i["integral"] == "(2*e*h + 1)/e^2"]
    assert vcst["polynomial_form"] == "d^2 + 2*d*h"
    assert vcst["derivatives"]["turn"] == {"expression": "0", "sign": "= 0"}
    assert vcst["derivatives"]["proportional"] == {"expression": "-2*g*(h + 1)/e",
                                                   "sign": "<= 0"}
    g, h, e = (sym(model, n) for n in "ghe")
    assert sympy.simplify(term(model, vcst["integral"]) - (1 + 2 * e * h) / e**2) == 0
    assert sympy.simplify(term(model, vcst["derivatives"]["proportional"]["expression"])
                          + 2 * g * (h + 1) / e) == 0


def test_integrals_safety_snippet_is_proved_by_check(tmp_path, integrals_turn):
    lines = integrals_turn.stdout.splitlines()
    start = lines.index("safety:")
    snippet = "\n".join(lines[start:start + 5]) + "\n"
    text = default_text()
    text = text[:text.index("safety:")] + snippet
    spec = write(tmp_path, text)
    from stationkeep_cli.cli import cli
    check = CliRunner().invoke(cli, ["check", str(spec), "--only", "safety/"],
                               catch_exceptions=False)
    assert check.exit_code == 0, check.output
    assert "proved   safety/turn_first_integral/proportional/" in check.output


def test_integrals_indefinite_sign_and_no_candidate(tmp_path):
    # a coasting mode (u = 0) on d > 0 only: V' = -2*g/e takes both signs
    text = mutate(default_text(), "  proportional:\n",
                  "  coast:\n    control: {u: 0}\n    domain: d > 0\n  proportional:\n")
    spec = write(tmp_path, text)
    r = run(integrals_command, str(spec), "--mode", "turn", "--vars", "g,h,e", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.stdout)
    (vcst,) = [i for i in data["integrals"] if i["integral"] == "(2*e*h + 1)/e^2"]
    assert vcst["derivatives"]["coast"] == {"expression": "-2*g/e", "sign": "indefinite"}
    r = run(integrals_command, str(spec), "--mode", "turn", "--vars", "g,h,e")
    assert "no candidate" in r.stdout


def test_integrals_proportional_has_only_the_trivial_one():
    r = run(integrals_command, "--mode", "proportional", "--vars", "g,h,e", "--json")
    data = json.loads(r.stdout)
    assert [i["integral"] for i in data["integrals"]] == ["g^2 + h^2"]


LOTKA_VOLTERRA = """\
name: lotka_volterra
variables:
  x: {}
  y: {}
dynamics:
  x: x*(2 - y)
  y: y*(x - 3)
modes:
  only:
    domain: x > 0 & y > 0
"""


def test_another_spec_without_coherence(tmp_path):
    spec = write(tmp_path, LOTKA_VOLTERRA)
    r = run(darboux_command, str(spec), "--mode", "only", "--degree", "3", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["polynomials"] == [
        {"polynomial": "x", "cofactor": "2 - y"}, {"polynomial": "y", "cofactor": "x - 3"}]
    r = run(integrals_command, str(spec), "--mode", "only")
    assert r.exit_code == 0
    assert "no rational first integral" in r.stdout and "candidate" not in r.stdout


# ---------------------------------------------------------------------------------------------
# issue 11 item 12: the snippet's level comes from the spec's init

ROTATION = """\
name: rotation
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
    init: INIT
    invariant: x^2 + y^2 <= 1
    post: x^2 + y^2 <= 1
"""


def _snippet(out: str) -> str:
    lines = out.splitlines()
    start = lines.index("safety:")
    return "\n".join(lines[start:start + 5]) + "\n"


@pytest.mark.parametrize("init, level", [
    ("x^2 + y^2 <= 1/4", "1/4"),              # from init's own comparison
    ("-1/2 <= x & x <= 1/2 & -1/2 <= y & y <= 1/2", "1/2"),     # sampled, at the corners
    ("x^2 + y^2 <= 1/4 & x >= 0 & y >= 1/10", "1/4"),
])
def test_integrals_level_is_the_maximum_over_init_and_check_proves_it(tmp_path, init, level):
    spec = write(tmp_path, ROTATION.replace("INIT", init))
    r = run(integrals_command, str(spec), "--mode", "spin")
    assert r.exit_code == 0, r.output
    assert f"best candidate: x^2 + y^2 <= {level} (invariant in every mode: spin = 0)" \
        in r.stdout
    assert f"level {level}: the maximum of x^2 + y^2 over the spec's init" in r.stdout
    assert "decided exactly" in r.stdout and "proved there by z3, attained at x = " in r.stdout
    snippet = _snippet(r.stdout)
    assert f"    init: {init}\n" in snippet and f"invariant: x^2 + y^2 <= {level}\n" in snippet
    text = ROTATION.replace("INIT", init)
    pasted = write(tmp_path, text[:text.index("safety:")] + snippet, "pasted.yaml")
    from stationkeep_cli.cli import cli
    check = CliRunner().invoke(cli, ["check", str(pasted)], catch_exceptions=False)
    assert check.exit_code == 0, check.output
    # the smallest: a level below it does not contain init
    for key in ("invariant", "post"):
        snippet = snippet.replace(f"{key}: x^2 + y^2 <= {level}\n",
                                  f"{key}: x^2 + y^2 <= {level} - 1/100\n")
    lower = write(tmp_path, text[:text.index("safety:")] + snippet, "lower.yaml")
    check = CliRunner().invoke(cli, ["check", str(lower)], catch_exceptions=False)
    assert check.exit_code == 1
    assert "FALSE" in check.output


def test_integrals_without_a_bounded_level_prints_no_snippet(tmp_path):
    spec = write(tmp_path, ROTATION.replace("INIT", "x >= 0"))
    r = run(integrals_command, str(spec), "--mode", "spin")
    assert r.exit_code == 0, r.output
    assert "best candidate: x^2 + y^2 <= c (invariant in every mode: spin = 0) for every " \
        "level c; no level: x^2 + y^2 is not bounded by a decided level" in r.stdout
    assert "safety:" not in r.stdout.splitlines()


def test_integrals_without_safety_uses_level_0(tmp_path):
    text = ROTATION[:ROTATION.index("safety:")]
    spec = write(tmp_path, text)
    r = run(integrals_command, str(spec), "--mode", "spin")
    assert "level 0: the spec has no safety init to contain" in r.stdout
    assert "    init: x^2 + y^2 <= 0\n" in _snippet(r.stdout)


# ---------------------------------------------------------------------------------------------
# invariant (generated: prove/invgen.py)

CIRCLING = """name: rotation
variables: {x: {}, y: {}}
dynamics: {x: -y, y: x}
modes: {only: {control: {}, domain: "true"}}
safety:
  bounded:
    init: x = 1 & y = 0
    post: x <= 1
  leaves:
    init: x = 1 & y = 0
    post: y <= 1/2
"""

ROTATION_KYX = """ArchiveEntry "Rotation bounded"
ProgramVariables Real x; Real y; End.
Problem x = 1 & y = 0 -> [{x' = -y, y' = x}] x <= 1 End.
End.

ArchiveEntry "Rotation leaves"
ProgramVariables Real x; Real y; End.
Problem x = 1 & y = 0 -> [{x' = -y, y' = x}] y <= 1/2 End.
End.
"""


def test_invariant_of_a_spec_claim_pastes_back(tmp_path):
    from stationkeep_cli.spec.loader import load_spec
    from stationkeep_cli.spec.model import build_model
    path = write(tmp_path, CIRCLING)
    r = run(invariant_command, str(path), "--claim", "bounded")
    assert r.exit_code == 0, r.output
    assert "invariant: x^2 + y^2 <= 1" in r.output
    assert "first integral x^2 + y^2" in r.output and "by dI" in r.output
    # the safety: block pastes into the spec and is proved there
    block = r.output.split("paste:\n", 1)[1]
    lines = [ln[2:] for ln in block.splitlines()]
    text = CIRCLING.split("safety:")[0] + "\n".join(lines) + "\n"
    model = build_model(load_spec(write(tmp_path, text, "pasted.yaml")))
    inv = model.safety["bounded"].invariant
    assert inv is not None and str(inv) == "x**2 + y**2 <= 1"


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_invariant_of_a_false_claim_is_not_found(tmp_path):
    path = write(tmp_path, CIRCLING)
    r = run(invariant_command, str(path), "--claim", "safety/leaves", "--json")
    assert r.exit_code == 1, r.output
    data = json.loads(r.output)
    assert data["closed"] is False and data["snippet"] is None


@pytest.mark.slow
def test_invariant_of_an_archive_entry(tmp_path):
    from stationkeep_cli.kyx.parser import parse_formula
    path = write(tmp_path, ROTATION_KYX, "rot.kyx")
    r = run(invariant_command, str(path), "--entry", "Rotation bounded", "--json")
    assert r.exit_code == 0, r.output
    data = json.loads(r.output)
    assert data["snippet"].startswith("@invariant(x^2 + y^2 <= 1)")
    for c in data["conjuncts"]:
        parse_formula(c["formula"])              # KeYmaera X syntax: our parser reads it
    r = run(invariant_command, str(path), "--entry", "Rotation leaves")
    assert r.exit_code == 1 and "no invariant found" in r.output


@pytest.mark.parametrize("args, message", [
    (["--claim", "nope"], "unknown safety claim 'nope'"),
    (["--entry", "x"], "--entry is for a .kyx archive"),
])
def test_invariant_bad_input(tmp_path, args, message):
    path = write(tmp_path, CIRCLING)
    r = CliRunner().invoke(invariant_command, [str(path), *args])
    assert r.exit_code == 2
    assert message in r.output and r.output.count("\n") == 1


@pytest.mark.slow
def test_invariant_station_keeping_near(tmp_path):
    """The default spec with init d = 1/2 & h = -1/2, post d <= 2, no invariant: a level set of
    V = d^2 + 2*d*h, found by the tool."""
    text = mutate(default_text(), """  station_keeping:
    init: d^2 + 2*d*h <= 0
    invariant: d^2 + 2*d*h <= 0
    post: d^2 + 2*d*h <= 0""", """  near:
    init: d = 1/2 & h = -1/2
    post: d <= 2""")
    r = run(invariant_command, str(write(tmp_path, text)))
    assert r.exit_code == 0, r.output
    assert "invariant: d^2 + 2*d*h <= -1/4" in r.output
