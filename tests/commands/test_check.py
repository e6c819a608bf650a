"""The skverify command through click's test runner: exit codes, JSON, JUnit, generate."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET

from click.testing import CliRunner

from stationkeep_cli.cli import cli

from spectext import default_text, mutate, run, write




SPINE = ("--only", "safety/")


def test_check_default_exits_0_and_leads_with_claims():
    r = run("check", *SPINE)
    assert r.exit_code == 0, r.output
    first = r.output.splitlines()[:3]
    assert [ln.split()[:2] for ln in first] == [["PROVED", "abstraction"], ["PROVED", "coherence"],
                                                ["PROVED", "safety/station_keeping"]]
    assert "turn: dI, proportional: dI" in first[2]
    assert "proved   safety/station_keeping/proportional/dI/step" in r.output
    assert "3/3 claims proved" in r.output


# The whole default run (every claim proved, nothing assumed, exit 0) is the README's first
# example: tests/test_readme.py asserts it there (whole_default_run), so that it runs once.


def test_a_false_claim_exits_1_with_its_counterexample(tmp_path):
    spec = write(tmp_path, mutate(default_text(), "control: {u: 1}", "control: {u: 2}"))
    r = run("check", str(spec), *SPINE)
    assert r.exit_code == 1
    assert "FALSE       safety/station_keeping" in r.output
    assert "counterexample: d=" in r.output
    assert f"{spec}:" in r.output          # file:line of the claim
    # the premise that failed is an obligation that 'failed', never 'refuted'/'false'
    assert "failed   safety/station_keeping/turn/dI/step" in r.output
    r = run("check", str(spec), "--json", *SPINE)
    data = json.loads(r.stdout)
    claim = next(c for c in data["claims"] if c["id"] == "safety/station_keeping")
    assert claim["verdict"] == "false" and set("dghe") <= set(claim["counterexample"])
    assert data["summary"]["claims"]["false"] == 1


# a rotation with two true claims: p's invariant is not inductive and does not imply its post
# (not proved, two failing premises named), q's is the circle (proved)
ROTATION = ("name: rot\nvariables: {x: {}, y: {}}\ndynamics: {x: -y, y: x}\n"
            "modes: {m: {control: {}, domain: 'true'}}\nsafety:\n"
            "  p: {init: x = 1 & y = 0, invariant: x <= 2, post: x^2 + y^2 <= 1}\n"
            "  q: {init: x = 1 & y = 0, invariant: x^2 + y^2 <= 1, post: x <= 1}\n")


def test_not_proved_is_exit_1_and_names_the_failing_premise(tmp_path):
    # one run for the text report and the JUnit file (a not-proved claim costs its refutation
    # searches, up to the time limit, while every other premise takes well under a second:
    # --timeout 1); a two-variable system, where those searches are cheap
    spec = write(tmp_path, ROTATION)
    out = tmp_path / "report.xml"
    r = run("check", str(spec), "--junit", str(out), "--timeout", "1")
    assert r.exit_code == 1
    assert "NOT PROVED  safety/p" in r.output and "PROVED      safety/q" in r.output
    assert "safety/p/post fails at" in r.output and "safety/p/m/dI/step fails at" in r.output
    assert "FALSE" not in r.output
    _junit_one_case_per_claim(out)


def test_check_json_shape():
    r = run("check", "--json", *SPINE)
    assert r.exit_code == 0
    data = json.loads(r.stdout)
    assert data["spec"].endswith("station_keeping.yaml")
    assert data["summary"]["claims"] == {"proved": 3, "false": 0, "not_proved": 0, "unknown": 0,
                                         "conditional": 0}
    claim = data["claims"][-1]
    assert {"id", "statement", "verdict", "method", "obligations", "counterexample",
            "reason"} <= set(claim)
    assert "safety/station_keeping/turn/dI/step" in claim["obligations"]
    ob = data["obligations"][0]
    assert {"id", "claim", "method", "description", "status", "backend", "seconds",
            "counterexample", "cached"} <= set(ob)


def _junit_one_case_per_claim(out):
    """The JUnit file of the run above: one test case per claim, the failed obligation."""
    root = ET.parse(out).getroot()
    cases = root.findall(".//testcase")
    assert [c.get("name") for c in cases] == ["safety/p", "safety/q"]
    assert [c.find("failure") is not None for c in cases] == [True, False]
    props = {p.get("name"): p.get("value") for p in cases[0].iter("property")}
    assert props["obligation safety/p/post"] == "failed"


def test_only_that_matches_nothing_is_exit_2(tmp_path):
    # a small spec: naming its claims needs no reachability build (the default's takes seconds)
    r = CliRunner().invoke(cli, ["check", str(write(tmp_path, ROTATION)), "--only", "safty/"])
    assert r.exit_code == 2
    assert "no claim matches" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_a_spec_with_nothing_to_check_is_exit_2(tmp_path):
    spec = write(tmp_path, "name: empty\nvariables: {x: {}}\ndynamics: {x: 1}\n"
                           "modes: {m: {control: {}, domain: 'true'}}\n")
    r = CliRunner().invoke(cli, ["check", str(spec)])
    assert r.exit_code == 2
    assert r.stderr.startswith(f"{spec}:1:") and "nothing to check" in r.stderr


CIRCLE = ("name: rot\nvariables: {x: {}, y: {}}\ndynamics: {x: -y, y: x}\n"     # q alone
          "modes: {m: {control: {}, domain: 'true'}}\nsafety:\n"
          "  q: {init: x = 1 & y = 0, invariant: x^2 + y^2 <= 1, post: x <= 1}\n")


def test_a_rerun_comes_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "cache"))
    spec = str(write(tmp_path, CIRCLE))          # a small spec whose claim is proved
    first = run("check", spec)
    assert "the whole report from the cache" not in first.stderr
    # the whole report is kept: a rerun of the unchanged spec replays it
    again = run("check", spec)
    assert again.exit_code == first.exit_code == 0
    assert again.stdout == first.stdout
    assert "the whole report from the cache" in again.stderr
    # with the report gone, every answer still comes from the decision cache
    for kept in (tmp_path / "cache" / "reports").iterdir():
        kept.unlink()
    third = run("check", spec)
    assert "answers from the cache" in third.stdout.splitlines()[-1]
    fresh = run("check", "--no-cache", spec)
    assert "from the cache" not in fresh.stdout + fresh.stderr


def test_a_kept_report_is_not_used_for_another_spec(tmp_path, monkeypatch):
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "cache"))
    good = write(tmp_path, CIRCLE, "a.yaml")
    assert run("check", str(good)).exit_code == 0
    good.write_text(mutate(CIRCLE, "post: x <= 1}", "post: x < 1}"))     # false at the start
    r = run("check", str(good))
    assert r.exit_code == 1 and "FALSE" in r.stdout


def test_generate_follows_the_rule_that_proved_each_mode(tmp_path):
    lv = write(tmp_path, "name: lv\nvariables: {x: {}, y: {}}\n"
                         "dynamics: {x: x*(1 - y), y: y*(x - 1)}\n"
                         "modes: {only: {control: {}, domain: 'true'}}\n"
                         "safety:\n  pos: {init: x > 0 & y > 0, invariant: x > 0 & y > 0, "
                         "post: x > 0 & y > 0}\n")
    r = run("generate", str(lv), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    text = (tmp_path / "out" / "lv.kyx").read_text()
    # x > 0 and y > 0 by Darboux (cofactors 1 - y and x - 1), cut in, then weakening
    assert 'dbx("' in text and "dC(" in text and "dW(1); QE" in text
    assert "dI(1)" not in text.split("Tactic")[1].split("End.")[0]
    r = run("lint", str(tmp_path / "out" / "lv.kyx"))
    assert r.exit_code == 0, r.output


def test_bad_spec_exit_2_one_line_no_traceback(tmp_path):
    spec = write(tmp_path, mutate(default_text(), "domain: d > 0 & 2*g <= s", "domain: d > 0 & 2*g <= r"))
    r = CliRunner().invoke(cli, ["check", str(spec)])
    assert r.exit_code == 2
    assert r.stderr.startswith(f"{spec}:21:")
    assert "undefined symbol 'r'" in r.stderr
    assert "Traceback" not in r.output + r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_missing_spec_exit_2(tmp_path):
    r = CliRunner().invoke(cli, ["check", str(tmp_path / "nope.yaml")])
    assert r.exit_code == 2
    assert "no such file" in r.stderr


def test_help_lists_commands_and_exit_codes():
    r = run("--help")
    assert r.exit_code == 0
    for word in ("check", "generate", "Exit status"):
        assert word in r.output
    r = run("check", "--help")
    for word in ("--timeout", "--json", "--junit", "--backend", "--no-cache", "Exit status",
                 "not proved", "conditional"):
        assert word in r.output


def test_the_kept_reports_key_covers_the_whole_package():
    from stationkeep_cli.commands.memo import package_files
    files = {p.as_posix().split("stationkeep_cli/", 1)[1] for p in package_files()}
    for needed in ("prove/invariance.py", "backends/decide.py", "spec/formula.lark",
                   "obligations/reach.py", "commands/check.py", "kyx/grammar.lark"):
        assert needed in files


def test_a_run_seen_only_in_simulation_is_not_false_and_is_saved(tmp_path):
    # x' = x^2 from x = 1 leaves x <= 2 at t = 1/2, but there is no exact closed form to
    # certify it: the claim is not proved (never false), and the simulated run is kept
    spec = write(tmp_path, "name: square\nvariables: {x: {}}\ndynamics: {x: x^2}\n"
                           "modes: {only: {control: {}, domain: 'true'}}\n"
                           "safety:\n  small: {init: x = 1, invariant: x <= 2, post: x <= 2}\n")
    runs = tmp_path / "runs"
    r = run("check", str(spec), "--falsify-dir", str(runs), "--timeout", "5")
    assert r.exit_code == 1
    assert "NOT PROVED  safety/small" in r.stdout and "FALSE" not in r.stdout
    assert "violated in simulation (not certified" in r.stdout
    saved = json.loads((runs / "safety-small.json").read_text())
    assert saved["verdict"] == "not proved" and saved["trajectory"]
    assert (runs / "safety-small.csv").read_text().startswith("t,x\n")


def test_generate_states_the_invariant_the_tool_generated(tmp_path):
    """A safety claim without `invariant:` gets an ArchiveEntry whose loop uses the invariant
    that check generated and proved (it had none, with a warning)."""
    from stationkeep_cli.kyx.parser import parse_archive
    spec = write(tmp_path, "name: rot\nvariables: {x: {}, y: {}}\ndynamics: {x: -y, y: x}\n"
                           "modes: {m: {control: {}, domain: \"true\"}}\nsafety:\n"
                           "  p: {init: x = 1 & y = 0, post: x <= 2}\n")
    r = run("generate", str(spec), "-o", str(tmp_path / "out"))
    assert r.exit_code == 0, r.output
    text = (tmp_path / "out" / "rot.kyx").read_text()
    assert 'loop("x^2 + y^2 <= 1", 1)' in text and "no ArchiveEntry" not in r.output
    assert any(e.name == "rot: safety p" and e.kind == "ArchiveEntry"
               for e in parse_archive(text).entries)
