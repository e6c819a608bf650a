"""Helpers for tests that edit the default spec's text."""
from __future__ import annotations

from stationkeep_cli.spec.loader import default_spec_path


def default_text() -> str:
    return default_spec_path().read_text(encoding="utf-8")


def mutate(text: str, old: str, new: str) -> str:
    """Replace one exact snippet of a spec (and fail loudly if it is not there)."""
    assert old in text, f"snippet not in spec: {old!r}"
    return text.replace(old, new, 1)


def write(tmp_path, text: str, name: str = "spec.yaml"):
    """Write a test input file into ``tmp_path`` and return its path."""
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def run(*args, **kw):
    """``skverify ARGS`` through click's test runner (exceptions propagate)."""
    from click.testing import CliRunner

    from stationkeep_cli.cli import cli
    return CliRunner().invoke(cli, list(args), catch_exceptions=False, **kw)


# An archive whose first tactic has a `"` in a `//` line comment: a splitter that does not know
# those comments reads a string from there on, and entry b's chunk loses its header and Problem
# (tests/kyx/test_parser.py, tests/kyximport/test_entry_cache.py).
QUOTE_IN_A_LINE_COMMENT = r"""
ArchiveEntry "a"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = x}] x > 0 End.
Tactic "t" // don't say "
  auto
End.
End.

ArchiveEntry "b"
ProgramVariables Real x; End.
Problem x > 0 -> [{x' = -x}] x > 0 End.
Description "Theorem about b".
End.
"""
