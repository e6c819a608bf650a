"""KeYmaera X archive entries -> skverify specs (YAML text), or the reason why not.

Supported shape (after expanding ``Definitions`` -- functions, predicates and ``HP`` programs --
and ``if`` as ``{?F; a} ++ {?!F; b}``)::

    pre -> [ {x' = f & Q} ] post                                   one ODE   (``loop = False``)
    pre -> [ { {?G1; x' = f1 & Q1; ?T1} ++ ... ++ {?Gn; ...} }* ] post   a loop of guarded ODEs

* ``pre`` may be a chain ``A -> B -> [..]P`` (read as ``A & B``) or absent; ``pre`` and ``post``
  must be first-order real arithmetic (no modality, no quantifier).
* right-hand sides, domains, pre and post must be polynomial, but for divisions by terms no
  ODE changes (a reciprocal parameter and its fact ``q*d = 1``, with the premise that the
  precondition shows ``q != 0``: reciprocals.py) and right-hand sides with a common
  denominator the domain shows positive (time rescaling, with that premise); ``min``,
  ``max`` and ``abs`` outside right-hand sides are split into cases (kyx/eliminate.py, exact);
  ``exp``, ``sin``, ``cos`` of polynomials and roots of constants of the ODE become fresh
  symbols with their derivatives and facts (the polynomial abstraction: abstraction.py; one
  that loses facts is never refuted); differential program constants, uninterpreted
  functions and the other ``kyx.math`` functions (``tan``, ``ln``, ...) are reported as
  unsupported.
* one ODE: tests before it join the precondition (``[?G; a]P`` is ``G -> [a]P``), tests after it
  the postcondition (``[a; ?T]P`` is ``[a](T -> P)``) -- both exact.
* a loop: each branch is ``?G*; ODE; ?T*``; a branch of tests only changes no state and is
  dropped (exact). The tests ``G`` (guards) and ``T`` are dropped from the *spec* and from the
  proof obligations, which over-approximates the runs (sound for proofs: more runs, same
  claim); the guards are kept on :class:`Mode` and used where they matter exactly (the
  counterexample runs of :mod:`.check`, the initial condition of an ODE's ``@invariant`` cuts).
* a sequence ``?G1; ODE1; ?G2; ODE2; ...`` is checked as the loop of its ODEs (its runs are
  runs of that loop: sound for proofs); only the run of duration 0 is used to refute it.
* every other entry of dL's box fragment -- discrete assignments (``x := t``, ``x := *``),
  choices outside a loop, nested loops, boxes in the pre- and postcondition, ``\forall`` --
  becomes a :class:`BoxProblem` (no spec; check-kyx decides it by the rules of
  prove/programs.py, see boxcheck.py); division by a symbol whose sign the precondition fixes
  (``B > 0``, constant along the program) is multiplied out exactly (to_sympy.clear_denominators);
  a division in an assignment or an ODE right-hand side runs under a test that its divisor is
  non-zero, with a branch that over-approximates the rest for proofs (_DLReader.nonzero).
  Hybrid games, diamonds and equivalences of modal formulas are listed with the reason.

Variables.  A symbol with an ODE in some mode is a state variable (its right-hand side is 0 in
the modes without one); every other symbol (program variables that no ODE changes, declared
constants ``Real A;``/``Real A();``) is a *parameter*: a spec variable with dynamics ``0``.
Conjuncts of ``pre`` over parameters only (``A > 0``) are constant along every run: they become
the spec's ``coherence`` (available in every differential-invariant premise, as KeYmaera X keeps
constant facts in the context).  For one ODE, a domain that is a conjunction of comparisons joins
``coherence`` too (a run exists only from a state in the domain, and the domain holds throughout).

Invariants, in this order (each is a :class:`Candidate`): ``@invariant(...)`` on the loop; on
the ODE (one ODE: a chain of differential cuts, each proved under the previous ones); the string
arguments of ``loop(...)`` and of ``dC(...)``/``diffInvariant(...)`` in the tactics; then the
obvious guesses: the postcondition, the precondition, both, and (one ODE) the domain.

One piece (about 1150 lines): the shapes an entry may take and their translation read as one case
analysis (convert_entry is a short driver over one helper per step: definitions, program shape,
ODEs, candidates, parameters).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from functools import cached_property
from typing import Iterable

import sympy
import yaml
from sympy.logic.boolalg import Boolean

from ..errors import KyxSyntaxError, Unsupported
from ..kyx import ast as A
from ..spec.formula import to_infix
from ..kyx.eliminate import eliminate_min_max_abs, term_cases
from ..kyx.to_sympy import definitions_table, dl_name, formula_to_sympy, lattice, term_to_sympy
from .abstraction import NotAbstracted, PolynomialAbstraction, imported_functions
from .abstraction import conjuncts as _conjuncts
from .reciprocals import Reciprocals, has_division, rescaled_field

__all__ = ["Mode", "Candidate", "Imported", "Skipped", "convert_entry", "convert_archive",
           "load_archive", "spec_identifier", "tactic_invariants"]

# names the spec grammar reserves (spec/formula.py, model._identifier)
_SPEC_RESERVED = frozenset({"pi", "sqrt", "cos", "sin", "true", "false"})
_SPEC_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class Mode:
    """One guarded ODE of the problem (``field`` has an entry for every state variable)."""

    name: str
    field: dict
    domain: Boolean = sympy.true
    guards: tuple = ()        # tests before the ODE (loop only)
    after: tuple = ()         # tests after the ODE (loop only)
    cuts: tuple = ()          # @invariant(...) on this ODE inside a loop


@dataclass(frozen=True)
class Candidate:
    """An invariant to try: ``parts`` is a chain of differential cuts (one ODE) or the loop
    invariant's conjuncts (loop); the invariant is their conjunction."""

    source: str
    parts: tuple
    given: bool = True

    @cached_property
    def invariant(self) -> Boolean:
        return lattice(sympy.And, tuple(self.parts))

    def text(self, names=None) -> str:
        return to_infix(self.invariant, names)


@dataclass
class Imported:
    """An entry in the supported shape, with everything :mod:`.check` needs."""

    entry: str
    index: int                  # position of the entry in its archive (0-based)
    kind: str                   # ArchiveEntry, Theorem, Lemma, Exercise
    file: str | None
    spec_name: str
    loop: bool
    state: tuple                # sympy symbols with an ODE
    params: tuple               # other symbols (constant)
    pre: Boolean
    post: Boolean
    facts: Boolean              # conjuncts of pre over parameters (the spec's coherence)
    modes: tuple                # Mode
    candidates: list
    notes: list = field(default_factory=list)
    dl_names: dict = field(default_factory=dict)   # sympy symbol -> name in the archive
    sequence: bool = False      # a sequence of ODEs, checked as the loop of them
    # (name, closed formula, description): must be proved before any candidate counts
    # (the divisors of the problem are non-zero: reciprocals.py)
    premises: tuple = ()
    abstraction: str = ""       # the polynomial abstraction used (abstraction.py), for reasons
    # why a counterexample of this problem need not be one of the entry ('' when it is one):
    # check-kyx then never reports "false"
    over_approximates: str = ""
    abstracted: tuple = ()      # its abstraction.AbstractedTerm (for counterexamples)
    # parameters pinned by a conjunct u = c of pre and substituted everywhere else (they occur
    # in that conjunct alone: constants, not dimensions of the problem) -> c
    pinned: dict = field(default_factory=dict)

    @property
    def zero_start(self) -> Boolean:
        """The states from which a run of duration 0 exists (and then must satisfy post):
        the precondition, and the domains and tests a zero-length run has to pass."""
        if self.sequence:
            return sympy.And(self.facts, self.pre,
                             *[sympy.And(*m.guards, m.domain, *m.after) for m in self.modes])
        if self.loop:
            return sympy.And(self.facts, self.pre)
        return sympy.And(self.facts, self.pre, self.modes[0].domain)

    @property
    def symbols(self) -> tuple:
        return self.state + self.params

    @property
    def ring(self) -> tuple:
        """The symbols of the problem's polynomial ring: without the pinned parameters."""
        return tuple(s for s in self.symbols if s not in self.pinned)

    def without_pins(self, f) -> Boolean:
        """``f`` without its conjuncts over pinned parameters only (their ``u = c``): where u
        occurs nowhere else, an equivalent hypothesis (u = c is satisfiable)."""
        if not self.pinned:
            return f
        pinned = set(self.pinned)
        return sympy.And(*[h for h in sympy.And.make_args(f)
                           if not (h.free_symbols and h.free_symbols <= pinned)])

    @property
    def given_candidates(self) -> list:
        return [c for c in self.candidates if c.given]

    @property
    def coherence(self) -> Boolean:
        """What the spec's coherence says: the parameter facts, and for one ODE its domain when
        it is a conjunction of comparisons."""
        parts = list(_conjuncts(self.facts))
        if not self.loop and _is_comparison_conjunction(self.modes[0].domain):
            parts += [a for a in _conjuncts(self.modes[0].domain) if a not in parts]
        return sympy.And(*parts)

    @property
    def spec_init(self) -> Boolean:
        if not self.loop and not _is_comparison_conjunction(self.modes[0].domain):
            return sympy.And(self.pre, self.modes[0].domain)
        return self.pre

    def spec_data(self, candidate: Candidate | None = None, method: str = "auto") -> dict:
        """The spec as plain data (strings only below the keys)."""
        cand = candidate or (self.candidates[0] if self.candidates else None)
        varying = {}
        for x in self.state:
            rhss = {sympy.expand(m.field[x]) for m in self.modes}
            varying[x] = len(rhss) > 1
        control_name = {x: f"{x.name}_rhs" for x in self.state if varying[x]}
        data: dict = {"name": self.spec_name, "title": self.entry}
        desc = [f"Imported by skverify from {self.file or '<kyx>'}, {self.kind} {self.entry!r}."]
        if cand is not None:
            desc.append(f"Invariant: {cand.source}.")
        desc += self.notes
        data["description"] = " ".join(desc)
        data["variables"] = {x.name: {} for x in self.symbols}
        coherence = self.coherence
        if coherence is not sympy.true:
            data["coherence"] = to_infix(coherence)
        dyn = {}
        for x in self.state:
            dyn[x.name] = control_name[x] if varying[x] else to_infix(self.modes[0].field[x])
        for p in self.params:
            dyn[p.name] = "0"
        data["dynamics"] = dyn
        modes = {}
        for m in self.modes:
            md: dict = {}
            if control_name:
                md["control"] = {control_name[x]: to_infix(m.field[x]) for x in self.state
                                 if x in control_name}
            if m.domain is not sympy.true:
                md["domain"] = to_infix(m.domain)
            if m.guards or m.after:
                md["description"] = ("guards dropped (the spec over-approximates): "
                                     + ", ".join(f"?{to_infix(g)}" for g in m.guards + m.after))
            modes[m.name] = md
        data["modes"] = modes
        if cand is not None:
            data["safety"] = {"problem": {
                "init": to_infix(self.spec_init),
                "invariant": to_infix(cand.invariant),
                "post": to_infix(self.post)}}
            if method != "auto":
                data["safety"]["problem"]["method"] = method
        return data

    def spec_yaml(self, candidate: Candidate | None = None, method: str = "auto") -> str:
        """The spec as YAML; no ``method:`` key by default (``auto``: ``skverify check`` runs the
        same proof search as check-kyx), else ``method: <method>`` to force one rule."""
        return yaml.safe_dump(self.spec_data(candidate, method), sort_keys=False,
                              allow_unicode=False, default_flow_style=False, width=100000)


@dataclass
class Skipped:
    entry: str | None
    index: int
    reason: str
    kind: str = "ArchiveEntry"
    verdict: str = "unsupported"     # or "error" for an entry that does not parse


# --------------------------------------------------------------------------------- helpers

def _ast_conjuncts(f) -> list:
    """The conjuncts of a dL formula's top ``&`` chain (translated one by one: a division in
    one conjunct does not taint the others, see _Translator.divided)."""
    if isinstance(f, A.BinaryFormula) and f.op == "&":
        return _ast_conjuncts(f.left) + _ast_conjuncts(f.right)
    return [f]


def _is_comparison_conjunction(f) -> bool:
    return all(isinstance(a, sympy.core.relational.Relational) for a in _conjuncts(f))


def spec_identifier(text: str, used: set | None = None, fallback: str = "entry") -> str:
    """A spec identifier from free text (an entry name): lower case, ``_`` for the rest."""
    s = re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").lower()
    if not s:
        s = fallback
    if not s[0].isalpha():
        s = f"e_{s}"
    s = s[:60].rstrip("_")
    if s in _SPEC_RESERVED:
        s += "_"
    if used is not None:
        base, n = s, 2
        while s in used:
            s = f"{base}_{n}"
            n += 1
        used.add(s)
    return s


class _SymbolTable(dict):
    """dL name -> sympy Symbol named with a valid, unique spec name (created on demand)."""

    def __init__(self):
        super().__init__()
        self.taken: set = set()

    def get(self, name, default=None):  # noqa: D401 - dict API used by to_sympy
        if name not in self:
            spec = name
            if not _SPEC_NAME.match(spec) or spec in _SPEC_RESERVED or spec in self.taken:
                base = re.sub(r"[^A-Za-z0-9_]", "_", spec) or "v"
                if not base[0].isalpha():
                    base = "v" + base
                spec, n = f"{base}_v", 2
                while spec in self.taken or spec in _SPEC_RESERVED:
                    spec = f"{base}_v{n}"
                    n += 1
            self.taken.add(spec)
            self[name] = sympy.Symbol(spec, real=True)
        return self[name]


def _where(what: str, fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except Unsupported as exc:
        raise type(exc)(f"{what}: {exc}") from None    # NotAbstracted stays one


_TACTIC_CALL = re.compile(r"\b(loop|dC|diffInvariant)\(\s*((?:\"[^\"]*\"\s*,\s*)*\"[^\"]*\")")
_STRING = re.compile(r"\"([^\"]*)\"")


def tactic_invariants(text: str) -> list[tuple[str, str]]:
    """(tactic, formula text) for every string argument of loop/dC/diffInvariant, in order."""
    out = []
    for m in _TACTIC_CALL.finditer(text):
        for s in _STRING.findall(m.group(2)):
            out.append((m.group(1), s))
    return out


# ----------------------------------------------------------------------------- programs

def _expand_programs(p, progs: dict, depth=0):
    if depth > 50:
        raise Unsupported("recursive program definitions")
    if isinstance(p, A.ProgramConst):
        if p.name not in progs:
            raise Unsupported(f"program constant {p.name} (uninterpreted)")
        return _expand_programs(progs[p.name], progs, depth + 1)
    if isinstance(p, A.Seq):
        return A.Seq(_expand_programs(p.first, progs, depth), _expand_programs(p.second, progs, depth))
    if isinstance(p, A.Choice):
        return A.Choice(_expand_programs(p.left, progs, depth),
                        _expand_programs(p.right, progs, depth))
    if isinstance(p, A.Loop):
        return A.Loop(_expand_programs(p.body, progs, depth), p.annotation)
    if isinstance(p, A.Dual):
        return A.Dual(_expand_programs(p.body, progs, depth))
    if isinstance(p, A.If):
        return A.If(p.cond, _expand_programs(p.then, progs, depth),
                    None if p.else_ is None else _expand_programs(p.else_, progs, depth))
    return p


def _flatten(p, cls) -> list:
    if isinstance(p, cls):
        a, b = (p.first, p.second) if cls is A.Seq else (p.left, p.right)
        return _flatten(a, cls) + _flatten(b, cls)
    return [p]


def _no_discrete(p) -> str | None:
    """Why a program is outside the shape, for the message (first offending construct)."""
    stack = [p]
    while stack:
        x = stack.pop()
        if isinstance(x, (A.Assign, A.AssignAny)):
            return "discrete assignments (x := ...) are not supported yet"
        if isinstance(x, A.Dual):
            return "hybrid games (dual ^@) are not supported"
        if isinstance(x, A.ProgramHole):
            return "exercise blank in the program"
        for v in getattr(x, "__dict__", {}).values():
            if isinstance(v, A.Program):
                stack.append(v)
    return None


def _guarded_ode(items: list, where: str):
    """[?G*, ODE, ?T*] -> (guards, ode, after)."""
    odes = [i for i, x in enumerate(items) if isinstance(x, A.ODESystem)]
    if len(odes) > 1:
        raise Unsupported(f"{where}: a sequence of several ODEs is not supported")
    for x in items:
        if not isinstance(x, (A.Test, A.ODESystem)):
            reason = _no_discrete(x)
            if reason:
                raise Unsupported(f"{where}: {reason}")
            if isinstance(x, A.Loop):
                raise Unsupported(f"{where}: nested loops are not supported")
            if isinstance(x, A.Choice):
                raise Unsupported(f"{where}: a choice inside a sequence is not supported")
            raise Unsupported(f"{where}: {type(x).__name__} is not supported")
    if not odes:
        return [x.formula for x in items], None, []
    k = odes[0]
    return [x.formula for x in items[:k]], items[k], [x.formula for x in items[k + 1:]]


# ------------------------------------------------------------------------------- entries

def _split_problem(f):
    """pre_1 -> ... -> pre_n -> [a] post  ->  ([pre_i], a, post)."""
    pres = []
    while True:
        if isinstance(f, A.Box):
            return pres, f.program, f.body
        if isinstance(f, A.BinaryFormula) and f.op == "->":
            pres.append(f.left)
            f = f.right
            continue
        if isinstance(f, A.Diamond):
            raise Unsupported("liveness (a diamond <a>P) is not supported; only safety [a]P")
        if isinstance(f, (A.Forall, A.Exists)):
            raise Unsupported("a quantifier around the problem is not supported")
        if isinstance(f, A.BinaryFormula):
            raise Unsupported(f"the problem is not of the shape pre -> [program] post "
                              f"(found '{f.op}' where the box should be)")
        raise Unsupported("the problem is not of the shape pre -> [program] post")


def _definition_blocks(entry: A.Entry, shared: A.Definitions | None) -> tuple:
    """The shared definitions' items and the entry's own, in that order."""
    return (shared.items if shared is not None else ()), entry.definitions


def _program_definitions(blocks: tuple) -> dict:
    """Program name -> its body (``HG`` games as a marked dual) for the ``HP`` definitions."""
    progs = {}
    for block in blocks:
        for item in block:
            if isinstance(item, A.ProgDecl):
                if item.sort == "HG":
                    progs[item.name] = A.Dual(A.ProgramHole())  # marks a game
                elif item.body is not None:
                    progs[item.name] = item.body
    return progs


def _symbol_table(entry: A.Entry, blocks: tuple) -> _SymbolTable:
    """The symbol table, seeded with the program variables and then the declared constants."""
    table = _SymbolTable()
    for decl in entry.program_variables:
        table.get(dl_name(decl.name, decl.index))
    for block in blocks:
        for item in block:
            if isinstance(item, A.FuncDecl) and item.body is None and item.sort == "Real" \
                    and not item.params and item.interp is None:
                table.get(dl_name(item.name, item.index))
    return table


def _interpreted_names(blocks: tuple) -> set:
    """The dL names of functions with an interpretation (<< ... >>) or an implicit definition."""
    # they are not free constants: treating them as such could turn a counterexample into a
    # false refutation
    interpreted = set()
    for block in blocks:
        for item in block:
            if isinstance(item, A.FuncDecl) and item.interp is not None and item.body is None:
                interpreted.add(dl_name(item.name, item.index))
            elif isinstance(item, A.ImplicitDef):
                interpreted.update(dl_name(d.name, d.index) for d in item.decls)
    return interpreted


@dataclass
class _Translator:
    """dL formulas and terms of one entry -> sympy, over its symbol table and definitions."""

    table: _SymbolTable
    defs: dict
    divisors: list = field(default_factory=list)   # of the rational terms (to_sympy)
    # the conjuncts of formulas that divided by a term as written (sympy may have cancelled
    # it: x^2/x = 1 reads x = 1): never a hypothesis of a premise that a divisor is non-zero
    divided: set = field(default_factory=set)
    abstraction: object = None      # exp, sin, cos, roots as symbols (abstraction.py)

    def formula(self, ast, what, polynomial=True):
        """A formula, an :class:`Unsupported` error prefixed with ``what`` (``polynomial=False``:
        rational terms kept, see to_sympy, their divisors collected); ``min``, ``max``, ``abs``
        eliminated by exact case splits (kyx/eliminate.py)."""
        before = len(self.divisors)
        f = _where(what, formula_to_sympy, ast, self.table, definitions=self.defs,
                   polynomial=polynomial, divisors=None if polynomial else self.divisors,
                   piecewise=True, abstraction=self.abstraction)
        f = _where(what, eliminate_min_max_abs, f)
        if len(self.divisors) > before:
            self.divided.update(_conjuncts(f))
        return f

    def term(self, ast, what, polynomial=True):
        """A term, an :class:`Unsupported` error prefixed with ``what`` (``polynomial=False``
        as for :meth:`formula`)."""
        return _where(what, term_to_sympy, ast, self.table, definitions=self.defs,
                      polynomial=polynomial, divisors=None if polynomial else self.divisors,
                      abstraction=self.abstraction)


@dataclass
class _Shape:
    """The program read as guarded ODEs: ``raw_modes`` holds (guards, ode, after) triples."""

    loop: bool
    raw_modes: list
    sequence: bool = False
    loop_annotation: object = None


def _loop_shape(prog: A.Loop, notes: list) -> _Shape:
    """A loop: one guarded ODE per branch of its body (test-only branches dropped)."""
    raw_modes = []
    for br in _flatten(prog.body, A.Choice):
        if isinstance(br, A.Loop):
            raise Unsupported("nested loops are not supported")
        guards, ode, after = _guarded_ode(_flatten(br, A.Seq), "loop body")
        if ode is None:
            notes.append(f"A loop branch without an ODE (tests only) changes no state and "
                         f"is dropped.")
            continue
        raw_modes.append((guards, ode, after))
    if not raw_modes:
        raise Unsupported("the loop contains no ODE")
    return _Shape(loop=True, raw_modes=raw_modes, loop_annotation=prog.annotation)


def _sequence_modes(items: list) -> list:
    """``?G1; ODE1; ?G2; ODE2; ...; ?T`` -> one (guards, ode, after) per ODE."""
    raw_modes: list = []
    tests: list = []
    for item in items:
        if isinstance(item, A.Test):
            tests.append(item.formula)
        else:
            raw_modes.append((tests, item, []))
            tests = []
    if tests:
        g, o, _ = raw_modes[-1]
        raw_modes[-1] = (g, o, tests)
    return raw_modes


def _program_shape(prog, notes: list) -> _Shape:
    """The expanded program -> :class:`_Shape`, or :class:`Unsupported` with the reason."""
    if isinstance(prog, A.Loop):
        return _loop_shape(prog, notes)
    items = _flatten(prog, A.Seq)
    if len(items) == 1 and isinstance(items[0], A.Choice):
        reason = _no_discrete(items[0])
        raise Unsupported(reason or "a choice outside a loop is not supported")
    if len(items) == 1 and isinstance(items[0], A.Loop):
        raise Unsupported("nested loops are not supported")
    n_odes = sum(isinstance(i, A.ODESystem) for i in items)
    if n_odes > 1 and all(isinstance(i, (A.Test, A.ODESystem)) for i in items):
        # [a; b]P: checked as the loop {a ++ b}* (more runs: sound for proofs)
        notes.append("A sequence of ODEs is checked as a loop of them (more runs: sound for "
                     "proofs).")
        return _Shape(loop=True, raw_modes=_sequence_modes(items), sequence=True)
    guards, ode, after = _guarded_ode(items, "program")
    if ode is None:
        raise Unsupported("the program contains no ODE")
    return _Shape(loop=False, raw_modes=[(guards, ode, after)])


def _read_ode(where: str, guards: list, ode, after: list, tr: _Translator, state: list,
              notes: list) -> tuple:
    """One guarded ODE -> (field, domain, guards, after, cuts); new state variables join state."""
    fld = {}
    for atom in ode.odes:
        if isinstance(atom, A.DiffProgramConst):
            raise Unsupported(f"{where}: differential program constant {atom.name}")
        if not isinstance(atom, A.AtomicODE):
            raise Unsupported(f"{where}: exercise blank")
        x = tr.table.get(dl_name(atom.var.name, atom.var.index))
        if x in fld:
            raise Unsupported(f"{where}: two equations for {x.name}'")
        fld[x] = sympy.expand(tr.term(atom.rhs, f"{where}, right-hand side of {x.name}'",
                                      polynomial=False))
        if x not in state:
            state.append(x)
    domain = tr.formula(ode.domain, f"{where}, domain", polynomial=False)
    g = [tr.formula(t, f"{where}, test", polynomial=False) for t in guards]
    t = [tr.formula(t, f"{where}, test", polynomial=False) for t in after]
    cuts = []
    if ode.annotation is not None and ode.annotation.kind == "invariant":
        try:
            cuts = [tr.formula(c, f"{where}, @invariant") for c in ode.annotation.formulas]
        except Unsupported as exc:
            notes.append(f"The @invariant of the {where} is not used ({exc}).")
            cuts = []
    return fld, domain, g, t, cuts


def _loop_modes(modes_data: list, state: list, sequence: bool, notes: list) -> tuple:
    """The modes ``ode1``, ``ode2``, ... of a loop (or sequence), with their guards and tests."""
    modes = []
    for i, (fld, domain, g, t, cuts) in enumerate(modes_data):
        modes.append(Mode(f"ode{i + 1}", {x: fld.get(x, sympy.Integer(0)) for x in state},
                          domain, tuple(g), tuple(t), tuple(cuts)))
    modes = tuple(modes)
    if any(m.guards or m.after for m in modes) and not sequence:
        notes.append("Tests around the ODEs are dropped from the spec (more runs: the proof "
                     "is still sound).")
    return modes


class _Candidates(list):
    """The invariant candidates in order, without empty or repeated invariants."""

    def add(self, source, parts, given=True):
        """Append ``Candidate(source, parts, given)`` unless it is empty or already there."""
        parts = tuple(dict.fromkeys(p for p in parts if p is not sympy.true))
        if not parts:
            return
        inv = lattice(sympy.And, parts)
        if any(c.invariant == inv for c in self):
            return
        self.append(Candidate(source, parts, given))


def _tactic_formulas(entry: A.Entry, tr: _Translator) -> tuple:
    """The invariants in the tactics -> (loop(...) formulas, dC/diffInvariant formulas, skipped)."""
    table = tr.table
    known = set(table.values())
    skipped_tactic = []
    tactic_loop, tactic_cuts = [], []
    for tac in entry.tactics:
        for name, text in tactic_invariants(tac.text):
            try:
                from ..kyx.parser import parse_formula
                ast = parse_formula(text)
                before = set(table.values())
                f = formula_to_sympy(ast, table, definitions=tr.defs,
                                     abstraction=tr.abstraction)
                new = set(table.values()) - before
                if new or not f.free_symbols <= known:
                    for k in [k for k, v in table.items() if v in new]:
                        del table[k]
                    raise Unsupported("mentions symbols that the problem does not have")
            except (Unsupported, KyxSyntaxError) as exc:
                skipped_tactic.append(f"{name}(\"{text}\"): {exc}")
                continue
            (tactic_loop if name == "loop" else tactic_cuts).append(f)
    return tactic_loop, tactic_cuts, skipped_tactic


def _candidates(entry: A.Entry, tr: _Translator, shape: _Shape, ode_cuts: list, modes: tuple,
                pre, post, notes: list) -> list:
    """The invariant candidates: annotations, tactic invariants, then the obvious guesses."""
    loop, loop_annotation = shape.loop, shape.loop_annotation
    candidates = _Candidates()
    add = candidates.add
    if loop and loop_annotation is not None and loop_annotation.kind == "invariant":
        try:
            add("@invariant on the loop",
                [tr.formula(c, "loop @invariant") for c in loop_annotation.formulas])
        except Unsupported as exc:
            notes.append(f"The @invariant of the loop is not used ({exc}).")

    def then_post(parts):
        """A chain of cuts, and then the postcondition (KeYmaera X proves it last, by dI or
        dW, under the cuts)."""
        return list(parts) + ([post] if post not in parts else [])

    if not loop and ode_cuts:
        add("@invariant on the ODE (differential cuts in order, then the postcondition)",
            then_post(ode_cuts))
    tactic_loop, tactic_cuts, skipped_tactic = _tactic_formulas(entry, tr)
    if loop:
        for f in tactic_loop:
            add("loop(...) in the tactic", [f])
    elif tactic_cuts:
        add("dC/diffInvariant in the tactic (differential cuts in order, then the "
            "postcondition)", then_post(tactic_cuts))
    if skipped_tactic:
        notes.append("Tactic invariants not used: " + "; ".join(skipped_tactic) + ".")
    add("the postcondition (guess)", [post], given=False)
    if pre is not sympy.true:
        add("the precondition (guess)", [pre], given=False)
        add("precondition & postcondition (guess)", [pre, post], given=False)
    if not loop and modes[0].domain is not sympy.true:
        add("the domain (guess)", [modes[0].domain], given=False)
    return list(candidates)


def _parameters(pre, post, modes: tuple, candidates: list, state_set: set) -> tuple:
    """The symbols used anywhere that no ODE changes, sorted by name."""
    used = set(pre.free_symbols) | set(post.free_symbols)
    for m in modes:
        used |= set(m.domain.free_symbols)
        for e in m.field.values():
            used |= e.free_symbols
        for f in m.guards + m.after + m.cuts:
            used |= f.free_symbols
    for c in candidates:
        used |= c.invariant.free_symbols
    return tuple(sorted(used - state_set, key=lambda s: s.name))


def _parameter_facts(pre, state_set: set, changed: frozenset = frozenset()) -> Boolean:
    """The comparisons of ``pre`` over parameters only (constant along every run), and the
    signs of parameters (not ``changed`` by the program either) that the other conjuncts give
    by their form (``_sign_facts``)."""
    own = [a for a in _conjuncts(pre) if isinstance(a, sympy.core.relational.Relational)
           and a.free_symbols and not (a.free_symbols & state_set)]
    derived = [f for f in _sign_facts(pre, state_set | set(changed)) if f not in own]
    return lattice(sympy.And, tuple(own + derived))


SIGN_FORM_DEGREE = 12     # a side of at most this degree (read off the tree) is expanded


def _sign_by_form(p) -> int:
    """1 when the polynomial ``p`` is positive everywhere by its form alone, 0 when it is
    non-negative so, else -1 (nothing known).  The form: as written, sums and products (with
    positive rational coefficients) of even powers and positive numbers (``(x - y)^2 + 1``);
    else, expanded, every monomial of even degree in each variable with a positive
    coefficient (positive with a positive constant term)."""
    written = _written_sign(p)
    if written >= 0:
        return written
    from ..prove.invariance import degree_bound
    if degree_bound(p) > SIGN_FORM_DEGREE:
        return -1
    try:
        P = sympy.Poly(sympy.expand(p), *sorted(p.free_symbols, key=lambda s: s.name))
    except sympy.PolynomialError:
        return -1
    if not P.domain.is_QQ and not P.domain.is_ZZ:
        return -1
    terms = P.terms()
    if not terms or any(c <= 0 or any(e % 2 for e in m) for m, c in terms):
        return -1
    return 1 if any(not any(m) for m, _ in terms) else 0


def _written_sign(p) -> int:
    """``_sign_by_form`` on the expression tree alone (1 positive, 0 non-negative, -1 unknown)."""
    if p.is_Rational:
        return 1 if p > 0 else (0 if p == 0 else -1)
    if isinstance(p, sympy.Pow) and p.exp.is_Integer and p.exp > 0 and p.exp % 2 == 0:
        return 0
    if isinstance(p, (sympy.Add, sympy.Mul)):
        signs = [_written_sign(a) for a in p.args]
        if min(signs) < 0:
            return -1
        if isinstance(p, sympy.Add):
            return 1 if max(signs) == 1 else 0
        return 1 if min(signs) == 1 else 0
    return -1


def _sign_facts(pre, changed: set) -> list:
    """``c >= 0`` (or ``c > 0``) for a symbol ``c`` not in ``changed`` (the state and whatever
    the program changes) that a conjunct of ``pre`` bounds below by a term over the state
    that is non-negative (positive) by its form: ``c = x^2``,
    ``c >= x^2 + 1``, ``c > y^4`` (and ``c <= 0`` / ``c < 0`` for ``c = -x^2``, ...).  Each is
    implied by ``pre`` and is about a constant: a fact of every state of a run (the
    precondition's own conjunct, about changing variables, is not)."""
    out = []
    for a in _conjuncts(pre):
        if not isinstance(a, sympy.core.relational.Relational) or a.rel_op == "!=" or \
                not (a.free_symbols & changed):
            continue
        for c, other, op in ((r.lhs, r.rhs, r.rel_op) for r in (a, a.reversed)):
            if not (c.is_Symbol and c not in changed and c not in other.free_symbols):
                continue
            for sign, bound in ((1, other), (-1, -other)):
                below = op in ("==", ">=", ">") if sign == 1 else op in ("==", "<=", "<")
                form = _sign_by_form(bound) if below else -1
                if form < 0:
                    continue
                strict = form == 1 or op in (">", "<")
                rel = (sympy.Gt if strict else sympy.Ge) if sign == 1 else \
                    (sympy.Lt if strict else sympy.Le)
                out.append(rel(c, 0))
    return list(dict.fromkeys(out))


def convert_entry(entry: A.Entry, *, index: int = 0, file: str | None = None,
                  shared: A.Definitions | None = None, used_names: set | None = None) -> Imported:
    """One parsed entry -> :class:`Imported`; raises :class:`Unsupported` with the reason."""
    defs = definitions_table(shared, entry.definitions)
    blocks = _definition_blocks(entry, shared)
    progs = _program_definitions(blocks)
    tr = _Translator(_symbol_table(entry, blocks), defs)
    bound = _ast_bound(entry.problem, set(), progs)
    tr.abstraction = PolynomialAbstraction(tr.table, bound,
                                           functions=imported_functions(blocks))
    _definitions_read_no_changed_variable(defs, bound)
    interpreted = _interpreted_names(blocks)

    pres, prog, post_ast = _split_problem(entry.problem)
    notes: list[str] = []
    pre_parts = [tr.formula(c, "precondition", polynomial=False)
                 for p in pres for c in _ast_conjuncts(p)]
    post = tr.formula(post_ast, "postcondition", polynomial=False)
    shape = _program_shape(A.expand_if(_expand_programs(prog, progs)), notes)
    loop = shape.loop

    state: list = []
    modes_data = [_read_ode("ODE" if not loop else f"ODE {i + 1} of the loop",
                            guards, ode, after, tr, state, notes)
                  for i, (guards, ode, after) in enumerate(shape.raw_modes)]
    if not loop:
        fld, domain, g, t, _ = modes_data[0]
        if g:
            pre_parts += g
            notes.append("Tests before the ODE are part of the precondition.")
        if t:
            post = sympy.Implies(sympy.And(*t), post)
            notes.append("Tests after the ODE are part of the postcondition.")
        modes = (Mode("flow", {x: fld.get(x, sympy.Integer(0)) for x in state}, domain),)
    else:
        modes = _loop_modes(modes_data, state, shape.sequence, notes)
    abstracted = ()
    if tr.abstraction.terms:
        modes, facts, abstracted, note = tr.abstraction.finish(modes, state, pre_parts,
                                                                 tr.divided, loop)
        pre_parts += facts
        notes.append(note)
    pre = lattice(sympy.And, tuple(pre_parts))
    premises = ()
    if tr.divisors:
        pre, post, modes, premises = _reciprocals(tr, pre, post, modes, state, notes)
    premises = abstracted + premises

    candidates = _candidates(entry, tr, shape, modes_data[0][4] if not loop else [], modes,
                             pre, post, notes)
    if loop:
        candidates = tr.abstraction.with_facts(candidates)
    state_set = set(state)
    # the symbols of the dL names the problem changes or binds (``bound`` holds names)
    changed = state_set | {tr.table[n] for n in bound if n in tr.table}
    pre, post, modes, candidates, pinned = _substituted_pins(pre, post, modes, candidates,
                                                             changed)
    params = _parameters(pre, post, modes, candidates, state_set)
    facts = _parameter_facts(pre, state_set, frozenset(changed))
    used_interpreted = sorted(interpreted & set(tr.table))
    if used_interpreted:
        raise Unsupported(f"function {used_interpreted[0]} is defined implicitly or by an "
                          f"interpretation << ... >> (not polynomial arithmetic)")
    dl_names = {v: k for k, v in tr.table.items()}
    name = spec_identifier(entry.name, used_names)
    return Imported(entry=entry.name, index=index, kind=entry.kind, file=file, spec_name=name,
                    loop=loop, sequence=shape.sequence, state=tuple(state), params=params,
                    pre=pre, post=post, facts=facts, modes=modes, candidates=candidates,
                    notes=notes, dl_names=dl_names, premises=premises,
                    abstraction="; ".join(t.text() for t in tr.abstraction.terms.values()),
                    over_approximates=tr.abstraction.over_approximation(),
                    abstracted=tuple(tr.abstraction.terms.values()), pinned=pinned)


def _substituted_pins(pre, post, modes: tuple, candidates: list, changed: set) -> tuple:
    """The problem with every parameter that a conjunct ``u = c`` of ``pre`` pins to a rational
    (and the program does not change) replaced by ``c`` everywhere but in its own conjunct --
    an equivalence (the hypothesis stays; u is constant).  Returns (pre, post, modes,
    candidates, pinned): ``pinned`` maps the parameters left in their conjuncts alone (then
    they are constants, not dimensions of the problem) to their values."""
    parts = list(_conjuncts(pre))
    pins = _pinned(parts, changed, nonzero=False)
    if not pins:
        return pre, post, modes, candidates, {}
    parts = [h if _is_pin(h, pins) else h.xreplace(pins) for h in parts]
    sub = [h for h in parts if not _is_pin(h, pins)]
    new_pre = lattice(sympy.And, tuple(parts))
    post = post.xreplace(pins)
    modes = tuple(dataclasses.replace(
        m, field={x: sympy.expand(e.xreplace(pins)) for x, e in m.field.items()},
        domain=m.domain.xreplace(pins), guards=tuple(g.xreplace(pins) for g in m.guards),
        after=tuple(g.xreplace(pins) for g in m.after),
        cuts=tuple(c.xreplace(pins) for c in m.cuts)) for m in modes)
    candidates = [dataclasses.replace(c, parts=tuple(p.xreplace(pins) for p in c.parts))
                  for c in candidates]
    elsewhere = set(_parameters(lattice(sympy.And, tuple(sub)), post, modes, candidates, set()))
    pinned = {u: c for u, c in pins.items() if u not in elsewhere}
    return new_pre, post, modes, candidates, pinned


def _is_pin(h, pins: dict) -> bool:
    return isinstance(h, sympy.Eq) and any(
        a in pins and b == pins[a] for a, b in ((h.lhs, h.rhs), (h.rhs, h.lhs)))


def _pinned(conjuncts: list, state: set, nonzero: bool = True) -> dict:
    """Parameter -> the (``nonzero``: non-zero) number a conjunct ``p = c`` (either way round)
    pins it to."""
    out = {}
    for h in conjuncts:
        if isinstance(h, sympy.Eq):
            for a, b in ((h.lhs, h.rhs), (h.rhs, h.lhs)):
                if a.is_Symbol and a not in state and b.is_Rational and (b != 0 or not nonzero):
                    out[a] = b
    return out


def _rescaling_premise(m: Mode, L, moving: list, pre, state: set, divided: set) -> tuple:
    """(name, formula, description): along the runs of ``m`` the time-rescaling factor ``L``
    is positive and the divisors that vary are non-zero -- from what holds at every state of
    a run: the parameter conjuncts of ``pre`` and the domain (those that divide by nothing,
    as written: not in ``divided``)."""
    H = [h for h in _conjuncts(pre) if h.free_symbols and not h.free_symbols & state]
    H = sympy.And(*[h for h in H + _conjuncts(m.domain)
                    if not has_division(h) and h not in divided])
    goal = ([sympy.Gt(L, 0)] if L is not None else []) + [sympy.Ne(q, 0)
                                                          for q in dict.fromkeys(moving)]
    return (f"rescaled/{m.name}", sympy.Implies(H, sympy.And(*goal)),
            f"the domain of {m.name} shows {to_infix(L if L is not None else sympy.Integer(1))} > 0 and its divisors non-zero "
            f"(time rescaling)")


def _reciprocals(tr: _Translator, pre, post, modes: tuple, state: list, notes: list):
    """The entry with its divisions by constants of the ODE replaced by reciprocal
    parameters, its fields with varying denominators rescaled (reciprocals.py) -> (pre with
    the reciprocals' facts, post, modes, the premises)."""
    clean = [h for h in _conjuncts(pre) if h not in tr.divided]
    rec = Reciprocals(tr.table, set(state), _pinned(clean, set(state)))
    moving = [q for q in tr.divisors if sympy.expand(q).free_symbols & set(state)]
    for q in moving:                # as Reciprocals.constant_divisor says for the constant ones
        if has_division(sympy.expand(q)):
            raise Unsupported(f"division by {q}, which divides itself")
    premises, out = [], []
    for m in modes:
        fld, L = rescaled_field(m.field, set(state))
        if L is not None or moving:
            premises.append(_rescaling_premise(m, L, moving, pre, set(state), tr.divided))
            notes.append(f"Time rescaled in {m.name} by {to_infix(L if L is not None else sympy.Integer(1))} (the same states "
                         f"are reached where it is positive; the time of a counterexample "
                         f"run is the rescaled one).")
            m = dataclasses.replace(m, field=fld)
        out.append(m)
    modes = tuple(out)
    # every factor that gets a reciprocal (the constant factors of varying divisors too: their
    # fact joins the precondition, which must not lose a state where one is 0)
    constant = [q for q in tr.divisors if q not in moving] + [
        f ** k for q in moving for f, k in sympy.factor_list(sympy.expand(q))[1]
        if not f.free_symbols & set(state)]
    premise = rec.premise(constant, clean)
    pre = rec.formula(pre, "precondition")
    post = rec.formula(post, "postcondition")
    modes = tuple(dataclasses.replace(
        m, field={x: rec.term(e, f"right-hand side of {x.name}'") for x, e in m.field.items()},
        domain=rec.formula(m.domain, "domain"),
        guards=tuple(rec.formula(g, "test") for g in m.guards),
        after=tuple(rec.formula(g, "test") for g in m.after)) for m in modes)
    facts = rec.facts()
    pre = lattice(sympy.And, tuple(_conjuncts(pre)) + tuple(facts))
    if rec.of:
        shown = ", ".join(f"{d.name} = 1/{f}" for f, d in rec.of.items())
        notes.append(f"Divisions by constants of the ODE are multiplied out: {shown} (the "
                     f"facts join the precondition; proved only with the premise that the "
                     f"divisors are non-zero).")
    if rec.divisors:
        qs = ", ".join(to_infix(q) for q in rec.divisors)
        premises.insert(0, ("divisors", premise,
                            f"the precondition shows every divisor non-zero: {qs}"))
    return pre, post, modes, tuple(premises)


def _box_if_signs_fixed(imp: Imported, entry: A.Entry, shared):
    """An entry with reciprocals (its divisors non-zero only by a premise) as the box-fragment
    problem instead when that one is made: the precondition fixes every divisor's sign and the
    divisions are multiplied out (as before reciprocals were made: no verdict changes)."""
    try:
        box = convert_box_entry(entry, index=imp.index, file=imp.file, shared=shared,
                                why_not_spec="divisions multiplied out by the signs the "
                                             "precondition fixes", reciprocals=False)
    except Unsupported:
        return imp
    box.spec_name = imp.spec_name
    return box


def load_archive(text: str, file: str | None = None):
    """(shared definitions or None, [Entry | KyxSyntaxError]) -- entry by entry, so that one bad
    entry does not hide the others."""
    from ..kyx.parser import parse_archive, parse_archive_entries
    try:
        archive = parse_archive(text, file=file)       # one parse when the whole file is fine
        return archive.definitions, list(archive.entries)
    except KyxSyntaxError:
        pass
    entries = parse_archive_entries(text, file=file)
    shared = None
    # the shared header on its own, with a stand-in entry
    m = re.search(r"^\s*(ArchiveEntry|Theorem|Lemma|Exercise)\b", text, re.M)
    if m and m.start() > 0 and "Definitions" in text[:m.start()]:
        try:
            shared = parse_archive(text[:m.start()] + '\nArchiveEntry "_" Problem true End.'
                                   ' End.\n', file=file).definitions
        except KyxSyntaxError:
            shared = None
    return shared, entries


def convert_archive(text: str, file: str | None = None) -> list:
    """Every entry of an archive -> :class:`Imported` or :class:`Skipped`, in file order."""
    shared, entries = load_archive(text, file)
    out: list = []
    used: set = set()
    for i, e in enumerate(entries):
        if isinstance(e, KyxSyntaxError):
            out.append(Skipped(e.entry, i, f"does not parse: {e}", verdict="error"))
            continue
        try:
            imp = convert_entry(e, index=i, file=file, shared=shared, used_names=used)
            out.append(_box_if_signs_fixed(imp, e, shared)
                       if imp.premises and not imp.abstraction else imp)
        except Unsupported as exc:
            try:
                out.append(convert_box_entry(e, index=i, file=file, shared=shared,
                                             used_names=used, why_not_spec=str(exc)))
            except Unsupported as box_exc:
                why = exc if isinstance(exc, NotAbstracted) else box_exc   # names the subterm
                out.append(Skipped(e.name, i, str(why), e.kind))
        except RecursionError:
            out.append(Skipped(e.name, i, "the problem is too deeply nested", e.kind))
    return out


def describe_formula(f, names: dict | None = None) -> str:
    return to_infix(f, names)


def iter_imported(items: Iterable) -> list:
    return [x for x in items if isinstance(x, Imported)]


# ----------------------------------------------------------------- dL's box fragment

@dataclass
class BoxProblem:
    """An entry outside the spec shape but inside dL's box fragment (prove/programs.py):
    assignments, tests, choices, loops, ODEs, boxes nested in pre- and postconditions,
    universal quantifiers.  ``problem`` is the programs.py formula; ``hints`` the loop(...) and
    dC(...) formulas of its tactics."""

    entry: str
    index: int
    kind: str
    file: str | None
    spec_name: str
    problem: object
    precondition: Boolean
    dl_names: dict
    loop_hints: tuple = ()
    cut_hints: tuple = ()
    notes: list = field(default_factory=list)
    why_not_spec: str = ""
    # the problem without the runs where a divisor is 0 (_DLReader.nonzero), for refutations:
    # ``problem`` has more runs than the entry there (sound for proofs only); None: the same
    refutable: object = None

    verdict = "unsupported"      # for `import`: no spec is written for it

    @property
    def reason(self) -> str:
        return (f"no spec written ({self.why_not_spec}); check-kyx decides it by dL's "
                f"box-fragment rules")


def _ast_bound(node, out: set, progs: dict | None = None) -> set:
    """The dL names an AST may change (assignments, ODEs) or bind (quantifiers); a program
    constant by its definition in ``progs`` (the reader has expanded them: not recursive)."""
    if isinstance(node, A.ProgramConst) and node.name in (progs or {}):
        return _ast_bound(progs[node.name], out, progs)
    if isinstance(node, (A.Assign, A.AssignAny)) and isinstance(node.target, A.Var):
        out.add(dl_name(node.target.name, node.target.index))
    elif isinstance(node, A.AtomicODE):
        out.add(dl_name(node.var.name, node.var.index))
    elif isinstance(node, (A.Forall, A.Exists)):
        out.add(dl_name(node.var.name, node.var.index))
    for v in getattr(node, "__dict__", {}).values():
        for w in (v if isinstance(v, tuple) else (v,)):
            if isinstance(w, (A.Program, A.Formula, A.AtomicODE, A.Annotation)):
                _ast_bound(w, out, progs)
    return out


def _ast_vars(node, out: set) -> set:
    """The dL names of the variables an AST reads."""
    if isinstance(node, A.Var):
        out.add(dl_name(node.name, node.index))
    for v in getattr(node, "__dict__", {}).values():
        for w in (v if isinstance(v, tuple) else (v,)):
            if isinstance(w, (A.Term, A.Formula, A.Program, A.AtomicODE)):
                _ast_vars(w, out)
    return out


def _definitions_read_no_changed_variable(definitions: dict, bound: set) -> None:
    """A definition whose body reads a variable the program changes is refused: expanding it
    where it is used would read the changed value, and KeYmaera X's uniform substitution would
    not expand it under that binder (``Real f() = x + 1`` with ``[x := 5;] f() = 1``)."""
    for d in definitions.values():
        read = _ast_vars(d.body, set()) - set(p for p in d.params if p is not None)
        clash = sorted(read & bound)
        if clash:
            raise Unsupported(f"definition {d.name} reads {clash[0]}, which the program "
                              f"changes (its expansion would not be the value it names)")


class _DLReader:
    """dL formulas and programs of one entry -> prove/programs.py objects (``refutable``:
    without the runs where a divisor is 0, see nonzero; ``reciprocals`` shared with another
    reader of the same entry)."""

    def __init__(self, tr: _Translator, progs: dict, refutable: bool = False,
                 reciprocals: Reciprocals | None = None):
        self.tr, self.progs, self.refutable = tr, progs, refutable
        if reciprocals is not None:
            self.__dict__["reciprocals"] = reciprocals

    @cached_property
    def reciprocals(self) -> Reciprocals:
        """The reciprocal symbols of divisions in assignments and ODEs (see nonzero)."""
        return Reciprocals(self.tr.table, set())

    def formula(self, f, what="problem"):
        from ..prove import programs as P
        if isinstance(f, A.Box):
            prog = A.expand_if(_expand_programs(f.program, self.progs))
            return P.Box(self.program(prog), self.formula(f.body, what))
        if isinstance(f, A.Diamond):
            raise Unsupported("liveness (a diamond <a>P) is not supported; only safety [a]P")
        if isinstance(f, A.BinaryFormula) and _has_modality(f):
            a, b = self.formula(f.left, what), self.formula(f.right, what)
            if f.op == "<->":
                raise Unsupported("an equivalence of modal formulas is not supported")
            return P.Connective(f.op, (a, b))
        if isinstance(f, A.Forall):
            x = self.tr.table.get(dl_name(f.var.name, f.var.index))
            return P.Forall(x, self.formula(f.body, what))
        if isinstance(f, A.Not) and _has_modality(f):
            raise Unsupported("a negated modality is not supported")
        if isinstance(f, A.Exists):
            raise Unsupported("an existential quantifier is not supported")
        return self.tr.formula(f, what, polynomial=False)

    def program(self, p):
        from ..prove import programs as P
        if isinstance(p, A.Seq):
            return P.Seq(tuple(self.program(q) for q in _flatten(p, A.Seq)))
        if isinstance(p, A.Choice):
            return P.Choice(tuple(self.program(q) for q in _flatten(p, A.Choice)))
        if isinstance(p, A.Assign) or isinstance(p, A.AssignAny):
            if not isinstance(p.target, A.Var):
                raise Unsupported("a differential assignment x' := e is not supported")
            x = self.tr.table.get(dl_name(p.target.name, p.target.index))
            if isinstance(p, A.AssignAny):
                return P.AssignAny(x)
            return self.assignment(x, p.term)
        if isinstance(p, A.Test):
            return P.Test(self.formula(p.formula, "test"))
        if isinstance(p, A.Loop):
            invs = ()
            if p.annotation is not None and p.annotation.kind == "invariant":
                invs = (sympy.And(*[self.tr.formula(c, "loop @invariant", polynomial=False)
                                    for c in p.annotation.formulas]),)
            return P.Loop(self.program(p.body), invs)
        if isinstance(p, A.ODESystem):
            return self.ode(p)
        reason = _no_discrete(p) if isinstance(p, (A.Dual, A.ProgramHole)) else None
        raise Unsupported(reason or f"{type(p).__name__} is not supported")

    def assignment(self, x, term):
        """``x := e``: min/max/abs as a choice of tests and assignments (exact, eliminate.py),
        a division by ``q`` under :meth:`nonzero` (``x := *`` where a divisor is 0)."""
        from ..prove import programs as P
        where = f"assignment to {x.name}"
        divisors: list = []
        e = _where(where, term_to_sympy, term, self.tr.table, definitions=self.tr.defs,
                   polynomial=False, divisors=divisors, piecewise=True,
                   abstraction=self.tr.abstraction)
        rec = self.reciprocals
        rec.changed = set()        # the reciprocals are set just before: any divisor will do
        cases = [(rec.formula(c, where), rec.term(v, where))
                 for c, v in _where(where, term_cases, e)]
        if len(cases) == 1:
            body = P.Assign(x, cases[0][1])
        else:
            body = P.Choice(tuple(P.Seq((P.Test(c), P.Assign(x, v))) for c, v in cases))
        return self.nonzero(divisors, body, (x,), where)

    def nonzero(self, divisors: list, body, changed: tuple, where: str):
        """``body`` (its divisions replaced by reciprocals, reciprocals.py) run only where every
        divisor is non-zero: ``{?q != 0; d := *; ?q*d = 1; body} ++ {?q = 0; changed := *}``.
        The second branch has every run of the original where a divisor is 0 (any value of
        ``p/0``): more runs, sound for proofs only -- ``refutable``: the first branch alone,
        every run real, for refutations.  The first is exact.  Each factor's reciprocal
        ``d`` is set afresh before the body: a divisor need not be constant elsewhere."""
        from ..prove import programs as P
        qs = [q for q in dict.fromkeys(sympy.expand(q) for q in divisors) if not q.is_number]
        if not qs:
            return body
        rec = self.reciprocals
        nonzero = sympy.And(*[sympy.Ne(q, 0) for q in qs])
        recips = {}
        for q in qs:
            for f, _ in sympy.factor_list(q)[1]:
                recips[f] = rec.symbol(f)
        if (_symbols_of(body) & set(rec.of.values())) - set(recips.values()):
            raise Unsupported(f"{where}: a denominator with a factor of no written divisor")
        facts = sympy.And(*[sympy.Eq(sympy.expand(f * d), 1) for f, d in recips.items()])
        exact = P.Seq((P.Test(nonzero),) + tuple(P.AssignAny(d) for d in recips.values())
                      + (P.Test(facts), body))
        if self.refutable:
            return exact
        zero = P.Seq((P.Test(sympy.Not(nonzero)),) + tuple(P.AssignAny(v) for v in changed))
        return P.Choice((exact, zero))

    def ode(self, p: A.ODESystem):
        from ..prove import programs as P
        fld = []
        divisors: list = []
        for atom in p.odes:
            if isinstance(atom, A.DiffProgramConst):
                raise Unsupported(f"differential program constant {atom.name}")
            if not isinstance(atom, A.AtomicODE):
                raise Unsupported("exercise blank in an ODE")
            x = self.tr.table.get(dl_name(atom.var.name, atom.var.index))
            if x in dict(fld):
                raise Unsupported(f"two equations for {x.name}'")
            where = f"right-hand side of {x.name}'"
            fld.append((x, _where(where, term_to_sympy, atom.rhs, self.tr.table,
                                  definitions=self.tr.defs, polynomial=False,
                                  divisors=divisors, abstraction=self.tr.abstraction)))
        cuts = ()
        if p.annotation is not None and p.annotation.kind == "invariant":
            cuts = tuple(self.tr.formula(c, "ODE @invariant", polynomial=False)
                         for c in p.annotation.formulas)
        changed = tuple(x for x, _ in fld)
        rec = self.reciprocals
        rec.changed = set(changed)
        fld = tuple((x, rec.term(e, f"right-hand side of {x.name}'")) for x, e in fld)
        for q in divisors:
            rec.constant_divisor(q, "ODE")
        evolve = P.Evolve(fld, self.tr.formula(p.domain, "ODE domain", polynomial=False), cuts)
        return self.nonzero(divisors, evolve, changed, "ODE")


def _symbols_of(x) -> set:
    """The symbols in the sympy objects of a programs.py program (its dataclass fields)."""
    if isinstance(x, sympy.Basic):
        return set(x.free_symbols)
    if isinstance(x, (tuple, list)):
        return set().union(*[_symbols_of(y) for y in x]) if x else set()
    if dataclasses.is_dataclass(x):
        return _symbols_of(tuple(getattr(x, f.name) for f in dataclasses.fields(x)))
    return set()


def _has_modality(f) -> bool:
    if isinstance(f, (A.Box, A.Diamond)):
        return True
    if isinstance(f, (A.Forall, A.Exists)):
        return True
    return any(_has_modality(v) for v in getattr(f, "__dict__", {}).values()
               if isinstance(v, A.Formula))


def _known_signs(pre, bound: set) -> dict:
    """Symbol -> sign for the conjuncts ``s > 0``, ``s < 0`` (either way round) of ``pre``
    over symbols no program changes."""
    signs = {}
    for a in _conjuncts(pre):
        if not isinstance(a, (sympy.StrictGreaterThan, sympy.StrictLessThan)):
            continue
        lhs, rhs = a.lhs, a.rhs
        big, small = (lhs, rhs) if isinstance(a, sympy.StrictGreaterThan) else (rhs, lhs)
        if big.is_Symbol and small.is_number and small >= 0 and big.name not in bound:
            signs[big] = 1
        elif small.is_Symbol and big.is_number and big <= 0 and small.name not in bound:
            signs[small] = -1
    return signs


def _top_precondition(problem) -> Boolean:
    """The first-order antecedents of the problem's top ``->`` chain, conjoined."""
    from ..prove import programs as P
    parts = []
    f = problem
    while True:
        if isinstance(f, P.Connective) and f.op == "->":
            if P.is_first_order(f.args[0]):
                parts.append(f.args[0])
            f = f.args[1]
        elif isinstance(f, P.Forall):
            f = f.body
        elif P.is_first_order(f) and isinstance(f, sympy.Implies):
            parts.append(f.args[0])
            f = f.args[1]
        else:
            return lattice(sympy.And, tuple(parts))


def convert_box_entry(entry: A.Entry, *, index: int = 0, file: str | None = None,
                      shared: A.Definitions | None = None, used_names: set | None = None,
                      why_not_spec: str = "", reciprocals: bool = True) -> BoxProblem:
    """One parsed entry -> :class:`BoxProblem`; raises :class:`Unsupported` with the reason
    (also when ``reciprocals`` is off and a division needs them: _DLReader.nonzero)."""
    from ..prove.programs import map_formulas
    from ..kyx.to_sympy import check_divisors, clear_denominators
    blocks = _definition_blocks(entry, shared)
    tr = _Translator(_symbol_table(entry, blocks), definitions_table(shared, entry.definitions))
    progs = _program_definitions(blocks)
    bound = _ast_bound(entry.problem, set(), progs)
    tr.abstraction = PolynomialAbstraction(tr.table, bound,
                                           constant_only=True,   # roots of constants
                                           functions=imported_functions(blocks))
    reader = _DLReader(tr, progs)
    problem = reader.formula(entry.problem)
    refutable = None
    if "reciprocals" in reader.__dict__ and reader.reciprocals.of:
        if not reciprocals:
            raise Unsupported("a division that only reciprocals multiply out")
        # the runs where no divisor is 0, every one a real run: for refutations only
        refutable = _DLReader(tr, progs, refutable=True,
                              reciprocals=reader.reciprocals).formula(entry.problem)
    notes = []
    if tr.abstraction.terms:
        problem, refutable, note = tr.abstraction.box_problem(problem, refutable)
        notes.append(note)
    _definitions_read_no_changed_variable(tr.defs, bound)
    pre = _top_precondition(problem)
    signs = _known_signs(pre, {tr.table[n].name for n in bound if n in tr.table})
    check_divisors(tr.divisors, signs)
    problem = map_formulas(problem, lambda f: clear_denominators(f, signs))
    if refutable is not None:
        refutable = map_formulas(refutable, lambda f: clear_denominators(f, signs))
    pre = _top_precondition(problem)
    used_interpreted = sorted(_interpreted_names(blocks) & set(tr.table))
    if used_interpreted:
        raise Unsupported(f"function {used_interpreted[0]} is defined implicitly or by an "
                          f"interpretation << ... >> (not polynomial arithmetic)")
    tactic_loop, tactic_cuts, _ = _tactic_formulas(entry, tr)
    tactic_loop = [clear_denominators(f, signs) for f in tactic_loop]
    tactic_cuts = [clear_denominators(f, signs) for f in tactic_cuts]
    return BoxProblem(entry=entry.name, index=index, kind=entry.kind, file=file,
                      spec_name=spec_identifier(entry.name, used_names), problem=problem,
                      precondition=pre, dl_names={v: k for k, v in tr.table.items()},
                      loop_hints=tuple(tactic_loop), cut_hints=tuple(tactic_cuts),
                      why_not_spec=why_not_spec, refutable=refutable, notes=notes)
