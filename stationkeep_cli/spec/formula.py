"""Formulas of a spec: KeYmaera X infix text -> exact sympy objects, and back.

The text is parsed by a real grammar (``formula.lark``, LALR); names are resolved against a symbol
table the caller passes in.  Nothing here evaluates user text: no ``eval``, ``sympify`` or
``parse_expr``.  Numbers are exact rationals (``0.1`` is 1/10).  ``pi``, ``sqrt``, ``cos`` and
``sin`` are the only built-in names; ``cos``/``sin`` apply only to variables that have a range
(angles), which the caller lists in ``angles``.

``to_infix`` prints terms and formulas back in the same syntax, so tool output can be pasted into
a spec; the KeYmaera X renderer uses it too, with a name map.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Callable, Mapping

import lark
import sympy
from sympy.logic.boolalg import Boolean, BooleanFalse, BooleanTrue

from ..errors import SpecError

__all__ = ["parse_formula", "parse_term", "parse_interval", "to_infix", "FormulaContext"]


# Powers are computed exactly when the base is a number: 9^9^9 would have 370 million digits.
MAX_EXPONENT = 1000
MAX_NUMBER_BITS = 100_000


@lru_cache(maxsize=1)
def _parser() -> lark.Lark:
    """The LALR parser; its tables (60 ms to build, 3 ms to load) are kept beside this module's
    bytecode, as Python keeps the .pyc files (not when it writes none; lark checks a hash of
    the grammar, the options and its version, and builds them again on any difference)."""
    text = resources.files(__package__).joinpath("formula.lark").read_text(encoding="utf-8")
    return lark.Lark(text, parser="lalr", propagate_positions=True, maybe_placeholders=False,
                     cache=_tables_file())


def _tables_file() -> str | bool:
    from ..resources import lark_tables_file
    return lark_tables_file(__file__, "formula.lark-tables")


@dataclass(frozen=True)
class FormulaContext:
    """Where a formula comes from (for messages) and what its names mean."""

    symbols: Mapping[str, sympy.Basic]
    angles: frozenset = frozenset()      # names of variables that cos/sin may take
    file: str | None = None
    line: int | None = None
    column: int | None = None            # column of the formula's first character, if known
    what: str = "formula"

    def error(self, message: str, column: int | None = None) -> SpecError:
        col = None
        if column is not None:
            col = (self.column or 1) + column - 1 if self.column is not None else None
            if col is None:
                message = f"{message} (at character {column} of the {self.what})"
        return SpecError(message, file=self.file, line=self.line, column=col)


class _Sort:
    TERM = "term"
    FORMULA = "formula"


def _is_formula(x) -> bool:
    return isinstance(x, (Boolean, _Chain)) and not isinstance(x, sympy.Expr)


class _Chain:
    """A chain ``a & b & c ...`` (or ``|``) being parsed: sympy.And is built once at the end.
    Building it conjunct by conjunct (And(And(a, b), c) ...) re-filters all arguments at every
    step: 100 distinct conjuncts took 3 s, 400 took 46 s."""

    __slots__ = ("op", "args")

    def __init__(self, op, args):
        self.op = op
        self.args = args

    def build(self):
        return self.op(*self.args)


def _built(x):
    return x.build() if isinstance(x, _Chain) else x


class _ToSympy(lark.visitors.Transformer_NonRecursive):
    # non-recursive: "!!!...!x > 0" or a chain of 3000 conjuncts must not hit Python's
    # recursion limit (a RecursionError is not a SpecError)
    def __init__(self, ctx: FormulaContext):
        super().__init__()
        self.ctx = ctx

    # -- helpers -------------------------------------------------------------------------
    def _col(self, meta) -> int | None:
        return getattr(meta, "column", None)

    def _term(self, x, what: str):
        if _is_formula(x):
            raise self.ctx.error(f"expected a term {what}, found a formula")
        return x

    def _formula(self, x, what: str):
        if not _is_formula(x):
            raise self.ctx.error(f"expected a formula {what}, found the term {to_infix(x)}")
        return _built(x)

    def _chain(self, op, a, b, sym: str):
        """``a sym b`` where ``a`` may be a chain of the same connective (left-recursive)."""
        if isinstance(a, _Chain) and a.op is op:
            head = a.args
        else:
            head = [self._formula(a, f"before '{sym}'")]
        return _Chain(op, head + [self._formula(b, f"after '{sym}'")])

    # -- leaves --------------------------------------------------------------------------
    def number(self, items):
        (tok,) = items
        text = str(tok)
        if "." in text:
            whole, frac = text.split(".")
            return sympy.Rational(int(whole + frac), 10 ** len(frac))
        return sympy.Integer(int(text))

    def name(self, items):
        (tok,) = items
        text = str(tok)
        if text == "true":
            return sympy.true
        if text == "false":
            return sympy.false
        if text == "pi":
            return sympy.pi
        if text in self.ctx.symbols:
            return self.ctx.symbols[text]
        known = ", ".join(sorted(self.ctx.symbols)) or "none"
        raise self.ctx.error(f"undefined symbol '{text}' (known: {known})", tok.column)

    def call(self, items):
        fname = str(items[0])
        args = items[1:]
        col = items[0].column
        if fname not in ("sqrt", "cos", "sin"):
            raise self.ctx.error(f"unknown function '{fname}' (expected sqrt, cos or sin)", col)
        if len(args) != 1:
            raise self.ctx.error(f"{fname} takes one argument, got {len(args)}", col)
        (arg,) = args
        arg = self._term(arg, f"as the argument of {fname}")
        if fname == "sqrt":
            if arg.is_number and arg.is_negative:
                raise self.ctx.error(f"sqrt of a negative number: sqrt({to_infix(arg)})", col)
            return sympy.sqrt(arg)
        if not (isinstance(arg, sympy.Symbol) and arg.name in self.ctx.angles):
            angles = ", ".join(sorted(self.ctx.angles)) or "none declared"
            raise self.ctx.error(
                f"{fname} applies only to a variable with a range (an angle: {angles}), "
                f"not to {to_infix(arg)}", col)
        return sympy.cos(arg) if fname == "cos" else sympy.sin(arg)

    # -- terms ---------------------------------------------------------------------------
    def add(self, items):
        a, b = items
        return self._term(a, "before '+'") + self._term(b, "after '+'")

    def sub(self, items):
        a, b = items
        return self._term(a, "before '-'") - self._term(b, "after '-'")

    def negate(self, items):
        (a,) = items
        return -self._term(a, "after unary '-'")

    def mul(self, items):
        a, b = items
        return self._term(a, "before '*'") * self._term(b, "after '*'")

    def div(self, items):
        a, b = items
        b = self._term(b, "after '/'")
        if b == 0:
            raise self.ctx.error("division by zero")
        return self._term(a, "before '/'") / b

    def pow(self, items):
        a, b = items
        a = self._term(a, "before '^'")
        b = self._term(b, "after '^'")
        if not (b.is_Integer):
            raise self.ctx.error(
                f"exponent must be an integer literal, not {to_infix(b)} (write sqrt(...) for square roots)")
        if b < 0 and a == 0:
            raise self.ctx.error("division by zero (0 to a negative power)")
        if abs(b) > MAX_EXPONENT:
            raise self.ctx.error(f"exponent {b} is too large (at most {MAX_EXPONENT})")
        if a.is_Rational and abs(b) * max(a.p.bit_length(), a.q.bit_length()) > MAX_NUMBER_BITS:
            raise self.ctx.error(f"exponent {b}: {to_infix(a)}^{b} is too large a number "
                                 f"(more than {MAX_NUMBER_BITS} bits)")
        return a ** b

    # -- formulas ------------------------------------------------------------------------
    def compare(self, items):
        a, op, b = items
        a = self._term(a, f"before '{op}'")
        b = self._term(b, f"after '{op}'")
        rel = {"=": sympy.Eq, "!=": sympy.Ne, "<": sympy.Lt, "<=": sympy.Le,
               ">": sympy.Gt, ">=": sympy.Ge}[str(op)]
        return rel(a, b, evaluate=False)

    def not_(self, items):
        (a,) = items
        return sympy.Not(self._formula(a, "after '!'"))

    def and_(self, items):
        a, b = items
        return self._chain(sympy.And, a, b, "&")

    def or_(self, items):
        a, b = items
        return self._chain(sympy.Or, a, b, "|")

    def implies(self, items):
        a, b = items
        return sympy.Implies(self._formula(a, "before '->'"), self._formula(b, "after '->'"))

    def revimp(self, items):
        raise self.ctx.error(
            "'<-' is reverse implication in KeYmaera X syntax; to compare with a negative "
            "number write 'x < -1' with a space")

    def equiv(self, items):
        a, _op, b = items
        return sympy.Equivalent(self._formula(a, "before '<->'"), self._formula(b, "after '<->'"))


def _parse(text: str, ctx: FormulaContext):
    if isinstance(text, bool):        # YAML reads an unquoted true/false as a boolean
        text = "true" if text else "false"
    if not isinstance(text, str):
        raise ctx.error(f"expected the {ctx.what} as text, found {type(text).__name__} {text!r}")
    if not text.strip():
        raise ctx.error(f"empty {ctx.what}")
    try:
        tree = _parser().parse(text)
    except lark.exceptions.UnexpectedCharacters as exc:
        raise ctx.error(f"unexpected character {text[exc.pos_in_stream]!r} in {ctx.what} "
                        f"{text!r}", exc.column) from None
    except lark.exceptions.UnexpectedToken as exc:
        tok = exc.token
        if tok.type == "$END":
            raise ctx.error(f"{ctx.what} {text!r} ends too early") from None
        expected = ", ".join(sorted(_pretty_expected(exc.expected)))
        raise ctx.error(f"unexpected {str(tok)!r} in {ctx.what} {text!r} (expected {expected})",
                        tok.column) from None
    except lark.exceptions.UnexpectedInput as exc:  # pragma: no cover - other lark errors
        raise ctx.error(f"cannot parse {ctx.what} {text!r}: {exc}") from None
    try:
        return _built(_ToSympy(ctx).transform(tree))
    except lark.exceptions.VisitError as exc:
        if isinstance(exc.orig_exc, SpecError):
            raise exc.orig_exc from None
        if isinstance(exc.orig_exc, RecursionError):
            raise ctx.error(f"{ctx.what} is nested too deeply") from None
        raise
    except RecursionError:
        raise ctx.error(f"{ctx.what} is nested too deeply") from None


_TOKEN_NAMES = {"NUMBER": "a number", "NAME": "a name", "LPAR": "'('", "RPAR": "')'",
                "COMPOP": "a comparison", "MINUS": "'-'", "PLUS": "'+'", "STAR": "'*'",
                "SLASH": "'/'", "CIRCUMFLEX": "'^'", "BANG": "'!'", "AMPERSAND": "'&'",
                "VBAR": "'|'", "COMMA": "','", "REVIMP": "'<-'", "EQUIV": "'<->'",
                "__ANON_0": "'->'", "__ANON_1": "'->'"}


def _pretty_expected(names) -> set[str]:
    return {_TOKEN_NAMES.get(n, n.lower()) for n in names}


def parse_formula(text: str, ctx: FormulaContext) -> Boolean:
    """Parse a formula (comparisons joined by ! & | -> <->)."""
    value = _parse(text, ctx)
    if not _is_formula(value):
        raise ctx.error(f"expected a formula (a comparison such as 'x >= 0'), found the term "
                        f"{text!r}")
    return value


def parse_term(text, ctx: FormulaContext) -> sympy.Expr:
    """Parse a term.  YAML numbers (int, float written in the file) arrive as text."""
    if isinstance(text, bool):
        raise ctx.error(f"expected a term, found {text!r}")
    if isinstance(text, int):
        text = str(text)
    value = _parse(text, ctx)
    if _is_formula(value):
        raise ctx.error(f"expected a term, found the formula {text!r}")
    return value


def parse_interval(text: str, ctx: FormulaContext):
    """``[0, 2*pi)`` -> (lo, hi, lo_closed, hi_closed) with exact ends."""
    t = text.strip() if isinstance(text, str) else ""
    if len(t) < 5 or t[0] not in "[(" or t[-1] not in "])" or "," not in t:
        raise ctx.error(f"expected an interval such as \"[0, 2*pi)\", found {text!r}")
    inner = t[1:-1]
    lo_text, _, hi_text = inner.partition(",")
    lo = parse_term(lo_text, ctx)
    hi = parse_term(hi_text, ctx)
    if lo.free_symbols or hi.free_symbols:
        raise ctx.error(f"interval ends must be constants, found {text!r}")
    if not bool(sympy.Lt(lo, hi)):
        raise ctx.error(f"empty interval {text!r}")
    return lo, hi, t[0] == "[", t[-1] == "]"


# ---------------------------------------------------------------------------------------
# Printing
# ---------------------------------------------------------------------------------------
# precedence levels, loosest first
_P_EQUIV, _P_IMPL, _P_OR, _P_AND, _P_NOT, _P_CMP, _P_SUM, _P_PROD, _P_NEG, _P_POW, _P_ATOM = range(11)


def to_infix(obj, names: Mapping[sympy.Symbol, str] | None = None,
             constant: Callable[[sympy.Expr], str] | None = None) -> str:
    """Print a sympy term or formula in KeYmaera X infix syntax.

    ``names`` renames symbols (for sanitised KeYmaera X identifiers); ``constant`` may print
    irrational numbers (e.g. map ``sqrt(2)`` to a declared constant); by default ``sqrt(2)`` and
    ``pi`` print as written in a spec.
    """
    if names or constant is not None:
        return _Printer(names or {}, constant).p(obj, _P_EQUIV)
    try:                               # the plain text, kept per term (descriptions and notes
        key = (type(obj), obj)         # print the same formulas again and again)
        text = _INFIX.get(key)
    except TypeError:                  # not hashable: not kept
        return _Printer({}, None).p(obj, _P_EQUIV)
    if text is None:
        text = _Printer({}, None).p(obj, _P_EQUIV)
        if len(_INFIX) >= 4096:
            _INFIX.clear()
        _INFIX[key] = text
    return text


_INFIX: dict = {}          # (type, term) -> to_infix(term) with no renaming, in this process


class _Printer:
    def __init__(self, names, constant):
        self.names = names
        self.constant = constant

    def p(self, e, ctx: int) -> str:
        text, prec = self.node(e)
        return f"({text})" if prec < ctx else text

    def node(self, e):
        if e is sympy.true or isinstance(e, BooleanTrue):
            return "true", _P_ATOM
        if e is sympy.false or isinstance(e, BooleanFalse):
            return "false", _P_ATOM
        if isinstance(e, sympy.Equivalent):
            args = list(e.args)
            out = self.p(args[0], _P_IMPL)
            for a in args[1:]:
                out = f"{out} <-> {self.p(a, _P_IMPL)}"
            return out, _P_EQUIV if len(args) == 2 else _P_ATOM
        if isinstance(e, sympy.Implies):
            a, b = e.args
            return f"{self.p(a, _P_OR)} -> {self.p(b, _P_IMPL)}", _P_IMPL
        if isinstance(e, sympy.Or):
            return " | ".join(self.p(a, _P_AND) for a in _ordered(e.args)), _P_OR
        if isinstance(e, sympy.And):
            return " & ".join(self.p(a, _P_NOT) for a in _ordered(e.args)), _P_AND
        if isinstance(e, sympy.Not):
            return "!" + self.p(e.args[0], _P_NOT + 1 if not isinstance(e.args[0], sympy.Not) else _P_NOT), _P_NOT
        if isinstance(e, sympy.core.relational.Relational):
            op = {"==": "=", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}[e.rel_op]
            return f"{self.p(e.lhs, _P_SUM)} {op} {self.p(e.rhs, _P_SUM)}", _P_CMP
        if isinstance(e, sympy.Symbol):
            return self.names.get(e, e.name), _P_ATOM
        if e.is_Integer:
            v = int(e)
            return (str(v), _P_ATOM) if v >= 0 else (f"-{-v}", _P_NEG)
        if e.is_Rational:
            num, den = int(e.p), int(e.q)
            if num < 0:
                return f"-{-num}/{den}", _P_NEG
            return f"{num}/{den}", _P_PROD
        if e is sympy.pi:
            return "pi", _P_ATOM
        if self.constant is not None and e.is_number and not e.is_Rational:
            text = self.constant(e)
            if text is not None:
                return text, _P_ATOM
        if isinstance(e, sympy.Add):
            terms = e.as_ordered_terms()
            out = self.p(terms[0], _P_SUM)
            for t in terms[1:]:
                coeff, rest = t.as_coeff_Mul()
                if coeff.is_negative:
                    out = f"{out} - {self.p(-t, _P_PROD)}"
                else:
                    out = f"{out} + {self.p(t, _P_PROD)}"
            return out, _P_SUM
        if isinstance(e, sympy.Mul):
            coeff, rest = e.as_coeff_Mul()
            if coeff.is_negative:
                return "-" + self.p(-e, _P_PROD), _P_NEG
            num, den = sympy.fraction(e)
            if den != 1:
                return f"{self.p(num, _P_PROD)}/{self.p(den, _P_POW)}", _P_PROD
            factors = e.as_ordered_factors()
            # each factor is printed at ^'s precedence: a sum, quotient or negative factor
            # keeps its parentheses
            return "*".join(self.p(f, _P_POW) for f in factors), _P_PROD
        if isinstance(e, sympy.Pow):
            base, ex = e.args
            if ex == sympy.Rational(1, 2):
                return f"sqrt({self.p(base, _P_EQUIV)})", _P_ATOM
            if ex.is_Integer and ex < 0:
                return f"1/{self.p(base ** (-ex), _P_POW)}", _P_PROD
            if ex.is_Rational and not ex.is_Integer and ex.q == 2:
                return f"sqrt({self.p(base, _P_EQUIV)})^{int(ex.p)}", _P_POW
            return f"{self.p(base, _P_ATOM)}^{self.p(ex, _P_ATOM)}", _P_POW
        if isinstance(e, (sympy.cos, sympy.sin)):
            return f"{type(e).__name__}({self.p(e.args[0], _P_EQUIV)})", _P_ATOM
        if isinstance(e, sympy.Abs):
            # sympy turns sqrt(t^2) of a real t into Abs(t): printed back as it is written
            return f"sqrt({self.p(e.args[0], _P_ATOM)}^2)", _P_ATOM
        raise ValueError(f"cannot print {e!r} in infix syntax")


def _ordered(args):
    """A stable order for the arguments of And/Or (sympy stores them as a set)."""
    return sorted(args, key=sympy.default_sort_key)
