"""A table of closed real-arithmetic claims with known truth, one or more per obligation kind
(after pysmt's ``examples.py``): the soundness suite runs every installed backend on each.

``formula`` and ``context`` are written in the spec's infix syntax over the symbols below (all
real); the meaning is ``forall <symbols>. context -> formula``.  ``valid`` is the truth of that
closed formula, established by hand (each false one says where it fails in ``note``).

The false claims are built to be hard to refute by accident: false only on a boundary (strict
vs non-strict), only at an irrational point (true for every rational x), only at a point of
measure zero, or only for the constant s = sqrt(2) given by its defining facts.

Kinds are the obligation builders' own: ``di-step``, ``darboux``, ``implication``, ``domain``,
``abstraction`` (safety, coherence) and ``progress``, ``lzz``, ``chain`` (reachability, issue 3).
The reachability premises are written as the plain formulas they are: SP premise 1 progress
``S -> p >= 0 & p' <= -eps`` (``progress``), 2 entry ``X0 & !XT -> S`` (``implication``), 3 LZZ
invariance ``S & H -> In_f(S)`` with the higher-order Lie derivatives spelt out (``lzz``), 4
domain ``X0 | S -> H`` (``domain``); chain coverage ``generic & coherence -> R1 | R2 | ...`` and
handover ``target -> next region`` (``chain``).  The case names say which premise they are.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy

from stationkeep_cli.obligation import Obligation, Provenance
from stationkeep_cli.spec.formula import FormulaContext, parse_formula, parse_term

NAMES = "x y z d e g h u s x1 x2".split()
SYMBOLS = {n: sympy.Symbol(n, real=True) for n in NAMES}
CTX = FormulaContext(symbols=SYMBOLS, what="case")

SQRT2 = "s^2 = 2 & s > 0"          # the spec's constant s = sqrt(2), as defining facts
COHERENT = "d*e = 1 & g^2 + h^2 = 1"  # the default spec's coherence (e = 1/d, (g, h) on a circle)


@dataclass(frozen=True)
class Case:
    name: str
    formula: str
    valid: bool
    kind: str
    context: str = "true"
    note: str = ""

    def obligation(self) -> Obligation:
        ctx = sympy.true if self.context == "true" else parse_formula(self.context, CTX)
        return Obligation(id=f"case/{self.name}", formula=parse_formula(self.formula, CTX),
                          description=self.note or self.formula,
                          provenance=Provenance("soundness", lemma=self.name), kind=self.kind,
                          context=ctx)


CASES = [
    # -- differential invariant premises: domain & coherence -> (invariant)' -----------------
    Case("di-contracting-disc", "x^2 + y^2 <= 1 -> 2*x*(-x) + 2*y*(-y) <= 0", True, "di-step"),
    Case("di-strict-positive", "x > 0 -> -x < 0", True, "di-step"),
    Case("di-strict-boundary", "x >= 0 -> -x < 0", False, "di-step",
         note="false only on the boundary x = 0"),
    Case("di-irrational", "y > 0 -> -(x^2 - 2)^2*y < 0", False, "di-step",
         note="false only at x = +-sqrt(2) (true for every rational x)"),
    Case("di-irrational-ok", "y > 0 -> -(x^2 - 2)^2*y <= 0", True, "di-step"),
    Case("di-turn-step", f"{COHERENT} & 2*g <= s & d > 0 -> 2*d*e*g*h - 2*g*h <= 0", True,
         "di-step", context=SQRT2, note="the default spec's turn-mode invariant step"),
    Case("di-proportional-step",
         f"{COHERENT} & 2*g >= s & d > 0 -> 2*d*e*g*h - 2*d*g*h - 2*d*g - 2*g*h <= 0",
         True, "di-step", context=SQRT2),
    Case("di-proportional-open-domain",
         f"{COHERENT} & 2*g >= -s & d > 0 -> 2*d*e*g*h - 2*d*g*h - 2*d*g - 2*g*h <= 0",
         False, "di-step", context=SQRT2, note="domain widened past g = 0: fails for g < 0"),
    Case("di-constant-sign", "2*g > s -> g > 0", True, "di-step", context=SQRT2),
    Case("di-constant-boundary", "2*g >= s -> 2*g > s", False, "di-step", context=SQRT2,
         note="false only at g = sqrt(2)/2"),

    # -- Darboux / coherence identities: p' = c*p ---------------------------------------------
    Case("darboux-default", "d*e^2*g - e*g = e*g*(d*e - 1)", True, "darboux"),
    Case("darboux-wrong-cofactor", "d*e^2*g - e*g = e*g*(d*e + 1)", False, "darboux",
         note="wrong sign in the cofactor"),
    Case("darboux-square", "x^2 - 2*x*y + y^2 = (x + y)^2", False, "darboux"),
    Case("darboux-needs-constant", "(x - s)*(x + s) = x^2 - 2", True, "darboux", context=SQRT2),
    Case("darboux-point-constant", "(x - s)*(x + s) = x^2 - 2", False, "darboux",
         context="s^3 = 2*s", note="false only at s = 0 (s = +-sqrt(2) satisfy it)"),
    Case("darboux-coherent", f"{COHERENT} -> e*g*(d*e) = e*g", True, "darboux"),

    # -- implications (init, post, chain links) ----------------------------------------------
    Case("impl-init", f"{COHERENT} & d^2 + 2*d*h <= 0 & d > 0 -> d^2 + 2*d*h <= 0", True,
         "implication", context=SQRT2),
    Case("impl-boundary", "x^2 <= 1 -> x < 1", False, "implication",
         note="false only at x = 1"),
    Case("impl-boundary-ok", "x^2 < 1 -> x < 1", True, "implication"),
    Case("impl-irrational", "x > 1 & x < 2 -> x^2 != 2", False, "implication",
         note="false only at x = sqrt(2)"),
    Case("impl-irrational-square", "(x^2 - 2)^2 > 0", False, "implication",
         note="false only at x = +-sqrt(2)"),
    Case("impl-irrational-constant", "x != s", False, "implication", context=SQRT2,
         note="false only at x = s = sqrt(2)"),
    Case("impl-measure-zero", "x^2 + y^2 > 0 | x + y != 0", False, "implication",
         note="false only at the origin"),
    Case("impl-measure-zero-3d", "x^2 + y^2 + z^2 != 0 | x*y*z = 1", False, "implication",
         note="false only at the origin"),
    Case("impl-cube-root", "x^3 != x + 1", False, "implication",
         note="false only at the real root of x^3 - x - 1 (degree 3, no radicals needed)"),
    Case("impl-motzkin", "x^4*y^2 + x^2*y^4 - 3*x^2*y^2*z^2 + z^6 >= 0", True, "implication",
         note="Motzkin's polynomial: nonnegative, not a sum of squares"),
    Case("impl-half-sqrt2", "x > 0 -> 2*x^2 != 1", False, "implication",
         note="false only at x = sqrt(2)/2"),
    Case("impl-inline-sqrt-ok", "x^2 - sqrt(2)*x + 1/2 >= 0", True, "implication",
         note="(x - sqrt(2)/2)^2 >= 0, with sqrt(2) inline"),
    Case("impl-inline-sqrt-strict", "x^2 - sqrt(2)*x + 1/2 > 0", False, "implication",
         note="false only at x = sqrt(2)/2, sqrt(2) inline"),
    # cvc5 issues 12926 / 12927 (wrong unsat with McCallum's projection on nullifying
    # polynomials): their satisfiable systems, negated, are false claims
    Case("impl-nullification-1",
         "!(x1^5 = 0 & x2^5 = 0 & 1/3 - x^4 + x2*z + x1*z^3 = 0)", False, "implication",
         note="false at x1 = x2 = 0, x = 3^(-1/4): a point of measure zero, irrational"),
    Case("impl-nullification-2",
         "!((x2 - 1)*(x1 - 1)^3 = 0 & x2^3 = 0 & x > 0 & z - (x - 1) > 0 & "
         "z^3 + 2*(x2 + (x - 1)^3) - 3*z*((x1 - 1) + (x - 1)^2) < 0)", False, "implication",
         note="false at x1 = 1, x2 = 0 (e.g. x = 1/2, z = 0)"),

    # -- coherence by the domain ---------------------------------------------------------------
    Case("domain-conjunct", "2*g <= s & d > 0 -> d > 0", True, "domain", context=SQRT2),
    Case("domain-not-implied", "2*g <= s & d >= 0 -> d > 0", False, "domain", context=SQRT2,
         note="false only at d = 0"),

    # -- abstraction links ---------------------------------------------------------------------
    Case("abstraction-h", f"{COHERENT} & d > 0 -> e*g*h + g*u = e*g*h + g*u", True, "abstraction"),
    Case("abstraction-e", f"{COHERENT} & d > 0 -> -e^2*g = -g*e*e", True, "abstraction"),
    Case("abstraction-wrong", f"{COHERENT} & d > 0 -> -e^2*g = -g*e", False, "abstraction",
         note="e' = -e^2*g, not -e*g (fails where e != 1)"),

    # -- SP premise 1: progress  S -> p >= 0 & p' <= -eps ---------------------------------------
    Case("sp-progress-ok", "x >= 1 & x <= 2 -> x >= 0 & -x <= -1/2", True, "progress"),
    Case("sp-progress-boundary", "x >= 1 & x <= 2 -> x >= 0 & -x < -1", False, "progress",
         note="false only at x = 1"),
    Case("sp-progress-constant", "2*g >= s & g <= 1 -> g >= 0 & -g <= -s/2", True,
         "progress", context=SQRT2),
    Case("sp-progress-constant-strict", "2*g >= s & g <= 1 -> g >= 0 & -g < -s/2", False,
         "progress", context=SQRT2, note="false only at g = sqrt(2)/2"),
    Case("sp-progress-reach1", f"{COHERENT} & s < 2*g & h > 0 & d > 0 -> d >= 0 & -g <= -s/2",
         True, "progress", context=SQRT2, note="reach1: p = d, d' = -g, eps = s/2"),

    # -- SP premise 2: entry  X0 & !XT -> S -----------------------------------------------------
    Case("sp-entry-ok", "x > 0 & !(x <= 1) -> x >= 1", True, "implication"),
    Case("sp-entry-boundary", "x >= 0 & !(x < 0) -> x > 0", False, "implication",
         note="false only at x = 0"),
    Case("sp-entry-irrational", "x > 0 & !(x^2 > 2) -> x^2 < 2", False, "implication",
         note="false only at x = sqrt(2)"),

    # -- SP premise 3: LZZ invariance conditions, S & H -> In_f(S) -----------------------------
    # rotation x' = -y, y' = x; S: x^2 + y^2 <= 1 (p = 1 - x^2 - y^2, p' = 0)
    Case("lzz-disc-rotation", "1 - x^2 - y^2 >= 0 -> 1 - x^2 - y^2 > 0 | "
         "(1 - x^2 - y^2 = 0 & 0 >= 0)", True, "lzz"),
    # rotation; S: y >= 0 (p = y, p' = x, p'' = -y): the flow leaves at (x < 0, y = 0)
    Case("lzz-halfplane-rotation", "y >= 0 -> y > 0 | (y = 0 & (x > 0 | (x = 0 & -y >= 0)))",
         False, "lzz", note="false only on the boundary y = 0, x < 0"),
    # x' = 1, y' = 0; S: y^2 <= x^2 ... p = x^2 - y^2, p' = 2*x, p'' = 2: leaves at x < 0
    Case("lzz-cone-leaves", "x^2 - y^2 >= 0 -> x^2 - y^2 > 0 | "
         "(x^2 - y^2 = 0 & (2*x > 0 | (2*x = 0 & 2 >= 0)))", False, "lzz",
         note="false on the cone's boundary x = +-y with x < 0"),
    Case("lzz-cone-right", "x >= 0 & x^2 - y^2 >= 0 -> x^2 - y^2 > 0 | "
         "(x^2 - y^2 = 0 & (2*x > 0 | (2*x = 0 & 2 >= 0)))", True, "lzz"),
    # x' = -x*(x^2 - 2): S: x >= s with s = sqrt(2); p = x - s, p' = -x*(x^2 - 2)
    Case("lzz-equilibrium-constant", "x - s >= 0 -> x - s > 0 | (x - s = 0 & -x*(x^2 - 2) >= 0)",
         True, "lzz", context=SQRT2, note="x = s is an equilibrium"),
    Case("lzz-equilibrium-strict", "x - s >= 0 -> x - s > 0 | (x - s = 0 & -x*(x^2 - 2) > 0)",
         False, "lzz", context=SQRT2, note="false only at the equilibrium x = sqrt(2)"),

    # -- SP premise 4: domain  X0 | S -> H --------------------------------------------------------
    Case("sp-domain-ok", "x > 1 | (x >= 1 & x <= 2) -> x >= 1", True, "domain"),
    Case("sp-domain-boundary", "x >= 1 | x > 2 -> x > 1", False, "domain",
         note="false only at x = 1"),
    Case("sp-domain-surface", "2*g = s & 2*h = s | s < 2*g & h > 0 -> 2*g >= s", True,
         "domain", context=SQRT2),
    Case("sp-domain-paper-strict", "2*g = s & 2*h = s | s < 2*g & h > 0 -> 2*g > s", False,
         "domain", context=SQRT2,
         note="the paper's strict domain 2*g > s misses the target surface 2*g = s"),

    # -- chain coverage: generic & coherence -> R1 | R2 | ... -----------------------------------
    Case("coverage-circle", "g^2 + h^2 = 1 -> h > 0 | h < 0 | g > 0 | g < 0", True, "chain"),
    Case("coverage-point-missed", "g^2 + h^2 = 1 -> h > 0 | h < 0 | g > 0", False, "chain",
         note="misses the single point (g, h) = (-1, 0)"),
    Case("coverage-sectors", "g^2 + h^2 = 1 -> 2*g < s | 2*g >= s", True, "chain",
         context=SQRT2),
    Case("coverage-sector-boundary", "g^2 + h^2 = 1 -> 2*g < s | 2*g > s | h < 0", False,
         "chain", context=SQRT2,
         note="misses (g, h) = (sqrt(2)/2, sqrt(2)/2), phi = pi/4: irrational, measure zero"),
    Case("coverage-regions", f"{COHERENT} & d > 0 -> (h > 0 | h <= 0 & d^2 + 2*d*h > 0) | "
         "d^2 + 2*d*h <= 0", True, "chain"),

    # -- handover: a lemma's target implies the next region ---------------------------------------
    Case("handover-reach1", f"{COHERENT} & 2*g = s & 2*h = s & d > 0 -> d > 0 & d^2 + 2*d*h > 0",
         True, "chain", context=SQRT2),
    Case("handover-closed-d", "2*g = s & 2*h = s & d >= 0 -> d^2 + 2*d*h > 0", False, "chain",
         context=SQRT2, note="false only at d = 0"),
    Case("handover-sign", "2*g = s & g^2 + h^2 = 1 -> h > 0", False, "chain", context=SQRT2,
         note="false only at h = -sqrt(2)/2"),
]

# -- the invariance rules' premises (prove/invariance.py) ----------------------------------------
CASES += [
    Case("dbx-quadrant", "x > 0 -> x*(1 - y) >= (1 - y)*x", True, "darboux",
         note="Lotka-Volterra's x > 0: x' = x*(1 - y), cofactor 1 - y"),
    Case("dbx-remainder", "x >= 0 -> x^2 - 1 >= x*x", False, "darboux",
         note="the remainder -1 of x^2 - 1 by x is negative everywhere"),
    Case("barrier-inward", "x = 0 -> -1 - x^2 < 0", True, "barrier",
         note="x <= 0 under x' = -1 - x^2: the flow points inward on x = 0"),
    Case("barrier-tangent", "x^2 - 1 = 0 & y >= 0 -> -2*x*y < 0", False, "barrier",
         note="false at y = 0, where the flow is tangent to x^2 = 1"),
    # shaped for the SOS stage (backends/sos.py) too: a certificate of the true one exists,
    # none of the false ones (their only counterexamples: irrational, or a single point)
    Case("barrier-spiral-in", "x^2 + y^2 - 1 = 0 -> 2*x*(-x + y) + 2*y*(-x - y) < 0", True,
         "barrier"),
    Case("barrier-tangent-irrational", "x^2 + y^2 - 1 = 0 -> 2*x*(-x + y) + 2*y*(x - y) < 0",
         False, "barrier", note="p' = -2*(x - y)^2: 0 at x = y = sqrt(2)/2 only"),
    Case("impl-motzkin-below", "x^4*y^2 + x^2*y^4 - 3*x^2*y^2 + 999/1000 >= 0", False,
         "implication", note="Motzkin's polynomial minus 1/1000: -1/1000 at x = y = 1"),
]

# -- a transition's premise (issue 13): inv_from & domain & guard -> inv_to[reset] -------------
# the bouncing ball (x: velocity, h: height, g: gravity, d: the initial height H, u: the
# restitution c), its bounce v := -c*v at h = 0
CASES += [
    Case("jump-bounce", "h >= 0 & 2*g*h <= 2*g*d - x^2 & h >= 0 & h = 0 & x <= 0 -> "
         "h >= 0 & 2*g*h <= 2*g*d - u^2*x^2", True, "implication",
         context="g > 0 & 0 <= u & u <= 1 & d >= 0", note="c^2 <= 1 keeps the energy"),
    Case("jump-bounce-gains", "h >= 0 & 2*g*h <= 2*g*d - x^2 & h >= 0 & h = 0 & x <= 0 -> "
         "h >= 0 & 2*g*h <= 2*g*d - u^2*x^2", False, "implication",
         context="g > 0 & 0 <= u & u <= 2 & d >= 0",
         note="c > 1 with v^2 = 2*g*H > 0 (e.g. g = 1, H = 1/2, v = -1, c = 2)"),
    Case("jump-any-value", "x <= 1 -> y <= 1", False, "implication",
         note="a reset y := '*' gives y any value: its fresh symbol is universally quantified"),
]

KINDS = sorted({c.kind for c in CASES})

# -- cases the costly backends (a process per decision: cvc5, QEPCAD B; ~0.1 s each) decide only
# in the slow run (``pytest -m slow``); z3 decides every case in the default run.  Each is true,
# or false at a rational point, on the same path as a case of its kind and premise that stays in
# the default run on every backend; every case false only at an irrational point or by a
# constant's defining facts, and the cvc5 regressions, stay there too (tests/soundness checks
# that the default run keeps a true and a false case of every kind and premise).
SLOW_ON_COSTLY_BACKENDS = frozenset({
    # true, beside a true case of the same kind and premise
    "abstraction-h", "coverage-regions", "coverage-sectors", "darboux-coherent",
    "di-constant-sign", "di-contracting-disc", "di-irrational-ok", "di-proportional-step",
    "di-strict-positive", "sp-domain-ok", "impl-boundary-ok", "impl-init", "lzz-cone-right",
    "lzz-disc-rotation", "sp-progress-constant", "sp-progress-ok",
    # false at a rational point, beside a false case of the same kind and premise
    "di-strict-boundary", "sp-domain-boundary", "impl-boundary", "sp-entry-boundary",
    "impl-measure-zero-3d", "coverage-point-missed", "handover-closed-d", "darboux-square",
    "lzz-cone-leaves", "sp-progress-boundary", "jump-any-value",
})


# -- whole invariance questions: I & Q -> [x' = f & Q] I, decided by proof search --------------------
@dataclass(frozen=True)
class InvarianceCase:
    name: str
    field: dict                 # variable name -> right-hand side (infix)
    invariant: str
    valid: bool
    domain: str = "true"
    note: str = ""

    def parsed(self):
        field = {SYMBOLS[k]: parse_term(v, CTX) for k, v in self.field.items()}
        return field, parse_formula(self.domain, CTX), parse_formula(self.invariant, CTX)


INVARIANCE_CASES = [
    InvarianceCase("lotka-volterra", {"x": "x*(1 - y)", "y": "y*(x - 1)"}, "x > 0 & y > 0", True,
                   note="Darboux in each conjunct"),
    InvarianceCase("rotation-disc", {"x": "-y", "y": "x"}, "x^2 + y^2 <= 1", True),
    InvarianceCase("cut-needed", {"x": "y", "y": "0"}, "y >= 0 & x >= 0", True,
                   note="x >= 0 only with y >= 0 cut in first"),
    InvarianceCase("barrier", {"x": "-1 - x^2"}, "x <= 0", True),
    InvarianceCase("darboux-inequality", {"x": "x^2", "z": "z*x + y"}, "x + z >= 0", True,
                   domain="y = x^2", note="the corpus' 'Dynamics: Darboux inequality'"),
    InvarianceCase("rotation-halfplane", {"x": "-y", "y": "x"}, "x <= 1", False,
                   note="the circle through (1, 1) leaves x <= 1"),
    InvarianceCase("blowup-bound", {"x": "x^2"}, "x <= 1", False),
    InvarianceCase("quadrant-rotation", {"x": "-y", "y": "x"}, "x >= 0 & y >= 0", False,
                   note="left at once on the positive x axis"),
    InvarianceCase("lv-shifted", {"x": "x*(1 - y)", "y": "y*(x - 1)"}, "x > 0 & y > 1", False,
                   note="y falls below 1 where x < 1"),
]

# proved by dI, as cut-needed's two parts are: on the costly backends only in the slow run
SLOW_INVARIANCE_ON_COSTLY_BACKENDS = frozenset({"rotation-disc", "barrier"})


# -- specs whose claims must never be reported proved (issue 15) --------------------------------
# Each is a whole spec; ``claim`` names a claim (a theorem id) that is false in dL although every
# premise of the rule the tool applies holds: soundness rests on the premise it cannot discharge.

@dataclass(frozen=True)
class SpecCase:
    name: str
    text: str
    claim: str
    note: str = ""


BLOWUP = """name: blowup
variables: {x: {}, y: {}}
dynamics: {x: x^2, y: 1}
modes: {only: {control: {}, domain: "true"}}
reachability:
  generic: x >= 1 & y <= 2
  regions: {A: x >= 1 & y < 2, B: y >= 2}
  lemmas: {go: {mode: only, from: x >= 1 & y < 2, to: y >= 2, progress: 2 - y, epsilon: 1}}
  chain: [{region: A, lemma: go, next: B}]
  goal: B
"""

# -- safety claims of specs with transitions (issue 13): the verdict skverify must give ------------
@dataclass(frozen=True)
class HybridCase:
    name: str
    text: str
    claim: str
    verdict: str                # "proved" or "false" (a jumping run, certified exactly)
    note: str = ""


def _model_text(name: str, *edits) -> str:
    from stationkeep_cli.resources import data_dir
    text = data_dir("models").joinpath(name).read_text(encoding="utf-8")
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


THERMOSTAT = """\
name: thermostat
variables: {x: {}}
dynamics: {x: u}
modes:
  heat:
    control: {u: 1}
    domain: x <= 22
    transitions: [{to: cool, guard: x >= 21}]
  cool:
    control: {u: -1}
    domain: x >= 18
    transitions: [{to: heat, guard: x <= 19}]
initial_mode: heat
safety:
  range:
    init: x = 20
    invariant: {heat: 18 <= x & x <= 22, cool: 18 <= x & x <= 22}
    post: 18 <= x & x <= 22
"""

HYBRID_CASES = [
    HybridCase("bouncing-ball", _model_text("bouncing_ball.yaml"), "safety/below_start",
               "proved", note="energy 2*g*h + v^2 never grows: c^2 <= 1 at each bounce"),
    HybridCase("bouncing-ball-gains", _model_text(
        "bouncing_ball.yaml", ("0 <= c & c <= 1", "0 <= c & c <= 2")), "safety/below_start",
        "false", note="with c = 2 the ball rises above H after the first bounce"),
    HybridCase("sampled-controller", _model_text("sampled_controller.yaml"), "safety/bounded",
               "proved", note="the sampled u = -k*x keeps x in [-1, 1] between samples"),
    HybridCase("sampled-controller-gain", _model_text(
        "sampled_controller.yaml", ("0 < k & k <= 2", "0 < k & k <= 3")),
        "safety/bounded", "false", note="k = 3 overshoots: x = 1 - 3*T*x ... leaves [-1, 1]"),
    HybridCase("thermostat", THERMOSTAT, "safety/range", "proved",
               note="per-mode invariants; each switch keeps x in [18, 22]"),
    HybridCase("thermostat-drop", THERMOSTAT.replace(
        "guard: x <= 19}", "guard: x <= 19, reset: {x: x - 3}}"), "safety/range", "false",
        note="heat to 21 (t = 1), cool to 19 (t = 3), the reset drops x to 16"),
]

SPEC_CASES = [
    SpecCase("blowup", BLOWUP, "reachability/go",
             note="every SP premise holds (p = 2 - y falls at rate 1), but from x = 1, y = 0 the "
                  "solution x = 1/(1 - t) ends at t = 1 with y = 1: the existence of solutions "
                  "cannot be discharged, so the lemma stays conditional"),
]


# -- specs whose coherence does not transfer to the original system (issue 15 section 2) --------
# The default spec with a coherence that no original state satisfies: g^2 + h^2 is a first
# integral, so every coherence obligation holds for the radius 2, and the safety claim below is
# "proved" about the polynomial model -- a proof that cos(phi)^2 + sin(phi)^2 >= 3.  The
# abstraction links give g^2 + h^2 = 1: the claim must not be reported proved.
def _circle4() -> str:
    from spectext import default_text, mutate
    text = mutate(default_text(), "coherence: g^2 + h^2 = 1 & e*d = 1 & d > 0",
                  "coherence: g^2 + h^2 = 4 & e*d = 1 & d > 0")
    text = mutate(text, "safety:\n", "safety:\n  big:\n    init: \"true\"\n"
                  "    invariant: g^2 + h^2 >= 3\n    post: g^2 + h^2 >= 3\n")
    start, end = text.index("reachability:"), text.index("# Optional: the plant")
    return text[:start] + text[end:]


CIRCLE4 = _circle4()

TRANSFER_CASES = [
    SpecCase("circle-radius-2", CIRCLE4, "safety/big",
             note="g = cos(phi), h = sin(phi) gives g^2 + h^2 = 1: coherence's g^2 + h^2 = 4 "
                  "contradicts it, no original state exists, the claim is vacuous"),
]


# -- a parametric spec (issue 15 section 3): its exact parameter set is known ------------------
# init x^2 + y^2 <= 1 gives x^2 + k*y^2 <= 1 iff k <= 1; its dI step under x' = -x + y,
# y' = -y holds iff k >= 1/4: the reference proof (at k = 1) holds exactly for 1/4 <= k <= 1
DISC_PARAMETRIC = """name: disc
constants:
  k: {parameter: "0 < k & k < 4"}
variables: {x: {}, y: {}}
dynamics: {x: -x + y, y: -y}
modes: {only: {control: {}, domain: "true"}}
safety:
  disc: {init: x^2 + y^2 <= 1, invariant: x^2 + k*y^2 <= 1 & x^2 + y^2 <= 1, post: x^2 + y^2 <= 1}
"""


# -- invariant generation (prove/invgen.py, issue 14): init -> [x' = f & Q] post -------------------
# ``valid``: the truth of the problem; a false one must never be closed by the generator.
# ``found``: a true one the generator is expected to close (with ``expect`` among its parts).
@dataclass(frozen=True)
class GenerationCase:
    name: str
    field: dict                 # variable name -> right-hand side (infix)
    init: str
    post: str
    valid: bool
    domain: str = "true"
    found: bool = True
    expect: str = ""
    stage: str = ""             # the one stage whose candidate, ``expect`` alone, closes it
    note: str = ""

    def parsed(self):
        field = {SYMBOLS[k]: parse_term(v, CTX) for k, v in self.field.items()}
        return (field, parse_formula(self.domain, CTX), parse_formula(self.init, CTX),
                parse_formula(self.post, CTX))


GENERATION_CASES = [
    GenerationCase("rotation-first-integral", {"x": "-y", "y": "x"}, "x = 1 & y = 0", "x <= 1",
                   True, expect="x^2 + y^2 <= 1", stage="kernel",
                   note="post is not inductive; the level set of x^2 + y^2 through init is "
                        "(an exact first integral, before any numerical barrier)"),
    GenerationCase("lotka-volterra-darboux", {"x": "x*(1 - y)", "y": "y*(x - 1)"},
                   "x = 1 & y = 2", "x > 0", True, note="post itself, by Darboux"),
    GenerationCase("stable-linear-lyapunov", {"x": "-x + y", "y": "-x - 2*y"}, "x = 1 & y = 0",
                   "x <= 2", True, note="a level set of the Lyapunov quadratic (or Darboux)"),
    GenerationCase("cut-chain", {"x": "y", "y": "1"}, "x = 0 & y = 0", "x >= 0", True,
                   note="x >= 0 only after y >= 0 is cut in"),
    GenerationCase("rotation-leaves-strip", {"x": "-y", "y": "x"}, "x = 1 & y = 0", "y <= 1/2",
                   False, note="the circle through (1, 0) reaches y = 1"),
    GenerationCase("rotation-boundary", {"x": "-y", "y": "x"}, "x = 1 & y = 0", "x^2 + y^2 < 1",
                   False, note="init itself violates post (on the circle)"),
    GenerationCase("blowup", {"x": "x^2"}, "x = 1", "x <= 10", False,
                   note="x = 1/(1 - t) passes 10 before t = 1"),
    GenerationCase("drift", {"x": "1"}, "x = 0", "x <= 5", False, note="x = t"),
    GenerationCase("damped-irrational", {"x": "y", "y": "-x"}, "x^2 = 2 & y = 0", "x <= 1",
                   False, note="init is x = sqrt(2) or -sqrt(2): the first violates post"),
    GenerationCase("double-well-quartic-energy", {"x": "y", "y": "x - x^3"}, "x = 1/2 & y = 0",
                   "x <= 7/5", True, stage="kernel", expect="x^4/2 - x^2 + y^2 <= -7/32",
                   note="the quartic energy x^4/2 - x^2 + y^2 <= -7/32 (kernel integrals); "
                        "its orbit turns at x = sqrt(7)/2 < 7/5"),
    GenerationCase("double-well-passes", {"x": "y", "y": "x - x^3"}, "x = 1/2 & y = 0",
                   "x <= 13/10", False, note="the orbit reaches x = sqrt(7)/2 > 13/10"),
    # products of independent subsystems (prove/components.py): generated part by part
    GenerationCase("product-and", {"x": "-y", "y": "x", "z": "-z"}, "x = 1 & y = 0 & z = 1",
                   "x <= 1 & z <= 1", True,
                   note="the rotation's circle and z's decay, each for its own part"),
    GenerationCase("product-or", {"x": "-y", "y": "x", "z": "-z"}, "x = 1 & y = 0 & z = 1",
                   "y <= 1/2 | z <= 1", True, note="z <= 1 alone closes the disjunction"),
    GenerationCase("product-and-false", {"x": "-y", "y": "x", "z": "-z"},
                   "x = 1 & y = 0 & z = 1", "y <= 1/2 & z <= 1", False,
                   note="the circle through (1, 0) reaches y = 1, whatever z does"),
    GenerationCase("product-or-false", {"x": "-y", "y": "x", "z": "z"},
                   "x = 1 & y = 0 & z = 1", "y <= 1/2 | z <= 2", False,
                   note="at t = pi/2: y = 1 and z = e^(pi/2) > 2"),
]
