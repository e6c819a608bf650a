"""dL terms and formulas (``stationkeep_cli.kyx.ast``) -> exact sympy objects.

The translation is exact: numbers are :class:`sympy.Rational` (``0.1`` is 1/10), comparisons are
unevaluated relations, connectives are sympy's ``And``/``Or``/``Not``/``Implies``/``Equivalent``.

Names.  A variable ``x``, a nullary function ``f()`` and a declared constant ``Real A;`` all become
the sympy symbol of their name (``x_1`` for an indexed name); ``symbols`` maps dL names to the
symbols to use.  A name missing from ``symbols`` is created as ``Symbol(name, real=True)`` and
*added to the dict* (so the caller can see which names occurred), unless ``strict=True``, when it
is :class:`Unsupported`.

Definitions (``Real sq(Real x) = x^2;``, ``Bool p(Real x) <-> x > 0;``) are expanded: pass them as
``definitions`` (see :func:`definitions_table`).  A definition's parameters are substituted by the
translated arguments (simultaneously, so definitions may not capture).

``piecewise=True``: ``abs``, ``min``, ``max`` become sympy's unevaluated Abs, Min, Max (for
kyx/eliminate.py to split into cases).  Everything else raises :class:`Unsupported` with a
reason that says what was found: non-polynomial functions (``abs``, ``min``, ``max`` without
``piecewise``, ``sqrt``, ``exp``, ``sin``, ... and any
uninterpreted function with arguments), ``x^y`` with a non-numeric exponent, differential symbols
``x'`` and differentials ``(t)'``, modalities ``[a]P``/``<a>P``, quantifiers (sympy's
boolean algebra has none; the backends decide quantifier-free formulas) and exercise blanks.
With ``polynomial=True`` (the default) division is allowed only by a non-zero constant and powers only with non-negative integer exponents; with
``polynomial=False`` rational terms (``x/y``, ``x^-1``) are kept as sympy rational expressions.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, MutableMapping

import sympy
from sympy.logic.boolalg import Boolean

from ..errors import Unsupported
from . import ast as A

__all__ = ["Unsupported", "Definition", "definitions_table", "dl_name", "term_to_sympy",
           "formula_to_sympy", "KYX_MATH", "clear_denominators", "check_divisors", "lattice"]

# abs, min, max: piecewise polynomial (translated only on request: ``piecewise=True``)
_PIECEWISE = {"abs": sympy.Abs, "min": sympy.Min, "max": sympy.Max}

# the functions of KeYmaera X's kyx.math package (and the legacy built-ins): never polynomial
KYX_MATH = frozenset({"abs", "min", "max", "sqrt", "div", "exp", "e", "sin", "cos", "pi", "tan",
                      "tanh", "arcsin", "arctan", "ln", "log"})


@dataclass(frozen=True)
class Definition:
    """A ``Definitions`` item with a body: ``name(params) = body`` (term) or ``<-> body``
    (formula).  ``params`` are dL names (``None`` for an unnamed parameter: the body uses ``.``)."""

    name: str
    params: tuple
    body: object          # A.Term or A.Formula
    is_formula: bool


def dl_name(name: str, index: int | None = None) -> str:
    """The written form of a dL name: ``x`` or ``x_1``."""
    return name if index is None else f"{name}_{index}"


def definitions_table(*blocks) -> dict[str, Definition]:
    """Definitions (``A.FuncDecl`` with a body) from archive-level and entry-level items ->
    name -> :class:`Definition`.  Accepts :class:`A.Definitions`, iterables of items, or None;
    later blocks override earlier ones (an entry's own definitions win over shared ones)."""
    out: dict[str, Definition] = {}
    for block in blocks:
        if block is None:
            continue
        items = block.items if isinstance(block, A.Definitions) else block
        for item in items:
            if isinstance(item, A.FuncDecl) and item.body is not None:
                params = tuple(dl_name(p.name, p.index) if p.name is not None else None
                               for p in (item.params or ()))
                out[dl_name(item.name, item.index)] = Definition(
                    dl_name(item.name, item.index), params, item.body, item.sort == "Bool")
    return out


class _Translator:
    def __init__(self, symbols, definitions, strict, polynomial, divisors=None,
                 piecewise=False, abstraction=None):
        self.symbols = symbols
        # exp/sin/cos/sqrt and fractional powers as fresh symbols (kyximport/abstraction.py)
        self.abstraction = abstraction
        self.piecewise = piecewise   # abs/min/max as sympy's Abs/Min/Max (kyx/eliminate.py)
        self.divisors = divisors     # a list: every divisor as written (sympy cancels x/x)
        self.definitions = definitions or {}
        self.strict = strict
        self.polynomial = polynomial
        self.bound: dict[str, sympy.Expr] = {}   # definition parameters in scope
        self.depth = 0

    # -- names ---------------------------------------------------------------------------
    def symbol(self, name: str) -> sympy.Expr:
        if name in self.bound:
            return self.bound[name]
        sym = self.symbols.get(name)
        if sym is None:
            if self.strict:
                raise Unsupported(f"undeclared symbol '{name}'")
            sym = sympy.Symbol(name, real=True)
            self.symbols[name] = sym
        return sym

    def expand(self, d: Definition, args: tuple, what: str):
        if len(args) != len(d.params) and not (len(d.params) == 1 and d.params[0] is None
                                               and len(args) == 1):
            raise Unsupported(f"{what} '{d.name}' takes {len(d.params)} arguments, got {len(args)}")
        if self.depth > 50:
            raise Unsupported(f"definition '{d.name}' is recursive")
        values = [self.term(a) for a in args]
        saved = self.bound
        self.bound = {}
        for p, v in zip(d.params, values):
            self.bound["." if p is None else p] = v
        self.depth += 1
        try:
            return self.formula(d.body) if d.is_formula else self.term(d.body)
        finally:
            self.depth -= 1
            self.bound = saved

    # -- terms ---------------------------------------------------------------------------
    def term(self, t) -> sympy.Expr:
        if isinstance(t, A.Num):
            return sympy.Rational(t.value.numerator, t.value.denominator)
        if isinstance(t, A.Var):
            name = dl_name(t.name, t.index)
            if name in self.bound:
                return self.bound[name]
            d = self.definitions.get(name)
            if d is not None and not d.is_formula and not d.params:
                return self.expand(d, (), "function")
            return self.symbol(name)
        if isinstance(t, A.FuncApp):
            name = dl_name(t.name, t.index)
            d = self.definitions.get(name)
            if d is not None:
                if d.is_formula:
                    raise Unsupported(f"'{name}' is a predicate, used as a term")
                return self.expand(d, t.args, "function")
            if not t.args and name in self.symbols:
                return self.symbols[name]           # a declared constant f()
            if name in _PIECEWISE and self.piecewise:
                return self.piecewise_term(name, t.args)
            if self.abstraction is not None and name in self.abstraction.FUNCTIONS:
                return self.abstraction.function(name, [self.term(a) for a in t.args])
            if name in KYX_MATH:
                raise Unsupported(f"non-polynomial function {name}")
            if t.args:
                raise Unsupported(f"uninterpreted function {name}(...) with arguments")
            return self.symbol(name)
        if isinstance(t, A.Neg):
            return -self.term(t.operand)
        if isinstance(t, A.BinOp):
            a = self.term(t.left)
            b = self.term(t.right)
            if t.op == "+":
                return a + b
            if t.op == "-":
                return a - b
            if t.op == "*":
                return a * b
            if t.op == "/":
                quotient = self.quotient(a, b)
                if quotient is not None:
                    return quotient
                if b.is_number:
                    if b.is_zero is not False:     # also abs(0), min(0, 1): unevaluated
                        raise Unsupported("division by zero")
                    return a / b
                if self.polynomial:
                    raise Unsupported(f"division by the non-constant term {b} (not polynomial)")
                if self.divisors is not None:
                    self.divisors.append(b)
                return a / b
            if t.op == "^":
                if not b.is_number:
                    raise Unsupported(f"power with the non-numeric exponent {b} (not polynomial)")
                a, b = self.rooted(a, b)
                if not b.is_Integer:
                    raise Unsupported(f"power with the non-integer exponent {b} (not polynomial)")
                if b < 0:
                    if self.polynomial and not a.is_number:
                        raise Unsupported(f"negative power {a}^{b} (not polynomial)")
                    if a.is_number and a.is_zero is not False:
                        raise Unsupported("division by zero (0 to a negative power)")
                    if self.divisors is not None and not a.is_number:
                        self.divisors.append(a)
                return a ** b
        if isinstance(t, A.DiffVar):
            raise Unsupported(f"differential symbol {dl_name(t.name, t.index)}'")
        if isinstance(t, A.Differential):
            raise Unsupported("differential (t)' of a term")
        if isinstance(t, A.DotTerm):
            key = "." if t.index is None else f"._{t.index}"
            if key in self.bound:
                return self.bound[key]
            raise Unsupported("dot term '.' outside a definition")
        if isinstance(t, A.TermHole):
            raise Unsupported("exercise blank in a term")
        raise Unsupported(f"term {type(t).__name__} is not real arithmetic")

    def quotient(self, a, b):
        """``a/b`` by the abstraction (a division by a root made polynomial), else None."""
        if self.abstraction is None or b.is_number:
            return None
        return self.abstraction.quotient(a, b)

    def rooted(self, a, b) -> tuple:
        """``a^b`` as ``(a', b')`` with ``b'`` an integer when the abstraction takes a
        fractional ``b`` (``a^(p/q) = a'^b'``), else ``(a, b)``."""
        if b.is_Integer or not b.is_Rational or self.abstraction is None:
            return a, b
        base, k = self.abstraction.root(a, b.q, b.p)
        return base, sympy.Integer(k)

    def piecewise_term(self, name: str, args: tuple) -> sympy.Expr:
        """``abs(a)``, ``min(a, b)``, ``max(a, b)`` as unevaluated Abs, Min, Max."""
        if len(args) != (1 if name == "abs" else 2):
            raise Unsupported(f"{name} with {len(args)} arguments")
        values = [self.term(a) for a in args]
        return _PIECEWISE[name](*values, evaluate=False)

    # -- formulas ------------------------------------------------------------------------
    def formula(self, f) -> Boolean:
        if isinstance(f, A.TrueF):
            return sympy.true
        if isinstance(f, A.FalseF):
            return sympy.false
        if isinstance(f, A.Compare):
            a, b = self.term(f.left), self.term(f.right)
            rel = {"=": sympy.Eq, "!=": sympy.Ne, "<": sympy.Lt, "<=": sympy.Le,
                   ">": sympy.Gt, ">=": sympy.Ge}[f.op]
            return rel(a, b, evaluate=False)
        if isinstance(f, A.Not):
            return sympy.Not(self.formula(f.operand))
        if isinstance(f, A.BinaryFormula):
            a, b = self.formula(f.left), self.formula(f.right)
            if f.op in ("&", "|"):
                return lattice(sympy.And if f.op == "&" else sympy.Or, (a, b))
            return {"->": sympy.Implies, "<->": sympy.Equivalent}[f.op](a, b)
        if isinstance(f, A.PredApp):
            name = dl_name(f.name, f.index)
            d = self.definitions.get(name)
            if d is not None:
                if not d.is_formula:
                    raise Unsupported(f"'{name}' is a function, used as a predicate")
                return self.expand(d, f.args, "predicate")
            raise Unsupported(f"uninterpreted predicate {name}")
        if isinstance(f, (A.Forall, A.Exists)):
            kind = "forall" if isinstance(f, A.Forall) else "exists"
            raise Unsupported(f"quantifier \\{kind} {dl_name(f.var.name, f.var.index)}")
        if isinstance(f, A.Box):
            raise Unsupported("box modality [a]P inside a formula")
        if isinstance(f, A.Diamond):
            raise Unsupported("diamond modality <a>P inside a formula")
        if isinstance(f, A.DifferentialFormula):
            raise Unsupported("differential formula (F)'")
        if isinstance(f, A.FormulaHole):
            raise Unsupported("exercise blank in a formula")
        raise Unsupported(f"formula {type(f).__name__} is not first-order real arithmetic")


_LATTICES: dict = {}     # (And or Or, arguments) -> sympy's result


def lattice(cls, args: tuple):
    """``cls(*args)`` for sympy's ``And`` or ``Or``, kept: its constructor sorts and
    canonicalises its arguments on every call, and an import builds the same conjunctions
    again and again (an entry tried as an ODE problem and then as a box problem, a
    candidate's invariant, the same problem in two archives: 166 distinct of 774 in
    benchmarks-basic and -essential).  The same object as ``cls(*args)``."""
    key = (cls, args)
    out = _LATTICES.get(key)
    if out is None:
        if len(_LATTICES) >= 4096:
            _LATTICES.clear()
        out = _LATTICES[key] = cls(*args)
    return out


def term_to_sympy(ast, symbols: MutableMapping[str, sympy.Symbol] | None = None, *,
                  definitions: Mapping[str, Definition] | None = None, strict: bool = False,
                  polynomial: bool = True, divisors: list | None = None,
                  piecewise: bool = False, abstraction=None) -> sympy.Expr:
    """A dL term -> an exact sympy expression (see the module docstring; ``divisors`` and
    ``piecewise`` as for formula_to_sympy)."""
    return _Translator({} if symbols is None else symbols, definitions, strict,
                       polynomial, divisors, piecewise, abstraction).term(ast)


def formula_to_sympy(ast, symbols: MutableMapping[str, sympy.Symbol] | None = None, *,
                     definitions: Mapping[str, Definition] | None = None, strict: bool = False,
                     polynomial: bool = True, divisors: list | None = None,
                     piecewise: bool = False, abstraction=None) -> Boolean:
    """A first-order dL formula -> an exact sympy Boolean (see the module docstring);
    ``divisors`` (a list, ``polynomial=False``) gets every non-constant divisor as written;
    ``piecewise``: ``abs``, ``min``, ``max`` become sympy's unevaluated Abs, Min, Max (for
    kyx/eliminate.py to split) instead of :class:`Unsupported`; ``abstraction`` (an object
    with ``FUNCTIONS``, ``function(name, args)``, ``root(base, n, p) -> (base', k)`` and
    ``quotient(a, b)`` (``a/b`` without a division, or None), see
    kyximport/abstraction.py): those functions and ``a^(p/n)`` become its symbols."""
    return _Translator({} if symbols is None else symbols, definitions, strict,
                       polynomial, divisors, piecewise, abstraction).formula(ast)


def _denominator_sign(den, signs: Mapping) -> int | None:
    """The sign of a denominator that is a constant times powers of symbols of known strict
    sign (``signs``: symbol -> 1 or -1), else None."""
    coeff, factors = sympy.factor_list(den)
    sign = 1 if coeff > 0 else -1
    for base, exp in factors:
        if base.is_number:
            sign *= 1 if base > 0 or exp % 2 == 0 else -1
            continue
        if not (base.is_Symbol and base in signs):
            return None
        sign *= signs[base] ** int(exp)
    return sign


def check_divisors(divisors, signs: Mapping) -> None:
    """:class:`Unsupported` unless every divisor as written has a sign that ``signs`` fixes
    (as for clear_denominators): sympy cancels ``x/x`` to 1 before a denominator is seen, and
    ``x = 0 -> x/x > 0`` is not valid."""
    for d in divisors:
        if not d.is_number and _denominator_sign(sympy.expand(d), signs) is None:
            raise Unsupported(f"division by {d}, whose sign the precondition does not fix")


def clear_denominators(f, signs: Mapping):
    """``f`` with every comparison ``a ~ b`` over rational terms multiplied out exactly: with
    ``a - b = n/d`` and the sign of ``d`` known (a constant times powers of symbols whose strict
    sign ``signs`` gives: facts that hold wherever ``f`` is evaluated), ``n*sign(d) ~ 0``.  A
    denominator of unknown sign is :class:`Unsupported`."""
    if f is sympy.true or f is sympy.false or isinstance(f, bool):
        return f
    if isinstance(f, sympy.core.relational.Relational):
        if all(p.exp.is_Rational and p.exp >= 0 for p in f.atoms(sympy.Pow)):
            return f                  # no division by a term: nothing to clear (and fast)
        key = (f, frozenset(signs.items()))
        out = _CLEARED.get(key)
        if out is None:
            out = _cleared(f, signs)
            if len(_CLEARED) >= 1024:
                _CLEARED.clear()
            _CLEARED[key] = out
        return out
    if isinstance(f, Boolean) and f.args:
        args = [clear_denominators(a, signs) for a in f.args]
        if all(a is b for a, b in zip(args, f.args)):
            return f              # nothing cleared: not rebuilt (And sorts its arguments)
        return f.func(*args)
    return f


_CLEARED: dict = {}   # (comparison, signs) -> it cleared: an invariant recurs in its entry


def _cleared(f, signs: Mapping):
    """One comparison with a division by a term, multiplied out (see clear_denominators)."""
    num, den = sympy.fraction(sympy.together(f.lhs - f.rhs))
    if den.is_number:
        return f
    sign = _denominator_sign(sympy.expand(den), signs)
    if sign is None:
        raise Unsupported(f"division by {den}, whose sign the precondition does not fix")
    return f.func(sympy.expand(num * sign), 0, evaluate=False)
