"""Spec -> HybridModel: symbols, constants, polynomial vector fields per mode, transitions.

Without ``transitions:`` in any mode the hybrid program is the loop of the modes' guarded ODEs
(the paper's alpha): ``{ {x' = f_1 & Q_1} ++ ... ++ {x' = f_n & Q_n} }*`` (any mode may follow
any mode, no variable jumps).  With transitions it is the automaton's dL encoding with a mode
variable q: ``{ flow of mode q ; one enabled transition of q (guard, reset, q := to) or none }*``
(README, "Transitions").  Every semantic fault of the spec is a SpecError at the spec line
where it was written.

One piece (over 600 lines): the readers of the blocks share the spec's symbols, contexts and
line marks, and build the dataclasses defined here; split, every reader would import them back.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Mapping

import sympy
from sympy.logic.boolalg import Boolean

from ..maths.algebraic import NotAlgebraic, defining_facts
from ..errors import SpecError
from .formula import FormulaContext, parse_formula, parse_interval, parse_term, to_infix
from .loader import Spec

__all__ = ["AlgebraicConstant", "Mode", "SafetyProperty", "Transition", "Variable", "HybridModel",
           "build_model", "TOP_LEVEL_KEYS"]

# Top-level keys a spec may have.  Later stages own their blocks (e.g. reachability); they are
# listed here so that a typo in a key name is reported instead of ignored.
TOP_LEVEL_KEYS = {
    "name": "the spec's name (an identifier)",
    "title": "a one-line title",
    "description": "free text",
    "constants": "named constants: exact (s: sqrt(2)) or symbolic with an assumption "
                 "(c: {assume: 0 <= c & c <= 1}) or a parameter (k: {parameter: 0 < k})",
    "variables": "the state variables",
    "coherence": "a formula that links the variables (conjoined to every initial condition)",
    "dynamics": "the right-hand side of each variable's ODE",
    "modes": "the modes: control values, evolution domain, transitions",
    "initial_mode": "the mode the system starts in (absent: any mode)",
    "safety": "safety properties: init, invariant, post",
    "reachability": "regions, SP lemmas and their chain",
    "cartesian": "Cartesian coordinates for simulation",
    "simulation": "simulation settings",
}
REQUIRED_KEYS = ("name", "variables", "dynamics", "modes")
VARIABLE_KEYS = {"range": "an interval such as \"[0, 2*pi)\"",
                 "abstracts": "the term the variable stands for, e.g. cos(phi)",
                 "discrete": "true: no ODE changes it (derivative 0 in every mode; it has no "
                             "entry under dynamics); transitions may reset it",
                 "description": "free text"}
MODE_KEYS = {"control": "a mapping from control names to terms",
             "domain": "the mode's evolution domain (a formula)",
             "transitions": "a list of transitions {to, guard, reset}",
             "description": "free text"}
TRANSITION_KEYS = {"to": "the target mode", "guard": "the formula under which the jump may "
                   "happen (default true)",
                   "reset": "a mapping from variables to their new values ('*': any value)",
                   "description": "free text"}
CONSTANT_KEYS = {"assume": "what is assumed of the constant (a formula)",
                 "parameter": "a parameter: a constant with an assumption (a formula)",
                 "description": "free text"}
SAFETY_KEYS = {"init": "the initial condition",
               "invariant": "the loop invariant: one formula, or one per mode ({mode: formula})",
               "post": "the postcondition", "description": "free text",
               "method": "how the invariant is shown invariant in each mode: auto (the default: "
                         "dW, dI, Darboux, barrier, differential cuts, then the complete "
                         "Liu-Zhan-Zhao criterion, first that holds), or one of dW, dI, "
                         "darboux, barrier, lzz"}
SAFETY_METHODS = ("auto", "dW", "dI", "darboux", "barrier", "lzz")


@dataclass(frozen=True)
class AlgebraicConstant:
    """A named constant.  Exact: a rational, or a real algebraic number given by its minimal
    polynomial and facts that single out the root (e.g. s^2 = 2 & s > 0).  Symbolic (``value``
    None): any real satisfying ``facts``, its assumption (``c: {assume: 0 <= c & c <= 1}``); a
    ``parameter`` is a symbolic constant whose range issue 15 analyses."""

    name: str
    symbol: sympy.Symbol
    value: sympy.Expr | None          # exact sympy number, e.g. sqrt(2); None when symbolic
    facts: Boolean                    # over `symbol` (and earlier constants) only
    line: int | None = None
    parameter: bool = False

    @property
    def is_rational(self) -> bool:
        return self.value is not None and bool(self.value.is_Rational)

    @property
    def symbolic(self) -> bool:
        return self.value is None


@dataclass(frozen=True)
class Variable:
    name: str
    symbol: sympy.Symbol
    range: tuple | None = None        # (lo, hi, lo_closed, hi_closed) exact
    abstracts: sympy.Expr | None = None
    line: int | None = None
    discrete: bool = False            # no ODE changes it (its derivative is 0 in every mode)


@dataclass(frozen=True)
class Transition:
    """A jump from ``source`` to ``target`` when ``guard`` holds: each variable of ``reset``
    gets its new value (None: any real, ``x: '*'``), computed from the state before the jump;
    the others keep theirs."""

    source: str
    target: str
    guard: Boolean
    reset: Mapping[sympy.Symbol, sympy.Expr | None]   # polynomial, abstractions substituted
    line: int | None = None

    def assignment(self, *, fresh: Mapping | None = None) -> dict:
        """The reset as a substitution; a nondeterministic variable is mapped to ``fresh[x]``
        (a symbol the caller quantifies), or left out when ``fresh`` is None."""
        out = {}
        for x, e in self.reset.items():
            if e is not None:
                out[x] = e
            elif fresh is not None:
                out[x] = fresh[x]
        return out

    @property
    def havocked(self) -> tuple:
        """The variables set to any value (``x: '*'``)."""
        return tuple(x for x, e in self.reset.items() if e is None)


@dataclass(frozen=True)
class Mode:
    name: str
    control: Mapping[sympy.Symbol, sympy.Expr]
    domain: Boolean
    field: Mapping[sympy.Symbol, sympy.Expr]     # control substituted; polynomial
    line: int | None = None
    transitions: tuple = ()                      # Transition, in spec order


@dataclass(frozen=True)
class SafetyProperty:
    """``init -> [program] post`` by a loop invariant: one formula (``invariant``), one per mode
    (``mode_invariants``; then ``invariant`` is their disjunction, the states some mode's
    invariant allows), or none given (``invariant`` None: to be generated)."""

    name: str
    init: Boolean
    invariant: Boolean | None
    post: Boolean
    line: int | None = None
    method: str = "auto"
    mode_invariants: Mapping[str, Boolean] | None = None

    def invariant_of(self, mode: str) -> Boolean | None:
        """The invariant that holds in ``mode`` (None when the spec gives none)."""
        if self.mode_invariants is not None:
            return self.mode_invariants[mode]
        return self.invariant


@dataclass(frozen=True)
class HybridModel:
    name: str
    title: str
    spec: Spec = field(repr=False)
    symbols: Mapping[str, sympy.Symbol]
    constants: Mapping[sympy.Symbol, AlgebraicConstant]
    variables: tuple                           # Variable, in declared order
    controls: tuple                            # control symbols
    coherence: Boolean
    dynamics: Mapping[sympy.Symbol, sympy.Expr]  # with control symbols free
    modes: Mapping[str, Mode]
    safety: Mapping[str, SafetyProperty]
    initial_mode: str | None = None

    @property
    def source(self) -> str:
        return self.spec.file

    @property
    def has_transitions(self) -> bool:
        """Some mode has a ``transitions:`` key (else: today's any-to-any switching, no jumps)."""
        raw = self.spec.data.get("modes") or {}
        return any(isinstance(m, dict) and "transitions" in m for m in raw.values())

    @property
    def transitions(self) -> tuple:
        """Every transition, mode by mode in spec order."""
        return tuple(t for m in self.modes.values() for t in m.transitions)

    @property
    def initial_modes(self) -> tuple:
        """The modes a run may start in: ``initial_mode``, or every mode."""
        return (self.initial_mode,) if self.initial_mode is not None else tuple(self.modes)

    @property
    def parameters(self) -> tuple:
        """The parameter symbols (constants declared with ``parameter:``), in spec order."""
        return tuple(c.symbol for c in self.constants.values() if c.parameter)

    @property
    def discrete(self) -> tuple:
        """The discrete variables' symbols (no ODE changes them)."""
        return tuple(v.symbol for v in self.variables if v.discrete)

    @property
    def state(self) -> tuple:
        """The state symbols, in declared order."""
        return tuple(v.symbol for v in self.variables)

    @functools.cached_property
    def constant_facts(self) -> Boolean:
        """The constants' facts (built once: the builders ask for them for every obligation)."""
        return sympy.And(*[c.facts for c in self.constants.values()])

    @property
    def angles(self) -> frozenset:
        return frozenset(v.name for v in self.variables if v.range is not None)

    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    def abstractions(self) -> dict:
        """symbol -> the term it abstracts (g -> cos(phi), e -> 1/d)."""
        return {v.symbol: v.abstracts for v in self.variables if v.abstracts is not None}

    def context(self, what: str, *path, angles: bool = True) -> FormulaContext:
        return FormulaContext(symbols=self.symbols, angles=self.angles if angles else frozenset(),
                              file=self.spec.file, line=self.spec.line(*path),
                              column=self.spec.column(*path), what=what)

    def formula(self, text, what: str, *path) -> Boolean:
        """Parse a further formula of the spec (e.g. for the reachability block)."""
        return parse_formula(text, self.context(what, *path))

    def term(self, text, what: str, *path) -> sympy.Expr:
        return parse_term(text, self.context(what, *path))


# ---------------------------------------------------------------------------------------------

def check_keys(spec: Spec, value, allowed: Mapping[str, str], *path, what: str):
    if not isinstance(value, dict):
        raise spec.error(f"{what} must be a mapping (keys: {', '.join(allowed)})", *path)
    for key in value:
        if key not in allowed:
            raise spec.error(f"unknown key '{key}' in {what} (expected one of: "
                             f"{', '.join(allowed)})", *path, key)


def check_identifier(spec: Spec, name, *path, what: str) -> str:
    if not isinstance(name, str) or not name or not (name[0].isalpha() and name.isascii()
                                                     and name.replace("_", "").isalnum()):
        raise spec.error(f"{what} '{name}' is not a name (letters, digits and _, starting "
                         f"with a letter)", *path)
    if name in ("pi", "sqrt", "cos", "sin", "true", "false"):
        raise spec.error(f"{what} '{name}' is a reserved word", *path)
    return name


def _ctx(spec: Spec, symbols, what: str, *path, angles=frozenset()) -> FormulaContext:
    return FormulaContext(symbols=dict(symbols), angles=frozenset(angles), file=spec.file,
                          line=spec.line(*path), column=spec.column(*path), what=what)


def _algebraic_constant(spec: Spec, name: str, value: sympy.Expr, *path) -> AlgebraicConstant:
    sym = sympy.Symbol(name, real=True)
    if value.free_symbols:
        raise spec.error(f"constant '{name}' must not depend on variables", *path)
    if value.has(sympy.pi) or value.has(sympy.cos) or value.has(sympy.sin):
        raise spec.error(f"constant '{name}' must be an algebraic number (pi, cos and sin may "
                         f"only appear in conditions on angle variables)", *path)
    try:
        facts = defining_facts(value, sym)
    except NotAlgebraic as exc:
        raise spec.error(f"constant '{name}': {exc}", *path) from None
    return AlgebraicConstant(name, sym, value, facts, spec.line(*path))


def _check_top_level(spec: Spec) -> tuple[str, str]:
    """Check the top-level keys; the spec's name and title."""
    data = spec.data
    for key in data:
        if key not in TOP_LEVEL_KEYS:
            raise spec.error(f"unknown key '{key}' (expected one of: {', '.join(TOP_LEVEL_KEYS)})",
                             key)
    for key in REQUIRED_KEYS:
        if key not in data:
            raise spec.error(f"missing key '{key}' ({TOP_LEVEL_KEYS[key]})")
    name = check_identifier(spec, data["name"], "name", what="name")
    title = data.get("title") or name
    if not isinstance(title, str):
        raise spec.error("title must be text", "title")
    return name, title


def _read_constants(spec: Spec, symbols: dict) -> dict[sympy.Symbol, AlgebraicConstant]:
    """The ``constants:`` block, each constant's symbol added to ``symbols``."""
    constants: dict[sympy.Symbol, AlgebraicConstant] = {}
    raw_consts = spec.data.get("constants") or {}
    if not isinstance(raw_consts, dict):
        raise spec.error("constants must be a mapping from names to exact values", "constants")
    values: dict[str, sympy.Expr] = {}
    for cname, ctext in raw_consts.items():
        check_identifier(spec, cname, "constants", cname, what="constant")
        if ctext is None:
            raise spec.error(f"constant '{cname}' has no value", "constants", cname)
        if isinstance(ctext, dict):
            const = _symbolic_constant(spec, cname, ctext, symbols)
        else:       # exact: over the exact constants before it only
            value = parse_term(ctext, _ctx(spec, values, f"value of constant '{cname}'",
                                           "constants", cname))
            const = _algebraic_constant(spec, cname, value, "constants", cname)
            values[cname] = value
        constants[const.symbol] = const
        symbols[cname] = const.symbol
    return constants


def _symbolic_constant(spec: Spec, cname: str, cdata: dict, symbols: dict) -> AlgebraicConstant:
    """``c: {assume: F}`` or ``c: {parameter: F}``: a constant known only by the formula F over
    itself and the constants declared before it."""
    check_keys(spec, cdata, CONSTANT_KEYS, "constants", cname, what=f"constant '{cname}'")
    kinds = [k for k in ("assume", "parameter") if k in cdata]
    if len(kinds) != 1:
        raise spec.error(f"constant '{cname}' needs exactly one of 'assume' and 'parameter' "
                         f"(or an exact value such as {cname}: 1/2)", "constants", cname)
    key = kinds[0]
    sym = sympy.Symbol(cname, real=True)
    text = cdata[key]
    if text is None or isinstance(text, (dict, list)):
        raise spec.error(f"the {key} of constant '{cname}' must be a formula such as "
                         f"'0 < {cname}'", "constants", cname, key)
    facts = parse_formula(text, _ctx(spec, {**symbols, cname: sym},
                                     f"{key} of constant '{cname}'", "constants", cname, key))
    return AlgebraicConstant(cname, sym, None, facts, spec.line("constants", cname),
                             parameter=key == "parameter")


def _declare_variables(spec: Spec, symbols: dict) -> tuple[dict[str, sympy.Symbol], frozenset]:
    """The variables' symbols (added to ``symbols``) and the names of the angles."""
    raw_vars = spec.data["variables"]
    if not isinstance(raw_vars, dict) or not raw_vars:
        raise spec.error("variables must be a non-empty mapping, e.g. 'x: {}'", "variables")
    var_syms: dict[str, sympy.Symbol] = {}
    for vname, vdata in raw_vars.items():
        check_identifier(spec, vname, "variables", vname, what="variable")
        if vname in symbols:
            raise spec.error(f"'{vname}' is both a constant and a variable", "variables", vname)
        var_syms[vname] = sympy.Symbol(vname, real=True)
    symbols.update(var_syms)
    angles = frozenset(v for v, d in raw_vars.items() if isinstance(d, dict) and "range" in d)
    return var_syms, angles


def _read_variable(spec: Spec, vname: str, vdata, symbols, var_syms, angles) -> Variable:
    """One entry of ``variables:``: its range and the term it abstracts."""
    vdata = {} if vdata is None else vdata
    check_keys(spec, vdata, VARIABLE_KEYS, "variables", vname, what=f"variable '{vname}'")
    rng = None
    if "range" in vdata:
        rng = parse_interval(vdata["range"], _ctx(spec, symbols, f"range of '{vname}'",
                                                  "variables", vname, "range"))
    discrete = vdata.get("discrete", False)
    if not isinstance(discrete, bool):
        raise spec.error(f"discrete of '{vname}' must be true or false", "variables", vname,
                         "discrete")
    if discrete and ("range" in vdata or "abstracts" in vdata):
        raise spec.error(f"discrete variable '{vname}' cannot have a range or abstract a term",
                         "variables", vname, "discrete")
    abstracts = None
    if "abstracts" in vdata:
        abstracts = parse_term(vdata["abstracts"], _ctx(
            spec, symbols, f"abstraction of '{vname}'", "variables", vname, "abstracts",
            angles=angles))
        if var_syms[vname] in abstracts.free_symbols:
            raise spec.error(f"'{vname}' cannot abstract a term that contains itself",
                             "variables", vname, "abstracts")
    return Variable(vname, var_syms[vname], rng, abstracts, spec.line("variables", vname),
                    discrete)


def _read_control_names(spec: Spec, symbols) -> dict[str, sympy.Symbol]:
    """First pass over ``modes:``: the modes' keys and the control names, in order of use."""
    raw_modes = spec.data["modes"]
    if not isinstance(raw_modes, dict) or not raw_modes:
        raise spec.error("modes must be a non-empty mapping of mode names", "modes")
    control_names: list[str] = []
    for mname, mdata in raw_modes.items():
        check_identifier(spec, mname, "modes", mname, what="mode")
        check_keys(spec, mdata if mdata is not None else {}, MODE_KEYS, "modes", mname,
                    what=f"mode '{mname}'")
        ctrl = (mdata or {}).get("control")
        if ctrl is not None and not isinstance(ctrl, dict):
            raise spec.error(f"control of mode '{mname}' must be a mapping such as {{u: 1}}",
                             "modes", mname, "control")
        for cname in (ctrl or {}):
            check_identifier(spec, cname, "modes", mname, "control", cname, what="control")
            if cname in symbols:
                raise spec.error(f"control '{cname}' is already a variable or constant",
                                 "modes", mname, "control", cname)
            if cname not in control_names:
                control_names.append(cname)
    return {c: sympy.Symbol(c, real=True) for c in control_names}


def _read_dynamics(spec: Spec, symbols, controls, var_syms, variables,
                   angles) -> dict[sympy.Symbol, sympy.Expr]:
    """The ``dynamics:`` block: one right-hand side (controls free) per declared variable."""
    raw_dyn = spec.data["dynamics"]
    if not isinstance(raw_dyn, dict):
        raise spec.error("dynamics must be a mapping from each variable to its right-hand side",
                         "dynamics")
    dyn_symbols = {**symbols, **controls}
    dynamics: dict[sympy.Symbol, sympy.Expr] = {}
    for vname, rhs in raw_dyn.items():
        if vname not in var_syms:
            raise spec.error(f"dynamics for '{vname}', which is not a declared variable",
                             "dynamics", vname)
        if any(v.discrete for v in variables if v.name == vname):
            raise spec.error(f"'{vname}' is discrete (no ODE changes it) but has dynamics",
                             "dynamics", vname)
        dynamics[var_syms[vname]] = parse_term(rhs, _ctx(
            spec, dyn_symbols, f"right-hand side of {vname}'", "dynamics", vname, angles=angles))
    for v in variables:
        if v.discrete:
            dynamics[v.symbol] = sympy.Integer(0)
        elif v.symbol not in dynamics:
            raise spec.error(f"variable '{v.name}' has no dynamics (add '{v.name}: <rhs>' under "
                             f"dynamics, 0 if it is constant, or declare it "
                             f"'{v.name}: {{discrete: true}}')", "dynamics")
    return dynamics


def _used_controls(spec: Spec, controls, dynamics) -> set:
    """The controls some right-hand side uses; a control that none uses is an error."""
    raw_modes = spec.data["modes"]
    used_controls = set().union(*[e.free_symbols for e in dynamics.values()]) & set(controls.values())
    for cname, csym in controls.items():
        if csym not in used_controls:
            # almost always a typo (u: 1 set, w used); silently ignored it would prove the
            # uncontrolled system
            where = next(m for m, md in raw_modes.items() if cname in ((md or {}).get("control") or {}))
            raise spec.error(f"control '{cname}' of mode '{where}' is used by no right-hand side "
                             f"under dynamics", "modes", where, "control", cname)
    return used_controls


def _polynomial(spec: Spec, expr, abst, gens, constants, *path, what):
    """``expr`` with its abstracted terms replaced, expanded as a polynomial in ``gens``
    (divisions by one constant cleared); a SpecError at ``path`` otherwise."""
    e = substitute_abstractions(expr, abst)
    if not _is_polynomial(e, gens):
        raise spec.error(f"{what} {to_infix(expr)} is not polynomial in the state and no "
                         f"variable abstracts its non-polynomial part (add e.g. "
                         f"'g: {{abstracts: cos(phi)}}')", *path)
    try:
        return sympy.expand(_clear_constant_denominators(e, constants))
    except _SymbolicDenominator as exc:
        raise spec.error(f"{what} {to_infix(expr)} divides by {to_infix(exc.args[0])}, "
                         f"which involves a symbolic constant (skverify needs the field "
                         f"polynomial in the constants: write it without that "
                         f"division)", *path) from None
    except _SeveralConstants as exc:
        raise spec.error(f"{what} {to_infix(expr)} divides by {to_infix(exc.args[0])}, "
                         f"which involves several constants (skverify needs the field "
                         f"polynomial in the constants: write it without that "
                         f"division)", *path) from None


def _read_mode(spec: Spec, mname: str, mdata, controls, used_controls, dynamics, ctx_all,
               polynomial) -> Mode:
    """Second pass over one mode: its control values, domain and polynomial field."""
    mdata = mdata or {}
    ctrl_raw = mdata.get("control") or {}
    if used_controls and not ctrl_raw:
        raise spec.error(f"mode '{mname}' sets no control (expected e.g. control: "
                         f"{{{sorted(c.name for c in used_controls)[0]}: 1}})", "modes", mname)
    control = {}
    for cname, ctext in ctrl_raw.items():
        control[controls[cname]] = parse_term(ctext, ctx_all(
            f"control {cname} of mode '{mname}'", "modes", mname, "control", cname))
    missing = [c.name for c in used_controls if c not in control]
    if missing:
        raise spec.error(f"mode '{mname}' sets no value for control '{missing[0]}'",
                         "modes", mname, "control")
    domain = sympy.true
    if mdata.get("domain") is not None:
        domain = parse_formula(mdata["domain"], ctx_all(f"domain of mode '{mname}'",
                                                        "modes", mname, "domain"))
    mfield = {}
    for x, e in dynamics.items():
        mfield[x] = polynomial(e.subs(control), "modes", mname, "control",
                               what=f"in mode '{mname}', the right-hand side of {x.name}'")
    return Mode(mname, control, domain, mfield, spec.line("modes", mname))


def _read_transitions(spec: Spec, mname: str, mdata, modes, variables, ctx_all,
                      polynomial) -> tuple:
    """One mode's ``transitions:`` list: target, guard and reset of each."""
    raw = (mdata or {}).get("transitions")
    if raw is None:
        return ()
    where = ("modes", mname, "transitions")
    if not isinstance(raw, list):
        raise spec.error(f"transitions of mode '{mname}' must be a list such as "
                         f"[{{to: {mname}, guard: ..., reset: {{...}}}}]", *where)
    out = []
    for i, tdata in enumerate(raw):
        check_keys(spec, tdata, TRANSITION_KEYS, *where, i, what=f"transition {i + 1} of "
                   f"mode '{mname}'")
        target = tdata.get("to")
        if target is None:
            raise spec.error(f"transition {i + 1} of mode '{mname}' has no 'to' (the target "
                             f"mode)", *where, i)
        if not isinstance(target, str) or target not in modes:
            raise spec.error(f"transition {i + 1} of mode '{mname}' goes to '{target}', which "
                             f"is not a mode (modes: {', '.join(modes)})", *where, i, "to")
        guard = sympy.true
        if tdata.get("guard") is not None:
            if not isinstance(tdata["guard"], (str, bool)):
                raise spec.error(f"the guard of transition {i + 1} of mode '{mname}' must be "
                                 f"a formula", *where, i, "guard")
            guard = parse_formula(tdata["guard"], ctx_all(
                f"guard of transition {i + 1} of mode '{mname}'", *where, i, "guard"))
        reset = _read_reset(spec, tdata.get("reset"), variables, ctx_all, polynomial,
                            *where, i, "reset", what=f"transition {i + 1} of mode '{mname}'")
        out.append(Transition(mname, target, guard, reset, spec.line(*where, i)))
    return tuple(out)


def _read_reset(spec: Spec, raw, variables, ctx_all, polynomial, *path, what) -> dict:
    """A transition's ``reset:``: variable -> polynomial term, or None for ``'*'``."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise spec.error(f"the reset of {what} must be a mapping such as {{x: 0}}", *path)
    by_name = {v.name: v for v in variables}
    linked = set().union(*[v.abstracts.free_symbols for v in variables if v.abstracts is not None])
    reset = {}
    for xname, text in raw.items():
        v = by_name.get(xname)
        if v is None:
            kind = ("a constant" if xname in ctx_all("", *path).symbols else
                    "not a state variable")
            raise spec.error(f"the reset of {what} sets '{xname}', which is {kind} (only "
                             f"state variables can be reset)", *path, xname)
        if v.range is not None or v.abstracts is not None or v.symbol in linked:
            raise spec.error(f"the reset of {what} sets '{xname}', which an abstraction or an "
                             f"angle range links to other variables (not supported)",
                             *path, xname)
        if text is None or isinstance(text, (dict, list, bool)):
            raise spec.error(f"the reset of {what} must give '{xname}' a term or '*' (any "
                             f"value)", *path, xname)
        if str(text).strip() == "*":
            reset[v.symbol] = None
            continue
        term = parse_term(text, ctx_all(f"reset of {xname} in {what}", *path, xname))
        early = sorted(x.name for x in term.free_symbols if x in reset)
        if early:
            raise spec.error(f"the reset of '{xname}' in {what} reads '{early[0]}', which this "
                             f"reset sets before it: list '{xname}' first (every value is "
                             f"computed from the state before the jump, and dL assigns them "
                             f"in the order written)", *path, xname)
        reset[v.symbol] = polynomial(term, *path, xname, what=f"the reset of {xname} in {what}")
    return reset


def _read_initial_mode(spec: Spec, modes) -> str | None:
    name = spec.data.get("initial_mode")
    if name is None:
        return None
    if not isinstance(name, str) or name not in modes:
        raise spec.error(f"initial_mode '{name}' is not a mode (modes: {', '.join(modes)})",
                         "initial_mode")
    return name


def _read_invariant(spec: Spec, pname: str, raw, modes, ctx_all) -> tuple:
    """A safety property's ``invariant:``: (the formula, the per-mode formulas or None); the
    formula is None when there is no invariant, the modes' disjunction when per mode."""
    path = ("safety", pname, "invariant")
    if raw is None:
        return None, None
    if not isinstance(raw, dict):
        return parse_formula(raw, ctx_all(f"invariant of '{pname}'", *path)), None
    for m in raw:
        if m not in modes:
            raise spec.error(f"the invariant of '{pname}' names '{m}', which is not a mode "
                             f"(modes: {', '.join(modes)})", *path, m)
    missing = [m for m in modes if m not in raw]
    if missing:
        raise spec.error(f"the invariant of '{pname}' gives no formula for mode '{missing[0]}' "
                         f"(per-mode invariants need one for every mode)", *path)
    per_mode = {m: parse_formula(raw[m], ctx_all(f"invariant of '{pname}' in mode '{m}'",
                                                 *path, m)) for m in modes}
    return sympy.Or(*per_mode.values()), per_mode


def _read_safety(spec: Spec, ctx_all, modes=()) -> dict[str, SafetyProperty]:
    """The ``safety:`` block: each property's init, invariant, post and method."""
    safety: dict[str, SafetyProperty] = {}
    raw_safety = spec.data.get("safety") or {}
    if not isinstance(raw_safety, dict):
        raise spec.error("safety must be a mapping of property names", "safety")
    for pname, pdata in raw_safety.items():
        check_identifier(spec, pname, "safety", pname, what="safety property")
        check_keys(spec, pdata, SAFETY_KEYS, "safety", pname, what=f"safety property '{pname}'")
        parts = {}
        for key in ("init", "post"):
            if key not in pdata:
                raise spec.error(f"safety property '{pname}' has no '{key}' ({SAFETY_KEYS[key]})",
                                 "safety", pname)
            parts[key] = parse_formula(pdata[key], ctx_all(f"{key} of '{pname}'",
                                                           "safety", pname, key))
        parts["invariant"], per_mode = _read_invariant(spec, pname, pdata.get("invariant"),
                                                       modes, ctx_all)
        method = pdata.get("method", "auto")
        if method not in SAFETY_METHODS:
            raise spec.error(f"method of '{pname}' must be one of {', '.join(SAFETY_METHODS)}, "
                             f"not {method!r}", "safety", pname, "method")
        safety[pname] = SafetyProperty(pname, parts["init"], parts["invariant"], parts["post"],
                                       spec.line("safety", pname), method, per_mode)
    return safety


def build_model(spec: Spec) -> HybridModel:
    """Spec -> HybridModel, every fault a SpecError at its line (blocks read in spec order)."""
    name, title = _check_top_level(spec)
    symbols: dict[str, sympy.Symbol] = {}
    constants = _read_constants(spec, symbols)
    var_syms, angles = _declare_variables(spec, symbols)
    variables = [_read_variable(spec, vname, vdata, symbols, var_syms, angles)
                 for vname, vdata in spec.data["variables"].items()]
    controls = _read_control_names(spec, symbols)
    dynamics = _read_dynamics(spec, symbols, controls, var_syms, variables, angles)
    used_controls = _used_controls(spec, controls, dynamics)

    # abstraction: replace abstracted terms by their variables
    abst = {v.abstracts: v.symbol for v in variables if v.abstracts is not None}
    gens = [v.symbol for v in variables] + list(controls.values())

    def polynomial(expr, *path, what):
        return _polynomial(spec, expr, abst, gens, constants, *path, what=what)

    for x, e in dynamics.items():      # each right-hand side must be polynomial
        polynomial(e, "dynamics", x.name, what=f"the right-hand side of {x.name}'")

    ctx_all = lambda what, *path: _ctx(spec, symbols, what, *path, angles=angles)  # noqa: E731

    coherence = sympy.true
    if spec.data.get("coherence") is not None:
        coherence = parse_formula(spec.data["coherence"], ctx_all("coherence", "coherence"))
    modes = {mname: _read_mode(spec, mname, mdata, controls, used_controls, dynamics, ctx_all,
                               polynomial)
             for mname, mdata in spec.data["modes"].items()}
    for mname, mdata in spec.data["modes"].items():
        jumps = _read_transitions(spec, mname, mdata, modes, variables, ctx_all, polynomial)
        modes[mname] = replace(modes[mname], transitions=jumps)
    initial_mode = _read_initial_mode(spec, modes)
    if "reachability" in spec.data and any(isinstance(m, dict) and "transitions" in m
                                           for m in spec.data["modes"].values()):
        # the SP lemmas and Theorem 2 are about the switched system (no jumps)
        raise spec.error("reachability is not supported for a spec with transitions (its "
                         "lemmas and chain are about modes that switch without jumps)",
                         "reachability")
    safety = _read_safety(spec, ctx_all, tuple(modes))
    return HybridModel(name=name, title=title, spec=spec, symbols=dict(symbols),
                       constants=constants, variables=tuple(variables),
                       controls=tuple(controls.values()), coherence=coherence,
                       dynamics=dynamics, modes=modes, safety=safety, initial_mode=initial_mode)


def substitute_abstractions(expr: sympy.Expr, abst: Mapping[sympy.Expr, sympy.Symbol]) -> sympy.Expr:
    """Replace each abstracted term (cos(phi), 1/d) by its variable.  Powers of a reciprocal
    (1/d^2) become powers of the variable (e^2)."""
    out = expr
    for term, var in abst.items():
        out = out.subs(term, var)
    return out


class _SeveralConstants(Exception):
    pass


class _SymbolicDenominator(Exception):
    pass


def _clear_constant_denominators(expr: sympy.Expr, constants: Mapping) -> sympy.Expr:
    """``expr`` with a division by a constant (1/s, x/(1 + s)) replaced by a multiplication by
    its exact inverse in Q(s): 1/D(s) = D(s)^-1 mod m(s), m the minimal polynomial of s's value
    (for s = sqrt(2): 1/s = s/2), so that the field is polynomial in the state *and* the
    constants, as the LZZ procedure and the Lie derivatives modulo the constants' facts need
    (1/s was a PolynomialError there).  Exact: D * D^-1 = 1 wherever m(s) = 0, i.e. at the
    constant's value.  A denominator with several constants is refused (_SeveralConstants)."""
    if not expr.has(sympy.exp) and all(p.exp.is_Number and p.exp >= 0
                                       for p in expr.atoms(sympy.Pow)):
        return expr     # no division by anything but numbers: no symbol in the denominator
    num, den = sympy.fraction(sympy.together(expr))
    consts = den.free_symbols
    if not consts or consts - set(constants):
        return expr
    if any(constants[c].symbolic for c in consts):
        raise _SymbolicDenominator(den)
    if len(consts) > 1:
        raise _SeveralConstants(den)
    (sym,) = consts
    m = sympy.minimal_polynomial(constants[sym].value, sym, domain=sympy.QQ)
    return sympy.expand(sympy.rem(sympy.expand(num * sympy.invert(den, m, sym)), m, sym))


def _is_polynomial(expr: sympy.Expr, gens) -> bool:
    """Polynomial in ``gens``; other symbols (constants) may appear in the coefficients, but
    no cos, sin or pi (the coefficients must be algebraic)."""
    try:
        poly = sympy.Poly(expr, *gens)
    except sympy.PolynomialError:
        return False
    return not any(c.has(sympy.cos, sympy.sin, sympy.pi) for c in poly.coeffs())
