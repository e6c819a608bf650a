"""Reading specs: the default, and bad specs that must give file:line and exit 2."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict
from stationkeep_cli.errors import SpecError
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.spec.loader import load_spec, load_spec_text

from spectext import mutate


def model_of(text):
    return build_model(load_spec_text(text, "bad.yaml"))


def test_default_model_reads_as_the_paper():
    m = build_model(load_spec())
    assert [v.name for v in m.variables] == ["d", "phi", "g", "h", "e"]
    s = m.symbols["s"]
    assert m.constants[s].value == sympy.sqrt(2)
    assert m.constants[s].facts == sympy.And(sympy.Eq(s ** 2, 2), s > 0)
    g, h, e, d = (m.symbols[n] for n in "ghed")
    assert set(m.modes) == {"turn", "proportional"}
    turn, prop = m.modes["turn"].field, m.modes["proportional"].field
    assert sympy.expand(turn[g] - (-(h * e + 1) * h)) == 0
    assert sympy.expand(prop[h] - (h * e - h) * g) == 0
    assert turn[d] == -g and turn[e] == g * e ** 2
    phi = m.symbols["phi"]
    assert m.variable("phi").range == (0, 2 * sympy.pi, True, False)
    assert m.variable("g").abstracts == sympy.cos(phi)


def test_constants_from_algebraic_values():
    text = mutate(load_spec().text, "s: sqrt(2)", "s: sqrt(2)\n  r: 1/3\n  t: -sqrt(3)\n  w: 1 + sqrt(2)")
    m = model_of(text)
    r, t, w = (m.symbols[n] for n in "rtw")
    assert m.constants[r].facts == sympy.Eq(r, sympy.Rational(1, 3))
    assert m.constants[t].facts == sympy.And(sympy.Eq(t ** 2, 3), t < 0)
    # 1 + sqrt(2) is a root of w^2 - 2w - 1, whose other root is negative
    assert m.constants[w].facts == sympy.And(sympy.Eq(w ** 2, 2 * w + 1), w > 0)


BAD = [
    # (old snippet, new snippet, the text on the line that must be named, message fragment)
    ("name: station_keeping", "name: station_keeping\nnmae: x", "nmae: x", "unknown key 'nmae'"),
    ("  d: -g\n", "", "dynamics:", "variable 'd' has no dynamics"),
    ("  phi: h*e + u", "  phi: h/g + u", "phi: h/g + u", "not polynomial"),
    ("  d: -g\n", "  d: -g\n  q: 1\n", "q: 1", "not a declared variable"),
    ("domain: d > 0 & 2*g <= s", "domain: d > 0 & 2*g <= r", "2*g <= r", "undefined symbol 'r'"),
    ("domain: d > 0 & 2*g <= s", "domain: d > 0 & 2*g <= ", "domain: d > 0 & 2*g <=", "ends too early"),
    ("    control: {u: 1}\n", "", "turn:", "sets no control"),
    # the typo v is named first (no right-hand side uses it); 'u' then has no value here
    ("    control: {u: -h}\n", "    control: {v: -h}\n", "control: {v: -h}",
     "control 'v' of mode 'proportional' is used by no right-hand side"),
    ("    control: {u: -h}\n", "    control: {u: -h, w: 0}\n", "control: {u: -h, w: 0}",
     "control 'w' of mode 'proportional' is used by no right-hand side"),
    ("  s: sqrt(2)", "  s: pi", "s: pi", "algebraic"),
    ("  s: sqrt(2)", "  s: [1, 2]", "s: [1, 2]", "as text, found list"),
    ("init: d^2 + 2*d*h <= 0", "init: d^2 + 2*d*h", "init: d^2 + 2*d*h", "expected a formula"),
    ("    post: d^2 + 2*d*h <= 0\n", "", "station_keeping:\n    init", "has no 'post'"),
    ("phi: {range: \"[0, 2*pi)\"}", "phi: {range: \"0..2\"}", "0..2", "interval"),
    ("  turn:\n", "  turn:\n    colour: red\n", "colour: red", "unknown key 'colour'"),
    ("  g: {abstracts: cos(phi)}", "  g: {abstracts: cos(d)}", "cos(d)", "applies only to a variable with a range"),
    ("title: Station keeping of a Dubins vehicle", "title: a: b", "title: a: b", "YAML syntax"),
    ("  d: {}\n", "  d: {}\n  d: {}\n", "  d: {}\n  d: {}", "duplicate key 'd'"),
    ("  d: -g", "  d: -g -", "d: -g -", "ends too early"),
    ("name: station_keeping", "name: 2fast", "name: 2fast", "is not a name"),
]


@pytest.mark.parametrize("old, new, marker, message", BAD, ids=[b[3] for b in BAD])
def test_bad_specs_name_file_and_line(old, new, marker, message):
    text = mutate(load_spec().text, old, new)
    with pytest.raises(SpecError) as err:
        model_of(text)
    rendered = str(err.value)
    assert message in rendered
    line = text[:text.index(marker)].count("\n") + 1
    if "\n" in marker and not marker.startswith("station_keeping"):
        line += marker.count("\n")
    assert rendered.startswith(f"bad.yaml:{line}"), rendered
    assert "\n" not in rendered


def test_empty_and_non_mapping_specs():
    with pytest.raises(SpecError, match="empty spec"):
        load_spec_text("", "e.yaml")
    with pytest.raises(SpecError, match="mapping at the top"):
        load_spec_text("- 1\n- 2\n", "l.yaml")
    with pytest.raises(SpecError, match="missing key 'variables'"):
        model_of("name: x\ndynamics: {}\nmodes: {a: {}}\n")
    with pytest.raises(SpecError, match="^bad.yaml:4: error: modes must be a non-empty mapping"):
        model_of("name: x\nvariables: {x: {}}\ndynamics: {x: 1}\nmodes: 3\n")


def test_yaml_tags_are_refused():
    with pytest.raises(SpecError, match="tags are not allowed|unsupported YAML"):
        load_spec_text("name: !!python/object:os.system x\n", "t.yaml")


def test_missing_file(tmp_path):
    with pytest.raises(SpecError, match="no such file"):
        load_spec(tmp_path / "nope.yaml")


def test_a_directory_is_one_clean_error(tmp_path):
    with pytest.raises(SpecError) as err:
        load_spec(tmp_path)
    assert str(err.value) == f"{tmp_path}: error: is a directory, expected a YAML spec file"


# -- bounded reading: size, aliases, nesting (issue 11, item 4) ----------------------------------

def _alias_bomb(levels=10, width=9):
    """Ten lines that expand to width**levels nodes (9**10: 3.5 billion)."""
    lines = ["a0: &a0 [" + ", ".join(["x"] * width) + "]"]
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]")
    return "\n".join(lines) + "\nname: r\n"


def test_an_alias_bomb_is_refused_not_expanded():
    with pytest.raises(SpecError, match=r"^b\.yaml:\d+: error: the spec has more than 100000 "
                                        r"YAML nodes \(aliases expanded\)"):
        load_spec_text(_alias_bomb(), "b.yaml")


def test_a_recursive_alias_is_refused():
    for text in ("a: &a [*a]\nname: r\n", "a: &a {b: *a}\nname: r\n", "a: &a [1, [2, *a]]\n"):
        with pytest.raises(SpecError, match=r"^r\.yaml:1: error: recursive YAML alias"):
            load_spec_text(text, "r.yaml")


def test_harmless_aliases_still_work():
    text = mutate(load_spec().text, "    init: d^2 + 2*d*h <= 0", "    init: &inv d^2 + 2*d*h <= 0")
    text = mutate(text, "    invariant: d^2 + 2*d*h <= 0", "    invariant: *inv")
    m = model_of(text)
    prop = m.safety["station_keeping"]
    assert prop.init == prop.invariant == build_model(load_spec()).safety["station_keeping"].init


def test_deep_nesting_is_refused_cleanly():
    from stationkeep_cli.spec.loader import MAX_SPEC_DEPTH
    # 600: deeper than PyYAML's recursion (its composer takes two frames a level: 1200 frames
    # over Python's limit of 1000; 5000 levels cost 1.5 s and test nothing more)
    for depth in (MAX_SPEC_DEPTH + 1, 600):
        with pytest.raises(SpecError, match=r"^n\.yaml:1: error: YAML nested too deeply"):
            load_spec_text("a: " + "[" * depth + "]" * depth + "\n", "n.yaml")
    load_spec_text("a: " + "[" * 10 + "]" * 10 + "\n", "n.yaml")     # not an error here


def test_spec_size_is_capped(tmp_path):
    from stationkeep_cli.spec.loader import MAX_SPEC_BYTES
    big = tmp_path / "big.yaml"
    big.write_text("name: r\n" + "# padding\n" * (MAX_SPEC_BYTES // 10 + 1), encoding="utf-8")
    with pytest.raises(SpecError, match=r"^.*big\.yaml:\d+: error: the spec is larger than 1024 KiB"):
        load_spec(big)
    with pytest.raises(SpecError, match="larger than"):
        load_spec_text(big.read_text(encoding="utf-8"), "big.yaml")
    # just under the cap is read (and then judged on its content)
    ok = tmp_path / "ok.yaml"
    ok.write_text(load_spec().text + "# x\n" * 1000, encoding="utf-8")
    assert build_model(load_spec(ok)).name == "station_keeping"


def test_an_endless_file_is_read_only_up_to_the_cap():
    import os
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero")
    with pytest.raises(SpecError, match="larger than"):
        load_spec("/dev/zero")


# -- controls and domains (issue 11, item 6) --------------------------------------------------------

SMALL = """name: r
variables:
  x: {}
dynamics:
  x: x
modes:
  m:
    control: {}
    domain: x <= 0
safety:
  p:
    init: x <= 0
    invariant: x <= 0
    post: x <= 0
"""


def test_a_control_no_right_hand_side_uses_is_an_error_at_its_line():
    text = SMALL.replace("control: {}", "control:\n      u: 1")
    with pytest.raises(SpecError) as err:
        model_of(text)
    assert str(err.value) == ("bad.yaml:9: error: control 'u' of mode 'm' is used by no right-hand "
                              "side under dynamics")
    # used: fine
    m = model_of(text.replace("  x: x\n", "  x: x*u\n"))
    assert m.modes["m"].field[m.symbols["x"]] == m.symbols["x"]


def test_a_control_some_mode_leaves_unset_is_named():
    text = mutate(load_spec().text, "  phi: h*e + u", "  phi: h*e + u + w")
    text = mutate(text, "    control: {u: -h}\n", "    control: {u: -h, w: 0}\n")
    with pytest.raises(SpecError) as err:
        model_of(text)
    line = text[:text.index("control: {u: 1}")].count("\n") + 1
    assert str(err.value) == f"bad.yaml:{line}: error: mode 'turn' sets no value for control 'w'"


SMALL_LZZ = """name: r
variables:
  x: {}
dynamics:
  x: 1
modes:
  m:
    domain: x <= 0
safety:
  p:
    method: lzz
    init: x <= 0
    invariant: x <= 0
    post: x <= 0
"""


def test_a_mode_without_domain_evolves_everywhere(tmp_path):
    """No `domain:` means `true`: x' = 1 keeps x <= 0 only while the domain x <= 0 holds."""
    from click.testing import CliRunner

    from stationkeep_cli.cli import cli
    with_domain = model_of(SMALL_LZZ)
    text = SMALL_LZZ.replace("    domain: x <= 0\n", "")
    without = model_of(text)
    assert without.modes["m"].domain is sympy.true
    assert with_domain.modes["m"].domain == (with_domain.symbols["x"] <= 0)
    for name, spec_text, status in (("with.yaml", SMALL_LZZ, 0), ("without.yaml", text, 1)):
        path = tmp_path / name
        path.write_text(spec_text, encoding="utf-8")
        r = CliRunner().invoke(cli, ["check", str(path), "--timeout", "20", "--no-cache"])
        assert r.exit_code == status, r.output
        if status:   # false, with a real counterexample: x = 0 flows out of x <= 0 at once
            assert "FALSE" in r.output and "counterexample: x=0" in r.output, r.output
        else:
            assert "PROVED" in r.output and "FALSE" not in r.output, r.output


def test_a_character_yaml_refuses_is_one_line_with_its_position():
    for text, where in (("\x00", "c.yaml:1:1:"), ("name: a\nb: \x07x\n", "c.yaml:2:4:")):
        with pytest.raises(SpecError) as err:
            load_spec_text(text, "c.yaml")
        assert str(err.value).startswith(f"{where} error: YAML syntax: the character U+00")
        assert "\n" not in str(err.value)


def test_every_positioned_error_is_one_line():
    err = SpecError("first\nsecond", file="f.yaml", line=3)
    assert str(err) == "f.yaml:3: error: first second"


def test_a_division_by_a_constant_becomes_a_multiplication_in_the_field():
    """1/s for s = sqrt(2) is s/2 exactly; the field stays polynomial in the state and the
    constants (1/s was a PolynomialError in the LZZ procedure: found by the fuzzer)."""
    text = mutate(load_spec().text, "  d: -g\n", "  d: -g/s + g/(1 + s) - g/(s^2)\n")
    m = model_of(text)
    s, g = m.symbols["s"], m.symbols["g"]
    field = m.modes["turn"].field[m.symbols["d"]]
    # -1/sqrt(2) + 1/(1 + sqrt(2)) - 1/2 = -s/2 + (s - 1) - 1/2
    assert sympy.expand(field - g * (s / 2 - sympy.Rational(3, 2))) == 0
    value = sympy.expand(field.subs(s, sympy.sqrt(2)) -
                         g * (-1 / sympy.sqrt(2) + 1 / (1 + sympy.sqrt(2)) - sympy.Rational(1, 2)))
    assert sympy.simplify(sympy.radsimp(value)) == 0
    bad = mutate(load_spec().text, "s: sqrt(2)", "s: sqrt(2)\n  c: 3")
    bad = mutate(bad, "  d: -g\n", "  d: -g/(s*c)\n")
    with pytest.raises(SpecError, match=r"divides by c\*s, which involves several constants"):
        model_of(bad)
