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


BUDGET = r"""
ArchiveEntry "every first-order premise is stuck"
ProgramVariables Real x, y; End.
Problem x >= 2 & y >= 0 -> [{x' = y, y' = 0}@invariant(y >= 0, x >= 1)] x >= 0 End.
End.
"""


def _stuck_first_order(monkeypatch, log, when):
    """tasks.check sleeps (the runner kills it at its limit) when ``when(ob, timeout)``; each
    call is logged as one line of ``log`` (the workers are forked: a file counts them)."""
    from stationkeep_cli.kyximport import runner, tasks
    real = tasks.check

    def check(ob, backend, timeout):
        with open(log, "a") as f:
            f.write(f"{ob.id} {timeout}\n")
        if when(ob, timeout):
            import time
            time.sleep(60)
        return real(ob, backend, timeout)

    monkeypatch.setattr(tasks, "check", check)
    monkeypatch.setattr(runner, "GRACE_S", 0.1)


@pytest.mark.slow
def test_the_entry_budget_stops_an_entry_whose_premises_time_out(monkeypatch, tmp_path):
    from stationkeep_cli.kyximport.check import ENTRY_BUDGET
    log = tmp_path / "calls"
    _stuck_first_order(monkeypatch, log, lambda ob, t: "/refute/" not in ob.id)
    (o,) = outcomes(BUDGET, timeout=1.0, generate=False)
    # a time limit is never a refutation, and not every method was tried: unknown
    assert o.verdict == "unknown", o.reason
    assert "time limit" in o.reason
    calls = [ln for ln in log.read_text().splitlines() if "/refute/" not in ln]
    # the short limit first (0.5 s of 1 s), and no more obligations than the budget allows:
    # each killed one costs its limit, the budget is ENTRY_BUDGET x timeout
    assert calls and all(float(ln.split()[1]) == 0.5 for ln in calls[:2])
    assert len(calls) <= ENTRY_BUDGET * 1.0 / 0.5 + 2, calls


@pytest.mark.slow
def test_a_premise_that_needs_the_full_limit_is_proved_in_the_second_pass(monkeypatch, tmp_path):
    log = tmp_path / "calls"
    # at the short limit (0.5 s of 2 s) every first-order premise times out; with the full
    # limit it is decided
    _stuck_first_order(monkeypatch, log, lambda ob, t: t < 2.0)
    (o,) = outcomes(BUDGET, timeout=2.0, generate=False)
    assert o.verdict == "proved", o.reason
    assert o.invariant_source.startswith("@invariant")
    limits = {float(ln.split()[1]) for ln in log.read_text().splitlines()}
    assert limits == {0.5, 2.0}


GENERATOR = r"""
ArchiveEntry "a wrong invariant given; the problem is true (x^2 + y^2 = 2 is invariant)"
ProgramVariables Real x, y; End.
Problem x = 1 & y = 1 -> [{x' = y, y' = -x}@invariant(y >= 5)] x <= 2 End.
End.
"""


@pytest.mark.slow
def test_a_generator_stopped_by_its_budget_leaves_the_entry_unknown(monkeypatch):
    # the given invariant fails for sure (y >= 5 at y = 1), the guess x <= 2 is not invariant
    # (LZZ, exact); the generator would find x^2 + y^2 <= 2, but here each of its decisions
    # takes 0.2 s and its budget is 0.5 s: it stops with candidates not decided.  Not every
    # method was really tried: unknown, never not proved
    import time

    from stationkeep_cli.backends import decide
    from stationkeep_cli.kyximport import check
    real = decide.Decider.decide

    def slow(self, obs):
        time.sleep(0.2)
        return real(self, obs)

    monkeypatch.setattr(decide.Decider, "decide", slow)
    monkeypatch.setattr(check, "GENERATION_BUDGET", 0.5)
    (o,) = outcomes(GENERATOR, timeout=1.0)
    assert o.verdict == "unknown", o.reason
    assert "stopped by its time budget" in o.reason, o.reason


STUCK_HINT = r"""
ArchiveEntry "a given invariant whose premises time out; the problem is true"
ProgramVariables Real x, y; End.
Problem x = 1 & y = 1 -> [{x' = y, y' = -x}@invariant(y >= 5, x >= 7)] x <= 2 End.
End.
"""


@pytest.mark.slow
def test_time_outs_of_the_given_invariant_leave_the_generator_its_share(monkeypatch, tmp_path):
    # every first-order premise of the given invariant (candidate 1) hangs: at the short limit
    # and again at the full one, 3 obligations x (0.5 + 4) s = 13.5 s of time-outs, more than
    # the whole ENTRY_BUDGET (12 s).  The generator keeps its own share (PHASE_SHARES) and
    # proves x^2 + y^2 <= 2 (before: "no invariant generated: 14 s of time limits already
    # spent", unknown)
    _stuck_first_order(monkeypatch, tmp_path / "calls", lambda ob, t: "/c1/" in ob.id)
    (o,) = outcomes(STUCK_HINT, timeout=4.0)
    assert o.verdict == "proved", o.reason
    assert o.invariant_source.startswith("generated by skverify"), o.invariant_source


def test_the_generator_with_its_budget_proves_that_entry():
    # timeout 3: the generator takes ~0.25 s of CPU but up to ~3 s of wall on a loaded machine
    # (its workers' start); with timeout 1 its share of the 3 s entry budget was borderline
    (o,) = outcomes(GENERATOR, timeout=3.0)
    assert o.verdict == "proved", o.reason
    assert o.invariant_source.startswith("generated by skverify"), o.invariant_source


def test_a_generator_whose_obligations_time_out_leaves_the_entry_unknown(monkeypatch):
    # the same entry; every decision of the generator ends at its time limit (unknown), well
    # within its budget: it closes no candidate, but not because each one failed -- unknown,
    # never not proved (before: not proved)
    from stationkeep_cli.backends import decide
    from stationkeep_cli.backends.base import Result, Verdict

    def timed_out(self, obs):
        return [Result(ob.id, "z3", Verdict.UNKNOWN, None, "timeout") for ob in obs]

    monkeypatch.setattr(decide.Decider, "decide", timed_out)
    (o,) = outcomes(GENERATOR, timeout=1.0)
    assert o.verdict == "unknown", o.reason
    # (or, on a loaded machine, its budget ran out first: the same verdict)
    assert ("obligations hit their time limit" in o.reason
            or "stopped by its time budget" in o.reason), o.reason


EXACT_RUNS = r"""
ArchiveEntry "decay below a half (false)"
ProgramVariables Real x; End.
Problem x = 1 -> [{x' = -x}] x > 1/2 End.
End.

ArchiveEntry "a heater passes 21 before it leaves its domain (false)"
ProgramVariables Real x; End.
Problem x = 20 -> [{x' = 30 - x & x <= 22}] x <= 21 End.
End.

ArchiveEntry "decay stays positive (true)"
ProgramVariables Real x; End.
Problem x = 1 -> [{x' = -x}] x > 0 End.
End.
"""


def test_an_exact_closed_form_run_refutes_before_an_invariant_is_generated(monkeypatch):
    from stationkeep_cli.kyximport import check as check_mod

    def never(self, tried):
        raise AssertionError("the generator ran")
        yield  # pragma: no cover

    monkeypatch.setattr(check_mod._Planner, "_generated", never)
    out = outcomes(EXACT_RUNS, timeout=5.0)
    assert [o.verdict for o in out] == ["false", "false", "proved"]
    assert out[0].premise == "run/flow" and "linear closed form" in out[0].reason
    assert out[1].counterexample == {"x": "20"}
