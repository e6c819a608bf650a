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


def test_a_build_started_early_is_the_plans_and_one_left_is_stopped_at_exit(tmp_path):
    from stationkeep_cli.prove.reach_build import background_build, start_build
    model = _model()
    start_build(model)
    build = background_build(model, ())          # model_plan takes the started build over
    assert isinstance(build, ReachChild) and background_build(model, ()) is not build
    assert build.result()[0] == built_reach(_model())[0]
    # one never taken over (an error, Ctrl-C before the proof search) ends with the process
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from cases import BLOWUP; "
            "from stationkeep_cli.spec.loader import load_spec_text; "
            "from stationkeep_cli.spec.model import build_model; "
            "from stationkeep_cli.prove.reach_build import start_build, background_build; "
            "from spectext import default_text; "
            "m = build_model(load_spec_text(default_text(), 's.yaml')); start_build(m); "
            "print(background_build.__globals__['_EARLY'][id(m)][1].pid, flush=True)")
    import subprocess
    import sys
    tests = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    out = subprocess.run([sys.executable, "-c", code, tests], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    pid = int(out.stdout.split()[0])
    assert not os.path.exists(f"/proc/{pid}")
