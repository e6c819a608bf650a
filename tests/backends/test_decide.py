"""The deciders' front door (backends/decide.py): verdicts through ``Decider`` on true and false
claims, splitting, the cheap falsifier, the persistent cache (hits, renamed variables, corrupt
files), hard deadlines, Ctrl-C, and no process left behind (issue 10 section 3, issue 11 item 7).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import sympy

from cases import CASES
from stationkeep_cli.backends import REGISTRY, Decider, Verdict, decide
from stationkeep_cli.backends.base import falsifies
from stationkeep_cli.obligation import Obligation, Provenance

x, y, z, w = sympy.symbols("x y z w", real=True)
a, b = sympy.symbols("a b", real=True)
INSTALLED = [n for n in REGISTRY if REGISTRY[n]().available()]


def _ob(formula, name="t") -> Obligation:
    return Obligation(id=name, formula=formula, description="", provenance=Provenance("t"),
                      kind="implication")


def _need(name):
    if name not in INSTALLED:
        pytest.skip(f"backend {name} is not installed")


# the cases no sampler or simplification decides: they reach the backend itself
BACKEND_CASES = ["di-irrational", "di-irrational-ok", "impl-cube-root", "impl-motzkin",
                 "impl-inline-sqrt-ok", "impl-inline-sqrt-strict", "lzz-equilibrium-constant",
                 "lzz-equilibrium-strict", "coverage-circle", "coverage-sector-boundary"]


@pytest.mark.parametrize("backend", list(REGISTRY))
def test_true_and_false_cases_on_each_backend(backend, tmp_path, monkeypatch):
    _need(backend)
    # the backend itself must decide: no sampling (the workers fork after the patch)
    monkeypatch.setattr(decide, "sample_counterexample", lambda *a, **k: None)
    cases = [c for c in CASES if c.name in BACKEND_CASES]
    assert len(cases) == len(BACKEND_CASES)
    with Decider(backend, timeout_s=30, jobs=2, cache_dir=tmp_path) as d:
        results = d.decide([c.obligation() for c in cases])
    for case, r in zip(cases, results):
        assert r.obligation_id == f"case/{case.name}"
        assert r.verdict is not Verdict.ERROR, (case.name, r.reason)
        if case.valid:
            assert r.verdict in (Verdict.PROVED, Verdict.UNKNOWN), (case.name, r.reason)
        else:
            assert r.verdict in (Verdict.REFUTED, Verdict.UNKNOWN), (case.name, r.reason)
        if r.verdict is Verdict.REFUTED:
            assert falsifies(case.obligation(), r.counterexample) is True
    decided = sum(r.verdict is not Verdict.UNKNOWN for r in results)
    assert decided >= len(cases) - 2, [(c.name, r.reason) for c, r in zip(cases, results)]


def test_every_case_in_auto_mode_then_from_the_cache(tmp_path):
    obs = [c.obligation() for c in CASES]
    with Decider("auto", timeout_s=30, cache_dir=tmp_path) as d:
        cold = d.decide(obs)
        assert d.stats["decided"] == len(obs)
    for case, r in zip(CASES, cold):
        want = Verdict.PROVED if case.valid else Verdict.REFUTED
        assert r.verdict is want, (case.name, r.verdict, r.reason)
        if r.verdict is Verdict.REFUTED:
            assert falsifies(case.obligation(), r.counterexample) is True
    with Decider("auto", timeout_s=30, cache_dir=tmp_path) as d:      # a new run
        warm = d.decide(obs)
        hits = d.stats["cache_hits"]
    assert [r.verdict for r in warm] == [r.verdict for r in cold]
    decided_by_solvers = [r for r in cold if r.backend not in ("simplification",)]
    assert hits >= len(decided_by_solvers)
    for case, r in zip(CASES, warm):
        if r.verdict is Verdict.REFUTED:     # mapped back and re-checked on load
            assert falsifies(case.obligation(), r.counterexample) is True


def test_splitting_decides_and_caches_each_part(tmp_path):
    hyp = sympy.And(x > 0, y > 0)
    good = sympy.Implies(hyp, sympy.And(x * y > 0, x + y > 0, x ** 2 + y ** 2 > 0))
    assert len(decide.split(good)) == 3
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        r = d.decide([_ob(good)])[0]
        assert r.verdict is Verdict.PROVED and "3 parts" in r.reason
        assert d.stats["parts"] == 3
        # one part alone, written differently (implication of the same atoms): from the cache
        part = _ob(sympy.Implies(sympy.And(y > 0, x > 0), x * y > 0))
        r = d.decide([part])[0]
        assert r.verdict is Verdict.PROVED and r.cached
    # one false part: a counterexample of the whole, re-checked against the whole
    bad_f = sympy.Implies(hyp, sympy.And(x * y > 0, x - y > 0))
    with Decider("z3", timeout_s=20, cache=False) as d:
        r = d.decide([_ob(bad_f)])[0]
    assert r.verdict is Verdict.REFUTED
    assert falsifies(_ob(bad_f), r.counterexample) is True


def test_nested_implications_merge_their_hypotheses():
    f = sympy.Implies(x > 0, sympy.Implies(y > 0, sympy.And(x + y > 0, x * y > 0)))
    parts = decide.split(f)
    assert len(parts) == 2
    assert all(isinstance(p, sympy.Implies) and p.args[0] == sympy.And(x > 0, y > 0)
               for p in parts)


def test_the_sampler_finds_rational_and_irrational_counterexamples():
    ob = _ob(sympy.Implies(x ** 2 <= 1, x < 1))                  # false only at x = 1
    cex = decide.sample_counterexample(ob, budget_s=5)
    assert cex is not None and falsifies(ob, cex) is True
    # on an equation: x*y = 1 -> x > 0 (x = y = -1)
    ob = _ob(sympy.Implies(sympy.Eq(x * y, 1), x > 0))
    cex = decide.sample_counterexample(ob, budget_s=5)
    assert cex is not None and falsifies(ob, cex) is True
    # only irrational points on the circle: x^2 + y^2 = 1 & y = 1/2 -> x > 0 fails at -sqrt(3)/2
    ob = _ob(sympy.Implies(sympy.And(sympy.Eq(4 * y, 2), sympy.Eq(x ** 2 + y ** 2, 1)), x > 0))
    cex = decide.sample_counterexample(ob, budget_s=5, irrational_points=8)
    assert cex is not None and falsifies(ob, cex) is True
    assert not cex["x"].is_Rational
    # true claims: nothing found
    for f in (sympy.Implies(x ** 2 < 1, x < 1), sympy.Ge(x ** 2 + y ** 2, 2 * x * y)):
        assert decide.sample_counterexample(_ob(f), budget_s=0.2) is None



def test_the_sampler_is_bounded_by_points_and_resumable():
    # false only where 3x - 2y = 1 and x > 7/3 (exact rationals: no float decides this)
    f = sympy.Implies(sympy.Eq(3 * x - 2 * y, 1), x * 3 <= 7)
    ob = _ob(f)
    whole = decide.sample_counterexample(ob)
    assert whole is not None and falsifies(ob, whole) is True
    # the same points whether the first ones were evaluated or not: find where it hits ...
    hit = next(n for n in range(1, 301) if decide.sample_counterexample(ob, stop=n))
    assert decide.sample_counterexample(ob, stop=hit - 1) is None
    assert decide.sample_counterexample(ob, start=hit - 1, stop=hit) == whole
    # ... and exact evaluation at rational points (false at x = 2, y = 0; the last one is
    # zero at x = 1/3 exactly, where a float may come out negative)
    g = sympy.Implies(sympy.And(x >= 0, y >= 0), x * y + sympy.Rational(1, 3) > x ** 2 / 7)
    cex = decide.sample_counterexample(_ob(g))
    assert cex is not None and falsifies(_ob(g), cex) is True
    assert decide.sample_counterexample(
        _ob(sympy.Implies(x > 0, 3 * x ** 2 - 2 * x + sympy.Rational(1, 3) >= 0))) is None

def test_the_sampler_refutes_before_any_backend(tmp_path):
    with Decider("auto", timeout_s=20, cache=False) as d:
        r = d.decide([_ob(sympy.Implies(x >= 0, -x < 0))])[0]
        assert r.verdict is Verdict.REFUTED and r.backend == "sampling"
        assert d.stats["sampled"] == 1


def test_canonical_form_ignores_names_not_meaning():
    f = sympy.Implies(sympy.And(x > 0, y ** 2 < 1), x ** 3 + y > 0)
    g = f.xreplace({x: a, y: b})
    h = f.xreplace({x: b, y: a})                       # names swapped: same formula
    assert decide.canonical(decide.simplify(f))[0] == decide.canonical(decide.simplify(g))[0] \
        == decide.canonical(decide.simplify(h))[0]
    other = sympy.Implies(sympy.And(x > 0, y ** 2 < 1), x ** 3 + y >= 0)
    assert decide.canonical(decide.simplify(other))[0] != decide.canonical(decide.simplify(f))[0]


def test_a_renamed_formula_hits_the_same_cache_entry(tmp_path):
    f = sympy.Implies(sympy.And(x > 1, y > x ** 2), y ** 3 > x)
    g = f.xreplace({x: b, y: a})
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        assert d.decide([_ob(f)])[0].verdict is Verdict.PROVED
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        r = d.decide([_ob(g, "renamed")])[0]
    assert r.verdict is Verdict.PROVED and r.cached and r.obligation_id == "renamed"
    # a refutation comes back in the new names, re-checked
    bad = sympy.Implies(sympy.And(x > 0, y > x), y ** 2 > 4 * x ** 2 + 1)
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        assert d.decide([_ob(bad)])[0].verdict is Verdict.REFUTED
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        r = d.decide([_ob(bad.xreplace({x: a, y: b}))])[0]
    assert r.verdict is Verdict.REFUTED and r.cached and set(r.counterexample) == {"a", "b"}
    assert falsifies(_ob(bad.xreplace({x: a, y: b})), r.counterexample) is True


def test_corrupt_or_forged_cache_files_are_ignored(tmp_path):
    true_f = sympy.Implies(x > 2, x ** 2 > 3)
    false_f = sympy.Implies(x > 2, x ** 2 > 5)
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        first = d.decide([_ob(true_f), _ob(false_f)])
    assert [r.verdict for r in first] == [Verdict.PROVED, Verdict.REFUTED]
    files = [p for p in tmp_path.rglob("*.json")]
    assert files
    for p in files:
        p.write_text("{ not json" if p.stat().st_size % 2 else "\x00\xff garbage")
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        again = d.decide([_ob(true_f), _ob(false_f)])
        assert d.stats["cache_hits"] == 0
    assert [r.verdict for r in again] == [Verdict.PROVED, Verdict.REFUTED]
    # a refutation whose stored counterexample does not falsify the formula: not trusted
    # (even with a valid checksum)
    for p in tmp_path.rglob("*.json"):
        rec = json.loads(p.read_text())
        if rec["verdict"] == "refuted":
            rec["counterexample"] = {k: {"q": "3"} for k in rec["counterexample"]}
            del rec["check"]
            rec["check"] = decide._digest(rec)
            p.write_text(json.dumps(rec))
    # a record edited by hand (checksum off), or moved under another key: ignored
    for p in tmp_path.rglob("*.json"):
        rec = json.loads(p.read_text())
        if rec["verdict"] == "proved":
            flipped = dict(rec, verdict="refuted", counterexample={})
            p.write_text(json.dumps(flipped))
    with Decider("z3", timeout_s=20, cache_dir=tmp_path) as d:
        r, t = d.decide([_ob(false_f), _ob(true_f)])
    assert r.verdict is Verdict.REFUTED and not r.cached
    assert falsifies(_ob(false_f), r.counterexample) is True
    assert t.verdict is Verdict.PROVED and not t.cached


def test_cache_off_and_environment_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "env"))
    assert decide.cache_directory() == tmp_path / "env"
    monkeypatch.delenv("SKVERIFY_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert decide.cache_directory() == tmp_path / "xdg" / "skverify"
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "env"))
    with Decider("z3", timeout_s=20, cache=False) as d:
        d.decide([_ob(x ** 2 + 1 > 0)])
        d.decide([_ob(x ** 2 + 1 > 0)])
        assert d.stats["cache_hits"] == 0
    assert not (tmp_path / "env").exists()


def test_unknown_is_never_cached(tmp_path):
    # non-polynomial: every backend says unsupported (UNKNOWN), twice, nothing stored
    f = sympy.Le(sympy.cos(x), 1)
    with Decider("auto", timeout_s=5, cache_dir=tmp_path) as d:
        assert d.decide([_ob(f)])[0].verdict is Verdict.UNKNOWN
        assert d.decide([_ob(f)])[0].verdict is Verdict.UNKNOWN
        assert d.stats["cache_hits"] == 0
    assert not list(tmp_path.rglob("*.json"))


def test_a_number_no_backend_reads_is_not_raced(tmp_path):
    # pi is not algebraic: z3's head start says so, and no other backend is started for it
    # (the race cost ~0.3 s of CPU for the same answer)
    f = sympy.Implies(sympy.And(x > 0, x < 2 * sympy.pi), x * (x - 7) < 0)
    with Decider("auto", timeout_s=5, cache_dir=tmp_path) as d:
        r = d.decide([_ob(f)])[0]
        assert r.verdict is Verdict.UNKNOWN and "not an algebraic number" in r.reason
        assert r.backend == "z3"
        # and a false one is not proved either
        bad = d.decide([_ob(sympy.Implies(sympy.And(x > 0, x < 2 * sympy.pi), x < 3))])[0]
        assert bad.verdict is not Verdict.PROVED


def test_backend_choices(monkeypatch, tmp_path):
    with pytest.raises(ValueError, match="unknown backend"):
        Decider("nlsat")
    monkeypatch.setenv("SKVERIFY_QEPCAD", str(tmp_path / "no-qepcad"))
    with pytest.raises(ValueError, match="not installed"):
        Decider("qepcad")
    with Decider("all", timeout_s=10, cache=False) as d:
        assert "qepcad" in d.stats["missing_backends"]
        assert "qepcad" not in d.stats["backends"]
        r = d.decide([_ob(sympy.Implies(x > 1, x ** 3 > 1))])[0]
    assert r.verdict is Verdict.PROVED


def test_all_combines_the_backends(tmp_path):
    if len(INSTALLED) < 2:
        pytest.skip("fewer than two backends installed")
    f = sympy.Implies(sympy.And(x > 0, x ** 2 < 2), x < sympy.Rational(3, 2))
    with Decider("all", timeout_s=20, cache=False) as d:
        r = d.decide([_ob(f)])[0]
    assert r.verdict is Verdict.PROVED
    assert len(r.details) == 1 and len(r.details[0].details) == len(INSTALLED)


def test_a_proof_against_a_counterexample_is_an_error(monkeypatch):
    """``all``: a backend that proves a false claim is caught by the others (the result names
    both); the lying backend runs in the workers, forked after the patch."""
    if "z3" not in INSTALLED or len(INSTALLED) < 2:
        pytest.skip("needs z3 and another backend")
    from stationkeep_cli.backends.base import Raw
    from stationkeep_cli.backends.z3backend import Z3Backend
    monkeypatch.setattr(Z3Backend, "decide", lambda self, ob, t: Raw("proved", "lie"))
    monkeypatch.setattr(decide, "sample_counterexample", lambda *a, **k: None)
    f = sympy.Implies(sympy.And(x > 1, x < 2), sympy.Ne(x ** 2, 2))       # false at sqrt(2)
    with Decider("all", timeout_s=20, cache=False) as d:
        r = d.decide([_ob(f)])[0]
    assert r.verdict is Verdict.ERROR and "disagree" in r.reason and "z3" in r.reason


# ------------------------------------------------------------------ processes and deadlines

PROBE = r"""
import json, os, signal, sys, time
import sympy
from stationkeep_cli.backends import Decider
from stationkeep_cli.backends.procs import become_subreaper, descendants, reap
from stationkeep_cli.obligation import Obligation, Provenance

become_subreaper()      # orphans of anything below come back here: nothing can hide
x, y, z, w, v = sympy.symbols("x y z w v", real=True)
HARD_QEPCAD = sympy.Not(sympy.And(
    x**3*y + z**2*w*v - v**3*x + 7*y**2*z - 3 > 0, x**2 + y**2 + z**2 + w**2 + v**2 < 1,
    w**3*y - v*x**2*z + 2*w < 0))
# true (AM-GM), and no backend decides it in seconds
DEGREE_40 = sympy.Ge(x**40 + y**40 + z**40 + 1 - 4*x**10*y**10*z**10, 0)
DEGREE_40_B = sympy.Ge(x**40 + y**40 + z**40 + 2 - 4*x**10*y**10*z**10, 0)


def ob(f):
    return Obligation("hard", f, "", Provenance("probe"), "implication")


def alive():
    reap()
    out = []
    for p in descendants(os.getpid()):
        try:
            with open(f"/proc/{p}/stat") as fh:
                stat = fh.read()
        except OSError:
            continue
        if stat[stat.rfind(")") + 2] != "Z":
            out.append(stat[stat.find("(") + 1:stat.rfind(")")])
    return out


def left():
    # what is still alive 0.3 s on (a killed process takes a moment to go): looked at every
    # 0.05 s, done as soon as nothing is
    until = time.monotonic() + 0.3
    while (out := alive()) and time.monotonic() < until:
        time.sleep(0.05)
    return out


def run(scenario):     # (verdict, the time the deadline or Ctrl-C started counting)
    t0 = time.monotonic()
    verdict = None
    if scenario == "qepcad-backend":
        from stationkeep_cli.backends.qepcad import QepcadBackend
        verdict = str(QepcadBackend().check(ob(HARD_QEPCAD), 1).verdict)
    elif scenario == "cvc5-backend":
        from stationkeep_cli.backends.cvc5backend import Cvc5Backend
        verdict = str(Cvc5Backend().check(ob(DEGREE_40), 1).verdict)
    elif scenario in ("qepcad", "auto"):
        f = HARD_QEPCAD if scenario == "qepcad" else DEGREE_40
        with Decider(scenario, timeout_s=1, cache=False) as d:
            verdict = str(d.decide([ob(f)])[0].verdict)
    elif scenario == "interrupt":
        interrupted = []
        def ctrl_c(signum, frame):
            interrupted.append(time.monotonic())
            raise KeyboardInterrupt
        signal.signal(signal.SIGALRM, ctrl_c)
        d = Decider("auto", timeout_s=60, jobs=2, cache=False)
        signal.setitimer(signal.ITIMER_REAL, 1.5)
        try:
            d.decide([ob(DEGREE_40), ob(DEGREE_40_B)])
            verdict = "returned"
        except KeyboardInterrupt:
            verdict = "interrupted"
            t0 = interrupted[0]
    return verdict, t0


for k, scenario in enumerate(sys.argv[1:]):
    if k:
        sys.stdin.readline()        # the watcher's go: what it sees from now on is this one's
    verdict, t0 = run(scenario)
    print("probe " + json.dumps({"scenario": scenario, "verdict": verdict,
                                 "elapsed": time.monotonic() - t0, "left": left()}), flush=True)
"""


def _probe(*scenarios: str) -> dict[str, tuple[dict, set]]:
    """Run the scenarios one after another in one child Python (a subreaper; its start-up and
    imports, ~1.5 s, paid once), watching its process tree: scenario -> (its answer, the names
    of the processes seen while it ran).  The child starts each next scenario only on the
    watcher's go, given once the answer of the one before is in."""
    import queue
    import threading

    from stationkeep_cli.backends.procs import descendants
    proc = subprocess.Popen([sys.executable, "-c", PROBE, *scenarios], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=Path(__file__).resolve().parents[2])
    lines: queue.Queue = queue.Queue()
    reader = threading.Thread(target=lambda: [lines.put(ln) for ln in proc.stdout], daemon=True)
    reader.start()
    answers: list = []
    seen: list = [set() for _ in scenarios]

    def read_answers():
        while True:
            try:
                line = lines.get_nowait()
            except queue.Empty:
                return
            if line.startswith("probe "):
                answers.append(json.loads(line[len("probe "):]))
                if len(answers) < len(scenarios):
                    proc.stdin.write("go\n")
                    proc.stdin.flush()

    while proc.poll() is None:
        now = seen[min(len(answers), len(scenarios) - 1)]
        for p in descendants(proc.pid):
            try:
                now.add(Path(f"/proc/{p}/comm").read_text().strip())
            except OSError:
                pass
        read_answers()
        time.sleep(0.05)
    reader.join(timeout=10)
    read_answers()
    err = proc.stderr.read()
    proc.stdin.close()
    assert proc.returncode == 0, err
    assert [a["scenario"] for a in answers] == list(scenarios), (answers, err)
    return {a["scenario"]: (a, names) for a, names in zip(answers, seen)}


def test_deadlines_and_ctrl_c_leave_no_process_behind():
    """A deadline is honoured (the Decider in auto mode; cvc5 and its solver child), Ctrl-C
    kills every worker at once, and nothing is left, in one probe (issue 10 section 3)."""
    scenarios = ["auto"] + (["cvc5-backend"] if "cvc5" in INSTALLED else []) + ["interrupt"]
    out = _probe(*scenarios)
    res, _seen = out["auto"]
    assert res["verdict"] == "unknown"
    assert res["elapsed"] < 1 + decide.GRACE_S + 6       # a generous bound: a loaded machine
    assert res["left"] == []
    if "cvc5" in INSTALLED:
        res, seen = out["cvc5-backend"]
        assert res["verdict"] == "unknown"
        assert res["elapsed"] < 1 + 6
        assert res["left"] == [], (res, seen)
    res, seen = out["interrupt"]
    assert res["verdict"] == "interrupted"
    assert res["elapsed"] < 3                            # 'at once', with a loaded machine
    assert res["left"] == [], (res, seen)


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_qepcad_and_its_singular_helpers_die_at_the_deadline():
    """Issue 11 item 7: QEPCAD B starts Singular in a session of its own; nothing may survive,
    whether the backend is called alone or through the Decider."""
    _need("qepcad")
    out = _probe("qepcad-backend", "qepcad")
    for scenario, (res, seen) in out.items():
        assert "qepcad" in seen, (scenario, seen)        # it did run
        assert res["verdict"] == "unknown", scenario
        assert res["left"] == [], (scenario, res, seen)


def test_close_is_idempotent_and_kills_the_workers():
    d = Decider("z3", timeout_s=10, jobs=2, cache=False)
    d.decide([_ob(x ** 2 >= 0), _ob(x ** 2 + y ** 2 >= 2 * x * y)])
    pids = [wk.pid for wk in d._workers]
    assert pids
    d.close()
    d.close()
    for pid in pids:
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)                  # reaped: gone


def test_the_head_start_decides_in_the_worker_and_rechecks_counterexamples():
    """z3's head start runs without a child process; its counterexamples are re-checked like
    every backend's (a true and a false part)."""
    cfg = {"choice": "auto", "names": INSTALLED, "timeout_s": 10.0, "cache_dir": None}
    before = decide.procs.SPAWNED
    good, _ = decide._decide_task(_ob(sympy.Implies(x > 3, x ** 3 - 2 * x > 1)), cfg)
    bad_ob = _ob(sympy.Implies(sympy.Eq(x ** 3, 2), x < 1))     # x = 2^(1/3): no sample
    bad, _ = decide._decide_task(bad_ob, cfg)
    assert good.verdict is Verdict.PROVED and good.backend == "z3"
    assert bad.verdict is Verdict.REFUTED and bad.backend == "z3"
    assert falsifies(bad_ob, bad.counterexample) is True
    assert decide.procs.SPAWNED == before


def test_a_square_root_counterexample_is_stored_as_its_minimal_polynomial():
    """The cache's record of a + b*sqrt(c) is read off the form (no minimal_polynomial): the
    same record as sympy's minimal polynomial and root index give, and it loads back exactly."""
    X = sympy.Symbol("x")
    R = sympy.Rational
    values = [sympy.sqrt(2), -sympy.sqrt(2) / 2, sympy.sqrt(7) / 4, R(1, 3) - 5 * sympy.sqrt(R(2, 3)),
              R(-7, 2) + R(3, 4) * sympy.sqrt(5), 1 + sympy.sqrt(8)]
    for v in values:
        rec = decide._value_to_json(v)
        poly = sympy.Poly(sympy.minimal_polynomial(v, X), X)
        assert rec["root"] == [str(c) for c in poly.all_coeffs()]
        roots = poly.real_roots(radicals=False)
        i = rec["index"]
        assert len(roots) == 2 and abs(sympy.N(roots[i] - v, 50)) < abs(sympy.N(roots[1 - i] - v))
        assert decide._value_from_json(rec) - v == 0 or sympy.simplify(
            decide._value_from_json(rec) - v) == 0
    # not of that form: sympy's way (a cube root), or a rational
    assert decide._quadratic_to_json(2 ** R(1, 3)) is None
    assert decide._quadratic_to_json(sympy.sqrt(4, evaluate=False)) is None
    assert decide._value_to_json(R(3, 4)) == {"q": "3/4"}


def test_canonical_text_is_the_same_from_the_quick_terms_and_from_poly():
    """The canonical text read off an atom's own terms (no Poly) is the one Poly gives: here
    an atom with a sqrt coefficient (Poly's way) beside polynomial ones (the quick way)."""
    x, y = sympy.symbols("x y")
    f = sympy.And(x ** 2 - 2 * x * y >= 0, sympy.sqrt(2) * y - x < 0, sympy.Eq(3 - y ** 2, 0))
    text, order = decide.canonical(f)
    g = f.xreplace({x: y, y: x})                      # renamed: the same text
    assert decide.canonical(g)[0] == text
    assert [s.name for s in decide.canonical(g)[1]] == [s.name for s in order][::-1]
    h = sympy.And(x ** 2 - 2 * x * y > 0, sympy.sqrt(2) * y - x < 0, sympy.Eq(3 - y ** 2, 0))
    assert decide.canonical(h)[0] != text             # another formula: another text
