"""The README's examples are real runs: every ```console block is run and its output compared.

A block holds ``$ skverify ...`` lines, each followed by the output it prints (stdout).  Before
comparing, times (``0.012s``, ``1.3 s``) and the count of answers from the cache are masked; a
line ``...`` stands for any number of lines.  The commands run from the repository's top folder,
with a fresh decision cache.
"""
from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from click.testing import CliRunner

from stationkeep_cli.cli import cli

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"

_BLOCK = re.compile(r"^```console\n(.*?)^```", re.S | re.M)
_MASKS = [
    (re.compile(r"\d+\.\d+ ?s\b"), "#s"),
    (re.compile(r"; \d+ answers? from the cache"), ""),
    (re.compile(r"\s+(z3|cvc5|qepcad|cache|simplification|sampling|auto|z3\+cvc5)$"), " <backend>"),
]


def examples() -> list:
    out = []
    for block in _BLOCK.findall(README.read_text(encoding="utf-8")):
        current = None
        for line in block.splitlines():
            if line.startswith("$ "):
                current = [line[2:], []]
                out.append(current)
            elif current is not None:
                current[1].append(line)
    return [(cmd, lines) for cmd, lines in out]


def mask(line: str) -> str:
    for pattern, repl in _MASKS:
        line = pattern.sub(repl, line)
    return line.rstrip()


def matches(expected: list, got: list) -> bool:
    """Line by line after masking; '...' matches any run of lines (fewest first)."""
    expected = [mask(x) for x in expected]
    got = [mask(x) for x in got]

    def go(i, j):
        if i == len(expected):
            return j == len(got)
        if expected[i] == "...":
            return any(go(i + 1, k) for k in range(j, len(got) + 1))
        return j < len(got) and expected[i] == got[j] and go(i + 1, j + 1)
    return go(0, 0)


EXAMPLES = examples()


def test_the_readme_has_examples():
    assert len(EXAMPLES) >= 3
    assert all(cmd.startswith("skverify ") for cmd, _ in EXAMPLES)


_SUMMARY = re.compile(r": (\d+)/(\d+) claims? proved")


def check_exit_status(r) -> None:
    """`check` exits 0 exactly when its summary says every claim is proved, else 1."""
    (proved, total), = _SUMMARY.findall(r.stdout.rstrip("\n").splitlines()[-1])
    assert r.exit_code == (0 if proved == total else 1), (r.exit_code, r.stdout)


def whole_default_run(r) -> None:
    """The default spec's whole run (seconds: it runs here only, test_check.py relies on it):
    every claim proved, nothing assumed -- whatever the README's example shows."""
    assert r.exit_code == 0, r.output
    assert "CONDITIONAL" not in r.output and "assumes:" not in r.output
    for claim in ("reachability/reach1", "reachability/reach2", "reachability/reach3",
                  "reachability ", "reachability/special"):
        assert f"PROVED      {claim}" in r.output


FACTS = {"skverify check": whole_default_run}


@pytest.mark.parametrize("cmd, expected", EXAMPLES, ids=[c for c, _ in EXAMPLES])
def test_readme_example(cmd, expected, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "cache"))
    args = shlex.split(cmd)[1:]
    r = CliRunner().invoke(cli, args)
    got = r.stdout.rstrip("\n").splitlines()
    assert matches(expected, got), (f"README example `{cmd}` prints:\n" + r.stdout)
    if args[0] == "check":
        check_exit_status(r)
    FACTS.get(cmd, lambda r: None)(r)


def test_the_whole_default_run_is_an_example():
    assert "skverify check" in dict(EXAMPLES)
