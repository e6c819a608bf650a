"""Reachability: the SP-exit chain and Theorem 2 prove on the default spec; the paper's exact
formulation is refused with the failing premise and the state; false variants are refuted
with exact counterexamples."""
from __future__ import annotations

import pytest
import sympy

from stationkeep_cli.backends.base import Verdict, falsifies
from stationkeep_cli.backends.z3backend import Z3Backend
from stationkeep_cli.errors import SpecError
from stationkeep_cli.spec.model import build_model
from stationkeep_cli.obligations import build_obligations, build_theorems
from stationkeep_cli.maths.lie import atoms_nnf
from stationkeep_cli.obligations.angles import AngleTranslator
from stationkeep_cli.obligation import Obligation, Provenance
from stationkeep_cli.obligations.reach import lemma_summaries
from stationkeep_cli.resources import data_dir
from stationkeep_cli.spec.loader import load_spec, load_spec_text

from cases import BLOWUP, SPEC_CASES
from spectext import default_text, mutate

Z3 = Z3Backend()


def theorem_verdict(theorem, obligations, results):
    """A theorem's verdict from its obligations (what the report does): PROVED when every
    obligation it covers is proved and it rests on no assumption ("conditional" otherwise),
    REFUTED only through ``refuted_by``, else UNKNOWN."""
    mine = [(ob, r) for ob, r in zip(obligations, results) if theorem.covers(ob.id)]
    if not mine:
        return Verdict.UNKNOWN
    worst = max(r.verdict for _, r in mine)
    if worst is Verdict.REFUTED and not any(
            r.verdict is Verdict.REFUTED and ob.id in theorem.refuted_by for ob, r in mine):
        return Verdict.UNKNOWN
    if worst is Verdict.PROVED and theorem.assumptions:
        return "conditional"
    return worst


def run(model, prefix="reachability/"):
    return {ob.id: (ob, Z3.check(ob, 30)) for ob in build_obligations(model, (prefix,))}


def model_of(text, name="m.yaml"):
    return build_model(load_spec_text(text, name))


@pytest.fixture(scope="module")
def default(default_model):
    model = default_model                      # tests/conftest.py: its obligations built once
    obs = build_obligations(model)
    results = [Z3.check(ob, 30) for ob in obs]
    return model, obs, results


# -- the default spec ------------------------------------------------------------------------

def test_default_proves_the_chain_and_theorem_2(default):
    model, obs, results = default
    bad = [(ob.id, r.verdict, r.reason) for ob, r in zip(obs, results)
           if r.verdict is not Verdict.PROVED]
    assert not bad
    theorems = {t.id: t for t in build_theorems(model)}
    for tid in ("reachability/reach1", "reachability/reach2", "reachability/reach3",
                "reachability"):
        assert theorem_verdict(theorems[tid], obs, results) is Verdict.PROVED


def test_default_obligation_ids(default):
    _model, obs, _results = default
    ids = {ob.id for ob in obs if ob.id.startswith("reachability/")}
    for lemma in ("reach1", "reach2", "reach3"):
        for premise in ("progress", "init", "invariance/inward", "invariance/closed", "domain",
                        "exit/reached", "exit/entered", "angle-branch"):
            assert f"reachability/{lemma}/{premise}" in ids
    for link in ("coverage", "link-R1-reach1", "handover-reach1-R2", "link-R2-reach2",
                 "handover-reach2-R3", "link-R3-reach3", "handover-reach3-R4"):
        assert f"reachability/chain/{link}" in ids
    assert "reachability/theorem" in ids
    # no lift premise without a domain override
    assert not any(i.endswith("/lift") for i in ids)


def test_every_reachability_obligation_is_polynomial(default):
    _model, obs, _results = default
    for ob in obs:
        if ob.id.startswith("reachability/"):
            assert not ob.closed_formula.has(sympy.pi, sympy.cos, sympy.sin), ob.id
            assert not any(s.name == "phi" for s in ob.closed_formula.free_symbols), ob.id


def test_time_bounds_and_existence_assumptions(default):
    model, _obs, _results = default
    theorems = {t.id: t for t in build_theorems(model)}
    assert "p(x0)/epsilon = sqrt(2)*d0" in theorems["reachability/reach1"].rule
    assert "p(x0)/epsilon = sqrt(2)*d0" in theorems["reachability/reach3"].rule
    assert "-2*phi0 + 7*pi/2" in theorems["reachability/reach2"].rule
    # existence of solutions is discharged (reachability/<lemma>/existence/*): no assumption
    for tid in ("reachability/reach1", "reachability/reach2", "reachability/reach3"):
        assert theorems[tid].assumptions == ()
        assert "existence/*" in theorems[tid].rule
        assert theorems[tid].covers(f"{tid}/existence/bound-e")
    assert "<{x' = f_proportional & 2*g >= s & d > 0}> (2*g = s & 2*h = s)" in \
        theorems["reachability/reach1"].statement
    # Theorem 2: nothing assumed; the angle's range and the abstraction links are hypotheses
    # of the statement (abstraction/* shows they persist)
    t2 = theorems["reachability"]
    assert t2.assumptions == ()
    assert t2.statement.startswith("(0 <= phi & phi < 2*pi & g = cos(phi) & h = sin(phi) & "
                                   "e = 1/d) & 0 < phi & phi < 2*pi & coherence -> <")
    assert t2.covers("abstraction/g") and t2.covers("reachability/reach2/existence/integral-1")


EXISTENCE = {
    # lemma: {premise: the claim on S}; g, h on the circle, d' = -g, then e = 1/d bounded
    # where a certificate stays away from 0: d*h (Darboux, cofactor -g) in the proportional
    # mode, V = d^2 + 2*d*h (a first integral, V > 0 on S) in the turn mode
    # (|d'| = |g| <= 1 and the cofactor bound |-g| <= 1 are the premise bound-g itself)
    "reach1": {"bound-g": "g^2 <= 1", "bound-h": "h^2 <= 1",
               "darboux-1": "d*e*g*h - d*g*h - g*h = -d*g*h", "sign-1": "d*h > 0",
               "bound-e": "d^2*e^2*h^2 <= h^2"},
    "reach2": {"bound-g": "g^2 <= 1", "bound-h": "h^2 <= 1",
               "integral-1": "2*d*e*g*h - 2*g*h = 0", "sign-1": "d^2 + 2*d*h > 0",
               "bound-e": "d^4*e^2 + 4*d^3*e^2*h + 4*d^2*e^2*h^2 <= d^2 + 4*d*h + 4*h^2"},
    "reach3": {"bound-g": "g^2 <= 1", "bound-h": "h^2 <= 1",
               "darboux-1": "d*e*g*h - d*g*h - g*h = -d*g*h", "sign-1": "d*h < 0",
               "bound-e": "d^2*e^2*h^2 <= h^2"},
}


def test_existence_premises_of_the_default(default):
    """Every variable is bounded on each staging set within finite time: the premises are the
    Lemma-sized facts of issue 15 (circle, |d'| <= 1, Groenwall on d*h, the integral V), each an
    obligation under S, and every one is proved."""
    model, obs, results = default
    by_id = {ob.id: (ob, r) for ob, r in zip(obs, results)}
    for lemma, premises in EXISTENCE.items():
        pre = f"reachability/{lemma}/existence/"
        assert {i[len(pre):] for i in by_id if i.startswith(pre)} == set(premises)
        for name, claim in premises.items():
            ob, r = by_id[pre + name]
            assert r.verdict is Verdict.PROVED, (ob.id, r.reason)
            assert ob.kind == "existence" and ob.assumptions == ()
            assert isinstance(ob.formula, sympy.Implies)
            expected = model.formula(claim, "test")
            assert sympy.simplify(atoms_nnf(ob.formula.args[1]).lhs
                                  - atoms_nnf(expected).lhs) == 0, ob.id
            assert type(atoms_nnf(ob.formula.args[1])) is type(atoms_nnf(expected)), ob.id
    s = lemma_summaries(model)
    assert "phi' = e*h + 1 is a polynomial in bounded variables" in s["reach2"]["existence_proof"].text()
    text = s["reach1"]["existence_proof"].text()
    assert "|d*h|(t) >= |d*h|(0)*exp(-t)" in text
    assert "|d'| <= 1 on S (existence/bound-g)" in text
    assert "with |-g| <= 1 (existence/bound-g)" in text


def test_no_bound_where_a_solution_really_blows_up(default):
    """reach1 from h >= 0 instead of h > 0 takes in the special case h = 0, g = 1, where
    d' = -1 and e = 1/d blows up at t = d0 (before the target is reached): d*h may vanish,
    nothing else bounds e, so the existence assumption stays (and names e)."""
    text = mutate(default_text(), "from: s < 2*g & h > 0, to:", "from: s < 2*g & h >= 0, to:")
    model = model_of(text)
    theorems = {t.id: t for t in build_theorems(model)}
    ids = [ob.id for ob in build_obligations(model, ("reachability/reach1/existence/",))]
    assert ids == []
    (assumption,) = theorems["reachability/reach1"].assumptions
    assert "exist on [0, sqrt(2)*d0]" in assumption and "no bound found on S for" in assumption
    assert "e" in assumption.split("no bound found on S for")[1]


def test_special_case_phi_zero(default):
    _model, obs, results = default
    by_id = {ob.id: (ob, r) for ob, r in zip(obs, results)}
    pre = "reachability/special/"
    assert by_id[pre + "turn/excluded"][1].verdict is Verdict.PROVED
    for part in ("invariant/inward", "invariant/closed", "no-goal", "rate-d"):
        assert by_id[pre + "proportional/" + part][1].verdict is Verdict.PROVED
    rate = by_id[pre + "proportional/rate-d"][0].description
    assert "d' = -1" in rate and "t = d0" in rate and "blow" in rate
    assert "h is Darboux" in by_id[pre + "proportional/invariant/inward"][0].description
    theorems = {t.id: t for t in build_theorems(_model)}
    special = theorems["reachability/special"]
    assert theorem_verdict(special, obs, results) is Verdict.PROVED
    assert "[{" in special.statement and "!(d^2 + 2*d*h <= 0)" in special.statement
    # Theorem 2 does not rest on the special case
    assert not theorems["reachability"].covers("reachability/special/turn/excluded")


# -- the paper's exact formulation -----------------------------------------------------------

@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_paper_spec_is_refused_with_premise_and_state():
    path = data_dir("models").joinpath("station_keeping_paper.yaml")
    model = build_model(load_spec(str(path)))
    obs = build_obligations(model)
    results = {ob.id: (ob, Z3.check(ob, 30)) for ob in obs}
    failed = {i for i, (_ob, r) in results.items() if r.verdict is not Verdict.PROVED}
    assert failed == {"reachability/reach1/exit/reached", "reachability/reach2/exit/entered"}
    s2 = sympy.sqrt(2) / 2
    # lemma 1: the flow leaves S on 2g = s (at phi = pi/4), outside the strict domain 2g > s
    ob, r = results["reachability/reach1/exit/reached"]
    assert r.verdict is Verdict.REFUTED and falsifies(ob, r.counterexample)
    assert (r.counterexample["g"], r.counterexample["h"]) == (s2, s2)
    # lemma 2: at phi = 7*pi/4 the turn mode enters the target 2g > s and leaves its domain
    ob, r = results["reachability/reach2/exit/entered"]
    assert r.verdict is Verdict.REFUTED and falsifies(ob, r.counterexample)
    assert (r.counterexample["g"], r.counterexample["h"]) == (s2, -s2)
    theorems = {t.id: t for t in build_theorems(model)}
    order = [ob for ob in obs]
    res = [results[ob.id][1] for ob in order]
    assert theorem_verdict(theorems["safety/station_keeping"], order, res) is Verdict.PROVED
    assert theorem_verdict(theorems["reachability/reach3"], order, res) is Verdict.PROVED
    # the SP proof fails (premise and state above); that does not show the statement false
    assert theorem_verdict(theorems["reachability"], order, res) is Verdict.UNKNOWN



def test_the_printed_sp_rule_rejects_the_paper_lemmas_too():
    """The paper's printed SP (invariance under !(H & XT), no exit premise) is not what lets
    lemmas 1 and 2 through: with the strict domain its invariance premise fails, at the same
    states as SP-exit's exit premise (g = h = s/2 for lemma 1, (s/2, -s/2) for lemma 2)."""
    from stationkeep_cli.maths.lie import atoms_nnf
    from stationkeep_cli.maths.lzz import invariance_conditions
    from stationkeep_cli.obligation import Obligation, Provenance
    from stationkeep_cli.obligations.flows import mode_flow

    path = data_dir("models").joinpath("station_keeping_paper.yaml")
    model = build_model(load_spec(str(path)))
    s2 = sympy.sqrt(2) / 2
    for lemma, gh in (("reach1", (s2, s2)), ("reach2", (s2, -s2))):
        data = model.spec.data["reachability"]["lemmas"][lemma]
        mode = model.modes[data["mode"]]
        S = sympy.And(model.formula(data["from"], "from"), model.coherence)
        XT = model.formula(data["to"], "to")
        domain = atoms_nnf(sympy.Not(sympy.And(mode.domain, XT)))
        verdicts = []
        for cond in invariance_conditions(mode_flow(model, mode), S, domain):
            ob = Obligation("printed", cond, "", Provenance("test"), "lzz",
                            context=model.constant_facts)
            r = Z3.check(ob, 30)
            verdicts.append(r.verdict)
            if r.verdict is Verdict.REFUTED:
                assert (r.counterexample["g"], r.counterexample["h"]) == gh
        assert Verdict.REFUTED in verdicts

# -- false variants of the default -----------------------------------------------------------

VARIANTS = [
    ("epsilon 1 in reach1", "progress: d, epsilon: s/2}\n    reach2",
     "progress: d, epsilon: 1}\n    reach2", "reachability/reach1/progress"),
    ("progress -d in reach3", "to: d^2 + 2*d*h <= 0, progress: d,",
     "to: d^2 + 2*d*h <= 0, progress: -d,", "reachability/reach3/progress"),
    ("progress 3*pi/2 - phi in reach2", "progress: 7*pi/4 - phi", "progress: 3*pi/2 - phi",
     "reachability/reach2/progress"),
    ("R1 narrowed to phi < pi/6", "R1: 0 < phi & phi < pi/4", "R1: 0 < phi & phi < pi/6",
     "reachability/chain/coverage"),
]


@pytest.fixture(scope="module")
def false_variants():
    """One spec with every false variant (each in its own lemma or the chain, so each premise
    sees only its own change): one reachability build instead of one per variant."""
    text = default_text()
    for _what, old, new, _refuted in VARIANTS:
        text = mutate(text, old, new)
    model = model_of(text)
    return {ob.id: (ob, Z3.check(ob, 30)) for ob in build_obligations(model)
            if ob.id in {v[3] for v in VARIANTS}}


@pytest.mark.parametrize("what, old, new, refuted", VARIANTS, ids=[v[0] for v in VARIANTS])
def test_false_variant_is_refuted(false_variants, what, old, new, refuted):
    ob, r = false_variants[refuted]
    assert r.verdict is Verdict.REFUTED, (what, r.reason)
    assert falsifies(ob, r.counterexample) is True
    cex = r.counterexample
    if what.startswith("R1 narrowed"):
        # the gap pi/6 <= phi < pi/4: (g, h) on the circle with 2g > s and 2h < s, h > 0
        g, h = cex["g"], cex["h"]
        assert sympy.simplify(g ** 2 + h ** 2 - 1) == 0 and h > 0
        assert g <= sympy.sqrt(3) / 2 and g > sympy.sqrt(2) / 2
    if what.startswith("progress 3*pi/2"):
        # a state of S beyond 3*pi/2: h < 0 and g > 0 (phi in (3*pi/2, 7*pi/4])
        assert cex["h"] < 0 and cex["g"] > 0


def test_staging_left_through_the_domain_boundary_outside_the_target_is_rejected():
    """reach3 from the whole proportional region (not only h < 0): at phi = pi/4 with d < 1 the
    flow leaves S through 2g = s, outside the target: invariance under !XT must fail."""
    text = mutate(default_text(), "from: s <= 2*g & h < 0 & d^2 + 2*d*h > 0",
                  "from: s <= 2*g & d^2 + 2*d*h > 0")
    results = run(model_of(text), "reachability/reach3/invariance/")
    ob, r = results["reachability/reach3/invariance/inward"]
    assert r.verdict is Verdict.REFUTED and falsifies(ob, r.counterexample)
    s2 = sympy.sqrt(2) / 2
    assert (r.counterexample["g"], r.counterexample["h"]) == (s2, s2)
    assert r.counterexample["d"] < 1


# -- options -----------------------------------------------------------------------------------

MISSING_EPSILON_1 = ("progress: d, epsilon: s/2}\n    reach2", "progress: d}\n    reach2")
MISSING_EPSILON_2 = ("progress: 7*pi/4 - phi, epsilon: 1/2}", "progress: 7*pi/4 - phi}")
ABSTRACTED_TERMS_3 = ("to: d^2 + 2*d*h <= 0, progress: d,",
                      "to: d^2 + 2*d*sin(phi) <= 0 & 1/d > 0, progress: d,")


@pytest.fixture(scope="module")
def true_variants():
    """One spec with the true variants of the default, each in its own lemma: no epsilon in
    reach1 and reach2, sin(phi) and 1/d in reach3's target (one reachability build)."""
    text = default_text()
    for old, new in (MISSING_EPSILON_1, MISSING_EPSILON_2, ABSTRACTED_TERMS_3):
        text = mutate(text, old, new)
    return model_of(text)


@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_missing_epsilon_is_the_exact_infimum(true_variants):
    model = true_variants
    results = run(model, "reachability/reach1/progress")
    ob, r = results["reachability/reach1/progress"]
    assert r.verdict is Verdict.PROVED
    assert "epsilon = s/2" in ob.description
    assert any("decided" in n for n in ob.notes)
    theorems = {t.id: t for t in build_theorems(model)}
    assert "sqrt(2)*d0" in theorems["reachability/reach1"].rule


@pytest.mark.slow
def test_missing_epsilon_with_angle_progress(true_variants):
    results = run(true_variants, "reachability/reach2/progress")
    ob, r = results["reachability/reach2/progress"]
    assert r.verdict is Verdict.PROVED and "epsilon = 1/2" in ob.description


@pytest.mark.slow
def test_staging_and_domain_overrides():
    text = mutate(default_text(), "to: d^2 + 2*d*h <= 0, progress: d, epsilon: s/2}",
                  "to: d^2 + 2*d*h <= 0, progress: d, epsilon: s/2, "
                  "staging: s <= 2*g & h < 0 & d^2 + 2*d*h > 0 & d^2 + 2*d*h < 10, "
                  "domain: d > 0 & 2*g >= s & h <= 0}")
    # in the same spec (one build), reach1 (same mode) gets a domain larger than the mode's
    text = mutate(text, "progress: d, epsilon: s/2}\n    reach2",
                  "progress: d, epsilon: s/2, domain: d > 0}\n    reach2")
    # the staging set adds V < 10, which X0 does not give: init must fail; the domain lifts
    model = model_of(text)
    results = run(model, "reachability/reach3/")
    assert results["reachability/reach3/lift"][1].verdict is Verdict.PROVED
    assert results["reachability/reach3/init"][1].verdict is Verdict.REFUTED
    assert results["reachability/reach3/invariance/inward"][1].verdict is Verdict.PROVED
    # a domain larger than the mode's cannot be lifted to alpha
    ob, r = run(model, "reachability/reach1/lift")["reachability/reach1/lift"]
    assert r.verdict is Verdict.REFUTED and falsifies(ob, r.counterexample)


def test_no_reachability_block_no_obligations():
    text = default_text()
    start = text.index("reachability:")
    end = text.index("  goal: R4\n") + len("  goal: R4\n")
    model = model_of(text[:start] + text[end:])
    assert not [ob for ob in build_obligations(model) if ob.id.startswith("reachability")]
    assert not [t for t in build_theorems(model) if t.id.startswith("reachability")]


@pytest.mark.parametrize("old, new, message", [
    ("progress: d, epsilon: s/2}\n    reach2", "progress: d, epsilon: s/2, speed: 1}\n    reach2",
     "unknown key 'speed'"),
    ("reach1: {mode: proportional", "reach1: {mode: sideways", "unknown mode 'sideways'"),
    ("- {region: R3, lemma: reach3, next: R4}", "- {region: R3, lemma: reach3, next: R2}",
     "cycle"),
    ("    - {region: R3, lemma: reach3, next: R4}\n", "", "neither the goal nor the start"),
    ("R1: 0 < phi & phi < pi/4", "R1: 0 < phi^2 & phi < pi/4", "a*phi + b"),
    ("R1: 0 < phi & phi < pi/4", "R1: 0 < phi & phi < 1/4", "rational multiple of pi"),
    ("epsilon: 1/2}", "epsilon: d}", "epsilon must be a constant"),
    ("goal: R4", "goal: R9", "goal 'R9'"),
    ("to: d^2 + 2*d*h <= 0, progress: d,", "to: 1/(d + 1) <= 0, progress: d,",
     "1/(d + 1) is not polynomial in the state"),
    ("to: d^2 + 2*d*h <= 0, progress: d,", "to: d^2 + 2*d*h <= 0, progress: d + 1/g,",
     "progress: d + 1/g is not polynomial in the state"),
])
def test_spec_errors(old, new, message):
    with pytest.raises(SpecError) as err:
        build_obligations(model_of(mutate(default_text(), old, new)))
    assert message in str(err.value)
    assert err.value.line is not None


# -- the angle translation ---------------------------------------------------------------------

@pytest.mark.slow
def test_angle_translation_is_exact_on_the_circle():
    """phi ~ c for thresholds c = k*pi/4, pi/6, pi/7 and two outside the range, checked at
    phi = j*pi/4 and j*pi/6 with (g, h) = (cos phi, sin phi), exactly."""
    model = build_model(load_spec())
    T = AngleTranslator(model)
    phi, g, h, s = (model.symbols[n] for n in ("phi", "g", "h", "s"))
    env_consts = {s: sympy.sqrt(2)}
    samples = sorted({j * sympy.pi / 4 for j in range(8)} | {j * sympy.pi / 6 for j in range(12)},
                     key=lambda a: float(a))
    points = [(a, {g: sympy.cos(a), h: sympy.sin(a)}) for a in samples]
    for c in [*[k * sympy.pi / 4 for k in range(0, 9)], sympy.pi / 6, sympy.pi / 7,
              -sympy.pi / 4, 9 * sympy.pi / 4]:
        for op in ("<", "<=", ">", ">=", "==", "!="):
            atom = sympy.core.relational.Relational(phi, c, op)
            tr = T.translate(atom)
            assert not tr.has(sympy.pi) and phi not in tr.free_symbols
            env = dict(env_consts)
            env.update({sym: value for (sym, _f, value) in T.fresh.values()})
            for angle, gh in points:
                expected = bool(sympy.core.relational.Relational(angle, c, op))
                got = _truth(tr, {**env, **gh})
                assert got == expected, (op, c, angle, tr)


def _sign(value) -> int:
    """Exact sign of an algebraic number: zero by its minimal polynomial, else by 60 digits."""
    value = sympy.expand(value)
    if value.is_Rational:
        return int(sympy.sign(value))
    approx = sympy.N(value, 60)
    if abs(approx) > sympy.Float("1e-40"):
        return 1 if approx > 0 else -1
    x = sympy.Dummy("x")
    assert sympy.minimal_polynomial(value, x) == x      # really zero
    return 0


def _truth(f, env) -> bool:
    if f in (sympy.true, sympy.false):
        return bool(f)
    if isinstance(f, sympy.And):
        return all(_truth(a, env) for a in f.args)
    if isinstance(f, sympy.Or):
        return any(_truth(a, env) for a in f.args)
    if isinstance(f, sympy.Not):
        return not _truth(f.args[0], env)
    sg = _sign((f.lhs - f.rhs).xreplace(env))
    return {"==": sg == 0, "!=": sg != 0, "<": sg < 0, "<=": sg <= 0, ">": sg > 0,
            ">=": sg >= 0}[f.rel_op]


# -- KeYmaera X entries ------------------------------------------------------------------------

def test_reach_entries_parse_and_state_the_lemmas(default):
    from stationkeep_cli.kyx.parser import parse_archive
    from stationkeep_cli.render.reach import render_reach_entries

    model, obs, _results = default
    text = render_reach_entries(model, obs)
    archive = parse_archive(text, file="reach.kyx")
    names = [e.name for e in archive.entries]
    assert names == [f"station_keeping: reachability {x}" for x in
                     ("reach1", "reach1 invariance", "reach2", "reach2 invariance", "reach3",
                      "reach3 invariance", "theorem")]
    import re
    problems = re.findall(r"Problem\n(.*?)\nEnd\.", text, flags=re.S)
    assert len(problems) == 7 and not any(re.search(r"\bpi\b|cos|sin", p) for p in problems)
    assert "Checked locally only" in text and "angle-branch" in text
    with_qe = parse_archive(render_reach_entries(model, obs, include_qe=True), file="r.kyx")
    assert {e.name for e in with_qe.entries} >= {ob.id for ob in obs
                                                  if ob.id.startswith("reachability/")}
    # existence: discharged, each premise a Lemma entry; no lemma comment assumes it
    assert "Assumes:" not in text and "under the existence assumption" not in text
    for lemma in ("reach1", "reach2", "reach3"):
        assert (f"by the Lemma entries reachability/{lemma}/existence/ *" in text)
    assert "reachability/reach1/existence/bound-e" in {e.name for e in with_qe.entries}


def test_reach_entries_of_a_spec_without_safety_state_the_premises_and_the_assumption():
    from stationkeep_cli.kyx.parser import parse_archive
    from stationkeep_cli.render import render_archives, self_check

    model = model_of(BLOWUP, "blowup.yaml")
    obs = build_obligations(model)
    (name, text), = render_archives(model, obs).items()
    self_check(name, text, model, obs)          # parses, re-prints, matches the obligations
    names = {e.name for e in parse_archive(text, file=name).entries}
    assert {ob.id for ob in obs} <= names       # every premise is a Lemma entry
    assert "Assumes: solutions of mode only from X0 exist on [0, 2 - y0]" in text
    assert "under the existence assumption" in text


# -- existence of solutions: a spec that really blows up (issue 15) --------------------------

@pytest.mark.parametrize("case", SPEC_CASES, ids=[c.name for c in SPEC_CASES])
def test_spec_cases_are_never_proved(case):
    """Every other SP premise of the blow-up spec is proved; the existence of solutions is not
    (x' = x^2 from x = 1 ends at t = 1, before y reaches 2), so the lemma and Theorem 2 keep
    their assumption and no existence premise is emitted."""
    model = model_of(case.text, f"{case.name}.yaml")
    obs = build_obligations(model)
    results = [Z3.check(ob, 30) for ob in obs]
    theorems = {t.id: t for t in build_theorems(model)}
    claim = theorems[case.claim]
    mine = [(ob, r) for ob, r in zip(obs, results) if claim.covers(ob.id)]
    assert mine and all(r.verdict is Verdict.PROVED for _ob, r in mine)
    assert not any("/existence/" in ob.id for ob in obs)
    (assumption,) = claim.assumptions
    assert "exist on [0, 2 - y0]" in assumption and "no bound found on S for x" in assumption
    assert theorem_verdict(claim, obs, results) == "conditional"
    assert theorem_verdict(theorems["reachability"], obs, results) == "conditional"
    # the claim is false: from x = 1, y = 0 the solution x = 1/(1 - t) has no limit at t = 1,
    # where y = 1 < 2 (checked on the closed form, exactly)
    t = sympy.Symbol("t")
    x = 1 / (1 - t)
    assert sympy.simplify(sympy.diff(x, t) - x ** 2) == 0 and x.subs(t, 0) == 1
    assert sympy.limit(x, t, 1, "-") is sympy.oo


def test_spec_cases_are_conditional_in_the_claims_report(case=SPEC_CASES[0]):
    """End to end through the claim verdicts: conditional, never proved."""
    from stationkeep_cli.prove.claims import ClaimVerdict
    from stationkeep_cli.prove.plans import drive
    from stationkeep_cli.prove.spec_claims import model_plan

    class InProcess:
        def decide(self, obligations):
            return [Z3.check(ob, 30) for ob in obligations]

    model = model_of(case.text, f"{case.name}.yaml")
    claims = {c.id: c for c in drive(model_plan(model), InProcess())}
    for cid in (case.claim, "reachability"):
        assert claims[cid].verdict is ClaimVerdict.CONDITIONAL, (cid, claims[cid].verdict)


def test_existence_bounds_for_a_linear_and_a_rotating_field():
    """Bounds the rules must find (true) and must not invent (false): a rotation x' = -y,
    y' = x is affine (Groenwall); x' = 1 + x^2 (tan, blows up at pi/2) from x >= 0 is not,
    although its progress 2 - t falls at rate 1 -- no bound, the assumption stays."""
    rot = BLOWUP.replace("name: blowup", "name: rot").replace(
        "variables: {x: {}, y: {}}", "variables: {x: {}, y: {}, t: {}}").replace(
        "dynamics: {x: x^2, y: 1}", "dynamics: {x: -y, y: x, t: 1}").replace(
        "x >= 1 & y <= 2", "t <= 2").replace("x >= 1 & y < 2", "t < 2").replace(
        "y >= 2", "t >= 2").replace("2 - y", "2 - t")
    model = model_of(rot, "rot.yaml")
    (t,) = [th for th in build_theorems(model) if th.id == "reachability/go"]
    assert t.assumptions == ()
    tan = rot.replace("name: rot", "name: tan").replace("dynamics: {x: -y, y: x, t: 1}",
                                                        "dynamics: {x: 1 + x^2, y: 0, t: 1}")
    tan = tan.replace("from: t < 2", "from: t < 2 & x >= 0")
    model = model_of(tan, "tan.yaml")
    (t,) = [th for th in build_theorems(model) if th.id == "reachability/go"]
    (assumption,) = t.assumptions
    assert "no bound found on S for x" in assumption


# -- reachability input (issue 11 item 14) ---------------------------------------------------

@pytest.mark.parametrize("epsilon, message", [
    ("0", "epsilon must be > 0"), ("-1/2", "epsilon must be > 0"),
    ("s - sqrt(2)", "epsilon must be > 0 (SP's rate: p' <= -epsilon), found s - sqrt(2) = 0"),
    ("1/(s^2 - 2)", "division by s^2 - 2, which is 0 for the spec's constants"),
    ("1/0", "division by zero"),
])
def test_epsilon_must_be_positive(epsilon, message):
    text = mutate(default_text(), "progress: d, epsilon: s/2}\n    reach2",
                  f"progress: d, epsilon: {epsilon}}}\n    reach2")
    with pytest.raises(SpecError) as err:
        build_obligations(model_of(text))
    assert message in str(err.value)
    assert err.value.line == default_text().splitlines().index(
        next(ln for ln in default_text().splitlines() if "reach1: {" in ln)) + 1


def test_epsilon_zero_is_one_line_exit_2_on_the_command_line(tmp_path):
    from click.testing import CliRunner
    from stationkeep_cli.cli import cli

    spec = tmp_path / "eps.yaml"
    spec.write_text(BLOWUP.replace("epsilon: 1}", "epsilon: 0}"), encoding="utf-8")
    r = CliRunner().invoke(cli, ["check", str(spec)])
    assert r.exit_code == 2, r.output
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{spec}:8: error: ") and "> 0" in err[0]
    assert "Traceback" not in r.output + r.stderr


def test_yaml_booleans_are_formulas_in_reachability_as_in_safety():
    """to: false (YAML's boolean) is the formula false, read by the same reader as safety's."""
    text = BLOWUP.replace("to: y >= 2,", "to: false,").replace("B: y >= 2", "B: false")
    model = model_of(text)
    obs = {ob.id: ob for ob in build_obligations(model)}
    ob = obs["reachability/go/init"]
    r = Z3.check(ob, 30)
    assert r.verdict is Verdict.PROVED          # X0 & !false -> S
    ob = obs["reachability/go/progress"]
    assert Z3.check(ob, 30).verdict is Verdict.PROVED
    text = BLOWUP.replace("generic: x >= 1 & y <= 2", "generic: true")
    assert "reachability/chain/coverage" in {o.id for o in build_obligations(model_of(text))}
    with pytest.raises(SpecError) as err:
        build_obligations(model_of(BLOWUP.replace("to: y >= 2,", "to: 3,")))
    assert "expected a" in str(err.value) and err.value.line == 8


def _existence(field, S, darboux=None):
    from stationkeep_cli.obligations.existence import find_existence_proof
    from stationkeep_cli.obligations.reach import _unsat

    syms = sorted(set(field), key=lambda x: x.name)
    S = atoms_nnf(S)
    return find_existence_proof(field, syms, {}, S, unsat=lambda f: _unsat(sympy.And(S, f),
                                                                             sympy.true),
                                darboux=darboux)


@pytest.mark.parametrize("what, rhs, S, complete", [
    # true: bounded
    ("disc atom bounds x", {"x": "x^2", "y": "1"}, "x^2 + y^2 <= 4", True),
    ("box atoms bound x", {"x": "x^2"}, "x >= 1 & x < 3", True),
    ("linear in x with bounded coefficient", {"x": "x*y", "y": "1"}, "y > 0", True),
    ("reciprocal of a decaying Darboux d", {"d": "-d", "e": "e^2*d"}, "d*e = 1 & d > 0", True),
    ("... of any sign", {"d": "-d", "e": "e^2*d"}, "d*e = 1", True),
    # false: the solution really blows up, no bound may be found
    ("x' = x^2", {"x": "x^2", "y": "1"}, "x >= 1 & y < 2", False),
    ("e = 1/d with d' = -1", {"d": "-1", "e": "e^2"}, "d*e = 1 & d > 0", False),
    ("x' = 1 + x^2", {"x": "1 + x^2"}, "x >= 0", False),
])
def test_existence_rules_on_small_fields(what, rhs, S, complete):
    syms = {n: sympy.Symbol(n, real=True) for n in "xyde"}
    from stationkeep_cli.spec.formula import FormulaContext, parse_formula, parse_term
    ctx = FormulaContext(symbols=syms, what="test")
    field = {syms[k]: sympy.expand(parse_term(v, ctx)) for k, v in rhs.items()}
    proof = _existence(field, parse_formula(S, ctx))
    assert proof.complete is complete, (what, proof.unbounded, proof.text())
    if complete:
        assert not proof.unbounded and proof.bounds
        # every premise holds on S (z3), so the deciders will prove them
        for p in proof.premises:
            ob = Obligation(f"t/{p.name}", sympy.Implies(parse_formula(S, ctx), p.claim), "",
                            Provenance("test"), "existence")
            assert Z3.check(ob, 30).verdict is Verdict.PROVED, (what, p.name, p.claim)
    else:
        assert proof.premises == () and proof.unbounded


def test_abstracted_terms_in_reachability_formulas_are_their_variables(default, true_variants):
    """sin(phi) and 1/d in a lemma's formulas are h and e (as in the dynamics): the same
    obligations as the default's (those of the module's fixture: built once)."""
    obs = {ob.id: ob for ob in build_obligations(true_variants, ("reachability/reach3/init",))}
    ref = {ob.id: (ob, r) for ob, r in zip(default[1], default[2])}
    ob = obs["reachability/reach3/init"]
    assert "sin" not in str(ob.formula) and "1/d" not in str(ob.formula)
    e = true_variants.symbols["e"]
    assert e in ob.formula.free_symbols
    assert Z3.check(ob, 30).verdict is Verdict.PROVED
    assert ref["reachability/reach3/init"][1].verdict is Verdict.PROVED


@pytest.mark.slow
def test_lzz_notes_do_not_depend_on_the_hash_seed():
    """The notes name polynomials in a fixed order (they were listed in set order)."""
    import os
    import subprocess
    import sys
    code = ("from stationkeep_cli.commands.support import load_model\n"
            "from stationkeep_cli.obligations import reachability_obligations\n"
            "for o in reachability_obligations(load_model(None)):\n"
            "    print(o.id, o.notes)\n")
    outs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": seed}).stdout
            for seed in ("1", "7")]
    assert "ideal-chain" in outs[0] and outs[0] == outs[1]


@pytest.mark.slow
def test_darboux_children_answer_as_the_builder_does_and_are_gone(monkeypatch):
    """The Darboux searches run in contained children beside the builder (start_darboux), one
    per mode: the obligations are those of the searches run in the builder itself, and no child
    is left."""
    import os

    from stationkeep_cli.backends.procs import descendants
    from stationkeep_cli.obligations.reach import ReachabilityBuilder, reachability_obligations
    started = []
    real = ReachabilityBuilder._start_next_darboux

    def spy(self):
        real(self)
        started.extend(self.children)
    monkeypatch.setattr(ReachabilityBuilder, "_start_next_darboux", spy)
    beside = reachability_obligations(build_model(load_spec()))
    assert sorted(set(started)) == ["proportional", "turn"] and not descendants(os.getpid())
    monkeypatch.setattr(ReachabilityBuilder, "start_darboux", lambda self: None)
    here = reachability_obligations(build_model(load_spec()))
    assert [(o.id, sympy.srepr(o.formula)) for o in beside] == \
        [(o.id, sympy.srepr(o.formula)) for o in here]
    assert any("/existence/" in o.id for o in here)
