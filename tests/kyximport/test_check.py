"""check-kyx's planner (kyximport/check.py): first-order premises decided part by part, the
entry's one time budget, short limits first (iterative deepening)."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

from stationkeep_cli.kyximport.check import check_imported
from stationkeep_cli.kyximport.convert import convert_archive


def _corpus() -> Path:
    env = os.environ.get("SKVERIFY_KYX_CORPUS")
    return Path(env) if env else Path(__file__).resolve().parents[3] / "shared" / "kyx" / "corpus"


def outcomes(text: str, **kw):
    out, interrupted = check_imported(convert_archive(text, "t.kyx"), jobs=1, **kw)
    assert not interrupted
    return out


SPLIT = r"""
ArchiveEntry "init: one part holds, one fails"
ProgramVariables Real x, y; End.
Problem x = 1 & y = 1 -> [{x' = y, y' = -x}@invariant(x^2 + y^2 = 2, y >= 5)] x <= 2 End.
End.

ArchiveEntry "init: every part holds"
ProgramVariables Real x, y; End.
Problem x = 1 & y = 1 -> [{x' = y, y' = -x}@invariant(x^2 + y^2 = 2, x^2 + y^2 <= 3)] x^2 + y^2 <= 2 End.
End.
"""


def test_a_conjunction_premise_is_decided_part_by_part():
    bad, good = outcomes(SPLIT, timeout=5.0, generate=False)
    assert good.verdict == "proved", good.reason
    # the given invariant fails at init (y >= 5 does not hold at y = 1): the failing part
    # and its state are named; the entry is not proved (a guess may still be tried)
    assert bad.verdict == "not_proved", bad.reason
    assert bad.premise == "init" and " of 3: counterexample" in bad.reason, bad.reason
    assert bad.counterexample["y"] == "1"


def test_pendulum_cuts_are_proved_once_init_is_split():
    # pre -> J1 & ... & J5 timed out in z3 as one formula; each part alone takes well under
    # a second, and the tactic's cuts are then proved by the invariance search
    path = _corpus() / "modern" / "examples-pendulum.kyx"
    if not path.exists():
        pytest.skip(f"KeYmaera X corpus not found at {path} (set SKVERIFY_KYX_CORPUS)")
    (o,) = outcomes(path.read_text(encoding="utf-8"), timeout=10.0)
    assert o.verdict == "proved", o.reason
    assert o.invariant_source.startswith("dC")
