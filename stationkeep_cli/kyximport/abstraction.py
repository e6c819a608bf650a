"""Polynomial abstraction of ``exp``, ``sin``, ``cos``, ``tanh``, ``pi``, ``e`` and fractional
powers (check-kyx).

Each transcendental subterm of an ODE entry (convert.py) becomes a fresh symbol, the same symbol
for the same subterm everywhere (pre, post, domain, tests, right-hand sides, annotations), with
its derivative by the chain rule and the facts that hold of it -- the standard polynomial
abstraction by differential ghosts (Platzer, "Logical Foundations of Cyber-Physical Systems",
2018, ch. 12; Sogokon, Mitsch, Tan, Cordwell & Platzer, "Pegasus: sound continuous invariant
generation", FMSD 2021, its preprocessing; Liu, Zhan & Zhao, EMSOFT 2011):

* ``exp(u)`` (``u`` a polynomial in the entry's symbols, divided at most by a polynomial the
  program does not change: the reciprocals of convert.py take that): ``z`` with
  ``z' = z * u'`` (``u'`` the Lie derivative of ``u`` in each mode) and the fact ``z > 0``;
* ``sin(u)``, ``cos(u)``: ``s``, ``c`` with ``s' = c * u'``, ``c' = -s * u'`` and the fact
  ``s^2 + c^2 = 1``;
* ``tanh(u)``: ``h`` with ``h' = (1 - h^2) * u'`` and the facts ``-1 < h < 1``;
* ``pi()``, ``e()``: parameters between rational bounds (eight decimals);
* where the precondition pins ``u`` to 0 (its conjuncts ``x = c``: ``t = 0`` in
  ``exp(-t/tau)``), the initial values ``z = 1``, ``s = 0``, ``c = 1`` join it (exact);
* ``sqrt(q)``, ``q^(p/n)`` of a term ``q`` that no ODE changes (a quotient ``a/d`` of such
  polynomials too): a parameter ``r`` (``r^p`` for ``q^(p/n)``) with the facts ``r^n = q``,
  ``r >= 0``, and the PREMISE ``H -> q >= 0`` (``d != 0 & a*d >= 0``) (``H``
  the conjuncts of the precondition that mention no abstraction symbol and divide by nothing),
  decided before any candidate like reciprocals.py's; a rational root of a number is that
  number (``4^(1/2)`` is 2);
* ``q^(p/n)`` of a polynomial ``q`` that the program changes: a state variable
  ``rho = q^(-1/n)`` with ``rho' = -(1/n) * rho^(n+1) * q'`` (polynomial), the facts
  ``rho^n * q = 1``, ``rho > 0``, and ``q^(p/n)`` written over ``q`` and ``rho``
  (:meth:`AbstractedTerm.power`); a division by ``q^j * rho^e`` is multiplied out the same way
  (:meth:`PolynomialAbstraction.quotient`: ``1/q = rho^n``).  PREMISES: ``q > 0`` at the start
  (the precondition, with the domain for one ODE: no run starts outside it) and in the domain
  of every mode that changes ``q`` (with the precondition's parameter facts); every state of
  a run is one of these, so ``rho`` is defined and differentiable along every run (the
  Kepler problem: ``1/(x^2+y^2)^(1/2)`` is ``rho``, ``x/(x^2+y^2)^(3/2)`` is ``x*rho^3``).

When ``u`` is a term no ODE changes, ``z``, ``s``, ``c`` are parameters (their facts constant).
The facts join the precondition, and those of state variables also every mode's domain.  Only
the functions the entry imports from ``kyx.math`` are abstracted (:func:`imported_functions`).
In an entry of dL's box fragment (discrete steps: convert_box_entry) only subterms that the
program does not change are, as parameters (:meth:`PolynomialAbstraction.box_problem`).
Unsupported, with the construct named: other functions (``tan``, ``arctan``, ...), an argument
that is not a polynomial (``abs``, a nested ``exp(sin(x))``, a division by a term the program
changes), a root of a rational term the ODE changes or of a negative or irrational number, and
in the box fragment every subterm the program changes.

Soundness (proofs).  Extend a state ``s`` of the original precondition by ``z = exp(u(s))``,
``s = sin(u(s))``, ``r = q(s)^(1/n)`` (``q(s) >= 0`` by the premise), ...: it satisfies the
abstraction's precondition.  Along a run ``x(t)`` of the original, ``z(t) = exp(u(x(t)))`` etc.
solve the extended ODE (the chain rule; by uniqueness of solutions they are its solution) and
satisfy the facts throughout (they are identities), so they stay in the extended domains; every
formula of the abstraction evaluates there as the original does.  So the abstraction, valid,
gives the original.

Refutations.  The converse fails where facts are lost: ``exp(u)``'s value at a state is not
algebraic, and ``z > 0`` admits states where ``z != exp(u)`` (so for sin, cos, tanh, pi, e).
Such an abstraction OVER-APPROXIMATES (``Imported.over_approximates``): a counterexample of it
is not one of the entry, and check-kyx reports "not proved" (:func:`abstracted_plan`), never
"false" -- but for a state of the run of duration 0 where every such subterm's argument is 0
and its symbols have their true values (``exp(0) = 1``: :func:`real_at_zero`); its runs are
not searched (check.py).  Roots are EXACT: ``r^n = q & r >= 0`` with
``q >= 0`` has the one solution ``r = q^(1/n)``, and
``rho^n * q = 1 & rho > 0`` the one solution ``rho = q^(-1/n)`` (in every domain too, so a run
of the abstraction is a run of the entry extended), so every state of the abstraction's
precondition is an original state extended, and a counterexample of an entry whose only
abstractions are roots is a real one (its premises, decided first, hold).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass

import sympy

from ..errors import Unsupported
from ..kyx import ast as A
from ..kyx.semantics import KYX_MATH
from ..maths.lie import lie_derivative
from ..spec.formula import to_infix
from .reciprocals import has_division

__all__ = ["PolynomialAbstraction", "AbstractedTerm", "NotAbstracted", "abstracted_plan",
           "abstracted_outcome", "imported_functions", "conjuncts"]


class NotAbstracted(Unsupported):
    """A transcendental subterm outside the abstraction (nested, of a non-polynomial term, a
    root of a changing term): the entry's reason, also when the box fragment is tried after."""


# pi and e: parameters between rational bounds (pi = 3.14159265358..., e = 2.71828182845...)
_CONSTANTS = {"pi": (sympy.Rational(314159265, 10 ** 8), sympy.Rational(314159266, 10 ** 8)),
              "e": (sympy.Rational(271828182, 10 ** 8), sympy.Rational(271828183, 10 ** 8))}


@dataclass(frozen=True)
class AbstractedTerm:
    """One abstracted subterm: ``kind`` is ``exp``, ``trig`` (``symbols`` = (sin, cos)) or
    ``root`` (``argument`` the radicand, ``index`` n)."""

    kind: str
    argument: sympy.Expr
    symbols: tuple
    index: int = 1

    @property
    def exact(self) -> bool:
        return self.kind in ("root", "vroot")

    def facts(self) -> list:
        if self.kind == "exp":
            return [sympy.Gt(self.symbols[0], 0, evaluate=False)]
        if self.kind == "tanh":
            return [sympy.Gt(self.symbols[0], -1, evaluate=False),
                    sympy.Lt(self.symbols[0], 1, evaluate=False)]
        if self.kind in _CONSTANTS:
            low, high = _CONSTANTS[self.kind]
            return [sympy.Gt(self.symbols[0], low, evaluate=False),
                    sympy.Lt(self.symbols[0], high, evaluate=False)]
        if self.kind == "trig":
            s, c = self.symbols
            return [sympy.Eq(s ** 2 + c ** 2, 1, evaluate=False)]
        (r,) = self.symbols
        if self.kind == "vroot":           # r = q^(-1/n)
            return [sympy.Eq(sympy.expand(r ** self.index * self.argument), 1, evaluate=False),
                    sympy.Gt(r, 0, evaluate=False)]
        return [sympy.Eq(r ** self.index, self.argument, evaluate=False),
                sympy.Gt(r, 0, evaluate=False) if self.argument.is_number
                else sympy.Ge(r, 0, evaluate=False)]

    def power(self, k: int) -> sympy.Expr:
        """``q^(k/n)`` as a polynomial in ``q`` and ``rho = q^(-1/n)`` (kind ``vroot``):
        ``rho^-k`` for ``k <= 0``, else ``q^a * (q*rho^(n-1))^b`` for ``k = a*n + b``."""
        (rho,), q, n = self.symbols, self.argument, self.index
        if k <= 0:
            return rho ** -k
        a, b = divmod(k, n)
        return q ** a * (q * rho ** (n - 1)) ** b     # kept a product: quotient reads it

    def at_zero(self, pins: dict) -> list:
        """The values where the precondition pins the argument to 0 (``pins``: symbol ->
        number, its conjuncts ``x = c``; ``t = 0`` in ``exp(-t/tau)``): ``z = 1``, or
        ``s = 0``, ``c = 1`` -- exact facts of the initial states."""
        values = self.zero_values()
        if values is None or sympy.expand(self.argument.xreplace(pins)) != 0:
            return []
        return [sympy.Eq(x, v, evaluate=False) for x, v in values.items()]

    def zero_values(self) -> dict | None:
        """symbol -> its value where the argument is 0 (exp, sin, cos, tanh), else None."""
        if self.kind in ("exp", "tanh"):
            return {self.symbols[0]: sympy.Integer(int(self.kind == "exp"))}
        if self.kind == "trig":
            return dict(zip(self.symbols, (sympy.Integer(0), sympy.Integer(1))))
        return None

    def derivatives(self, du) -> dict:
        """symbol -> its right-hand side, ``du`` the Lie derivative of the argument."""
        if self.kind == "exp":
            (z,) = self.symbols
            return {z: sympy.expand(z * du)}
        if self.kind == "tanh":            # tanh' = 1 - tanh^2
            (h,) = self.symbols
            return {h: sympy.expand((1 - h ** 2) * du)}
        if self.kind == "vroot":           # (q^(-1/n))' = -(1/n) q^(-1/n - 1) q'
            (r,) = self.symbols
            return {r: sympy.expand(-r ** (self.index + 1) * du / self.index)}
        s, c = self.symbols
        return {s: sympy.expand(c * du), c: sympy.expand(-s * du)}

    def text(self) -> str:
        u = to_infix(self.argument)
        if self.kind in ("exp", "tanh"):
            return f"{self.symbols[0].name} = {self.kind}({u})"
        if self.kind in _CONSTANTS:
            return f"{self.symbols[0].name} = {self.kind}"
        if self.kind == "trig":
            return f"{self.symbols[0].name} = sin({u}), {self.symbols[1].name} = cos({u})"
        if self.kind == "vroot":
            return f"{self.symbols[0].name} = ({u})^(-1/{self.index})"
        return f"{self.symbols[0].name} = ({u})^(1/{self.index})"


def imported_functions(blocks) -> frozenset:
    """The ``kyx.math`` functions that the Definitions ``blocks`` import (with those their
    interpretations use: ``tan`` brings ``sin`` and ``cos``).  Only they are abstracted: a
    function the archive declares itself named ``sin`` (uninterpreted, or defined implicitly)
    is not KeYmaera X's sine."""
    names: set = set()
    for block in blocks:
        for item in block or ():
            if isinstance(item, A.Import) and tuple(item.package) == ("kyx", "math"):
                todo = list(KYX_MATH) if tuple(item.names) == ("*",) else list(item.names)
                while todo:
                    n = todo.pop()
                    if n in KYX_MATH and n not in names:
                        names.add(n)
                        todo.extend(KYX_MATH[n][1])
    return frozenset(names)


class PolynomialAbstraction:
    """The abstracted subterms of one entry (the hooks of kyx/to_sympy.py: ``FUNCTIONS``,
    :meth:`function`, :meth:`root`); ``table`` is convert's symbol table (dL name -> symbol,
    with ``taken`` spec names)."""

    FUNCTIONS = frozenset({"exp", "sin", "cos", "sqrt", "tanh", "pi", "e"})

    def __init__(self, table, changing=frozenset(), constant_only: bool = False,
                 functions=FUNCTIONS):
        self.table = table
        # the functions abstracted: those of FUNCTIONS the entry imports from kyx.math
        self.FUNCTIONS = frozenset(functions) & type(self).FUNCTIONS
        self.changing = frozenset(changing)   # the dL names the program changes
        # a box-fragment entry (discrete steps): only subterms that the program does not
        # change, as parameters (box_problem)
        self.constant_only = constant_only
        self.terms: dict = {}        # (kind, argument, index) -> AbstractedTerm
        self.frozen = False          # after finish: no new subterm (its facts would be missing)
        self.shown: dict = {}        # abstraction symbol -> its subterm as text
        self.state_facts: list = []  # the facts of its state variables (in every domain)

    # -- the hooks of to_sympy -------------------------------------------------------------
    def function(self, name: str, args: list) -> sympy.Expr:
        """``exp(u)``, ``sin(u)``, ``cos(u)``, ``tanh(u)``, ``sqrt(q)``, ``pi()``, ``e()`` -> a
        number or an abstraction symbol."""
        if name in ("pi", "e"):
            if args:
                raise NotAbstracted(f"{name} with {len(args)} arguments")
            return self.term(name, sympy.Integer(0), (name,)).symbols[0]
        if len(args) != 1:
            raise NotAbstracted(f"{name} with {len(args)} arguments")
        u = self.argument(name, args[0])
        if name == "sqrt":
            base, k = self.root(u, 2)
            return base ** k
        if u == 0:
            return sympy.Integer(0 if name in ("sin", "tanh") else 1)
        self.constant(name, u)
        if name in ("exp", "tanh"):
            return self.term(name, u, (name,)).symbols[0]
        s, c = self.term("trig", u, ("sin", "cos")).symbols
        return s if name == "sin" else c

    def root(self, base, n: int, p: int = 1) -> tuple:
        """``base^(p/n)`` as ``(b, k)`` with ``b^k`` its value: ``b`` a rational number when
        the root is one, else a parameter ``r = base^(1/n)``; of a term the program changes,
        ``(AbstractedTerm.power(p), 1)`` over ``rho = base^(-1/n)`` (see the module)."""
        q = self.argument(f"the fractional power ^(1/{n})", base)
        if q.is_number:
            if not q.is_Rational:
                raise NotAbstracted(f"fractional power ({q})^(1/{n}) of an irrational number")
            if q < 0:
                raise NotAbstracted(f"fractional power ({q})^(1/{n}) of a negative number")
            num, exact_num = sympy.integer_nthroot(int(q.p), n)
            den, exact_den = sympy.integer_nthroot(int(q.q), n)
            if exact_num and exact_den:
                return sympy.Rational(num, den), p
        if q.free_symbols & self.changing_symbols():
            self.constant(f"the fractional power ^(1/{n})", q)
            q = self.argument(f"the fractional power ^(1/{n})", q, divisions=False)
            return self.term("vroot", q, ("invroot",), n).power(p), 1
        return self.term("root", q, ("root",), n).symbols[0], p

    def quotient(self, a, b):
        """``a / b`` without a division when ``b`` is a number times powers of radicands
        ``q`` and their ``rho = q^(-1/n)`` (``1/q = rho^n``, ``1/rho = q*rho^(n-1)``: exact
        where ``q > 0``, which the premises show along every run), else None."""
        coeff, rest = b.as_coeff_Mul()
        if coeff == 0:
            return None
        powers = dict(rest.as_powers_dict())
        factor, used = sympy.Integer(1), False
        for t in self.terms.values():
            if t.kind != "vroot":
                continue
            j, e = powers.pop(t.argument, 0), powers.pop(t.symbols[0], 0)
            if not all(sympy.Integer(k) == k and k >= 0 for k in (j, e)):
                return None
            if j or e:        # 1/(q^j rho^e) = q^(-j) q^(e/n)
                factor *= t.power(int(e) - t.index * int(j))
                used = True
        if not used or any(base != 1 for base in powers):
            return None
        return sympy.expand(a * factor / coeff)

    # -- the subterms ----------------------------------------------------------------------
    def argument(self, what: str, u, divisions: bool = True) -> sympy.Expr:
        """``u`` as it must be: a polynomial in the entry's own symbols, divided at most by a
        polynomial that the program does not change (the reciprocals of convert.py take it;
        none with ``divisions=False``)."""
        u = sympy.expand(u)
        shown = {s: sympy.Symbol(self.shown[s]) for s in u.free_symbols if s in self.shown}
        if shown:
            raise NotAbstracted(f"{what} of {u.xreplace(shown)}: nested transcendental "
                                f"functions are not abstracted")
        if u.has(sympy.Abs, sympy.Min, sympy.Max, sympy.Piecewise):
            raise NotAbstracted(f"{what} of the non-polynomial term {u}")
        num, den = sympy.fraction(sympy.together(u))
        if den.is_number and u.is_polynomial(*u.free_symbols):
            return u
        if not divisions or has_division(num) or has_division(den) \
                or not num.is_polynomial(*num.free_symbols) \
                or not den.is_polynomial(*den.free_symbols) \
                or den.free_symbols & self.changing_symbols():
            raise NotAbstracted(f"{what} of the non-polynomial term {u}")
        return u

    def constant(self, what: str, u) -> None:
        """In a box-fragment entry, ``u`` must be a term the program does not change."""
        moving = u.free_symbols & self.changing_symbols()
        if self.constant_only and moving:
            raise NotAbstracted(
                f"{what} of {u}, which the program changes ({sorted(m.name for m in moving)[0]}): "
                f"abstracted only in entries of guarded ODEs, not with discrete steps")

    def changing_symbols(self) -> set:
        """The symbols of the names the program changes (those made so far)."""
        return {self.table[n] for n in self.changing if n in self.table}

    def term(self, kind: str, u, names: tuple, index: int = 1) -> AbstractedTerm:
        key = (kind, u, index)
        t = self.terms.get(key)
        if t is None:
            if self.frozen:
                raise NotAbstracted(f"{names[0]}({to_infix(u)}) occurs only in an invariant "
                                  f"hint (no abstraction variable for it)")
            t = self.terms[key] = AbstractedTerm(kind, u, tuple(
                self.symbol(n, u, index) for n in names), index)
        return t

    def symbol(self, name: str, u, index: int) -> sympy.Symbol:
        """A fresh symbol, its dL-side name the subterm (for counterexamples)."""
        n = len(self.terms) + 1
        spec = f"{name}_{n}"
        while spec in self.table.taken:
            n += 1
            spec = f"{name}_{n}"
        self.table.taken.add(spec)
        sym = sympy.Symbol(spec, real=True)
        u = to_infix(u)
        shown = {"root": f"({u})^(1/{index})", "invroot": f"({u})^(-1/{index})",
                 "pi": "pi()", "e": "e()"}.get(name, f"{name}({u})")
        self.table[shown] = sym
        self.shown[sym] = shown
        return sym

    # -- the entry -------------------------------------------------------------------------
    @property
    def exact(self) -> bool:
        return all(t.exact for t in self.terms.values())

    def finish(self, modes: tuple, state: list, pre_parts: list, divided=(),
               loop: bool = True) -> tuple:
        """The modes with the abstraction's state variables (appended to ``state``) and their
        facts in every domain -> (modes, the facts for the precondition, the premises, a
        note); no new subterm after it.  ``divided``: the conjuncts that divided by a term as
        written (never a hypothesis of a premise, as in reciprocals.py); not ``loop`` (one
        ODE): a state outside the domain has no run, the premises may assume it."""
        self.frozen = True
        original = set(state)
        hypotheses = [h for h in pre_parts if h not in divided]
        pins = {a: b for h in hypotheses if isinstance(h, sympy.Eq)
                for a, b in ((h.lhs, h.rhs), (h.rhs, h.lhs)) if a.is_Symbol and b.is_Rational}
        facts, premises, moving = [], [], []
        for t in self.terms.values():
            changed = t.argument.free_symbols & original
            if t.kind == "root" and changed:
                raise NotAbstracted(
                    f"fractional power ({to_infix(t.argument)})^(1/{t.index}) of a term the "
                    f"ODE changes ({sorted(s.name for s in changed)[0]}')")
            facts += t.facts() + t.at_zero(pins)
            if changed:
                moving.append(t)
                state += [s for s in t.symbols if s not in state]
                self.state_facts += t.facts()
            if t.kind == "root" and not t.argument.is_number:
                premises.append(self.premise(t, hypotheses, sympy.Ge, "init"))
            if t.kind == "vroot":
                premises += self.positive_radicand(t, modes, hypotheses, original, loop)
        out = []
        for m in modes:
            fld = dict(m.field)
            for t in moving:
                fld.update(t.derivatives(self.derivative(t, m, original)))
            domain = sympy.And(m.domain, *self.state_facts)
            out.append(dataclasses.replace(m, field=fld, domain=domain))
        note = self.note()
        if premises:
            note += (" Proved only with its premises: " + "; ".join(d for _, _, d in premises)
                     + ".")
        return tuple(out), facts, tuple(premises), note

    @staticmethod
    def derivative(t: AbstractedTerm, mode, original: set):
        """The Lie derivative of ``t``'s argument in ``mode``."""
        return lie_derivative(t.argument, {x: mode.field.get(x, sympy.Integer(0))
                                           for x in original})

    def positive_radicand(self, t: AbstractedTerm, modes: tuple, hypotheses: list,
                          original: set, loop: bool) -> list:
        """The premises of ``rho = q^(-1/n)``: ``q > 0`` in the precondition and in the
        domain of every mode that changes ``q`` (with the precondition's parameter facts):
        every state of a run is one of these, so ``rho`` is defined, and differentiable,
        along every run (one ODE: the precondition with the domain, outside which no run
        starts)."""
        start = hypotheses if loop else hypotheses + list(conjuncts(modes[0].domain))
        out = [self.premise(t, start, sympy.Gt, "init")]
        constant = [h for h in hypotheses if h.free_symbols and not h.free_symbols & original]
        for m in modes:
            if self.derivative(t, m, original) != 0:
                out.append(self.premise(t, constant + conjuncts(m.domain), sympy.Gt, m.name))
        return out

    def with_facts(self, candidates: list) -> list:
        """A loop's candidates, each with the facts of the state variables: they hold at the
        start (the precondition) and throughout (every domain), and a loop's ``J -> post``
        has no domain to take them from."""
        if not self.state_facts:
            return candidates
        return [dataclasses.replace(c, parts=tuple(dict.fromkeys(c.parts + tuple(
            self.state_facts)))) for c in candidates]

    def premise(self, t: AbstractedTerm, hypotheses: list, rel, where: str) -> tuple:
        """(name, ``H -> q >= 0`` or ``q > 0``, description) for the root ``t``, ``H`` the
        ``hypotheses`` that divide by nothing and mention no abstraction symbol."""
        H = sympy.And(*[h for h in hypotheses if not has_division(h)
                        and not h.free_symbols & set(self.shown)])
        r = t.symbols[0]
        shown = "the precondition" if where == "init" else f"the domain of {where}"
        num, den = sympy.fraction(sympy.together(t.argument))
        goal = rel(t.argument, 0) if den.is_number else sympy.And(      # n/d >= 0, d != 0
            sympy.Ne(den, 0), rel(sympy.expand(num * den), 0))
        return (f"root/{r.name}/{where}", sympy.Implies(H, goal, evaluate=False),
                f"{shown} shows {to_infix(goal)} (the radicand of {r.name})")

    def box_problem(self, problem, refutable):
        """A box-fragment entry's (problem for proofs, problem for refutations, note) with
        the facts of its constant subterms: for proofs ``facts -> problem``, a root's facts
        only where its radicand is ``>= 0`` (there KeYmaera X's value is unknown: any ``r``);
        for refutations ``q >= 0 & r^n = q & r >= 0`` (every state a real one), or ``false``
        (no refutation) when some subterm loses facts (exp, sin, cos)."""
        self.frozen = True
        proof, refute = [], []
        for t in self.terms.values():
            facts = sympy.And(*t.facts())
            if t.kind == "root" and not t.argument.is_number:
                defined = sympy.Ge(t.argument, 0, evaluate=False)
                proof.append(sympy.Implies(defined, facts, evaluate=False))
                refute += [defined, facts]
            else:
                proof.append(facts)
                refute.append(facts)
        refute = sympy.false if not self.exact else sympy.And(*refute)
        return (_assuming(sympy.And(*proof), problem),
                _assuming(refute, problem if refutable is None else refutable), self.note())

    def note(self) -> str:
        texts = "; ".join(t.text() for t in self.terms.values())
        how = ("exact: every state of it is one of the entry" if self.exact else
               "over-approximating: its counterexamples are not the entry's")
        return (f"Polynomial abstraction ({how}): {texts} (derivatives by the chain rule, "
                f"facts in the precondition and the domains).")

    def over_approximation(self) -> str:
        """Why a counterexample of the abstraction need not be one of the entry ('' if
        exact)."""
        lossy = [f"{t.text()} (only {', '.join(to_infix(f) for f in t.facts())} kept)"
                 for t in self.terms.values() if not t.exact]
        return f"the polynomial abstraction {'; '.join(lossy)}" if lossy else ""


def _assuming(facts, problem):
    """``facts -> problem``, joined to the precondition of ``pre -> rest`` (the shape
    automaton.py reads)."""
    from ..prove.programs import Connective, is_first_order
    if isinstance(problem, Connective) and problem.op == "->" and is_first_order(problem.args[0]):
        return Connective("->", (sympy.And(facts, problem.args[0]), problem.args[1]))
    return Connective("->", (facts, problem))


def conjuncts(f) -> list:
    """The conjuncts of a sympy formula's top ``And`` ([] for true)."""
    if f is sympy.true:
        return []
    return list(f.args) if isinstance(f, sympy.And) else [f]


def abstracted_outcome(outcome, imp):
    """The outcome of the abstracted entry ``imp`` (convert.Imported): its reason names the
    abstraction; a "false" of an over-approximating one is "not proved" (its counterexample
    is one of the abstraction) unless :func:`real_at_zero` shows it one of the entry."""
    if outcome.verdict == "false" and imp.over_approximates and not real_at_zero(outcome, imp):
        return dataclasses.replace(
            outcome, verdict="not_proved",
            reason=(f"the abstraction is false, not shown for the entry "
                    f"({imp.over_approximates}): {outcome.reason}"), time=None)
    return dataclasses.replace(outcome,
                               reason=f"{outcome.reason}; abstraction: {imp.abstraction}")


def real_at_zero(outcome, imp) -> bool:
    """Is the counterexample state of a "false" by the run of duration 0 one of the entry: the
    argument of every fact-losing subterm 0 there and its symbols at their true values there
    (``exp(0) = 1``, ...; the roots are exact)?  Only rational values are read."""
    if outcome.premise != "refute/zero" or not outcome.counterexample:
        return False
    values = {}
    for sym in imp.symbols:
        text = outcome.counterexample.get(imp.dl_names.get(sym, sym.name))
        if text is not None and re.fullmatch(r"-?\d+(/\d+)?", text):
            values[sym] = sympy.Rational(text)
    for t in (t for t in imp.abstracted if not t.exact):
        truth = t.zero_values()
        if truth is None or sympy.expand(t.argument.xreplace(values)) != 0 \
                or any(values.get(x) != v for x, v in truth.items()):
            return False
    return True


def abstracted_plan(plan, imp):
    """The plan (a generator, see runner.py) with its outcome through
    :func:`abstracted_outcome`."""
    outcome = yield from plan
    return abstracted_outcome(outcome, imp)
