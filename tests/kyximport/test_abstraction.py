"""Polynomial abstraction of exp, sin, cos and fractional powers (kyximport/abstraction.py):
true entries proved, false ones never proved, and never "false" where the abstraction
over-approximates; what stays outside it is unsupported with the construct named."""
from __future__ import annotations

import re

import pytest
import sympy

from stationkeep_cli.errors import Unsupported
from stationkeep_cli.kyx.parser import parse_formula
from stationkeep_cli.kyx.to_sympy import formula_to_sympy
from stationkeep_cli.kyximport.check import check_imported
from stationkeep_cli.kyximport.convert import BoxProblem, Imported, Skipped, convert_archive

EXP = "Definitions import kyx.math.exp; End."
TRIG = "Definitions import kyx.math.sin; import kyx.math.cos; End."


def entry(name: str, problem: str, variables: str = "Real x;", definitions: str = "") -> str:
    return (f'ArchiveEntry "{name}"\n{definitions}\nProgramVariables {variables} End.\n'
            f"Problem {problem}\nEnd.\nEnd.\n")


TRUE = [
    entry("a conserved quantity with exp (Lotka-Volterra)",
          "x > 0 & y > 0 & K0 = exp(-x-3*y)*x*y^3 -> [{x' = 3*x - 3*x*y, y' = x*y - y}] "
          "exp(-x-3*y)*x*y^3 = K0", "Real x, y, K0;", EXP),
    entry("a rotation stays on its circle",
          "x = sin(p) & y = -cos(p) -> [{x' = cos(p), y' = sin(p), p' = 1}] x^2 + y^2 = 1",
          "Real x, y, p;", TRIG),
    entry("a loop of rotations both ways",
          "x = sin(p) & y = -cos(p) -> [{ {x' = cos(p), y' = sin(p), p' = w} ++ "
          "{x' = -cos(p), y' = -sin(p), p' = -w} }*@invariant(x = w*sin(p) & y = -w*cos(p))] "
          "x^2 + y^2 = w^2", "Real x, y, p, w;", TRIG).replace("x = sin(p) & y = -cos(p)",
                                                              "w = 1 & x = sin(p) & y = -cos(p)"),
    entry("exp of a parameter is positive", "x = 1 -> [{x' = exp(k)*x}] x > 0",
          "Real x, k;", EXP),
    entry("the square root of a constant", "x = 0 -> [{x' = 3^(1/2) - 1}] x >= 0"),
    entry("the square root of a parameter", "a >= 1 & x = 0 -> [{x' = a^(1/2) - 1}] x >= 0",
          "Real x, a;"),
    # Kepler (lfcps-tutorial-KeplerProblem.kyx): rho = (x^2+y^2)^(-1/2), rho' = -rho^3 (x v + y w)
    entry("the energy of the Kepler problem",
          "(v^2+w^2)/2-1/(x^2+y^2)^(1/2) = E -> [{x'=v, v'=-x/(x^2+y^2)^(3/2), y'=w, "
          "w'=-y/(x^2+y^2)^(3/2) & (x!=0|y!=0)}] (v^2+w^2)/2-1/(x^2+y^2)^(1/2) = E",
          "Real x, y, v, w, E;"),
    entry("the root of a positive changing term", "x = 1 -> [{x' = 1 & x > 0}] x^(1/2) >= 0"),
    entry("y follows sqrt(x)",
          "x = 1 & y = 0 -> [{x' = 1, y' = 1/(2*x^(1/2)) & x > 0}] y = x^(1/2) - 1", "Real x, y;"),
    # exact at the start: t = 0 pins exp(-t/tau) to 1 (u = 0 -> z = 1); the division by a
    # parameter inside the argument goes to the reciprocals
    entry("exponential decay with a time constant",
          "tau > 0 & t = 0 & x = 1 -> [{t' = 1, x' = -x/tau}] x = exp(-t/tau)", "Real x, t;",
          "Definitions import kyx.math.exp; Real tau; End."),
    entry("pi is above 3", "x = pi() -> [{x' = 0}] x > 3",
          definitions="Definitions import kyx.math.pi; End."),
    entry("tanh by its derivative 1 - tanh^2",
          "t = 0 & y = 0 -> [{t' = 1, y' = 1 - tanh(t)^2}] y = tanh(t)", "Real y, t;",
          "Definitions import kyx.math.tanh; End."),
    entry("a root of a quotient of parameters",
          "g > 0 & p > 0 & v = -(g/p)^(1/2) -> [{v' = -g + p*v^2}] v = -(g/p)^(1/2)", "Real v;",
          "Definitions Real g; Real p; End."),
]

# false, and the abstraction says so too (its zero run refutes it): never "false" when the
# abstraction loses facts, "false" when it is exact (roots)
FALSE_LOSSY = entry("false: exp(1) > 2", "x = 1 -> [{x' = 1}] exp(x) <= 2", definitions=EXP)
# true, but its abstraction is false (exp(x)^2 = exp(2x) is lost): "false" would be wrong
TRUE_BUT_LOST = entry("true: exp(x)^2 = exp(2x), a fact the abstraction loses",
                      "x = 1 -> [{x' = 0}] exp(x)^2 = exp(2*x)", definitions=EXP)
# false at time 0 where exp's argument is 0: the abstraction's value there is the true one
FALSE_AT_ZERO = entry("false: exp(0) = 1 > 1/2 at once", "x = 0 -> [{x' = 1}] exp(x) <= 1/2",
                      definitions=EXP)
PI_FALSE = entry("false: pi > 4, not reported false", "x = pi() -> [{x' = 0}] x > 4",
                 definitions="Definitions import kyx.math.pi; End.")
FALSE_EXACT = entry("false: x = 2 passes sqrt(2)", "x = 2 -> [{x' = 1}] x <= 2^(1/2)")
FALSE_EXACT_CHANGING = entry("false: sqrt(9) > 2 at once",
                             "x = 9 -> [{x' = 1 & x > 0}] x^(1/2) <= 2")
RADICAND_ZERO = entry("not proved: the radicand reaches 0", "x = 1 -> [{x' = -1}] x^(1/2) >= 0")
NO_PREMISE = entry("not proved: the radicand may be negative",
                   "x = 0 -> [{x' = sqrt(a)}] x >= 0", "Real x, a;",
                   "Definitions import kyx.math.sqrt; End.")
# the same problem written by hand without the exp: false, refuted
POLYNOMIAL = entry("false: z = exp(x) by hand", "x = 1 & z > 0 -> [{x' = 1, z' = z}] z <= 2",
                   "Real x, z;")

UNSUPPORTED = [
    (entry("tan", "x = 0 -> [{x' = tan(x)}] x >= 0",
           definitions="Definitions import kyx.math.tan; End."), "non-polynomial function tan"),
    (entry("nested", "x = 0 -> [{x' = exp(sin(x))}] x >= 0",
           definitions="Definitions import kyx.math.exp; import kyx.math.sin; End."),
     r"exp of sin\(x\): nested"),
    (entry("exp of a rational term", "x = 1 -> [{x' = exp(1/x)}] x >= 0", definitions=EXP),
     "exp of the non-polynomial term"),
    # the archive's own (uninterpreted) sin and cos are not KeYmaera X's: sin^2 + cos^2 = 1
    # does not hold of them
    (entry("an uninterpreted function named sin",
           "x = sin(p) & y = -cos(p) -> [{x' = cos(p), y' = sin(p), p' = 1}] x^2 + y^2 = 1",
           "Real x, y, p;", "Definitions Real sin(Real t); Real cos(Real t); End."),
     "non-polynomial function"),
    (entry("exp of a term divided by a changing one",
           "t = 1 & x = 1 -> [{t' = 1, x' = 1}] exp(x/t) > 0", "Real x, t;", EXP),
     "exp of the non-polynomial term x/t"),
    (entry("exp of abs", "x = 1 -> [{x' = 1}] exp(abs(x)) >= 1",
           definitions="Definitions import kyx.math.exp; import kyx.math.abs; End."),
     "exp of the non-polynomial term"),
    (entry("root of a rational term", "x = 1 -> [{x' = 1}] (1/x)^(1/2) >= 0"),
     r"fractional power \^\(1/2\) of the non-polynomial term"),
    (entry("root of a negative number", "x = 1 -> [{x' = (-2)^(1/3)}] x >= 0"),
     "negative number"),
]


def test_without_the_abstraction_to_sympy_still_refuses_exp():
    with pytest.raises(Unsupported, match="non-polynomial function exp"):
        formula_to_sympy(parse_formula("exp(x) > 0"), {})


def test_conversion_abstracts_with_the_chain_rule_and_the_facts():
    lv, rot = (convert_archive(text, "a.kyx")[0] for text in TRUE[:2])
    assert isinstance(lv, Imported) and lv.over_approximates
    x, y = lv.state[:2]
    (z,) = [s for s in lv.state if s.name.startswith("exp")]
    assert lv.dl_names[z] == "exp(-x - 3*y)"
    fx, fy = lv.modes[0].field[x], lv.modes[0].field[y]
    assert sympy.expand(lv.modes[0].field[z] - z * (-fx - 3 * fy)) == 0
    assert sympy.Gt(z, 0) in lv.pre.args and lv.modes[0].domain == sympy.Gt(z, 0)
    # the same subterm is the same symbol in the pre- and the postcondition
    assert z in lv.post.free_symbols and z in lv.pre.free_symbols
    assert any("Polynomial abstraction" in n for n in lv.notes)
    s, c = (next(v for v in rot.state if v.name.startswith(k)) for k in ("sin", "cos"))
    assert rot.modes[0].field[s] == c and rot.modes[0].field[c] == -s
    assert sympy.Eq(s ** 2 + c ** 2, 1) in rot.pre.args


def test_roots_are_exact_parameters_with_a_premise():
    const, param = (convert_archive(text, "a.kyx")[0] for text in TRUE[4:6])
    assert not const.over_approximates and not param.over_approximates and not const.premises
    (r,) = [p for p in const.params if p.name.startswith("root")]
    assert sympy.Eq(r ** 2, 3) in const.facts.args and sympy.Gt(r, 0) in const.facts.args
    (name, premise, _), = param.premises
    a = next(p for p in param.params if p.name == "a")
    assert name.startswith("root/") and premise.args[1] == sympy.Ge(a, 0)
    # a rational root is the number itself
    four = convert_archive(entry("four", "x = 0 -> [{x' = 4^(1/2)}] x >= 0"), "a.kyx")[0]
    assert four.modes[0].field[four.state[0]] == 2 and not four.abstraction


def test_a_root_of_a_changing_term_is_its_reciprocal_root_in_the_state():
    kepler = convert_archive(TRUE[6], "k.kyx")[0]
    assert isinstance(kepler, Imported) and not kepler.over_approximates
    x, y, v, w = (next(s for s in kepler.state if s.name == n) for n in "xyvw")
    (rho,) = [s for s in kepler.state if s.name.startswith("invroot")]
    field = kepler.modes[0].field
    assert field[v] == -x * rho ** 3                # -x/(x^2+y^2)^(3/2), no division
    assert sympy.expand(field[rho] + rho ** 3 * (x * v + y * w)) == 0
    assert sympy.Eq(sympy.expand(rho ** 2 * (x ** 2 + y ** 2)), 1) in kepler.pre.args
    names = [name for name, _, _ in kepler.premises]
    assert names == [f"root/{rho.name}/init", f"root/{rho.name}/flow"]


@pytest.mark.parametrize("text, reason", UNSUPPORTED)
def test_outside_the_abstraction_is_unsupported_with_the_construct(text, reason):
    (item,) = convert_archive(text, "u.kyx")
    assert isinstance(item, Skipped)
    assert re.search(reason, item.reason), item.reason


def test_true_entries_proved_false_ones_never_false_when_over_approximated():
    text = "\n".join(TRUE + [FALSE_LOSSY, TRUE_BUT_LOST, FALSE_EXACT, NO_PREMISE, POLYNOMIAL,
                             FALSE_EXACT_CHANGING, RADICAND_ZERO, PI_FALSE, FALSE_AT_ZERO])
    out, interrupted = check_imported(convert_archive(text, "a.kyx"), jobs=1, timeout=5)
    assert not interrupted
    v = {o.entry: o for o in out}
    for o in out[:len(TRUE)]:
        assert o.verdict == "proved", (o.entry, o.reason)
        assert "abstraction:" in o.reason
    assert v["false: z = exp(x) by hand"].verdict == "false"
    for name in ["false: exp(1) > 2", "true: exp(x)^2 = exp(2x), a fact the abstraction loses",
                 "false: pi > 4, not reported false"]:
        assert v[name].verdict == "not_proved", (name, v[name].reason)
        assert "the abstraction is false, not shown for the entry" in v[name].reason
    exact = v["false: x = 2 passes sqrt(2)"]
    assert exact.verdict == "false" and exact.counterexample["x"] == "2"
    at_zero = v["false: exp(0) = 1 > 1/2 at once"]
    assert at_zero.verdict == "false", at_zero.reason
    assert at_zero.counterexample == {"exp(x)": "1", "x": "0"}
    exact = v["false: sqrt(9) > 2 at once"]
    assert exact.verdict == "false" and exact.counterexample["x"] == "9"
    zero = v["not proved: the radicand reaches 0"]
    assert zero.verdict == "not_proved" and "the domain of flow shows x > 0" in zero.reason
    premise = v["not proved: the radicand may be negative"]
    assert premise.verdict == "not_proved" and "a >= 0" in premise.reason
    assert sympy.Rational(premise.counterexample["a"]) < 0


BOX = [
    entry("true: a root of parameters in a program with a discrete step",
          "g > 0 & p > 0 & v = -(g/p)^(1/2) -> [t := 0; {v' = -g + p*v^2, t' = 1}] "
          "v = -(g/p)^(1/2)", "Real v, t;", "Definitions Real g; Real p; End."),
    entry("true: exp of a parameter assigned", "k > 0 -> [x := exp(k);] x > 0", "Real x, k;",
          EXP),
    entry("false: 2 > sqrt(2), exactly", "x = 0 -> [x := 2;] x <= 2^(1/2)"),
    entry("false: exp(1) > 2, not reported false", "x = 0 -> [x := exp(1);] x <= 2",
          definitions=EXP),
    entry("unsupported: exp of a changing term with a discrete step",
          "x = 0 -> [x := x + 1;] exp(x) > 0", definitions=EXP),
]


def test_box_fragment_entries_abstract_constant_subterms_only():
    items = {it.entry: it for it in convert_archive("\n".join(BOX), "b.kyx")}
    assert isinstance(items["true: exp of a parameter assigned"], BoxProblem)
    assert "Polynomial abstraction" in items["true: exp of a parameter assigned"].notes[-1]
    skipped = items["unsupported: exp of a changing term with a discrete step"]
    assert isinstance(skipped, Skipped) and "which the program changes (x)" in skipped.reason
    out, interrupted = check_imported(list(items.values())[:4], jobs=1, timeout=5)
    v = {o.entry: o for o in out}
    assert v["true: a root of parameters in a program with a discrete step"].verdict == "proved"
    assert v["true: exp of a parameter assigned"].verdict == "proved"
    assert v["false: 2 > sqrt(2), exactly"].verdict == "false"
    assert v["false: exp(1) > 2, not reported false"].verdict in ("not_proved", "unknown")


# a derivative off by a sign or a factor: never proved (the ghosts' own derivatives are right)
WRONG_DERIVATIVE = [
    entry("exp with the wrong rate", "t = 0 & x = 1 -> [{t' = 1, x' = 2*x}] x = exp(t)",
          "Real x, t;", EXP),
    entry("sin with the wrong sign", "t = 0 & x = 0 -> [{t' = 1, x' = -cos(t)}] x = sin(t)",
          "Real x, t;", TRIG),
    entry("tanh with the wrong derivative",
          "t = 0 & y = 0 -> [{t' = 1, y' = 1 + tanh(t)^2}] y = tanh(t)", "Real y, t;",
          "Definitions import kyx.math.tanh; End."),
    entry("a root with the wrong sign",
          "x = 1 & y = 0 -> [{x' = 1, y' = -1/(2*x^(1/2)) & x > 0}] y = x^(1/2) - 1", "Real x, y;"),
]


def test_wrong_derivatives_are_never_proved():
    out, interrupted = check_imported(convert_archive("\n".join(WRONG_DERIVATIVE), "w.kyx"),
                                      jobs=1, timeout=2, generate=False)
    assert not interrupted
    for o in out:
        assert o.verdict != "proved", (o.entry, o.reason)
    # the root is exact: its violation at once is a real counterexample run, or not proved
    assert {o.verdict for o in out} <= {"not_proved", "unknown", "false"}
    assert all(o.verdict != "false" for o in out[:3])
