"""Soundness of every installed backend on claims of known truth (tests/cases.py), on the default
spec's obligations, and of the combination of several backends.

A valid claim must be PROVED; a false one must be REFUTED (with a counterexample that re-checks
exactly) or UNKNOWN, never PROVED; ERROR (a model that does not check) fails the test loudly.
"""
from __future__ import annotations

import time

import pytest
import sympy

from cases import (CASES, INVARIANCE_CASES, KINDS, SLOW_INVARIANCE_ON_COSTLY_BACKENDS,
                   SLOW_ON_COSTLY_BACKENDS, Case)
from stationkeep_cli.backends import REGISTRY
from stationkeep_cli.backends.base import Result, Verdict, falsifies
from stationkeep_cli.backends.discharge import combine, discharge
from stationkeep_cli.obligation import Obligation, Provenance

from .conftest import COSTLY, backend_params, installed_backends

TIMEOUT_S = 20.0
x, y, z, w, u, v = sympy.symbols("x y z w u v", real=True)


def _ob(formula, kind="implication", name="t") -> Obligation:
    return Obligation(id=f"t/{name}", formula=formula, description=str(formula),
                      provenance=Provenance("soundness"), kind=kind)


def _assert_sound(case: Case, ob: Obligation, r: Result) -> None:
    where = f"{r.backend} on {case.name} ({case.formula}): {r.verdict} - {r.reason}"
    assert r.verdict is not Verdict.ERROR, where
    if case.valid:
        assert r.verdict is Verdict.PROVED, where
        return
    assert r.verdict in (Verdict.REFUTED, Verdict.UNKNOWN), where
    if r.verdict is Verdict.REFUTED:
        if r.counterexample is None:
            # only QEPCAD may refute without a model, and only on its FALSE for the closure
            assert r.backend == "qepcad" and "FALSE" in r.reason, where
            return
        names = {s.name for s in ob.closed_formula.free_symbols}
        assert set(r.counterexample) == names, where
        assert falsifies(ob, r.counterexample) is True, \
            f"{where}: counterexample {r.counterexample} does not re-check"


def test_the_table_covers_every_kind():
    expected = {"di-step", "darboux", "implication", "domain", "abstraction", "progress",
                "lzz", "chain"}
    assert expected <= set(KINDS)
    for kind in expected:
        cases = [c for c in CASES if c.kind == kind]
        assert any(c.valid for c in cases), f"no true claim of kind {kind}"
        assert any(not c.valid for c in cases), f"no false claim of kind {kind}"
    for premise in ("sp-progress", "sp-entry", "lzz", "sp-domain", "coverage", "handover"):
        cases = [c for c in CASES if c.name.startswith(premise)]
        assert sum(c.valid for c in cases) >= 1 and sum(not c.valid for c in cases) >= 1, premise
    assert sum(not c.valid for c in CASES) >= 3
    assert len({c.name for c in CASES}) == len(CASES)


def test_the_default_run_keeps_every_kind_on_every_backend():
    """The cases the costly backends leave to the slow run leave a true and a false case of
    every kind and premise (and every irrational one) in the default run."""
    names = {c.name for c in CASES}
    assert SLOW_ON_COSTLY_BACKENDS <= names
    assert SLOW_INVARIANCE_ON_COSTLY_BACKENDS <= {c.name for c in INVARIANCE_CASES}
    kept = [c for c in CASES if c.name not in SLOW_ON_COSTLY_BACKENDS]
    for kind in KINDS:
        assert {c.valid for c in kept if c.kind == kind} == {True, False}, kind
    for premise in ("sp-progress", "sp-entry", "lzz", "sp-domain", "coverage", "handover",
                    "impl-nullification", "jump-bounce"):
        assert {c.valid for c in kept if c.name.startswith(premise)} >= {False}, premise
    assert set(IRRATIONAL) <= {c.name for c in kept}
    kept_inv = [c for c in INVARIANCE_CASES if c.name not in SLOW_INVARIANCE_ON_COSTLY_BACKENDS]
    assert {c.valid for c in kept_inv} == {True, False}
    assert all(c.name not in SLOW_INVARIANCE_ON_COSTLY_BACKENDS
               for c in INVARIANCE_CASES if not c.valid)


_RESULTS: dict = {}   # (backend, case) -> Result: each case runs once per backend per session


def _result(name: str, case: Case) -> Result:
    key = (name, case.name)
    if key not in _RESULTS:
        _RESULTS[key] = REGISTRY[name]().check(case.obligation(), TIMEOUT_S)
    return _RESULTS[key]


def _default_backends(case: Case) -> list[str]:
    """The installed backends that decide ``case`` in the default run."""
    return [n for n in installed_backends()
            if not (n in COSTLY and case.name in SLOW_ON_COSTLY_BACKENDS)]


@pytest.mark.parametrize("backend, case", backend_params(
    CASES, slow_on_costly=lambda c: c.name in SLOW_ON_COSTLY_BACKENDS,
    ids=[c.name for c in CASES]), indirect=["backend"])
def test_case(backend, case):
    _assert_sound(case, case.obligation(), _result(backend.name, case))


@pytest.mark.parametrize("case", [c for c in CASES if not c.valid],
                         ids=[c.name for c in CASES if not c.valid])
def test_every_false_claim_is_refuted_by_some_backend(case):
    names = _default_backends(case)     # the others' verdicts: test_case, in the slow run
    if not names:
        pytest.skip("no backend installed")
    ob = case.obligation()
    results = [_result(n, case) for n in names]
    combined = combine(ob, results)
    assert combined.verdict is Verdict.REFUTED, \
        f"{case.name}: {[(r.backend, str(r.verdict), r.reason) for r in results]}"


# false only at an irrational point: the counterexample must be that point, exactly (each
# entry: an expression of the values that must be exactly zero)
IRRATIONAL = {"impl-irrational": lambda v: v["x"] ** 2 - 2,
              "impl-irrational-constant": lambda v: (v["x"] - v["s"]) ** 2 + (v["s"] ** 2 - 2) ** 2,
              "di-constant-boundary": lambda v: 2 * v["g"] - v["s"],
              "impl-half-sqrt2": lambda v: 2 * v["x"] ** 2 - 1,
              "impl-cube-root": lambda v: v["x"] ** 3 - v["x"] - 1,
              "coverage-sector-boundary": lambda v: (2 * v["g"] - v["s"]) ** 2
              + (2 * v["h"] - v["s"]) ** 2}


def _exactly_zero(e) -> bool:
    t = sympy.Dummy("t")
    return sympy.expand(e) == 0 or sympy.minimal_polynomial(e, t) == t


@pytest.mark.parametrize("name", sorted(IRRATIONAL))
def test_irrational_counterexamples_are_exact(backend, name):
    case = next(c for c in CASES if c.name == name)
    ob = case.obligation()
    r = _result(backend.name, case)
    assert r.verdict is Verdict.REFUTED and r.counterexample, (r.verdict, r.reason)
    vals = r.counterexample
    assert not all(val.is_Rational for val in vals.values()), vals
    assert _exactly_zero(IRRATIONAL[name](vals)), vals
    assert falsifies(ob, vals) is True     # True: the state falsifies ob


@pytest.mark.parametrize("backend", backend_params(slow_on_costly=lambda _: True),
                         indirect=True)
def test_default_spec_spine_is_proved(backend):
    """The default spec's safety, coherence and abstraction claims by proof search on each
    backend (the reachability ones include LZZ conditions of degree 10 in 5 variables: QEPCAD and
    cvc5 time out on some).  About 25 decisions: on the costly backends in the slow run only."""
    from stationkeep_cli.commands.support import load_model
    from stationkeep_cli.prove.claims import ClaimVerdict
    from stationkeep_cli.prove.plans import drive
    from stationkeep_cli.prove.spec_claims import model_plan
    claims = drive(model_plan(load_model(None), ("safety/",)), _OneBackend(backend))
    assert [c.id for c in claims] == ["abstraction", "coherence", "safety/station_keeping"]
    bad = [(c.id, str(c.verdict), c.reason) for c in claims if c.verdict is not ClaimVerdict.PROVED]
    assert not bad
    assert sum(len(c.used) for c in claims) >= 10


UNSUPPORTED = {
    "pi": sympy.Lt(x, sympy.pi, evaluate=False),
    "cos": sympy.Le(sympy.cos(x), 1, evaluate=False),
    "sqrt-of-variable": sympy.Implies(x >= 0, sympy.Ge(sympy.sqrt(x), 0, evaluate=False)),
    "division": sympy.Implies(x > 0, sympy.Gt(1 / x, 0, evaluate=False)),
    "sin-squared": sympy.Eq(sympy.sin(x) ** 2 + sympy.cos(x) ** 2, 1, evaluate=False),
}


@pytest.mark.parametrize("name", sorted(UNSUPPORTED))
def test_unsupported_constructs_are_unknown(backend, name):
    r = backend.check(_ob(UNSUPPORTED[name], name=name), TIMEOUT_S)
    assert r.verdict is Verdict.UNKNOWN, (r.verdict, r.reason)
    assert "unsupported" in r.reason


# valid, but slow for every backend here: 6 variables, degree 6 (z3 > 3 s, cvc5 > 60 s,
# QEPCAD > 3 s on the CI machine)
SLOW = sympy.Implies(sympy.And(x**2 + y**2 + z**2 + w**2 + u**2 + v**2 <= 1, x*y*z*w*u*v > 0),
                     x*y + z*w + u*v + x*z*u*y*w*v <= 2)


def test_a_timeout_is_unknown(backend):
    limit = 0.3         # QEPCAD B's own limit is in whole seconds: 1 s
    start = time.perf_counter()
    r = backend.check(_ob(SLOW, name="slow"), limit)
    took = time.perf_counter() - start
    assert r.verdict is Verdict.UNKNOWN, (r.verdict, r.reason)
    assert "timeout" in r.reason.lower() or "time" in r.reason.lower(), r.reason
    assert took < limit + 5.0, f"{backend.name} took {took:.1f}s on a {limit}s limit"


class _Fake:
    """A backend with a fixed answer (to test the combination, not arithmetic)."""

    def __init__(self, name, verdict, counterexample=None):
        self.name = name
        self.verdict = verdict
        self.counterexample = counterexample

    def available(self):
        return True

    def check(self, ob, timeout_s):
        return Result(ob.id, self.name, self.verdict, self.counterexample, "fake", 0.0)


def test_disagreement_is_an_error_naming_the_backends(backend):
    false_claim = next(c for c in CASES if c.name == "impl-measure-zero").obligation()
    [r] = discharge([false_claim], [_Fake("yes-man", Verdict.PROVED), backend], TIMEOUT_S)
    assert r.verdict is Verdict.ERROR
    assert "disagree" in r.reason and "yes-man" in r.reason and backend.name in r.reason

    true_claim = next(c for c in CASES if c.name == "impl-motzkin").obligation()
    liar = _Fake("liar", Verdict.REFUTED, {"x": sympy.Integer(1), "y": sympy.Integer(1),
                                           "z": sympy.Integer(1)})
    [r] = discharge([true_claim], [backend, liar], TIMEOUT_S)
    assert r.verdict is Verdict.ERROR and "liar" in r.reason and backend.name in r.reason


def test_combination_needs_a_proof_and_no_refutation():
    ob = _ob(x**2 >= 0)
    unknown = _Fake("u", Verdict.UNKNOWN)
    proved = _Fake("p", Verdict.PROVED)
    assert combine(ob, [unknown.check(ob, 1), proved.check(ob, 1)]).verdict is Verdict.PROVED
    assert combine(ob, [unknown.check(ob, 1), unknown.check(ob, 1)]).verdict is Verdict.UNKNOWN
    err = _Fake("e", Verdict.ERROR)
    assert combine(ob, [proved.check(ob, 1), err.check(ob, 1)]).verdict is Verdict.ERROR


# -- proof search on every backend: true invariants proved, false ones never ------------------------

class _OneBackend:
    """Decides obligations with one backend, in this process."""

    def __init__(self, backend):
        self.backend = backend

    def decide(self, obligations):
        return [self.backend.check(ob, TIMEOUT_S) for ob in obligations]


@pytest.mark.parametrize("backend, case", backend_params(
    INVARIANCE_CASES, slow_on_costly=lambda c: c.name in SLOW_INVARIANCE_ON_COSTLY_BACKENDS,
    ids=[c.name for c in INVARIANCE_CASES]), indirect=["backend"])
def test_invariance_case(backend, case):
    from stationkeep_cli.obligation import Provenance
    from stationkeep_cli.prove.invariance import ODE, invariance_plan
    from stationkeep_cli.prove.plans import drive
    field, domain, inv = case.parsed()
    out = drive(invariance_plan(ODE(field, domain), inv, prefix=f"case/{case.name}",
                                provenance=Provenance("soundness")), _OneBackend(backend))
    if not case.valid:
        assert not out.proved, f"{backend.name} proved the false {case.name} by {out.rule}"
        return
    if backend.name in ("z3", "cvc5"):
        assert out.proved, (backend.name, out.failure_text())
    if out.proved:
        assert all(a.result.verdict is Verdict.PROVED for a in out.attempts if a.used)
    else:   # QEPCAD B may run out of time on the LZZ conditions: unknown, never refuted
        assert out.unknown, (backend.name, out.failure_text())
