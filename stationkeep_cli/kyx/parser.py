"""Parser of KeYmaera X 5 archives and dL expressions (lark, LALR(1), contextual lexer).

Public API::

    parse_archive(text, *, file=None) -> Archive             first error raises KyxSyntaxError
    parse_archive_entries(text, *, file=None) -> list[Entry | KyxSyntaxError]
    parse_formula(text) -> Formula
    parse_term(text) -> Term
    parse_program(text) -> Program

Every error is a :class:`stationkeep_cli.errors.KyxSyntaxError` with a 1-based line and column
(and the entry name inside an archive).  Files in the KeYmaera X 4 dialect get a message that
names the old construct (see :mod:`stationkeep_cli.kyx.legacy`).

One piece (about 1100 lines): the lark callbacks that build the AST and the error messages belong to one grammar.
"""
from __future__ import annotations

import re
import threading
from fractions import Fraction
from decimal import Decimal
from importlib import resources
from typing import Callable, List, Optional, Union

from lark import Lark, Token
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from ..errors import KyxSyntaxError
from . import ast as A
from . import legacy
from .lexical import ALLOWED_UNICODE, RESERVED, split_ident, strip_bom
from .semantics import EntryContext, check_entry, check_shared
from .tactic import TacticError, check_tactic, offset_to_line_col

__all__ = ["parse_archive", "parse_archive_entries", "parse_formula", "parse_term", "parse_program"]

_STARTS = ["archive", "header_chunk", "entry_chunk", "formula_only", "term_only", "program_only"]


# ------------------------------------------------------------------------------ typing helpers

class _Amb:
    """An expression that is a term or a formula depending on where it is used
    (``x``: variable or nullary predicate; ``f(x)``: function or predicate; ``__________``)."""

    __slots__ = ("to_term", "to_formula", "what")

    def __init__(self, to_term: Callable[[], A.Term], to_formula: Callable[[], A.Formula], what: str):
        self.to_term = to_term
        self.to_formula = to_formula
        self.what = what


class _Signed:
    """An operand of `*`, `/` or `^` with the number of prefix minus signs (KeYmaera X's
    Left/Right distinction in DLParser.signed): ``x * -y * z`` is ``x * -(y*z)``."""

    __slots__ = ("term", "negated")

    def __init__(self, term: A.Term, negated: bool):
        self.term = term
        self.negated = negated


_TERM_KIND_NAMES = {
    A.TrueF: "`true`", A.FalseF: "`false`", A.Compare: "a comparison", A.Not: "a negation `!`",
    A.BinaryFormula: "a formula", A.Forall: "a quantifier", A.Exists: "a quantifier",
    A.Box: "a box modality", A.Diamond: "a diamond modality", A.PredApp: "a predicate",
    A.DifferentialFormula: "a differential formula", A.FormulaHole: "a formula",
}


def _describe(x) -> str:
    if isinstance(x, _Amb):
        return x.what
    if isinstance(x, A.Formula):
        return _TERM_KIND_NAMES.get(type(x), "a formula")
    if isinstance(x, A.Term):
        return "a term"
    return "a program"


def _contains_differential(f) -> Optional[str]:
    """The first primed construct in a formula/term, as text, or None."""
    stack = [f]
    while stack:
        x = stack.pop()
        if isinstance(x, A.DiffVar):
            return x.name + (f"_{x.index}" if x.index is not None else "") + "'"
        if isinstance(x, (A.Differential, A.DifferentialFormula)):
            return "(...)'"
        if isinstance(x, (A.Box, A.Diamond)):
            stack.append(x.body)
            stack.append(x.program)
            continue
        for v in getattr(x, "__dict__", {}).values():
            if isinstance(v, tuple):
                stack.extend(v)
            elif isinstance(v, (A.Term, A.Formula, A.Program, A.AtomicODE, A.Annotation)):
                stack.append(v)
    return None


# --------------------------------------------------------------------------------- transformer

class _AstBuilder:
    """Inline LALR callbacks: builds the typed AST while parsing (no parse tree, no recursion)."""

    def __init__(self):
        self.reset("", None)

    def reset(self, text: str, file: Optional[str], shared: Optional[EntryContext] = None):
        self.text = text
        self.file = file
        self.entry_name: Optional[str] = None
        self.shared: Optional[EntryContext] = shared
        self.annotations: List[A.Annotation] = []
        self.occurrences: dict = {}     # (name, index) -> [(pos, line, col)] in the current entry
        self.primes: List[Token] = []   # primed tokens of the current entry (domain check)
        self.last_entry_end = -1

    # ---- errors and lexical checks

    def error(self, msg: str, tok=None, *, line=None, column=None) -> KyxSyntaxError:
        if tok is not None and isinstance(tok, Token):
            line, column = tok.line, tok.column
        return KyxSyntaxError(msg, file=self.file, line=line, column=column, entry=self.entry_name)

    def _id(self, tok: Token):
        """Validate an identifier token; returns (name, index) and records its position."""
        value = str(tok)
        try:
            name, index = split_ident(value)
        except ValueError as ex:
            raise self.error(str(ex), tok) from None
        self.occurrences.setdefault((name, index), []).append((tok.start_pos, tok.line, tok.column))
        return name, index

    def _primed_id(self, tok: Token):
        self.primes.append(tok)
        base = Token(tok.type, str(tok)[:-1], tok.start_pos, tok.line, tok.column)
        base.end_pos = tok.end_pos - 1
        return self._id(base)

    def as_term(self, x, tok=None) -> A.Term:
        if isinstance(x, A.Term):
            return x
        if isinstance(x, _Amb):
            return x.to_term()
        raise self.error(f"expected a term here, found {_describe(x)}", tok)

    def as_formula(self, x, tok=None) -> A.Formula:
        if isinstance(x, A.Formula):
            return x
        if isinstance(x, _Amb):
            return x.to_formula()
        if isinstance(x, A.Term):
            raise self.error("expected a formula here, found a term (a comparison such as `t > 0` "
                             "is a formula; a term alone is not)", tok)
        raise self.error(f"expected a formula here, found {_describe(x)}", tok)

    def _first_token(self, children):
        for c in children:
            if isinstance(c, Token):
                return c
        return None

    # ---- starts

    def formula_only(self, c):
        return self.as_formula(c[0], None)

    def term_only(self, c):
        return self.as_term(c[0], None)

    def program_only(self, c):
        return c[0]

    # ---- archive

    def archive(self, c):
        package = None
        shared = None
        entries = []
        for x in c:
            if isinstance(x, tuple) and x and x[0] == "package":
                package = x[1]
            elif isinstance(x, A.Definitions):
                shared = x
            elif isinstance(x, A.Entry):
                entries.append(x)
        if not entries and package is None:
            raise KyxSyntaxError(
                "no entry: an archive needs at least one `ArchiveEntry \"name\" ... End.` "
                "(only a definitions package `package p.q Definitions ... End.` may have none)",
                file=self.file, line=1, column=1)
        return A.Archive(entries=tuple(entries), package=package, definitions=shared)

    def header_chunk(self, c):
        package = None
        shared = None
        for x in c:
            if isinstance(x, tuple) and x and x[0] == "package":
                package = x[1]
            elif isinstance(x, A.Definitions):
                shared = x
        return package, shared

    def entry_chunk(self, c):
        return c[0]

    def package(self, c):
        return ("package", str(c[1]))

    def shared_defs(self, c):
        defs = A.Definitions(_flatten(c[1:-1]))
        self.shared = check_shared(defs, self)
        return defs

    def entry_head(self, c):
        kind = str(c[0])
        label = None
        if len(c) == 4:
            label = str(c[1])
            self._check_label(c[1])
        name = _string_value(c[-1])
        self.entry_name = name
        self.annotations = []
        self.occurrences = {}
        self.primes = []
        return ("head", kind, label, name, c[0])

    def _check_label(self, tok):
        if not re.fullmatch(r"[a-zA-Z][a-zA-Z0-9_]*", str(tok)):
            raise self.error(f"`{tok}` is not a valid entry label", tok)

    def meta(self, c):
        return ("meta", A.Meta(str(c[0]), _string_value(c[1])), c[0])

    def program_variables(self, c):
        decls = []
        for group in c[1:-1]:
            decls.extend(group)
        return A.ProgramVariables(tuple(decls))

    def pv_decl(self, c):
        sort_tok = c[0]
        sort = str(sort_tok)
        if sort not in ("Real", "Bool"):
            raise self.error(f"a program variable has sort Real or Bool, not {sort}", sort_tok)
        out = []
        for tok in c[1:]:
            if tok.type == "IDENT":
                name, index = self._id(tok)
                out.append(A.VarDecl(sort, name, index, line=tok.line, column=tok.column))
        return out

    def definitions(self, c):
        return A.Definitions(_flatten(c[1:-1]))

    def problem(self, c):
        return ("problem", self.as_formula(c[1], c[0]), c[0], c[-1])

    def tactic(self, c):
        name = None
        body_tok = c[-2]
        if len(c) == 4:
            name = _string_value(c[1])
        text = str(body_tok).strip()
        try:
            if text not in _VALID_TACTICS:        # 60 distinct of 218 in basic + essential
                check_tactic(text)
                if len(_VALID_TACTICS) < 4096:
                    _VALID_TACTICS.add(text)
        except TacticError as ex:
            line, col = offset_to_line_col(text, ex.offset, body_tok.line, body_tok.column)
            label = f" in tactic {name!r}" if name else ""
            raise self.error(ex.message + label, line=line, column=col) from None
        return A.Tactic(name, text, line=c[0].line)

    def entry_end(self, c):
        if len(c) == 1:
            return ("end", None, c[0])
        label = str(c[1]) if len(c) == 3 else None
        return ("end", label, c[0])

    def entry(self, c):
        head = c[0]
        _, kind, label, name, head_tok = head
        meta: List[A.Meta] = []
        meta_after: List[A.Meta] = []
        blocks = []
        tactics = []
        problem = None
        seen_keys: dict = {}      # per meta block, as DLArchiveParser.metaInfo checks it
        for x in c[1:]:
            if isinstance(x, tuple) and x[0] == "problem" and problem is None:
                seen_keys = {}
            if isinstance(x, tuple) and x[0] == "meta":
                m, tok = x[1], x[2]
                if m.key in seen_keys:
                    raise self.error(f"meta information `{m.key}` appears twice in this entry "
                                     f"(first on line {seen_keys[m.key]}); KeYmaera X rejects "
                                     f"a repeated key", tok)
                seen_keys[m.key] = tok.line
                (meta if problem is None else meta_after).append(m)
            elif isinstance(x, (A.Definitions, A.ProgramVariables)):
                blocks.append(x)
            elif isinstance(x, tuple) and x[0] == "problem":
                problem = x
            elif isinstance(x, A.Tactic):
                tactics.append(x)
            elif isinstance(x, tuple) and x[0] == "end":
                end_label, end_tok = x[1], x[2]
                if end_label is not None and end_label != label:
                    raise self.error(f"end label `{end_label}` does not match the entry's label "
                                     f"`{label}`" if label else
                                     f"end label `{end_label}` but the entry has no label", end_tok)
        entry = A.Entry(kind=kind, name=name, problem=problem[1], label=label, meta=tuple(meta),
                        blocks=tuple(blocks), tactics=tuple(tactics), meta_after=tuple(meta_after),
                        line=head_tok.line, column=head_tok.column)
        try:
            check_entry(entry, self, problem_span=(problem[2].start_pos, problem[3].start_pos))
        except KyxSyntaxError as e:
            e.semantic = True  # found after the entry parsed: never a legacy construct
            raise
        self.last_entry_end = c[-1][2].end_pos
        self.entry_name = None
        return entry

    # ---- definitions

    def sort(self, c):
        return c[0]

    def param(self, c):
        sort = str(c[0])
        if sort not in ("Real", "Bool"):
            raise self.error(f"a parameter has sort Real or Bool, not {sort}", c[0])
        if len(c) == 1:
            return A.Param(sort)
        name, index = self._id(c[1])
        return A.Param(sort, name, index)

    def params(self, c):
        return ("params", tuple(x for x in c if isinstance(x, A.Param)), c[0])

    def interp(self, c):
        return ("interp", self.as_formula(c[1], c[0]), c[0])

    def decl_part(self, c):
        tok = c[0]
        name, index = self._id(tok)
        interp = None
        params = None
        prev_end = tok.end_pos
        for x in c[1:]:
            if x[0] == "interp":
                if x[2].start_pos != prev_end:
                    raise self.error("no space allowed between a declared name and `<<`", x[2])
                interp = x[1]
                prev_end = None
            elif x[0] == "params":
                if prev_end is not None and x[2].start_pos != prev_end:
                    raise self.error(f"no space allowed between `{tok}` and `(` in a declaration "
                                     f"(KeYmaera X reads `{tok} (` as two declarations)", x[2])
                params = x[1]
        return (name, index, params, interp, tok)

    def _decl(self, sort_tok, part, body=None):
        sort = str(sort_tok)
        name, index, params, interp, tok = part
        if sort in ("HP", "HG"):
            if index is not None:
                raise self.error("program symbols cannot have an index", tok)
            if params is not None or interp is not None:
                raise self.error(f"a program symbol `{name}` takes no arguments", tok)
            return A.ProgDecl(sort, name, None, line=sort_tok.line, column=sort_tok.column)
        return A.FuncDecl(sort, name, index, params, interp, body, line=sort_tok.line,
                          column=sort_tok.column)

    def decl_list(self, c):
        sort_tok = c[0]
        parts = [x for x in c[1:] if isinstance(x, tuple)]
        return _Many([self._decl(sort_tok, p) for p in parts])

    def func_def(self, c):
        sort_tok, part, eq, body = c[0], c[1], c[2], c[3]
        if str(sort_tok) != "Real":
            raise self.error(f"`{part[0]}` is declared {sort_tok}: a {sort_tok} definition uses "
                             f"`<->`" if str(sort_tok) == "Bool" else
                             f"a {sort_tok} symbol is defined with `::=`", eq)
        if part[3] is not None:
            raise self.error(f"`{part[0]}` has an interpretation `<<...>>` and a definition", eq)
        return self._decl(sort_tok, part, self.as_term(body, eq))

    def pred_def(self, c):
        sort_tok, part, eqv, body = c[0], c[1], c[2], c[3]
        if str(sort_tok) != "Bool":
            raise self.error(f"`{part[0]}` is declared {sort_tok}: only a Bool symbol is defined "
                             f"with `<->`" + (" (use `=`)" if str(sort_tok) == "Real" else ""), eqv)
        if part[3] is not None:
            raise self.error(f"`{part[0]}` has an interpretation `<<...>>` and a definition", eqv)
        return self._decl(sort_tok, part, self.as_formula(body, eqv))

    def prog_def(self, c):
        sort_tok, name_tok = c[0], c[1]
        if str(sort_tok) not in ("HP", "HG"):
            raise self.error(f"`::=` defines a program (HP or HG), but `{name_tok}` is declared "
                             f"{sort_tok}", c[2])
        name, index = self._id(name_tok)
        if index is not None:
            raise self.error("program symbols cannot have an index", name_tok)
        body = c[4]
        if isinstance(body, tuple) and body[0] == "ode_program":
            body = A.ODESystem(body[1], body[2])
        return A.ProgDecl(str(sort_tok), name, body, line=sort_tok.line, column=sort_tok.column)

    def import_names(self, c):
        if len(c) == 1 and c[0].type == "STAR":
            return (("*",), False)
        names = []
        for tok in c:
            if tok.type == "IDENT":
                name, index = self._id(tok)
                names.append(str(tok))
        return (tuple(names), len(c) > 1)

    def import_def(self, c):
        tok = c[0]
        path = tuple(p for p in str(c[1]).split(".") if p)
        names, braces = c[2]
        return A.Import(path, names, braces, line=tok.line, column=tok.column)

    def implicit_def(self, c):
        tok = c[0]
        sort_tok = c[1]
        parts = [x for x in c[2:] if isinstance(x, tuple)]
        program = [x for x in c if isinstance(x, A.Program)][0]
        decls = []
        for p in parts:
            name, index, params, interp, ptok = p
            if str(sort_tok) != "Real" or params is None or len(params) != 1 or \
                    params[0].sort != "Real" or interp is not None:
                raise self.error("implicit ODE definitions declare real-valued functions of one "
                                 "real argument: `implicit Real f(Real t) = {...};`", ptok)
            decls.append(A.FuncDecl("Real", name, index, params, None, None, line=ptok.line,
                                    column=ptok.column))
        if len({p.params[0].name for p in decls}) != 1:
            raise self.error("implicit ODE definitions must all use the same time argument", tok)
        return A.ImplicitDef(tuple(decls), program, line=tok.line, column=tok.column)

    # ---- programs

    def choice(self, c):
        return A.Choice(c[0], c[2])

    def dchoice(self, c):
        return A.Dual(A.Choice(A.Dual(c[0]), A.Dual(c[2])))

    def seq(self, c):
        result = c[-1]
        for p in reversed(c[:-1]):
            result = A.Seq(p, result)
        return result

    def seq_item(self, c):
        return c[0]

    def dual(self, c):
        return A.Dual(c[0])

    def prog_const(self, c):
        name, index = self._id(c[0])
        if index is not None:
            raise self.error("program symbols cannot have an index", c[0])
        return A.ProgramConst(name)

    def prog_const_dual(self, c):
        return A.Dual(self.prog_const(c))

    def var(self, c):
        tok = c[0]
        if tok.type == "PRIMED_IDENT":
            name, index = self._primed_id(tok)
            return A.DiffVar(name, index)
        name, index = self._id(tok)
        return A.Var(name, index)

    def assign(self, c):
        return A.Assign(c[0], self.as_term(c[2], c[1]))

    def assign_any(self, c):
        return A.AssignAny(c[0])

    def test(self, c):
        return A.Test(self.as_formula(c[1], c[0]))

    def if_(self, c):
        cond = self.as_formula(c[2], c[1])
        then = c[4]
        else_ = c[6] if len(c) > 5 else None
        return A.If(cond, then, else_)

    def brace_p(self, c):
        return c[1]

    def loop(self, c):
        ann = c[4] if len(c) > 4 else None
        return A.Loop(c[1], ann)

    def dloop(self, c):
        return A.Dual(A.Loop(A.Dual(c[1])))

    def prog_hole(self, c):
        return A.ProgramHole()

    def odesystem(self, c):
        _, odes, domain, domain_tok = c[1]
        ann = c[3] if len(c) > 3 else None
        if domain_tok is not None:
            primed = _contains_differential(domain)
            if primed is not None:
                where = next((t for t in self.primes if domain_tok.start_pos < t.start_pos
                              < c[2].start_pos), None)
                raise self.error(
                    f"primed symbol `{primed}` in the evolution domain constraint of an ODE: "
                    f"KeYmaera X allows no differentials in evolution domains (use the "
                    f"right-hand sides of the ODE instead)", where if where is not None else domain_tok)
        return A.ODESystem(odes, domain, ann)

    def ode_exercise(self, c):
        ann = c[1] if len(c) > 1 else None
        return A.ODESystem((A.ODEHole(),), A.TrueF(), ann)

    def ode_program(self, c):
        odes = []
        domain = A.TrueF()
        domain_tok = None
        for x in c:
            if isinstance(x, tuple) and x[0] == "domain":
                domain, domain_tok = x[1], x[2]
            else:
                odes.append(x)
        return ("ode_program", tuple(odes), domain, domain_tok)

    def ode_more(self, c):
        return c[1]

    def ode_domain(self, c):
        return ("domain", self.as_formula(c[1], c[0]), c[0])

    def atomic_ode(self, c):
        name, index = self._primed_id(c[0])
        return A.AtomicODE(A.Var(name, index), self.as_term(c[2], c[1]))

    def dp_const(self, c):
        name, index = self._id(c[0])
        if index is not None:
            raise self.error("differential program symbols cannot have an index", c[0])
        return A.DiffProgramConst(name)

    def dp_hole(self, c):
        return A.ODEHole()

    def annotation(self, c):
        kind = str(c[0])[1:]
        formulas = tuple(self.as_formula(x, c[0]) for x in c[2:-1] if not isinstance(x, Token))
        ann = A.Annotation(formulas, kind)
        self.annotations.append(ann)
        return ann

    # ---- formulas

    def equiv(self, c):
        return A.BinaryFormula("<->", self.as_formula(c[0], c[1]), self.as_formula(c[2], c[1]))

    def backimp(self, c):
        tok = c[1]
        if str(tok) == "<-":
            before = self.text[tok.start_pos - 1] if tok.start_pos > 0 else ""
            after = self.text[tok.end_pos] if tok.end_pos < len(self.text) else ""
            if not (before.isspace() or self.text[max(0, tok.start_pos - 2):tok.start_pos] == "*/") \
                    or not after.isspace():
                raise self.error("`<-` is reverse implication and needs blanks around it (`p <- q`);"
                                 " for a comparison with a negative number write `x < -1`", tok)
        # KeYmaera X: p <- q is Imply(q, p)
        return A.BinaryFormula("->", self.as_formula(c[2], tok), self.as_formula(c[0], tok))

    def imply(self, c):
        return A.BinaryFormula("->", self.as_formula(c[0], c[1]), self.as_formula(c[2], c[1]))

    def or_(self, c):
        return A.BinaryFormula("|", self.as_formula(c[0], c[1]), self.as_formula(c[2], c[1]))

    def and_(self, c):
        return A.BinaryFormula("&", self.as_formula(c[0], c[1]), self.as_formula(c[2], c[1]))

    def not_(self, c):
        return A.Not(self.as_formula(c[1], c[0]))

    def qvars(self, c):
        out = []
        prev = None
        for tok in c:
            if prev is not None and tok.start_pos != prev.end_pos:
                raise self.error("no blanks allowed around `,` in a quantifier's variable list "
                                 "(`\\forall x,y P`); or write `\\forall x \\forall y P`", tok)
            if tok.type == "IDENT":
                name, index = self._id(tok)
                out.append((A.Var(name, index), tok))
            prev = tok
        return out

    def forall(self, c):
        body = self.as_formula(c[2], c[0])
        for v, _ in c[1]:
            body = A.Forall(v, body)
        return body

    def exists(self, c):
        body = self.as_formula(c[2], c[0])
        for v, _ in c[1]:
            body = A.Exists(v, body)
        return body

    def box(self, c):
        return A.Box(c[1], self.as_formula(c[3], c[2]))

    def diamond(self, c):
        return A.Diamond(c[1], self.as_formula(c[3], c[2]))

    def cmp_op(self, c):
        return c[0]

    _CMP = {"=": "=", "!=": "!=", "\u2260": "!=", ">": ">", ">=": ">=", "\u2265": ">=", "<": "<",
            "<=": "<=", "\u2264": "<="}

    def compare(self, c):
        op = c[1]
        return A.Compare(self._CMP[str(op)], self.as_term(c[0], op), self.as_term(c[2], op))

    # ---- terms

    def plus(self, c):
        return A.BinOp("+", self.as_term(c[0], c[1]), self.as_term(c[2], c[1]))

    def minus(self, c):
        return A.BinOp("-", self.as_term(c[0], c[1]), self.as_term(c[2], c[1]))

    def neg(self, c):
        return A.Neg(self.as_term(c[1], c[0]))

    def mulop(self, c):
        return c[0]

    def smult_plain(self, c):
        return _Signed(self.as_term(c[0]), False)

    def smult_neg(self, c):
        return _Signed(A.Neg(c[1].term), True)

    def summand(self, c):
        if len(c) == 1:
            return c[0]
        first = self.as_term(c[0], c[1])
        rest = [(str(c[i]), c[i + 1]) for i in range(1, len(c), 2)]
        return _muldiv(first, rest)

    def power(self, c):
        return A.BinOp("^", self.as_term(c[0], c[1]), c[2].term)

    def number(self, c):
        return A.Num(Fraction(Decimal(str(c[0]))), text=str(c[0]))

    def negnum(self, c):
        text = re.sub(r"/\*[\s\S]*?\*/|[\s()]", "", str(c[0]))
        return A.Num(Fraction(Decimal(text)), text=text)

    def dot(self, c):
        m = re.fullmatch(r"(?:\.|\u2022)(?:_(\d+))?", str(c[0]))
        return A.DotTerm(int(m.group(1)) if m.group(1) is not None else None)

    def ident(self, c):
        tok = c[0]
        name, index = self._id(tok)
        return _Amb(lambda: A.Var(name, index), lambda: A.PredApp(name, (), index), f"`{tok}`")

    def primed(self, c):
        name, index = self._primed_id(c[0])
        return A.DiffVar(name, index)

    def args(self, c):
        return [x for x in c if not isinstance(x, Token)]

    def rpar(self, c):
        return c[0]

    def app(self, c):
        tok = c[0]
        name, index = self._id(tok)
        args = c[2] if len(c) == 4 else []
        rp = c[-1]
        primed = rp.type == "RPAR_PRIME"
        if primed:
            self.primes.append(rp)

        def to_term():
            t = A.FuncApp(name, tuple(self.as_term(a, tok) for a in args), index)
            return A.Differential(t) if primed else t

        def to_formula():
            f = A.PredApp(name, tuple(self.as_term(a, tok) for a in args), index)
            return A.DifferentialFormula(f) if primed else f

        return _Amb(to_term, to_formula, f"`{tok}(...)`")

    def paren(self, c):
        inner = c[1]
        rp = c[2]
        if rp.type != "RPAR_PRIME":
            return inner
        self.primes.append(rp)
        if isinstance(inner, A.Term):
            return A.Differential(inner)
        if isinstance(inner, A.Formula):
            return A.DifferentialFormula(inner)
        return _Amb(lambda: A.Differential(inner.to_term()),
                    lambda: A.DifferentialFormula(inner.to_formula()), inner.what + "'")

    def hole(self, c):
        return _Amb(A.TermHole, A.FormulaHole, "`__________`")

    def true_(self, c):
        return A.TrueF()

    def false_(self, c):
        return A.FalseF()


class _Many(list):
    """Several definition items from one line (``Real A, B;``)."""


def _flatten(items) -> tuple:
    out = []
    for x in items:
        if isinstance(x, _Many):
            out.extend(x)
        else:
            out.append(x)
    return tuple(out)


def _string_value(tok) -> str:
    """The value of a STRING token: the text between the quotes, with ``\\"`` read as ``"``."""
    raw = str(tok)[1:-1]
    return raw.replace('\\"', '"')


def _muldiv(left: A.Term, rest) -> A.Term:
    """KeYmaera X's DLParser.mulDiv with weak negation: ``x * -y * z`` is ``x * -(y*z)``,
    ``x / -y * z`` is ``(x / -y) * z`` and ``x / -y / z`` is ``x / -(y/z)``."""
    i = 0
    while i < len(rest):
        op, s = rest[i]
        r = rest[i + 1:]
        if s.negated:
            c = s.term.operand
            if op == "*":
                return A.BinOp("*", left, A.Neg(_muldiv(c, r)))
            if not r:
                return A.BinOp("/", left, s.term)
            if r[0][0] == "*":
                left = A.BinOp("/", left, s.term)
                i += 1
                continue
            return A.BinOp("/", left, A.Neg(_muldiv(c, r)))
        left = A.BinOp(op, left, s.term)
        i += 1
    return left


# ---------------------------------------------------------------------------------- the parser

_lock = threading.RLock()
_VALID_TACTICS: set = set()    # tactic texts check_tactic accepted (the same ones recur)
_builder: Optional[_AstBuilder] = None
_lark: Optional[Lark] = None


def _grammar_cache():
    """Where lark keeps its analysis of the grammar (0.3 s to build, 0.03 s to load): beside
    this module's bytecode (``resources.lark_tables_file``)."""
    from ..resources import lark_tables_file
    return lark_tables_file(__file__, "kyx-grammar.lark-tables")


def _get() -> tuple:
    """The lark parser (built once per process, ~0.3 s, or loaded from lark's cache in
    0.03 s) and the builder its callbacks write to."""
    global _lark, _builder
    with _lock:
        if _lark is None:
            grammar = resources.files(__package__).joinpath("grammar.lark").read_text(encoding="utf-8")
            builder = _AstBuilder()
            lark = Lark(grammar, parser="lalr", lexer="contextual", start=_STARTS,
                        transformer=_BuilderProxy(builder), maybe_placeholders=False,
                        cache=_grammar_cache())
            _builder = builder
            _lark = lark
        return _lark, _builder


class _BuilderProxy:
    """lark looks callbacks up by rule name; map them to the builder's methods."""

    def __init__(self, builder: _AstBuilder):
        self._b = builder

    def __getattr__(self, name):
        attr = getattr(self._b, name)
        if not callable(attr):
            raise AttributeError(name)
        return attr


# ------------------------------------------------------------------------------ error messages

_TOKEN_NAMES = {
    "SEMI": "`;`", "COMMA": "`,`", "DOT": "`.`", "COLON": "`:`", "LPAR": "`(`", "RPAR": "`)`",
    "RPAR_PRIME": "`)'`", "LBRACE": "`{`", "RBRACE": "`}`", "LBRACK": "`[`", "RBRACK": "`]`",
    "END_DOT": "`End.`", "END": "`End`", "PROBLEM": "`Problem`", "DEFINITIONS": "`Definitions`",
    "PROGRAMVARIABLES": "`ProgramVariables`", "TACTIC": "`Tactic`", "KIND": "an entry header "
    "(`ArchiveEntry \"name\"`)", "META_KEY": "`Description \"...\".`", "STRING": "a string",
    "IDENT": "an identifier", "PRIMED_IDENT": "`x'`", "NUMBER": "a number", "NEGNUM": "a number",
    "ASSIGN": "`:=`", "DEFINE": "`::=`", "EQ": "`=`", "NE": "`!=`", "LT": "`<`", "LE": "`<=`",
    "GT": "`>`", "GE": "`>=`", "AND": "`&`", "OR": "`|`", "IMPLY": "`->`", "BACKIMP": "`<-`",
    "EQUIV": "`<->`", "NOT": "`!`", "PLUS": "`+`", "MINUS": "`-`", "STAR": "`*`", "SLASH": "`/`",
    "POW": "`^`", "CHOICE": "`++`", "DCHOICE": "`--`", "DUAL": "`^@`", "QUESTION": "`?`",
    "ANNOT": "`@invariant(...)`", "FORALL": "`\\forall`", "EXISTS": "`\\exists`",
    "TRUE": "`true`", "FALSE": "`false`", "IF": "`if`", "ELSE": "`else`", "EXERCISE": "`__________`",
    "REAL": "`Real`", "BOOL": "`Bool`", "HP": "`HP`", "HG": "`HG`", "IMPORT": "`import`",
    "IMPLICIT": "`implicit`", "PACKAGE": "`package`", "TACTIC_BODY": "a tactic",
    "INTERP_OPEN": "`<<`", "INTERP_CLOSE": "`>>`", "DOT_TERM": "`.`", "$END": "end of input",
    "IMPORT_PATH": "a package path (`kyx.math.`)", "PACKAGE_NAME": "a package name",
    "BRACE_EXERCISE": "`{__________}`", "DLOOP": "`×`",
}


_NOT_SHOWN = {"RPAR_PRIME", "INTERP_CLOSE", "BRACE_EXERCISE", "DLOOP", "NEGNUM", "TACTIC_BODY",
              "PRIMED_IDENT", "DOT_TERM", "EXERCISE"}


def _expected_text(expected) -> str:
    names = sorted({_TOKEN_NAMES.get(e, e) for e in expected
                    if not e.startswith("__") and e not in _NOT_SHOWN})
    if not names:
        return ""
    if len(names) > 8:
        names = names[:8] + ["..."]
    return "; expected " + ", ".join(names)


def _convert_lark_error(e: UnexpectedInput, text: str, file: Optional[str],
                        entry: Optional[str]) -> KyxSyntaxError:
    if isinstance(e, UnexpectedToken):
        tok = e.token
        if tok.type == "$END":
            msg = "unexpected end of input" + _expected_text(e.expected)
            line, col = _end_position(text)
            return KyxSyntaxError(msg, file=file, line=line, column=col, entry=entry)
        special = _char_level_message(text, tok.start_pos)
        if special:
            return KyxSyntaxError(special, file=file, line=tok.line, column=tok.column, entry=entry)
        shown = str(tok)
        if tok.type == "TACTIC_BODY":  # the catch-all terminal of the root lexer: show a word
            shown = re.match(r"\\?\w+|\S", shown).group(0)
        if len(shown) > 30:
            shown = shown[:27] + "..."
        msg = f"unexpected `{shown}`" + _expected_text(e.expected)
        hint = _hint_for(tok, e.expected)
        if hint:
            msg += f" ({hint})"
        return KyxSyntaxError(msg, file=file, line=tok.line, column=tok.column, entry=entry)
    if isinstance(e, UnexpectedCharacters):
        ch = text[e.pos_in_stream] if e.pos_in_stream < len(text) else ""
        msg = _char_level_message(text, e.pos_in_stream) or \
            f"unexpected character `{ch}`" + _expected_text(e.allowed or ())
        return KyxSyntaxError(msg, file=file, line=e.line, column=e.column, entry=entry)
    if isinstance(e, UnexpectedEOF):
        line, col = _end_position(text)
        return KyxSyntaxError("unexpected end of input" + _expected_text(e.expected), file=file,
                              line=line, column=col, entry=entry)
    return KyxSyntaxError(str(e), file=file, entry=entry)


_BLANK_KEYWORDS = ("ArchiveEntry", "Lemma", "Theorem", "Exercise", "Problem", "Definitions",
                   "ProgramVariables", "Tactic", "Description", "Title", "Link", "Author", "See",
                   "Illustration", "Citation", "implicit", "import", "package")


def _char_level_message(text: str, pos: int) -> str:
    """Messages that depend on the characters at `pos` rather than on the token."""
    ch = text[pos] if pos < len(text) else ""
    if ch == '"' and re.match(r'"(?:[^"\\]|\\"|\\(?!"))*"', text[pos:]) is None:
        return "unterminated string"
    if text.startswith("/*", pos) and "*/" not in text[pos + 2:]:
        return "unterminated comment `/*`"
    if text.startswith("//", pos) or (ch == "/" and pos > 0 and text[pos - 1] == "/"):
        return "`//` comments are not allowed in KeYmaera X archives; use `/* ... */`"
    if ch == "_" and not text.startswith("__________", pos):
        return "identifiers start with a letter (`_` is not allowed here)"
    if ch == "\\" and re.match(r"\\(forall|exists)(?![ \t\r\n])", text[pos:]):
        return "`\\forall`/`\\exists` must be followed by a blank: `\\forall x P`"
    m = re.match(r"[A-Za-z]+", text[pos:])
    if m and m.group(0) in _BLANK_KEYWORDS:
        nxt = text[pos + len(m.group(0)):pos + len(m.group(0)) + 1]
        if nxt and nxt not in " \t\r\n" and not (nxt.isalnum() or nxt == "_"):
            return f"`{m.group(0)}` must be followed by a blank (KeYmaera X 5 syntax)"
    return ""


def _hint_for(tok: Token, expected) -> str:
    value = str(tok)
    if tok.type == "IDENT" and value in RESERVED:
        return f"`{value}` is a reserved word"
    if value == "Functions":
        return "the `Functions.` block is KeYmaera X 4 syntax; write `Definitions ... End.`"
    if tok.type == "BACKIMP" and value == "<-":
        return "`<-` is reverse implication; write `x < -1` for a comparison"
    if value == "End" and "END_DOT" in expected:
        return "blocks end with `End.` (no space before the dot)"
    return ""


def _end_position(text: str):
    line = text.count("\n") + 1
    col = len(text) - (text.rfind("\n") + 1) + 1
    return line, col


def _check_unicode(text: str, file: Optional[str], offset_text: Optional[str] = None):
    """KeYmaera X's ParserHelper.checkUnicode: outside double-quoted strings (comments included)
    only ASCII and the logical symbols are allowed."""
    if text.isascii():
        return
    masked = _STRING_RE.sub(lambda m: " " * len(m.group(0)), text)
    for m in _NON_ASCII_RE.finditer(masked):
        i, ch = m.start(), m.group(0)
        if ch not in ALLOWED_UNICODE:
            line = text.count("\n", 0, i) + 1
            col = i - (text.rfind("\n", 0, i) + 1) + 1
            raise KyxSyntaxError(f"unsupported Unicode character `{ch}` (U+{ord(ch):04X}) outside a "
                                 f"string; KeYmaera X accepts only ASCII there, comments included",
                                 file=file, line=line, column=col)


_STRING_RE = re.compile(r'"(?:[^"\\]|\\.)*"', re.S)
_NON_ASCII_RE = re.compile(r"[^\x00-\x7f]")


def _run(text: str, start: str, file: Optional[str], shared: Optional[EntryContext] = None,
         entry_hint: Optional[str] = None):
    lark, builder = _get()
    with _lock:
        builder.reset(text, file, shared)
        try:
            return lark.parse(text, start=start), builder
        except UnexpectedInput as e:
            entry = builder.entry_name or entry_hint
            raise _convert_lark_error(e, text, file, entry) from None
        except RecursionError:
            raise KyxSyntaxError("expression nested too deeply", file=file,
                                 entry=builder.entry_name or entry_hint) from None
        finally:
            builder.text = ""


def _offset(text: str, line: Optional[int], col: Optional[int]) -> int:
    if line is None:
        return len(text)
    pos = 0
    for _ in range(line - 1):
        nxt = text.find("\n", pos)
        if nxt < 0:
            return len(text)
        pos = nxt + 1
    return pos + (col or 1) - 1


def _with_legacy(err: KyxSyntaxError, text: str, file: Optional[str], *,
                 has_header: Optional[bool] = None) -> KyxSyntaxError:
    """Replace an error by the legacy construct that caused it, if there is one before it."""
    if getattr(err, "semantic", False):
        return err
    err_pos = _offset(text, err.line, err.column)
    found = legacy.find_legacy(text, min(len(text), err_pos + 400), has_header=has_header)
    if not found:
        return err
    before = [f for f in found if f.pos <= err_pos]
    if not before:
        return err
    first = before[0]
    others = []
    for f in found:
        if f.kind != first.kind and f.kind not in [o.kind for o in others]:
            others.append(f)
    msg = "legacy syntax: " + first.message
    if others:
        msg += "; also " + ", ".join(f"{o.short} (line {o.line})" for o in others)
    return KyxSyntaxError(msg, file=file, line=first.line, column=first.column,
                          entry=err.entry if first.kind != "headerless" else None)


# ----------------------------------------------------------------------------------- public API

def _as_text(text, file: Optional[str]) -> str:
    """str as is; bytes must be UTF-8 (else KyxSyntaxError); a BOM is dropped."""
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as ex:
            data = bytes(text)
            line = data.count(b"\n", 0, ex.start) + 1
            col = ex.start - (data.rfind(b"\n", 0, ex.start) + 1) + 1
            raise KyxSyntaxError(f"not UTF-8 text (byte 0x{data[ex.start]:02x})", file=file,
                                 line=line, column=col) from None
    elif not isinstance(text, str):
        raise TypeError(f"the KeYmaera X parser takes str (or UTF-8 bytes), not {type(text).__name__}")
    return strip_bom(text)


def parse_archive(text: str, *, file: Optional[str] = None) -> A.Archive:
    """Parse a whole archive; the first error (syntax, legacy construct, or one of the semantic
    checks KeYmaera X's parser makes) raises :class:`KyxSyntaxError`."""
    text = _as_text(text, file)
    try:
        _check_unicode(text, file)
    except KyxSyntaxError as e:
        pos = _offset(text, e.line, e.column)
        names = [c.name for c in legacy.split_entries(text) if c.start <= pos < c.end]
        raise KyxSyntaxError(e.message, file=file, line=e.line, column=e.column,
                             entry=names[0] if names else None) from None
    try:
        archive, _ = _run(text, "archive", file)
    except KyxSyntaxError as err:
        raise _with_legacy(err, text, file) from None
    return archive


def parse_archive_entries(text: str, *, file: Optional[str] = None) -> List[Union[A.Entry, KyxSyntaxError]]:
    """Parse entry by entry, so that one bad entry does not hide the others.

    Returns the entries in file order, each an :class:`Entry` or the :class:`KyxSyntaxError` that
    rejects it (naming the entry).  An error before the first entry (package, top-level
    ``Definitions``) or a file without any entry gives a leading error element.
    """
    try:
        text = _as_text(text, file)
    except KyxSyntaxError as bad_bytes:
        return [bad_bytes]
    chunks = legacy.split_entries(text)
    if not chunks:
        # no entry header at all: the whole-file parse gives the real error (or a package file)
        try:
            _check_unicode(text, file)
            _run(text, "archive", file)
        except KyxSyntaxError as e:
            return [_with_legacy(e, text, file)]
        return []
    out: List[Union[A.Entry, KyxSyntaxError]] = []
    header_text = text[:chunks[0].start]
    shared: Optional[EntryContext] = None
    if header_text.strip():
        try:
            _check_unicode(header_text, file)
            (_pkg, _defs), b = _run(header_text, "header_chunk", file)
            shared = b.shared
        except KyxSyntaxError as e:
            out.append(_with_legacy(e, header_text, file, has_header=True))
            shared = EntryContext.unknown_context()    # do not judge symbols against a broken header
    for ch in chunks:
        # the chunk at its original line and column (the padding is blanks)
        padded = _pad(text, ch.start) + text[ch.start:ch.end]
        try:
            _check_unicode(padded, file)
            entry, _ = _run(padded, "entry_chunk", file, shared=shared, entry_hint=ch.name)
            out.append(entry)
        except KyxSyntaxError as e:
            if e.entry is None:
                e = KyxSyntaxError(e.message, file=e.file, line=e.line, column=e.column, entry=ch.name)
            out.append(_with_legacy(e, padded, file, has_header=True))
    return out


def _pad(text: str, pos: int) -> str:
    """Whitespace that puts the chunk starting at `pos` at its original line and column."""
    line_start = text.rfind("\n", 0, pos) + 1
    return "\n" * text.count("\n", 0, pos) + " " * (pos - line_start)


def parse_formula(text: str) -> A.Formula:
    """Parse one dL formula (no declarations are checked)."""
    return _parse_expr(text, "formula_only")


def parse_term(text: str) -> A.Term:
    """Parse one dL term."""
    return _parse_expr(text, "term_only")


def parse_program(text: str) -> A.Program:
    """Parse one hybrid program (or game)."""
    return _parse_expr(text, "program_only")


def _parse_expr(text: str, start: str):
    text = _as_text(text, None)
    _check_unicode(text, None)
    result, _ = _run(text, start, None)
    return result


# The printer is re-exported here for callers that import everything from the parser module.
from .printer import print_archive, print_entry, print_formula, print_program, print_term  # noqa: E402,F401
