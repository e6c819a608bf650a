"""check-kyx's kept verdicts (kyximport/entry_cache.py): a rerun decides nothing, a changed
entry is decided again, a damaged record is a miss, the same problem under another name is
decided once -- and a false entry stays false, a forged record is never trusted."""
from __future__ import annotations

import json
import shutil

import pytest

from stationkeep_cli.kyximport.check import check_archive
from stationkeep_cli.kyximport.entry_cache import EntryCache, problem_key, text_keys
from stationkeep_cli.kyximport.convert import convert_archive

ARCHIVE = r"""
ArchiveEntry "Rotation keeps the circle"
ProgramVariables Real x, y; End.
Problem x^2 + y^2 = 1 -> [{x' = -y, y' = x}@invariant(x^2 + y^2 = 1)] x^2 + y^2 = 1 End.
End.

ArchiveEntry "False at the start"
ProgramVariables Real x; End.
Problem x = 2 -> [{x' = 1}] x <= 1 End.
End.

ArchiveEntry "False by a run"
ProgramVariables Real x; End.
Problem x = 0 -> [{x' = 1}] x <= 1 End.
End.
"""


def _run(tmp_path, text, cache):
    path = tmp_path / "a.kyx"
    path.write_text(text)
    rep = check_archive(path, jobs=1, timeout=5.0, cache=cache)
    return {o.entry: o for o in rep.outcomes}


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """The archive decided once, into a cache folder of its own (seconds): its outcomes and the
    folder, which each test copies (the tests change their copy)."""
    folder = tmp_path_factory.mktemp("first-run")
    return _run(folder, ARCHIVE, EntryCache(folder / "c", "salt")), folder / "c"


def kept(tmp_path, first_run) -> EntryCache:
    """A cache holding what the first run kept (a copy: as if this test had run it)."""
    shutil.copytree(first_run[1], tmp_path / "c")
    return EntryCache(tmp_path / "c", "salt")


def test_a_rerun_keeps_every_verdict_and_decides_nothing(tmp_path, first_run):
    cache = kept(tmp_path, first_run)
    first = first_run[0]
    verdicts = {k: o.verdict for k, o in first.items()}
    assert verdicts["Rotation keeps the circle"] == "proved"
    assert verdicts["False at the start"] == "false"
    assert verdicts["False by a run"] == "false"
    assert not any(o.cached for o in first.values())
    again = _run(tmp_path, ARCHIVE, cache)
    assert {k: o.verdict for k, o in again.items()} == verdicts
    assert all(o.cached and o.cpu_seconds == 0 for o in again.values())
    assert again["False at the start"].counterexample == first["False at the start"].counterexample
    assert [o.index for o in again.values()] == [0, 1, 2]


@pytest.mark.slow
def test_another_salt_or_a_changed_entry_is_decided_again(tmp_path, first_run):
    cache = kept(tmp_path, first_run)
    other = _run(tmp_path, ARCHIVE, EntryCache(tmp_path / "c", "other options"))
    assert not any(o.cached for o in other.values())
    # the circle of radius 1 becomes a false claim: the kept "proved" must not be used
    changed = ARCHIVE.replace("x^2 + y^2 = 1 -> [", "x^2 + y^2 = 4 -> [", 1)
    out = _run(tmp_path, changed, cache)
    rot = out["Rotation keeps the circle"]
    assert not rot.cached and rot.verdict == "false"
    assert out["False at the start"].cached


def test_the_same_problem_under_another_name_is_decided_once(tmp_path, first_run):
    cache = kept(tmp_path, first_run)
    renamed = ARCHIVE.replace("Rotation keeps the circle", "Benchmarks/Rotation")
    out = _run(tmp_path, renamed, cache)
    rot = out["Benchmarks/Rotation"]
    assert rot.cached and rot.verdict == "proved" and rot.entry == "Benchmarks/Rotation"
    a = [it for it in convert_archive(ARCHIVE) if it.index == 0][0]
    b = [it for it in convert_archive(renamed) if it.index == 0][0]
    assert problem_key(a, "s") == problem_key(b, "s")
    assert text_keys(ARCHIVE, "s")[0] != text_keys(renamed, "s")[0]
    # the names before an entry are part of its text key (its spec name depends on them)
    assert text_keys(ARCHIVE, "s")[1] != text_keys(renamed, "s")[1]


@pytest.mark.slow
def test_a_damaged_record_is_a_miss(tmp_path, first_run):
    cache = kept(tmp_path, first_run)
    for p in (tmp_path / "c").rglob("*.json"):
        rec = json.loads(p.read_text())
        if rec["outcome"]["verdict"] == "false":
            rec["outcome"]["verdict"] = "proved"
            rec["key"] = "forged"
            p.write_text(json.dumps(rec))
        else:
            p.write_text("{not json")
    out = _run(tmp_path, ARCHIVE, cache)
    assert not any(o.cached for o in out.values())
    assert out["False at the start"].verdict == "false"


@pytest.mark.slow
def test_a_kept_rerun_of_check_kyx_imports_no_sympy(tmp_path):
    """The rerun's verdicts come from the cache alone: no parse, no decision, no sympy."""
    import os
    import subprocess
    import sys
    path = tmp_path / "a.kyx"
    path.write_text(ARCHIVE)
    env = dict(os.environ, SKVERIFY_CACHE_DIR=str(tmp_path / "c"))
    env.pop("SKVERIFY_NO_CACHE", None)
    probe = ("import sys\nfrom stationkeep_cli.cli import cli\n"
             "try:\n    cli(['check-kyx', sys.argv[1], '-j', '1'])\n"
             "except SystemExit as e:\n    print('exit', e.code, 'sympy' in sys.modules)\n")
    runs = [subprocess.run([sys.executable, "-c", probe, str(path)], env=env,
                           capture_output=True, text=True, timeout=120) for _ in range(2)]
    first, again = (r.stdout for r in runs)
    assert "1 proved, 2 false" in first and "exit 1 True" in first
    assert "1 proved, 2 false" in again and "3 kept from an earlier run" in again
    assert "exit 1 False" in again


def test_an_edited_problem_is_decided_again_even_where_the_splitter_misreads(tmp_path):
    """The no-parse splitter reads a quote in a tactic's ``//`` comment as a string: its chunks
    no longer hold each entry's Problem.  Editing b's postcondition to a false one must not
    bring back b's old "proved" (it did, when a text key covered only the entry's chunk)."""
    from spectext import QUOTE_IN_A_LINE_COMMENT
    cache = EntryCache(tmp_path / "c", "salt")
    first = _run(tmp_path, QUOTE_IN_A_LINE_COMMENT, cache)
    assert first["b"].verdict == "proved"
    edited = QUOTE_IN_A_LINE_COMMENT.replace("[{x' = -x}] x > 0", "[{x' = -x}] x > 1")
    second = _run(tmp_path, edited, EntryCache(tmp_path / "c", "salt"))
    assert second["b"].verdict == "false"
    assert second["a"].verdict == "proved"       # the same problem: found by its problem key


def test_problem_keys_tell_apart_what_srepr_tells_apart():
    """The key's text of sympy objects: numbers by their digits, symbols by name and
    assumptions, compounds by class and arguments."""
    import dataclasses

    import sympy

    @dataclasses.dataclass
    class Item:
        entry: str
        formula: object

    x, xr = sympy.Symbol("x"), sympy.Symbol("x", real=True)
    variants = [x > sympy.Rational(1, 2), xr > sympy.Rational(1, 2), xr > sympy.Rational(1, 3),
                xr >= sympy.Rational(1, 2), sympy.Implies(xr > 0, xr ** 2 > 0),
                sympy.Implies(xr > 0, xr ** 3 > 0), sympy.Implies(xr ** 2 > 0, xr > 0)]
    keys = [problem_key(Item("e", f), "salt") for f in variants]
    assert len(set(keys)) == len(variants)
    assert problem_key(Item("other name", variants[4]), "salt") == keys[4]
