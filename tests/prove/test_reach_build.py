"""The reachability build in a forked child (prove/reach_build.ReachChild): the same
obligations, theorems and lemma summaries as the build made here, its errors raised here, and
no process left when it is stopped."""
from __future__ import annotations

import os
import time

import pytest
import sympy

from stationkeep_cli.backends import procs
from stationkeep_cli.errors import SpecError
from stationkeep_cli.obligations.reach import lemma_summaries
from stationkeep_cli.prove.reach_build import ReachChild, built_reach
from stationkeep_cli.spec.loader import load_spec_text
from stationkeep_cli.spec.model import build_model

from cases import BLOWUP
from spectext import default_text

pytestmark = pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")


def _model(text=BLOWUP):
    return build_model(load_spec_text(text, "spec.yaml"))


def _summary(sums: dict) -> dict:
    return {lemma: {k: sympy.srepr(v) if isinstance(v, sympy.Basic) else repr(v)
                    for k, v in entry.items()} for lemma, entry in sums.items()}


def test_the_child_sends_the_build_made_here():
    there, here = _model(), _model()
    child = ReachChild(there)
    obligations, theorems, why_not = child.result()
    ref_obligations, ref_theorems, ref_why_not = built_reach(here)
    assert [(o.id, sympy.srepr(o.formula), o.description, o.notes) for o in obligations] == \
        [(o.id, sympy.srepr(o.formula), o.description, o.notes) for o in ref_obligations]
    assert obligations and theorems == ref_theorems and why_not is ref_why_not is None
    assert _summary(lemma_summaries(there)) == _summary(lemma_summaries(here))
    assert built_reach(there)[0] == obligations          # adopted: not built again
    assert child.made() == obligations                   # as sent, in the order made here
    with pytest.raises(ChildProcessError):
        os.waitpid(child.pid, os.WNOHANG)                # reaped


def test_a_spec_error_of_the_build_is_raised_here():
    text = BLOWUP.replace("mode: only", "mode: elsewhere")
    child = ReachChild(_model(text))
    with pytest.raises(SpecError) as err:
        child.result()
    assert "elsewhere" in str(err.value)


def test_a_stopped_child_leaves_no_process():
    before = set(procs.descendants(os.getpid()))
    child = ReachChild(_model(default_text()))    # a build of about a second, Darboux children
    for _ in range(1000):                          # until its Darboux children run
        tree = procs.descendants(child.pid)
        if tree:
            break
        time.sleep(0.01)
    child.stop()
    child.stop()                                   # idempotent
    assert tree and set(procs.descendants(os.getpid())) <= before
    assert not [p for p in tree if os.path.exists(f"/proc/{p}")]   # not even zombies
    with pytest.raises(ChildProcessError):
        os.waitpid(child.pid, os.WNOHANG)
