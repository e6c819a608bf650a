"""Properties of the code base and of every command that no single feature test owns (issue 11):
nothing evaluates text, errors that are real checks (not asserts), the mode of written files, a
directory given as SPEC."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest
import sympy
from click.testing import CliRunner

import stationkeep_cli
from stationkeep_cli.cli import cli
from stationkeep_cli.commands.support import write_atomic
from stationkeep_cli.errors import InternalCheckError

PACKAGE = Path(stationkeep_cli.__file__).resolve().parent


# -- nothing evaluates text (issue 11, item 17) ---------------------------------------------------

def _call_name(func: ast.expr) -> str | None:
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return None


def _is_true(node: ast.expr) -> bool:
    return isinstance(node, ast.Constant) and node.value is True


def evaluating_calls(source: str, filename: str = "<src>") -> list[str]:
    """Places in ``source`` that could evaluate a string as code: the builtins eval/exec/compile
    (called by name: ``model.eval(...)`` is z3's evaluation of a term, not Python's), sympy's
    parse_expr and sympify without ``strict=True`` (``sympify("...")`` runs ``eval``), and
    imports that rename those."""
    out = []
    tree = ast.parse(source, filename)
    for node in ast.walk(tree):
        where = f"{filename}:{getattr(node, 'lineno', '?')}"
        if isinstance(node, ast.Call):
            name = _call_name(node.func)
            if isinstance(node.func, ast.Name) and name in ("eval", "exec", "compile", "__import__"):
                out.append(f"{where}: {name}(")
            elif name == "parse_expr":
                out.append(f"{where}: parse_expr(")
            elif name == "sympify" and not any(k.arg == "strict" and _is_true(k.value)
                                               for k in node.keywords):
                out.append(f"{where}: sympify( without strict=True")
        elif isinstance(node, ast.ImportFrom):
            for alias in node.names:
                if alias.name == "parse_expr" or (node.module or "").startswith("sympy.parsing"):
                    out.append(f"{where}: imports {alias.name} from {node.module}")
                elif alias.name == "sympify" and alias.asname not in (None, "sympify"):
                    out.append(f"{where}: imports sympify as {alias.asname}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("sympy.parsing"):
                    out.append(f"{where}: imports {alias.name}")
    return out


def test_the_checker_finds_what_it_looks_for():
    bad = ("import sympy\nfrom sympy.parsing.sympy_parser import parse_expr\n"
           "from sympy import sympify as S\n"
           "eval('1')\nexec('x = 1')\nsympy.sympify(t)\nsympy.sympify(t, strict=False)\n"
           "parse_expr(t)\n")
    found = evaluating_calls(bad)
    assert [f.split(": ", 1)[1] for f in found] == [
        "imports parse_expr from sympy.parsing.sympy_parser", "imports sympify as S", "eval(",
        "exec(", "sympify( without strict=True", "sympify( without strict=True", "parse_expr("]
    good = ("sympy.sympify(x, strict=True)\nmodel.eval(c, model_completion=True)\n"
            "_parse_expr(text, 'x')\n_ieval(e, env)\nfrom sympy import sympify\n")
    assert evaluating_calls(good) == []


def test_no_module_evaluates_text():
    """The whole package (every .py under stationkeep_cli/, whoever wrote it)."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        found += evaluating_calls(path.read_text(encoding="utf-8"),
                                  str(path.relative_to(PACKAGE.parent)))
    assert found == [], "\n".join(found)


def test_darboux_refuses_strings():
    """A string given to the public Darboux functions is an error, never evaluated."""
    from stationkeep_cli.maths import darboux
    x = sympy.Symbol("x", real=True)
    with pytest.raises(sympy.SympifyError):
        darboux.darboux_polynomials({x: "x"}, [x], 1)
    with pytest.raises(sympy.SympifyError):
        darboux.darboux_polynomials({x: x}, [x], 1, modulo=["x - 1"])
    with pytest.raises(sympy.SympifyError):
        darboux.polynomial_form("x + 1", ())
    # sympy objects (and plain numbers) still work
    result = darboux.darboux_polynomials({x: x}, [x], 1)
    assert [(p.polynomial, p.cofactor) for p in result.polynomials] == [(x, 1)]


# -- duplicate obligation ids are a real error (issue 11, item 15) ----------------------------------

def test_duplicate_obligation_ids_are_an_error_not_an_assert(monkeypatch):
    import stationkeep_cli.obligations as O
    from stationkeep_cli.spec.model import build_model
    from stationkeep_cli.spec.loader import load_spec

    model = build_model(load_spec())
    only = ("abstraction/", "safety/")          # the cheap builders (reachability: seconds)
    first = O.build_obligations(model, only)
    assert len({ob.id for ob in first}) == len(first)        # the default: all distinct
    twice = first[0]
    monkeypatch.setattr(O, "OBLIGATION_BUILDERS", [*O.OBLIGATION_BUILDERS,
                                                   ("abstraction/", lambda m: [twice])])
    with pytest.raises(InternalCheckError, match=f"two obligations have the id '{twice.id}'"):
        O.build_obligations(model, only)


@pytest.mark.slow   # a fresh interpreter (seconds); the test above fails too on an `assert`
def test_duplicate_ids_are_caught_under_python_O():
    code = ("import stationkeep_cli.obligations as O\n"
            "from stationkeep_cli.spec.model import build_model\n"
            "from stationkeep_cli.spec.loader import load_spec\n"
            "from stationkeep_cli.errors import InternalCheckError\n"
            "m = build_model(load_spec())\n"
            "ob = O.build_obligations(m, ('abstraction/',))[0]\n"
            "O.OBLIGATION_BUILDERS.append(('abstraction/', lambda m: [ob]))\n"
            "try:\n    O.build_obligations(m, ('abstraction/',))\n"
            "except InternalCheckError:\n    print('raised')\n")
    proc = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert proc.stdout.strip() == "raised", proc.stdout + proc.stderr


# -- files written get the mode open(..., "w") gives (issue 11, item 8) ------------------------------

@pytest.fixture
def umask():
    old = os.umask(0o022)
    os.umask(old)

    def set_mask(mask):
        os.umask(mask)
    yield set_mask
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002, 0o027])
def test_write_atomic_gives_the_plain_open_mode(tmp_path, umask, mask):
    umask(mask)
    plain = tmp_path / "plain.txt"
    with open(plain, "w") as fh:
        fh.write("x")
    ours = tmp_path / "ours.txt"
    write_atomic(ours, "x")
    write_atomic(tmp_path / "bytes.bin", b"\x00\x01")
    want = plain.stat().st_mode & 0o777
    assert want == 0o666 & ~mask
    assert ours.stat().st_mode & 0o777 == want
    assert (tmp_path / "bytes.bin").stat().st_mode & 0o777 == want
    assert ours.read_text() == "x"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]   # no temporary left


def test_write_atomic_keeps_an_existing_files_mode(tmp_path, umask):
    umask(0o022)
    p = tmp_path / "f.txt"
    p.write_text("old")
    p.chmod(0o640)
    write_atomic(p, "new")
    assert p.stat().st_mode & 0o777 == 0o640 and p.read_text() == "new"


SMALL_SPEC = """name: decay
variables:
  x: {}
dynamics:
  x: -x
modes:
  m:
    domain: x >= 0
safety:
  p:
    init: x <= 1 & x >= 0
    invariant: x <= 1
    post: x <= 1
"""


def test_generated_archive_has_the_umask_mode(tmp_path, umask):
    umask(0o022)
    spec = tmp_path / "decay.yaml"
    spec.write_text(SMALL_SPEC, encoding="utf-8")
    r = CliRunner().invoke(cli, ["generate", str(spec), "-o", str(tmp_path / "out"), "--no-cache"])
    assert r.exit_code == 0, r.output
    (kyx,) = (tmp_path / "out").glob("*.kyx")
    assert kyx.stat().st_mode & 0o777 == 0o644


SMALL_KYX = """ArchiveEntry "decay"
ProgramVariables
  Real x;
End.
Problem
  x > 1 -> [{x' = -x}] x > 0
End.
End.
"""


def test_imported_specs_and_csv_have_the_umask_mode(tmp_path, umask):
    # one umask other than the usual 022 shows the commands follow it (the modes under each
    # umask: test_write_atomic_gives_the_plain_open_mode, which every writer goes through)
    mask = 0o002
    umask(mask)
    kyx = tmp_path / "a.kyx"
    kyx.write_text(SMALL_KYX, encoding="utf-8")
    r = CliRunner().invoke(cli, ["import", str(kyx), "-o", str(tmp_path / "specs")])
    assert r.exit_code == 0, r.output
    (spec,) = (tmp_path / "specs").glob("*.yaml")
    assert spec.stat().st_mode & 0o777 == 0o666 & ~mask
    csv = tmp_path / "run.csv"
    decay = tmp_path / "decay.yaml"                  # one variable: a run in milliseconds
    decay.write_text(SMALL_SPEC, encoding="utf-8")
    r = CliRunner().invoke(cli, ["simulate", str(decay), "--from", "x=1/2", "--until", "1",
                                 "--csv", str(csv)])
    assert r.exit_code == 0, r.output
    assert csv.stat().st_mode & 0o777 == 0o666 & ~mask


# -- a directory given as SPEC (issue 11, item 5) -------------------------------------------------------

# options a command needs before it reads its SPEC
REQUIRED = {"darboux": ["--mode", "turn"], "integrals": ["--mode", "turn"],
            "simulate": ["--from", "d=10, phi=2"]}


def _spec_commands():
    commands = {name: cli.get_command(None, name) for name in cli.list_commands(None)}
    return sorted(name for name, cmd in commands.items()
                  if any(p.name == "spec" for p in cmd.params))


def test_every_spec_command_is_listed():
    assert {"check", "generate", "darboux", "integrals", "simulate", "plot", "areas"} <= set(
        _spec_commands())


@pytest.mark.parametrize("command", _spec_commands())
def test_a_directory_as_spec_is_one_error_line(tmp_path, command):
    r = CliRunner().invoke(cli, [command, str(tmp_path), *REQUIRED.get(command, [])])
    assert r.exit_code == 2, r.output
    assert r.stderr == f"{tmp_path}: error: is a directory, expected a YAML spec file\n"
    assert "Traceback" not in r.output and "Usage" not in r.output


# -- counts and articles read as English (issue 11, item 10) -------------------------------------------

ONE_BAD_ENTRY = """ArchiveEntry "one"
Definitions
  Real f(Real x);
End.
ProgramVariables
  Real x;
End.
Problem
  x > 0 -> f(x, x) > 0
End.
End.
"""


def test_lint_counts_one_error_and_one_entry(tmp_path):
    p = tmp_path / "one.kyx"
    p.write_text(ONE_BAD_ENTRY, encoding="utf-8")
    r = CliRunner().invoke(cli, ["lint", str(p)])
    assert r.exit_code == 1
    lines = r.output.strip().splitlines()
    assert lines[0].endswith("error: `f` is declared with 1 argument but used with 2 (entry 'one')")
    assert lines[-1] == f"{p}: 1 error; 0 of 1 entry OK"
    p.write_text(ONE_BAD_ENTRY.replace("Real f(Real x)", "Real f(Real x, Real y, Real z)"))
    r = CliRunner().invoke(cli, ["lint", str(p)])
    assert "declared with 3 arguments but used with 2" in r.output


def test_a_formula_of_the_wrong_type_names_it_with_an_article():
    from stationkeep_cli.spec.formula import FormulaContext, parse_formula
    from stationkeep_cli.errors import SpecError
    for what in ("init of 'p'", "invariant of 'p'", "domain of mode 'm'"):
        with pytest.raises(SpecError) as err:
            parse_formula(["x > 0"], FormulaContext(symbols={}, what=what))
        assert f"expected the {what} as text, found list" in str(err.value)
        assert "expected a i" not in str(err.value)
