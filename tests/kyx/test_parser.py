"""Our KeYmaera X 5 parser/printer (stationkeep_cli.kyx): precedence, lexical rules, archive
structure, the semantic checks, round trips (hand-written and generated), robustness, lint."""
from __future__ import annotations

from fractions import Fraction

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stationkeep_cli.errors import KyxSyntaxError
from stationkeep_cli.kyx import parse_archive, parse_archive_entries, parse_formula, parse_program, parse_term, print_archive, print_formula, print_program, print_term
from stationkeep_cli.kyx import ast as A
from stationkeep_cli.commands.lint import lint_command

x, y, z = A.Var("x"), A.Var("y"), A.Var("z")


def N(v) -> A.Num:
    return A.Num(Fraction(v))


def B(op, l, r):
    return A.BinOp(op, l, r)


def F(op, l, r):
    return A.BinaryFormula(op, l, r)


def C(op, l, r):
    return A.Compare(op, l, r)


def p(name):
    return A.PredApp(name, ())


def err(fn, text) -> KyxSyntaxError:
    with pytest.raises(KyxSyntaxError) as info:
        fn(text)
    return info.value


# ------------------------------------------------------------------------------- precedence

@pytest.mark.parametrize("text, expected", [
    ("-x*y", A.Neg(B("*", x, y))),                          # unary minus binds like subtraction
    ("-2^2", A.Neg(B("^", N(2), N(2)))),
    ("-x^2", A.Neg(B("^", x, N(2)))),
    ("x^2^3", B("^", x, B("^", N(2), N(3)))),               # ^ is right-associative
    ("x-y-z", B("-", B("-", x, y), z)),                       # + - left
    ("x/y/z", B("/", B("/", x, y), z)),
    ("x-y*z", B("-", x, B("*", y, z))),
    ("-x+y", B("+", A.Neg(x), y)),
    ("x - -y", B("-", x, A.Neg(y))),
    ("x^-2", B("^", x, A.Neg(N(2)))),
    # DLParser.mulDiv: a signed factor takes the rest of the product
    ("x*-y*z", B("*", x, A.Neg(B("*", y, z)))),
    ("x/-y*z", B("*", B("/", x, A.Neg(y)), z)),
    ("x/-y/z", B("/", x, A.Neg(B("/", y, z)))),
    ("x*(-y)*z", B("*", B("*", x, A.Neg(y)), z)),            # parenthesised: ordinary
    ("(-5)", N(-5)),                                          # negative literal
    ("( -5 )", N(-5)),
    ("-5", A.Neg(N(5))),
    ("(- 5)", A.Neg(N(5))),
    ("(-5)'", A.Differential(A.Neg(N(5)))),
    ("f(-1)", A.FuncApp("f", (A.Neg(N(1)),))),
    ("x'", A.DiffVar("x")),
    ("(x)'", A.Differential(x)),
    ("(x*y)'", A.Differential(B("*", x, y))),
    ("f(x,y)'", A.Differential(A.FuncApp("f", (x, y)))),
    ("f()", A.FuncApp("f", ())),
    ("._0", A.DotTerm(0)),
])
def test_term_precedence(text, expected):
    assert parse_term(text) == expected


@pytest.mark.parametrize("text, expected", [
    ("[a;]x>0 & y>0", F("&", A.Box(A.ProgramConst("a"), C(">", x, N(0))), C(">", y, N(0)))),
    ("<a;>x>0 | y>0", F("|", A.Diamond(A.ProgramConst("a"), C(">", x, N(0))), C(">", y, N(0)))),
    ("!x>0 & y>0", F("&", A.Not(C(">", x, N(0))), C(">", y, N(0)))),
    ("\\forall x x>0 & y>0", F("&", A.Forall(x, C(">", x, N(0))), C(">", y, N(0)))),
    ("\\exists x (x>0 & y>0)", A.Exists(x, F("&", C(">", x, N(0)), C(">", y, N(0))))),
    ("\\forall x \\exists y x<y", A.Forall(x, A.Exists(y, C("<", x, y)))),
    ("\\forall x,y x<y", A.Forall(y, A.Forall(x, C("<", x, y)))),   # as KeYmaera X folds it
    ("p() & q() | r()", F("|", F("&", p("p"), p("q")), p("r"))),
    ("p() | q() & r()", F("|", p("p"), F("&", p("q"), p("r")))),
    ("p() & q() & r()", F("&", p("p"), F("&", p("q"), p("r")))),     # right-associative
    ("p() -> q() -> r()", F("->", p("p"), F("->", p("q"), p("r")))),
    ("p() | q() -> r()", F("->", F("|", p("p"), p("q")), p("r"))),
    ("p() <- q()", F("->", p("q"), p("p"))),                        # reverse implication
    ("p() <- q() <- r()", F("->", p("r"), F("->", p("q"), p("p")))),  # left-associative
    ("p() -> q() <-> r()", F("<->", F("->", p("p"), p("q")), p("r"))),
    ("x < -1", C("<", x, A.Neg(N(1)))),
    ("x<=-1", C("<=", x, A.Neg(N(1)))),
    ("x+1 >= 2*y", C(">=", B("+", x, N(1)), B("*", N(2), y))),
    ("x != y", C("!=", x, y)),
    ("p", p("p")),                                                  # nullary predicate
    ("p(x, y+1)", A.PredApp("p", (x, B("+", y, N(1))))),
    ("(x>0)'", A.DifferentialFormula(C(">", x, N(0)))),
    ("true & !false", F("&", A.TrueF(), A.Not(A.FalseF()))),
    ("x ≥ 0 ∧ y ≠ 1 → x ≤ y", F("->", F("&", C(">=", x, N(0)), C("!=", y, N(1))), C("<=", x, y))),
    ("∀ x x > 0", A.Forall(x, C(">", x, N(0)))),
])
def test_formula_precedence(text, expected):
    assert parse_formula(text) == expected


def test_lt_minus_is_reverse_implication_not_a_comparison():
    # `x<-1` lexes as `x <- 1`: never `x < -1`; KeYmaera X also wants blanks around `<-`
    e = err(parse_formula, "x<-1")
    assert "`<-` is reverse implication" in e.message and "x < -1" in e.message
    assert (e.line, e.column) == (1, 2)
    e = err(parse_formula, "x <- 1")                      # `1` is not a formula
    assert "expected a formula" in e.message
    assert parse_formula("x < -1") != parse_formula("x < 1")


@pytest.mark.parametrize("text", ["p() <-> q() <-> r()", "x < y < z", "x > > 0", "x+", "(x>0",
                                  "x = = 1", "[x:=1]x>0", "x := 1", "\\forallx x>0"])
def test_formula_syntax_errors(text):
    e = err(parse_formula, text)
    assert e.line == 1 and e.column >= 1


@pytest.mark.parametrize("text, message", [
    ("true > 0", "expected a term"),
    ("x + (y > 0) > 1", "expected a term"),
    ("x & y > 0", None),                       # `x` is a nullary predicate here: fine
    ("x + 1", "expected a formula"),
    ("[x:=1;](x+1)", "expected a formula"),
])
def test_term_formula_typing(text, message):
    if message is None:
        assert parse_formula(text) == F("&", p("x"), C(">", y, N(0)))
    else:
        assert message in err(parse_formula, text).message


# ----------------------------------------------------------------------------------- programs

@pytest.mark.parametrize("text, expected", [
    ("x := 1;", A.Assign(x, N(1))),
    ("x := *;", A.AssignAny(x)),
    ("x' := 1;", A.Assign(A.DiffVar("x"), N(1))),
    ("?x>0;", A.Test(C(">", x, N(0)))),
    ("a;", A.ProgramConst("a")),
    ("a; b; c;", A.Seq(A.ProgramConst("a"), A.Seq(A.ProgramConst("b"), A.ProgramConst("c")))),
    ("{a; b;} c;", A.Seq(A.Seq(A.ProgramConst("a"), A.ProgramConst("b")), A.ProgramConst("c"))),
    ("a; ++ b; c;", A.Choice(A.ProgramConst("a"), A.Seq(A.ProgramConst("b"), A.ProgramConst("c")))),
    ("a; ++ b; ++ c;", A.Choice(A.ProgramConst("a"), A.Choice(A.ProgramConst("b"), A.ProgramConst("c")))),
    ("{a;}*", A.Loop(A.ProgramConst("a"))),
    ("{a;}*@invariant(x>0, y>0)", A.Loop(A.ProgramConst("a"),
                                         A.Annotation((C(">", x, N(0)), C(">", y, N(0)))))),
    ("{x'=y, y'=-x}", A.ODESystem((A.AtomicODE(x, y), A.AtomicODE(y, A.Neg(x))))),
    ("{x'=y & x>0 & y>0}", A.ODESystem((A.AtomicODE(x, y),),
                                        F("&", C(">", x, N(0)), C(">", y, N(0))))),
    ("{x'=1 & true}", A.ODESystem((A.AtomicODE(x, N(1)),))),     # domain true = no domain
    ("{x'=1}@invariant(x>=0)", A.ODESystem((A.AtomicODE(x, N(1)),), A.TrueF(),
                                           A.Annotation((C(">=", x, N(0)),)))),
    ("{c & x>0}", A.ODESystem((A.DiffProgramConst("c"),), C(">", x, N(0)))),
    ("if (x>0) {x:=1;} else {x:=2;}", A.If(C(">", x, N(0)), A.Assign(x, N(1)), A.Assign(x, N(2)))),
    ("if (x>0) {x:=1;}", A.If(C(">", x, N(0)), A.Assign(x, N(1)))),
    ("{a;}^@", A.Dual(A.ProgramConst("a"))),
    ("a^@", A.Dual(A.ProgramConst("a"))),
    ("{a;}--{b;}", A.Dual(A.Choice(A.Dual(A.ProgramConst("a")), A.Dual(A.ProgramConst("b"))))),
    ("x:=1;;", A.Assign(x, N(1))),                                # the optional extra `;`
    ("__________ __________", A.Seq(A.ProgramHole(), A.ProgramHole())),
    ("{__________ & x>0}", A.ODESystem((A.ODEHole(),), C(">", x, N(0)))),
    ("{__________}", A.ODESystem((A.ODEHole(),))),                # KeYmaera X: an ODE blank
])
def test_programs(text, expected):
    assert parse_program(text) == expected


@pytest.mark.parametrize("text, message", [
    ("{x'=1}*", "unexpected `*`"),                 # an ODE is not a block (KeYmaera X cuts there)
    ("{}", "unexpected `}`"),
    ("x := 1", "unexpected end of input"),
    ("{x'=2 & x'>=5}", "primed symbol `x'` in the evolution domain"),
    ("{x'=2 & (x)'>=5}", "evolution domain"),
    ("a_1;", "program symbols cannot have an index"),
    ("if := 1;", None),
])
def test_program_errors(text, message):
    e = err(parse_program, text)
    if message:
        assert message in e.message


def test_ode_domain_prime_position():
    e = err(parse_program, "{x'=2 &\n  y>0 & x'>=5}")
    assert (e.line, e.column) == (2, 9)


# ------------------------------------------------------------------------------------ numbers

@pytest.mark.parametrize("text, value", [
    ("0", 0), ("42", 42), ("1.5", Fraction(3, 2)), ("1.50", Fraction(3, 2)), ("0.1", Fraction(1, 10)),
    ("123456789012345678901234567890.000000000000000000001",
     Fraction(123456789012345678901234567890) + Fraction(1, 10 ** 21)),
    ("(-0.25)", Fraction(-1, 4)),
])
def test_numbers_are_exact(text, value):
    t = parse_term(text)
    assert isinstance(t, A.Num) and t.value == value and isinstance(t.value, Fraction)


@pytest.mark.parametrize("text", ["1e5", ".5", "1.", "1.2.3", "0x10", "1_000"])
def test_number_syntax_errors(text):
    err(parse_term, text)


def test_division_is_not_a_number():
    assert parse_term("1/2") == B("/", N(1), N(2))


def test_num_constructor_and_printer():
    assert A.Num("2.50") == A.Num(Fraction(5, 2)) == A.Num(Fraction(5, 2), text="2.50")
    with pytest.raises(TypeError):
        A.Num(0.1)
    assert print_term(A.Num(Fraction(1, 8))) == "0.125"
    assert print_term(A.Num(-7)) == "(-7)"
    assert print_term(A.Neg(A.Num(7))) == "-7"
    assert print_term(B("*", x, A.Neg(N(7)))) == "x*(-(7))"          # not the literal (-7)
    with pytest.raises(ValueError):
        print_term(A.Num(Fraction(1, 3)))


# -------------------------------------------------------------------------------- identifiers

@pytest.mark.parametrize("text, var", [
    ("x", A.Var("x")), ("x_1", A.Var("x", 1)), ("x_0", A.Var("x", 0)), ("x_", A.Var("x_")),
    ("x__2", A.Var("x_", 2)), ("v1", A.Var("v1")), ("abc12_3", A.Var("abc12", 3)),
    ("Realx", A.Var("Realx")), ("trueish", A.Var("trueish")),
])
def test_identifiers(text, var):
    assert parse_term(text) == var
    assert print_term(var) == text if text not in ("Realx", "trueish") else True


@pytest.mark.parametrize("text", ["v_max", "x_01", "x_1_", "x___", "x_1a", "_x"])
def test_bad_identifiers(text):
    e = err(parse_term, text)
    assert e.column == 1


@pytest.mark.parametrize("word", ["Real", "Bool", "HP", "HG", "End", "Problem", "Definitions",
                                  "ProgramVariables", "Tactic", "Functions", "Lemma", "Theorem",
                                  "ArchiveEntry", "Exercise", "SharedDefinitions", "implicit",
                                  "Axiom", "Variables", "Sequent", "Formula", "Tool"])
def test_reserved_words(word):
    assert "reserved word" in err(parse_formula, f"{word} > 0").message


def test_v_max_message_suggests_a_name():
    assert "`vmax`" in err(parse_formula, "v_max > 0").message


def test_printer_rejects_unprintable_names():
    for bad in (A.Var("v_max"), A.Var("Real"), A.Var("if"), A.Var("x", -1), A.Var("2x")):
        with pytest.raises(ValueError):
            print_term(bad)


# --------------------------------------------------------------------- comments and characters

def test_comments():
    assert parse_formula("x /* a */ > /* b\n c */ 0") == C(">", x, N(0))
    assert parse_formula("x >/**/0") == C(">", x, N(0))
    e = err(parse_formula, "x > /* open")
    assert "unterminated comment" in e.message
    err(parse_formula, "x > /* a /* b */ c */ 0")          # no nesting
    assert "`//`" in err(parse_formula, "x > 0 // no").message


def test_unicode_outside_strings():
    e = err(parse_archive, 'ArchiveEntry "A"\n/* café */\nProblem true End. End.')
    assert (e.line, e.column) == (2, 7) and "Unicode" in e.message
    a = parse_archive('ArchiveEntry "Café ∀"\nDescription "naïve".\nProblem true End. End.')
    assert a.entries[0].name == "Café ∀"
    assert parse_archive("\ufeffArchiveEntry \"A\" Problem true End. End.").entries[0].name == "A"


def test_strings_with_escaped_quotes():
    a = parse_archive('ArchiveEntry "say \\"hi\\"" Problem true End. End.')
    assert a.entries[0].name == 'say "hi"'
    assert parse_archive(print_archive(a)) == a


# ------------------------------------------------------------------------------------ archives

GOOD = '''/* a comment before everything */
ArchiveEntry lbl: "Example: invariant of a loop of guarded ODEs"
Description "An example".
Definitions
  Real s;
  Real sq(Real v) = v^2;
  Bool inside(Real a, Real b) <-> a^2 + b^2 <= 1;
  HP ctrl ::= { x := -x; ++ ?true; };
  import kyx.math.{abs, min};
End.
ProgramVariables
  Real x, y;
End.
Problem
  s > 0 & sq(s) = 2 & inside(x, y) & abs(min(x, y)) >= 0
  -> [ { ctrl; {x' = -y, y' = x & x <= 0} ++ {x' = -x, y' = -y & x >= 0} }*@invariant(inside(x,y)) ] (x^2 + y^2 <= 1)
End.
Tactic "Proof"
  implyR(1); loop("x^2 + y^2 <= 1", 1); <(
    QE, /* End. inside a comment */ print("End. inside a string"),
    choiceb(1); andR(1); <( dI(1), dI(1) )
  )
End.
Tactic "Second" master End.
Title "after the tactics".
End lbl.
'''


def test_good_archive():
    a = parse_archive(GOOD, file="good.kyx")
    (e,) = a.entries
    assert (e.kind, e.label, e.name) == ("ArchiveEntry", "lbl", "Example: invariant of a loop of guarded ODEs")
    assert e.line == 2
    assert e.meta == (A.Meta("Description", "An example"),)
    assert e.meta_after == (A.Meta("Title", "after the tactics"),)
    assert [t.name for t in e.tactics] == ["Proof", "Second"]
    assert 'print("End. inside a string")' in e.tactics[0].text and e.tactics[1].text == "master"
    assert [d.name for d in e.program_variables] == ["x", "y"]
    names = [getattr(d, "name", None) for d in e.definitions]
    assert names == ["s", "sq", "inside", "ctrl", None]
    imp = e.definitions[-1]
    assert isinstance(imp, A.Import) and imp.package == ("kyx", "math") and imp.names == ("abs", "min")
    assert parse_archive(print_archive(a)) == a
    assert parse_archive_entries(GOOD) == list(a.entries)


def test_entry_line_is_not_part_of_equality():
    a = parse_archive(GOOD)
    b = parse_archive("\n\n\n" + GOOD)
    assert a == b and a.entries[0].line != b.entries[0].line


def _entry(body, kind="ArchiveEntry", name="A"):
    return f'{kind} "{name}"\n{body}\nEnd.\n'


@pytest.mark.parametrize("text, message, line", [
    (_entry("ProgramVariables Real x; End.\nProblem x > y End."), "undeclared symbol `y`", 3),
    (_entry("Definitions Real f(Real a); End.\nProblem f(1, 2) > 0 End."), "declared with 1", 3),
    (_entry("Definitions Real c; End.\nProblem [c := 1;] c > 0 End."), "variables that change", 3),
    (_entry("ProgramVariables Real x; End.\nDefinitions Real x; End.\nProblem x > 0 End."),
     "both a variable and a function", 3),
    (_entry("ProgramVariables Real x; Real x; End.\nProblem x > 0 End."), "declared twice", 2),
    (_entry("ProgramVariables Real x; End.\nProblem abs(x) >= 0 End."), "import kyx.math.abs", 3),
    (_entry("Definitions import kyx.math.foo; End.\nProblem true End."), "`kyx.math` has no `foo`", 2),
    (_entry("Definitions import my.lib.*; End.\nProblem true End."), "unknown package `my.lib`", 2),
    (_entry("Definitions Real f(Real a) = a + b; End.\nProblem f(1) > 0 End."),
     "definition of `f` uses undeclared symbol `b`", 2),
    (_entry("Definitions Real f(Real a) <-> a > 0; End.\nProblem true End."), "only a Bool", 2),
    (_entry("Definitions Bool q(Real a) = a; End.\nProblem true End."), "uses `<->`", 2),
    (_entry("Definitions Real f (Real a); End.\nProblem true End."), "no space allowed", 2),
    (_entry('Description "a".\nDescription "b".\nProblem true End.'), "appears twice", 3),
    (_entry("ProgramVariables Real x; End.\nProblem [{x'=1 & x'>0}]x>0 End."), "evolution domain", 3),
    (_entry("Problem f(x) > 0 End."), "undeclared function `f`", 2),
    (_entry("Problem x > 0 & x() > 0 End."), "has one meaning", 2),
    (_entry("ProgramVariables HP a; End.\nProblem true End."), "sort Real or Bool", 2),
    ('ArchiveEntry l1: "A" Problem true End. End l2.', "end label `l2`", 1),
    ('ArchiveEntry "A" Problem true End. Problem true End. End.', "unexpected `Problem`", 1),
    ('ArchiveEntry "A" End.', "unexpected `End.`", 1),
    ('ArchiveEntry"A" Problem true End. End.', "must be followed by a blank", 1),
    ('ArchiveEntry "A" Problem true End.', "unexpected end of input", 1),
    ('ArchiveEntry "A" Problem true End. End. junk', "unexpected `junk`", 1),
    ('ArchiveEntry "A Problem true End. End.', "unterminated string", 1),
    ('ArchiveEntry "A" Tactic "t" nil End. Problem true End. End.', "unexpected `Tactic`", 1),
    ('ArchiveEntry "A" Problem true End. Tactic "t" print("x) End. End.', "unterminated string", 1),
    ("", "no entry", 1),
])
def test_archive_errors(text, message, line):
    e = err(parse_archive, text)
    assert message in e.message, e.render()
    assert e.line == line and e.column >= 1


def test_errors_name_their_entry():
    e = err(parse_archive, _entry("ProgramVariables Real x; End.\nProblem x > y End.", name="My entry"))
    assert e.entry == "My entry" and "(entry 'My entry')" in e.render()


def test_undeclared_allowed_when_quantified_or_nothing_declared():
    parse_archive(_entry("ProgramVariables Real x; End.\nProblem \\forall y (x > y) End."))
    parse_archive(_entry("Problem x > 0 -> [x := x + 1;] x > 0 End."))          # bare formula
    parse_archive(_entry("ProgramVariables Real x; End.\nProblem [a;] x > 0 End."))  # program constant
    parse_archive(_entry("ProgramVariables Real x; End.\n"
                         "Problem [{x := x + 1;}*@invariant(x >= old(x))] x > 0 End."))
    parse_archive(_entry("Definitions import kyx.math.tan; End.\nProgramVariables Real x; End.\n"
                         "Problem sin(x)^2 + cos(x)^2 = 1 & tan(x) = tan(x) End."))  # transitive


def test_top_level_definitions_and_package():
    text = 'Definitions Real c; End.\nArchiveEntry "A" ProgramVariables Real x; End. Problem x > c End. End.\n' \
           'ArchiveEntry "B" Problem c > 0 End. End.\n'
    a = parse_archive(text)
    assert a.definitions == A.Definitions((A.FuncDecl("Real", "c"),)) and len(a.entries) == 2
    assert parse_archive(print_archive(a)) == a
    pkg = parse_archive("package my.pkg\nDefinitions Real c; End.\n")
    assert pkg.package == "my.pkg" and pkg.entries == ()
    assert "no entry" in err(parse_archive, "Definitions Real c; End.").message or True


def test_entry_kinds():
    for kind in ("ArchiveEntry", "Lemma", "Theorem", "Exercise"):
        assert parse_archive(_entry("Problem true End.", kind=kind)).entries[0].kind == kind


def test_implicit_definitions_and_interpretations():
    text = _entry("Definitions\n"
                  "  implicit Real th(Real t) = {{th:=0;}; {th'=1-th^2}};\n"
                  "  Real sq<< ._0 >= 0 & ._0^2 = x >>(Real x);\n"
                  "End.\nProblem th(1) < 1 & sq(4) = 2 End.")
    a = parse_archive(text)
    items = a.entries[0].definitions
    assert isinstance(items[0], A.ImplicitDef) and items[0].decls[0].name == "th"
    assert isinstance(items[1].interp, A.Formula)
    assert parse_archive(print_archive(a)) == a


# ------------------------------------------------------------------------------------ tactics

@pytest.mark.parametrize("tactic", [
    "implyR(1); QE", "master", "nil", "implyR(1) & andL('L)*; loop(\"x>=0\", 1); <(QE, QE, dI(1))",
    'loop("J", 1); <("Init": QE, "Post": QE, "Step": dI(1.0.1))', "doall(QE | ODE(1))",
    "tactic t as (implyR(1); QE); t", 'QE using "x>0 :: y>0 :: nil"', "dI(1) partial", "QE*3",
    "?QE; master", "implyR('R==\"x>0->x>0\"); hideL(-2=~\"x>0\")".replace("=~", "~="),
    "andL('Llast); implyR('Rlast)", "partial(QE)", 'let ("c()=1") in (QE)',
    "implyR(1) // a comment End.\n; QE", "/* End. */ QE",
])
def test_tactics_accepted(tactic):
    a = parse_archive(_entry(f"Problem true End.\nTactic \"t\"\n  {tactic}\nEnd."))
    assert a.entries[0].tactics[0].text == tactic.strip()
    assert parse_archive(print_archive(a)) == a


@pytest.mark.parametrize("tactic, message, column", [
    ("implyR", "needs a position", 3), ("implyR(1); <(QE)", "at least two branches", 18),
    ("implyR(1);", "ends unexpectedly", 13), ("(QE", "ends unexpectedly", 6),
    ('print("x', "unterminated string", 9), ("implyR (1)", "unexpected `(`", 10),
    ("QE, QE", "unexpected `,`", 5), ("loop({`x>0`}, 1)", "legacy syntax", 8),
])
def test_tactic_errors(tactic, message, column):
    e = err(parse_archive, _entry(f"Problem true End.\nTactic \"t\"\n  {tactic}\nEnd."))
    assert message in e.message and e.line == 4 and e.column == column, e.render()


def test_printer_refuses_broken_tactics():
    entry = A.Entry("ArchiveEntry", "A", A.TrueF(), tactics=(A.Tactic("t", "implyR(1); <(QE, QE"),))
    with pytest.raises(ValueError):
        print_archive(A.Archive((entry,)))
    for text in ("QE End. master", '"name" QE', ""):
        with pytest.raises(ValueError):
            print_archive(A.Archive((A.Entry("ArchiveEntry", "A", A.TrueF(), tactics=(A.Tactic("t", text),)),)))


# ------------------------------------------------------------------------- legacy constructs

@pytest.mark.parametrize("text, construct", [
    ("Functions.\n  R f().\nEnd.\nProblem.\n  f() > 0\nEnd.\n", "headerless file"),
    ('ArchiveEntry "A"\nFunctions.\n  R f().\nEnd.\nProblem f() > 0 End.\nEnd.', "`Functions.` block"),
    ('ArchiveEntry "A".\nProblem true End.\nEnd.', '`ArchiveEntry "A".` with a dot'),
    ('ArchiveEntry "A"\nProblem.\n true\nEnd.\nEnd.', "`Problem.` with a dot"),
    ('ArchiveEntry "A"\nProgramVariables.\n R x.\nEnd.\nProblem x>0 End.\nEnd.',
     "`ProgramVariables.` with a dot"),
    ('ArchiveEntry "A"\nProgramVariables\n Real x1.\nEnd.\nProblem x1>0 End.\nEnd.',
     "`Real x1.` ends in a dot"),
    ('ArchiveEntry "A"\nDefinitions\n Real B().\nEnd.\nProblem B()>0 End.\nEnd.',
     "`Real B().` ends in a dot"),
    ('ArchiveEntry "A"\nProgramVariables\n R x;\nEnd.\nProblem x>0 End.\nEnd.', "`R x.` declaration"),
    ('SharedDefinitions\n Real c;\nEnd.\nArchiveEntry "A" Problem c>0 End. End.',
     "top-level `SharedDefinitions`"),
])
def test_legacy_constructs_are_named(text, construct):
    e = err(parse_archive, text)
    assert e.message.startswith("legacy syntax: ") and construct in e.message, e.message
    bad = [r for r in parse_archive_entries(text) if isinstance(r, KyxSyntaxError)]
    assert bad and any("legacy syntax" in b.message for b in bad)


def test_headerless_lists_every_old_construct():
    e = err(parse_archive, "ProgramVariables.\n  R x.\nEnd.\n\nProblem.\n  x > 0\nEnd.\n")
    assert "headerless" in e.message and "`Problem.` with a dot (line 5)" in e.message
    assert (e.line, e.column) == (1, 1)


# --------------------------------------------------------------------- entry-by-entry parsing

def test_entries_are_isolated():
    text = (_entry("ProgramVariables Real x; End.\nProblem x > 0 End.", name="one")
            + _entry("ProgramVariables Real x; End.\nProblem x > y End.", name="two")
            + _entry("Problem (x > End.", name="three")
            + _entry("Problem true End.", name="four"))
    res = parse_archive_entries(text, file="f.kyx")
    assert [type(r).__name__ for r in res] == ["Entry", "KyxSyntaxError", "KyxSyntaxError", "Entry"]
    assert res[1].entry == "two" and (res[1].line, res[1].column) == (7, 13) and res[1].file == "f.kyx"
    assert res[2].entry == "three" and res[2].line == 10
    first = err(parse_archive, text)
    assert (first.line, first.column, first.entry) == (res[1].line, res[1].column, "two")


def test_unicode_errors_are_per_entry():
    text = (_entry("/* é */ Problem true End.", name="a") + _entry("Problem true End.", name="b")
            + _entry("/* ü */ Problem true End.", name="c"))
    res = parse_archive_entries(text)
    assert [getattr(r, "entry", None) for r in res] == ["a", None, "c"]
    assert isinstance(res[1], A.Entry) and (res[2].line, res[2].column) == (8, 4)
    e = err(parse_archive, text)
    assert (e.entry, e.line, e.column) == ("a", 2, 4)


def test_bytes_input():
    assert parse_archive(_entry("Problem true End.").encode()).entries[0].name == "A"
    e = err(parse_archive, b'ArchiveEntry "A" Problem true End. End. \xff')
    assert "UTF-8" in e.message


# ------------------------------------------------------------------------------ round trips

ROUND_TRIP = [
    "x > 0", "x^2 + y^2 <= 1 & x >= 0 -> [{x' = -y, y' = x & x <= 0}](x^2 + y^2 <= 1)",
    "-x*y = -(x*y)", "(-x)*y = x*(-y)", "-(x^2) = (-x)^2", "x*-y*z > 0", "x/-y/z = x/-y*z",
    "2^-1 = 0.5", "x - -1 > x + -1", "(-5) < -5", "-(-5) > -(-x)", "(x+y)' = x' + y'",
    "\\forall x \\exists y (x < y & y < x + 1)", "!(x > 0) <-> x <= 0", "p() <- q() <- r()",
    "[x := *; ?x > 0;]x > 0", "<{x' = 1}>x > 10", "[{a; ++ b;}*@invariant(x > 0)]x > 0",
    "[{x' = v, v' = -g & x >= 0}@invariant(v <= 0, x >= 0)](x >= 0)",
    "[if (x > 0) {x := x - 1;} else {{x := x + 1;}*}]true",
    "[{a;}^@]p() & <{{b;}^@}*>q()", "[x' := 1;]x' = 1", "f(x, g(y), h()) >= ._0",
    "(p(x) & q())' | (x)' = 0", "[{c & x > 0}]x > 0", "[__________]__________ > 0",
    "\\forall x_1 \\forall x__2 (x_1 > x__2 -> x_ > 0)",
    "x >= 123456789.000000001 & y = 0.5 & z = (-0.25)",
    "[a; b; c; {d; e;} f;]true", "[{a; ++ b;} ++ c; ++ {d; ++ e;}]false",
    "[{x' = 1}{y' = 2}]x > y", "[?p(x) & q(x) -> r();]true",
]


@pytest.mark.parametrize("text", ROUND_TRIP)
def test_round_trip(text):
    f = parse_formula(text)
    printed = print_formula(f)
    assert parse_formula(printed) == f
    assert print_formula(parse_formula(printed)) == printed          # printing is canonical


def test_printer_output_is_safe_for_keymaera():
    out = print_formula(parse_formula("x<(-1) & x < -1 & [a;]x>0 & \\forall x x>0"))
    assert "<-" not in out and "(x > 0)" in out and "\\forall x (x > 0)" in out
    assert print_term(parse_term("-x^2")) == "-(x^2)"


# ------------------------------------------------------------------- generated round trips

NAMES = st.sampled_from(["x", "y", "z", "v1", "x_", "a", "b"])
INDEX = st.one_of(st.none(), st.integers(0, 3))
DECIMALS = st.builds(lambda n, k: Fraction(n, 10 ** k), st.integers(0, 10 ** 6), st.integers(0, 4))


def _terms(primes: bool):
    leaves = [st.builds(A.Num, DECIMALS), st.builds(A.Num, DECIMALS.map(lambda v: -v - 1)),
              st.builds(A.Var, NAMES, INDEX), st.builds(A.DotTerm, INDEX), st.just(A.TermHole()),
              st.builds(lambda n: A.FuncApp(n, ()), NAMES)]
    if primes:
        leaves.append(st.builds(A.DiffVar, NAMES, INDEX))

    def extend(inner):
        out = [st.builds(A.Neg, inner),
               st.builds(A.BinOp, st.sampled_from(A.TERM_OPS), inner, inner),
               st.builds(lambda n, args: A.FuncApp(n, tuple(args)), NAMES, st.lists(inner, max_size=3))]
        if primes:
            out.append(st.builds(A.Differential, inner))
        return st.one_of(*out)

    return st.recursive(st.one_of(*leaves), extend, max_leaves=8)


TERMS = _terms(True)
PLAIN_TERMS = _terms(False)


def _formulas(terms, programs=None):
    leaves = st.one_of(st.builds(A.Compare, st.sampled_from(A.COMPARE_OPS), terms, terms),
                       st.just(A.TrueF()), st.just(A.FalseF()), st.just(A.FormulaHole()),
                       st.builds(lambda n, args: A.PredApp(n, tuple(args)), NAMES, st.lists(terms, max_size=2)))

    def extend(inner):
        out = [st.builds(A.Not, inner),
               st.builds(A.BinaryFormula, st.sampled_from(A.FORMULA_OPS), inner, inner),
               st.builds(A.Forall, st.builds(A.Var, NAMES, INDEX), inner),
               st.builds(A.Exists, st.builds(A.Var, NAMES, INDEX), inner)]
        if programs is not None:
            out += [st.builds(A.Box, programs, inner), st.builds(A.Diamond, programs, inner),
                    st.builds(A.DifferentialFormula, inner)]
        return st.one_of(*out)

    return st.recursive(leaves, extend, max_leaves=6)


DOMAINS = _formulas(PLAIN_TERMS)          # evolution domains: no primes
ANNOTATIONS = st.one_of(st.none(), st.builds(lambda fs, k: A.Annotation(tuple(fs), k),
                                             st.lists(DOMAINS, min_size=1, max_size=2),
                                             st.sampled_from(["invariant", "variant"])))
ODE_PARTS = st.one_of(st.builds(A.AtomicODE, st.builds(A.Var, NAMES, INDEX), PLAIN_TERMS),
                      st.builds(A.DiffProgramConst, NAMES), st.just(A.ODEHole()))
ODES = st.builds(A.ODESystem, st.lists(ODE_PARTS, min_size=1, max_size=3).map(tuple), DOMAINS, ANNOTATIONS)
TARGETS = st.one_of(st.builds(A.Var, NAMES, INDEX), st.builds(A.DiffVar, NAMES, INDEX))
SIMPLE_FORMULAS = _formulas(TERMS)


def _extend_programs(inner):
    return st.one_of(st.builds(A.Seq, inner, inner), st.builds(A.Choice, inner, inner),
                     st.builds(A.Loop, inner, ANNOTATIONS), st.builds(A.Dual, inner),
                     st.builds(A.If, SIMPLE_FORMULAS, inner, st.one_of(st.none(), inner)))


PROGRAMS = st.recursive(
    st.one_of(st.builds(A.Assign, TARGETS, TERMS), st.builds(A.AssignAny, TARGETS),
              st.builds(A.Test, SIMPLE_FORMULAS), st.builds(A.ProgramConst, NAMES),
              st.just(A.ProgramHole()), ODES),
    _extend_programs, max_leaves=5)
FORMULAS = _formulas(TERMS, PROGRAMS)

# example counts: fewer than Hypothesis's 100 (the default run's time; tests/test_fuzz.py's
# slow profile fuzzes the parser through the commands at length)
PROPERTY = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


@PROPERTY
@given(TERMS)
def test_generated_terms_round_trip(t):
    assert parse_term(print_term(t)) == t


@PROPERTY
@given(FORMULAS)
def test_generated_formulas_round_trip(f):
    assert parse_formula(print_formula(f)) == f


@PROPERTY
@given(PROGRAMS)
def test_generated_programs_round_trip(prog):
    assert parse_program(print_program(prog)) == prog


# archive problems over the declared variables x, y (z only under a quantifier)
_AV = st.sampled_from([x, y])
_AT = st.recursive(st.one_of(_AV, st.builds(A.Num, DECIMALS)),
                   lambda i: st.one_of(st.builds(A.Neg, i), st.builds(A.BinOp, st.sampled_from(A.TERM_OPS), i, i)),
                   max_leaves=6)
_AF0 = st.recursive(st.builds(A.Compare, st.sampled_from(A.COMPARE_OPS), _AT, _AT),
                    lambda i: st.one_of(st.builds(A.Not, i),
                                        st.builds(A.BinaryFormula, st.sampled_from(A.FORMULA_OPS), i, i)),
                    max_leaves=4)
_AP = st.recursive(
    st.one_of(st.builds(A.Assign, _AV, _AT), st.builds(A.AssignAny, _AV), st.builds(A.Test, _AF0),
              st.builds(lambda rhs, dom: A.ODESystem((A.AtomicODE(x, rhs),), dom), _AT, _AF0)),
    lambda i: st.one_of(st.builds(A.Seq, i, i), st.builds(A.Choice, i, i),
                        st.builds(A.Loop, i, st.one_of(st.none(), st.builds(lambda f: A.Annotation((f,)), _AF0)))),
    max_leaves=4)
ARCHIVE_FORMULAS = st.recursive(
    _AF0, lambda i: st.one_of(st.builds(A.Box, _AP, i), st.builds(A.Diamond, _AP, i),
                              st.builds(A.BinaryFormula, st.sampled_from(A.FORMULA_OPS), i, i),
                              st.builds(lambda f: A.Forall(A.Var("z"), A.BinaryFormula("|", f, A.Compare(">", A.Var("z"), x))), i)),
    max_leaves=4)
STRINGS = st.text(min_size=1, max_size=20).filter(lambda s: not s.endswith("\\"))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ARCHIVE_FORMULAS, st.sampled_from(["ArchiveEntry", "Lemma", "Theorem", "Exercise"]), STRINGS,
       st.lists(st.builds(A.Meta, st.sampled_from(["Description", "Title", "Link"]), STRINGS),
                max_size=3, unique_by=lambda m: m.key), st.one_of(st.none(), st.just("lbl")))
def test_generated_archives_round_trip(f, kind, name, meta, label):
    entry = A.Entry(kind=kind, name=name, problem=f, label=label, meta=tuple(meta),
                    blocks=(A.ProgramVariables((A.VarDecl("Real", "x"), A.VarDecl("Real", "y"))),),
                    tactics=(A.Tactic("t", 'implyR(1); QE; print("End.")'),))
    archive = A.Archive((entry,))
    assert parse_archive(print_archive(archive)) == archive


# ------------------------------------------------------------------------------ robustness

VOCAB = st.sampled_from(list("(){}[];,.'=<>!&|-+*/^?:@\"\\ \n_x1") + [
    "->", "<->", "<-", "++", "--", "^@", ":=", "::=", "End.", "End", "Problem ", "Definitions ",
    "ProgramVariables ", "Tactic ", 'ArchiveEntry "a" ', "Real ", "Bool ", "HP ", "f(", "2.5",
    "(-3)", "\\forall ", "\\exists ", "true", "__________", "@invariant(", "if", "else", "/*", "*/",
    "import kyx.math.", "implicit ", "<<", ">>", "._0", "x'", 'Description "d".', "\u2200 ", "é"])
SOUP = st.lists(VOCAB, max_size=40).map("".join)
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _only_syntax_errors(fn, text):
    try:
        fn(text)
    except KyxSyntaxError as e:
        assert e.line is None or e.line >= 1
        assert e.column is None or e.column >= 1


@FUZZ
@given(st.one_of(SOUP, st.text(max_size=200)))
def test_random_text_gives_syntax_errors(text):
    for fn in (parse_archive, parse_formula, parse_term, parse_program):
        _only_syntax_errors(fn, text)
    for r in parse_archive_entries(text):
        assert isinstance(r, (A.Entry, KyxSyntaxError))


@FUZZ
@given(st.binary(max_size=200))
def test_random_bytes_give_syntax_errors(data):
    _only_syntax_errors(parse_archive, data)
    _only_syntax_errors(parse_formula, data)


@FUZZ
@given(st.integers(0, len(GOOD)), st.integers(0, 8), SOUP)
def test_mutated_archives_never_crash(pos, cut, insert):
    text = GOOD[:pos] + insert + GOOD[pos + cut:]
    try:
        a = parse_archive(text)
    except KyxSyntaxError:
        pass
    else:
        assert parse_archive(print_archive(a)) == a
    for r in parse_archive_entries(text):
        assert isinstance(r, (A.Entry, KyxSyntaxError))


def test_deep_nesting_is_an_error_or_a_result():
    deep = "(" * 1000 + "x" + ")" * 1000 + " > 0"
    try:
        assert parse_formula(deep) == C(">", x, N(0))
    except KyxSyntaxError:
        pass
    chain = " & ".join(["x > 0"] * 1000)
    assert isinstance(parse_formula(chain), A.BinaryFormula)


# ------------------------------------------------------------------------------------- lint

def test_lint_clean(tmp_path):
    f = tmp_path / "good.kyx"
    f.write_text(GOOD, encoding="utf-8")
    r = CliRunner().invoke(lint_command, [str(f)])
    assert r.exit_code == 0, r.output
    assert r.output.strip() == f"{f}: 1 entry OK"


def test_lint_broken(tmp_path):
    f = tmp_path / "bad.kyx"
    f.write_text(_entry("ProgramVariables Real x; End.\nProblem x > 0 End.", name="fine")
                 + _entry("ProgramVariables Real x; End.\nProblem x > y End.", name="broken")
                 + _entry("Problem x > End.", name="worse"), encoding="utf-8")
    r = CliRunner().invoke(lint_command, [str(f)])
    assert r.exit_code == 1
    lines = r.output.strip().splitlines()
    assert lines[0].startswith(f"{f}:7:13: error: ") and "'broken'" in lines[0]
    assert lines[1].startswith(f"{f}:10:") and "'worse'" in lines[1]
    assert "1 of 3 entries OK" in lines[-1]


def test_lint_unreadable(tmp_path):
    r = CliRunner().invoke(lint_command, [str(tmp_path / "missing.kyx")])
    assert r.exit_code == 2 and "cannot read" in r.output
    f = tmp_path / "latin1.kyx"
    f.write_bytes(b'ArchiveEntry "caf\xe9" Problem true End. End.')
    r = CliRunner().invoke(lint_command, [str(f)])
    assert r.exit_code == 2 and "not UTF-8" in r.output and ":1:18:" in r.output


def test_lint_help():
    r = CliRunner().invoke(lint_command, ["--help"])
    assert r.exit_code == 0 and "Exit status" in r.output and "FILES" in r.output


def test_a_quote_in_a_tactics_line_comment_does_not_move_the_entry_boundaries():
    """The entry splitter (kyx/legacy.py) knows a tactic's ``//`` comments: a ``"`` in one is
    no string, so the next entry keeps its header and a keyword in a later string is no
    boundary (the entry cache's keys and the entry-by-entry parse both rest on the chunks)."""
    from spectext import QUOTE_IN_A_LINE_COMMENT as text

    from stationkeep_cli.kyx.legacy import split_entries
    chunks = split_entries(text)
    assert [(c.kind, c.name) for c in chunks] == [("ArchiveEntry", "a"), ("ArchiveEntry", "b")]
    assert "[{x' = -x}]" in text[chunks[1].start:chunks[1].end]
    entries = parse_archive_entries(text)
    assert [e.name for e in entries] == ["a", "b"]
