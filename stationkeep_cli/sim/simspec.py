"""The spec's optional ``cartesian:`` and ``simulation:`` blocks (and a reading of the regions
and lemmas of ``reachability:`` for simulation), validated with file:line errors.

```yaml
cartesian:                  # the plant in the original coordinates, to cross d = 0
  variables:                # like the model's: a name, optionally {range: ...} for an angle
    x: {}
    y: {}
    theta: {range: "[0, 2*pi)"}
  dynamics:                 # may use the model's controls (u)
    x: cos(theta)
    y: sin(theta)
    theta: u
  to_model:                 # the model's state as terms of (x, y, theta), valid where d > 0
    d: sqrt(x^2 + y^2)
    g: -(x*cos(theta) + y*sin(theta))/sqrt(x^2 + y^2)
    h: (y*cos(theta) - x*sin(theta))/sqrt(x^2 + y^2)
    e: 1/sqrt(x^2 + y^2)    # phi is recovered from g = cos(phi), h = sin(phi)
  from_model:               # a Cartesian start for a model state (here: polar angle alpha = 0)
    x: d
    y: 0
    theta: phi - pi

simulation:
  from: d=6, phi=1/2        # default start of `skverify simulate` and of the plots
  until: 40                 # default horizon (time units)
  max_step: 1/20            # the integrator's largest step
  tolerance: 1/10000000     # slack of domain, invariant and target tests, and of set
                            # membership (relative to each comparison's size; floats)
  window: {phi: "[0, 2*pi]", d: "[0, 8]"}   # the plane of plots and areas, x axis first
                            # (default: chosen from the spec's sets, phase.WINDOW_RULE)
  sample: {d: "(0, 10]"}    # falsification box of variables without a range
  falsify_until: 20         # horizon of falsification runs of safety invariants
  sets:                     # further named sets to draw and measure (not claims)
    attractor: d^2 + 2*d*h <= -1/2
  trajectories:             # named starts drawn by `skverify plot`
    loop: d=3/2, phi=3*pi/2
```

Every block is optional; numbers are exact terms of the spec grammar (read as floats only
for simulation).  Both blocks are checked against the model: ``to_model`` must invert
``from_model`` and the Cartesian dynamics must push forward to the model's (checked numerically
at a few states, since simulation relies on it).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
import sympy

from ..errors import SpecError
from ..spec.model import check_keys as _keys, check_identifier
from .numeric import CompiledFormula, CompiledTerm, constant_values, derive_state
from ..spec.formula import FormulaContext, parse_formula, parse_interval, parse_term, to_infix

__all__ = ["CartesianSpec", "SimulationSpec", "Lemma", "Reachability", "cartesian_spec",
           "simulation_spec", "reachability_spec", "parse_assignments", "start_state",
           "CARTESIAN_KEYS", "SIMULATION_KEYS", "watch_sets"]

CARTESIAN_KEYS = {"variables": "the Cartesian state variables (name: {} or {range: ...})",
                  "dynamics": "the right-hand side of each Cartesian variable",
                  "to_model": "the model's variables as terms of the Cartesian ones",
                  "from_model": "each Cartesian variable as a term of the model's",
                  "description": "free text"}
SIMULATION_KEYS = {"from": "the default start, e.g. \"d=6, phi=1/2\"",
                   "until": "the default horizon",
                   "max_step": "the integrator's largest step",
                   "tolerance": "slack of numerical membership tests",
                   "window": "the plane of plots and areas: {x_var: interval, y_var: interval}",
                   "sample": "falsification box: {var: interval} for variables without a range",
                   "falsify_until": "horizon of falsification runs of safety invariants",
                   "sets": "further named sets (formulas) to draw and measure",
                   "trajectories": "named starts drawn by the plots",
                   "constants": "values of the symbolic constants for simulation, e.g. "
                                "{g: 981/100, c: 4/5} (each must satisfy its assumption)",
                   "description": "free text"}

_NAME = re.compile(r"\s*([A-Za-z][A-Za-z0-9_]*)\s*=(?!=)(.*)\Z", re.S)


# ---------------------------------------------------------------------------------------------
# assignments: "d=10, phi=2"

def _split_top(text: str) -> list[str]:
    parts, depth, cur = [], 0, []
    for ch in text:
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
        else:
            cur.append(ch)
    parts.append("".join(cur))
    return parts


def parse_assignments(text, model, *, file: str, line: int | None = None,
                      what: str = "the start", names=None,
                      kind: str = "variable") -> dict[str, sympy.Expr]:
    """``name = term, ...`` -> {name: exact value}.  Names must be state variables (or one of
    ``names``, e.g. the symbolic constants); terms are parsed by the spec grammar over the
    model's constants with values (so ``7*pi/4`` and ``s/2`` work)."""
    def err(msg):
        return SpecError(msg, file=file, line=line)
    if not isinstance(text, str) or not text.strip():
        raise err(f"empty {what}: expected assignments such as \"d=10, phi=2\"")
    names = list(names) if names is not None else [v.name for v in model.variables]
    consts = constant_values(model)
    ctx = FormulaContext(symbols={c.name: c for c in consts}, file=file, line=line,
                         what=f"value in {what}")
    out: dict[str, sympy.Expr] = {}
    for part in _split_top(text):
        m = _NAME.match(part)
        if not m:
            raise err(f"expected 'name = value' in {what}, found {part.strip()!r}")
        name, rhs = m.group(1), m.group(2)
        if name not in names:
            raise err(f"unknown {kind} '{name}' in {what} ({kind}s: {', '.join(names)})")
        if name in out:
            raise err(f"'{name}' is assigned twice in {what}")
        value = parse_term(rhs, ctx).subs(consts)
        if value.free_symbols or not value.is_real:
            raise err(f"the value of '{name}' in {what} is not a real number: {rhs.strip()}")
        out[name] = value
    return out


def _in_range(value: float, rng) -> bool:
    lo, hi, lo_c, hi_c = (float(rng[0]), float(rng[1]), rng[2], rng[3])
    return (value >= lo if lo_c else value > lo) and (value <= hi if hi_c else value < hi)


def start_state(model, assignment: Mapping[str, sympy.Expr], *, file: str, line=None,
                what: str = "the start", tol: float = 1e-9) -> dict[str, float]:
    """Complete an assignment through the abstraction links and check it: ranges, every
    variable known, finite values, coherence (within ``tol``).  Returns name -> float."""
    def err(msg):
        return SpecError(msg, file=file, line=line)
    given = {k: float(v) for k, v in assignment.items()}
    for k, v in given.items():
        rng = model.variable(k).range
        if rng is not None and not _in_range(v, rng):
            lo, hi, lo_c, hi_c = rng
            raise err(f"{k}={v:g} is outside its range {'[' if lo_c else '('}{to_infix(lo)}, "
                      f"{to_infix(hi)}{']' if hi_c else ')'} in {what}")
    derived = derive_state(model, given)
    missing = [v.name for v in model.variables if v.name not in derived]
    if missing:
        base = [v.name for v in model.variables if v.abstracts is None]
        raise err(f"{what} does not determine {', '.join(missing)} (give {', '.join(base)})")
    state = {v.name: float(derived[v.name]) for v in model.variables}
    bad = [k for k, v in state.items() if not math.isfinite(v)]
    if bad:
        raise err(f"{what} is not a coherent state: {bad[0]} is not finite "
                  f"({', '.join(f'{k}={v:g}' for k, v in given.items())})")
    coh = CompiledFormula(model.coherence, model.state, constant_values(model))
    vals = [state[v.name] for v in model.variables]
    failing = coh.failing(*vals, tol=tol)
    if failing:
        raise err(f"{what} is not a coherent state: {failing[0]} fails at "
                  + ", ".join(f"{k}={v:.6g}" for k, v in state.items()))
    return state


# ---------------------------------------------------------------------------------------------
# cartesian

@dataclass(frozen=True)
class CartesianSpec:
    names: tuple                    # Cartesian variable names, in order
    symbols: tuple                  # their sympy symbols
    ranges: Mapping[str, tuple]     # name -> exact interval (angles)
    dynamics: Mapping[sympy.Symbol, sympy.Expr]     # control symbols free
    to_model: Mapping[str, sympy.Expr]              # model variable name -> term in Cartesian vars
    recover: Mapping[str, tuple]    # angle name -> (cos-variable name, sin-variable name)
    from_model: Mapping[str, sympy.Expr]            # Cartesian name -> term in the model's vars
    line: int | None = None


def _mapping(spec, value, *path, what):
    if not isinstance(value, dict) or not value:
        raise spec.error(f"{what} must be a non-empty mapping", *path)
    return value


def _ctx(model, symbols, angles, what, *path):
    spec = model.spec
    return FormulaContext(symbols=dict(symbols), angles=frozenset(angles), file=spec.file,
                          line=spec.line(*path), column=spec.column(*path), what=what)


def _angle_pairs(model) -> dict[str, tuple]:
    """angle -> (variable abstracting cos(angle), variable abstracting sin(angle))."""
    out = {}
    for a in model.variables:
        if a.range is None:
            continue
        c = [v.name for v in model.variables if v.abstracts == sympy.cos(a.symbol)]
        s = [v.name for v in model.variables if v.abstracts == sympy.sin(a.symbol)]
        if c and s:
            out[a.name] = (c[0], s[0])
    return out


def cartesian_spec(model) -> CartesianSpec | None:
    """The ``cartesian:`` block (None when absent), checked against the model."""
    spec = model.spec
    raw = spec.data.get("cartesian")
    if raw is None:
        return None
    P = ("cartesian",)
    _keys(spec, raw, CARTESIAN_KEYS, *P, what="cartesian")
    for key in ("variables", "dynamics", "to_model", "from_model"):
        if key not in raw:
            raise spec.error(f"cartesian has no '{key}' ({CARTESIAN_KEYS[key]})", *P)
    consts = {c.name: c for c in model.constants}
    names, syms, ranges = _cartesian_variables(model, raw, consts)
    dynamics = _cartesian_dynamics(model, raw, consts, names, syms, set(ranges))
    to_model, recover = _cartesian_to_model(model, raw, consts, syms, set(ranges))
    from_model = _cartesian_from_model(model, raw, consts, names, syms)
    cs = CartesianSpec(tuple(names), tuple(syms[n] for n in names), ranges, dynamics,
                       to_model, recover, from_model, spec.line(*P))
    _check_cartesian(model, cs)
    return cs


def _cartesian_variables(model, raw, consts):
    """cartesian.variables: the names in order, their symbols and the angles' ranges."""
    spec = model.spec
    P = ("cartesian",)
    model_names = {v.name for v in model.variables}
    rv = _mapping(spec, raw["variables"], *P, "variables", what="cartesian.variables")
    names, syms, ranges = [], {}, {}
    for name, vdata in rv.items():
        check_identifier(spec, name, *P, "variables", name, what="cartesian variable")
        if name in model_names or name in consts or name in {c.name for c in model.controls}:
            raise spec.error(f"cartesian variable '{name}' is already a name of the model",
                             *P, "variables", name)
        vdata = {} if vdata is None else vdata
        _keys(spec, vdata, {"range": "an interval", "description": "free text"},
              *P, "variables", name, what=f"cartesian variable '{name}'")
        syms[name] = sympy.Symbol(name, real=True)
        names.append(name)
        if "range" in vdata:
            ranges[name] = parse_interval(vdata["range"], _ctx(
                model, consts, (), f"range of '{name}'", *P, "variables", name, "range"))
    return names, syms, ranges


def _cartesian_dynamics(model, raw, consts, names, syms, angles):
    """cartesian.dynamics: one right-hand side (the model's controls free) per variable."""
    spec = model.spec
    P = ("cartesian",)
    controls = {c.name: c for c in model.controls}
    rd = _mapping(spec, raw["dynamics"], *P, "dynamics", what="cartesian.dynamics")
    dynamics = {}
    for name, rhs in rd.items():
        if name not in syms:
            raise spec.error(f"cartesian dynamics for '{name}', which is not a cartesian variable",
                             *P, "dynamics", name)
        dynamics[syms[name]] = parse_term(rhs, _ctx(model, {**consts, **syms, **controls}, angles,
                                                    f"right-hand side of {name}'",
                                                    *P, "dynamics", name))
    for name in names:
        if syms[name] not in dynamics:
            raise spec.error(f"cartesian variable '{name}' has no dynamics", *P, "dynamics")
    return dynamics


def _cartesian_to_model(model, raw, consts, syms, angles):
    """cartesian.to_model: the model variables' terms, and the angles recovered from their
    cos and sin."""
    spec = model.spec
    P = ("cartesian",)
    model_names = {v.name for v in model.variables}
    rt = _mapping(spec, raw["to_model"], *P, "to_model", what="cartesian.to_model")
    to_model = {}
    for name, term in rt.items():
        if name not in model_names:
            raise spec.error(f"cartesian.to_model gives '{name}', which is not a model variable",
                             *P, "to_model", name)
        to_model[name] = parse_term(term, _ctx(model, {**consts, **syms}, angles,
                                               f"cartesian.to_model of '{name}'",
                                               *P, "to_model", name))
    pairs = _angle_pairs(model)
    recover = {}
    for v in model.variables:
        if v.name in to_model:
            continue
        pair = pairs.get(v.name)
        if pair and pair[0] in to_model and pair[1] in to_model:
            recover[v.name] = pair
            continue
        hint = (f" or both of {pair[0]}, {pair[1]} (it is recovered from its cos and sin)"
                if pair else "")
        raise spec.error(f"cartesian.to_model does not give the model variable '{v.name}' "
                         f"(give it{hint})", *P, "to_model")
    return to_model, recover


def _cartesian_from_model(model, raw, consts, names, syms):
    """cartesian.from_model: each Cartesian variable as a term of the model's state."""
    spec = model.spec
    P = ("cartesian",)
    rf = _mapping(spec, raw["from_model"], *P, "from_model", what="cartesian.from_model")
    from_model = {}
    msyms = {v.name: v.symbol for v in model.variables}
    for name, term in rf.items():
        if name not in syms:
            raise spec.error(f"cartesian.from_model gives '{name}', which is not a cartesian "
                             f"variable", *P, "from_model", name)
        from_model[name] = parse_term(term, _ctx(model, {**consts, **msyms}, model.angles,
                                                 f"cartesian.from_model of '{name}'",
                                                 *P, "from_model", name))
    for name in names:
        if name not in from_model:
            raise spec.error(f"cartesian.from_model does not give '{name}'", *P, "from_model")
    return from_model


def _check_cartesian(model, cs: CartesianSpec) -> None:
    """to_model o from_model = id and the Cartesian field pushes forward to the model's, at a
    few coherent states of each mode (numerically: simulation relies on both)."""
    from .simulate import CartesianMap   # late: simulate imports this module
    cmap = CartesianMap(model, cs)
    rng = np.random.default_rng(12345)
    base = [v for v in model.variables if v.abstracts is None]
    checked = 0
    for _ in range(200):
        given = {}
        for v in base:
            if v.range is not None:
                lo, hi = float(v.range[0]), float(v.range[1])
                given[v.name] = float(rng.uniform(lo, hi))
            else:
                given[v.name] = float(rng.uniform(0.3, 5.0))
        state = derive_state(model, given)
        if not all(v.name in state for v in model.variables):
            break
        m = np.array([float(state[v.name]) for v in model.variables])
        coh = CompiledFormula(model.coherence, model.state, constant_values(model))
        if not bool(coh.holds(*m, tol=1e-9)):
            continue
        c = cmap.from_model(m)
        back = cmap.to_model(c)
        if not np.allclose(_unwrap(model, back, m), m, rtol=1e-7, atol=1e-7):
            where = ", ".join(f"{v.name}={x:.4g}" for v, x in zip(model.variables, m))
            raise model.spec.error(f"cartesian.to_model does not invert cartesian.from_model at "
                                   f"{where}", "cartesian", "to_model")
        for mode in model.modes.values():
            fm = cmap.model_field(mode, m)
            h = 1e-6
            fc = cmap.field(mode, c)
            push = _angle_diff(model, cmap.to_model(c + h * fc), cmap.to_model(c - h * fc)) / (2 * h)
            if not np.allclose(push, fm, rtol=1e-4, atol=1e-4):
                bad = [v.name for v, a, b in zip(model.variables, push, fm)
                       if not np.isclose(a, b, rtol=1e-4, atol=1e-4)]
                where = ", ".join(f"{v.name}={x:.4g}" for v, x in zip(model.variables, m))
                raise model.spec.error(
                    f"cartesian.dynamics do not match the model's in mode {mode.name}: the "
                    f"derivative of {bad[0]} differs (e.g. at {where})", "cartesian", "dynamics")
        checked += 1
        if checked >= 6:
            break


def _unwrap(model, back, ref):
    """back, with each angle moved by whole periods next to ref."""
    return ref + _angle_diff(model, back, ref)


def _angle_diff(model, a, b):
    """a - b, the angles' differences taken in [-period/2, period/2)."""
    out = np.array(a, dtype=float) - np.array(b, dtype=float)
    for i, v in enumerate(model.variables):
        if v.range is not None:
            period = float(v.range[1] - v.range[0])
            out[i] = (out[i] + period / 2) % period - period / 2
    return out


# ---------------------------------------------------------------------------------------------
# simulation

@dataclass(frozen=True)
class SimulationSpec:
    start: dict | None              # name -> float, or None
    start_text: str | None
    until: float = 40.0
    max_step: float = 0.2
    tolerance: float = 1e-7
    # name -> (lo, hi) floats, ordered (x axis first); without simulation.window an angle's
    # range, and None for the others (phase.plane_of chooses them from the spec's sets)
    window: Mapping[str, tuple | None] = field(default_factory=dict)
    sample: Mapping[str, tuple] = field(default_factory=dict)   # name -> exact interval
    falsify_until: float = 20.0
    sets: Mapping[str, sympy.Basic] = field(default_factory=dict)
    set_lines: Mapping[str, int] = field(default_factory=dict)
    trajectories: Mapping[str, dict] = field(default_factory=dict)   # name -> state
    trajectory_texts: Mapping[str, str] = field(default_factory=dict)

    @property
    def plane(self) -> tuple:
        return tuple(self.window)


def _positive(model, raw, key, default):
    if key not in raw:
        return default
    t = parse_term(raw[key], _ctx(model, {c.name: c for c in model.constants}, (),
                                  f"simulation.{key}", "simulation", key))
    t = t.subs(constant_values(model))
    if t.free_symbols or not (t.is_real and t > 0):
        raise model.spec.error(f"simulation.{key} must be a positive number", "simulation", key)
    return float(t)


def simulation_spec(model) -> SimulationSpec:
    """The ``simulation:`` block (defaults where absent), checked against the model."""
    spec = model.spec
    raw = spec.data.get("simulation") or {}
    P = ("simulation",)
    _keys(spec, raw, SIMULATION_KEYS, *P, what="simulation")
    base = [v for v in model.variables if v.abstracts is None]
    consts = {c.name: c for c in model.constants}
    start = start_text = None
    if "from" in raw:
        start_text = raw["from"]
        start = start_state(model, parse_assignments(raw["from"], model, file=spec.file,
                                                     line=spec.line(*P, "from"),
                                                     what="simulation.from"),
                            file=spec.file, line=spec.line(*P, "from"), what="simulation.from")
    window = _simulation_window(model, raw, base, consts)
    sample = _simulation_sample(model, raw, base, consts)
    sets, set_lines = _simulation_sets(model, raw)
    trajectories, ttexts = _simulation_trajectories(model, raw)
    return SimulationSpec(start=start, start_text=start_text,
                          until=_positive(model, raw, "until", 40.0),
                          max_step=_positive(model, raw, "max_step", 0.2),
                          tolerance=_positive(model, raw, "tolerance", 1e-7),
                          window=window, sample=sample,
                          falsify_until=_positive(model, raw, "falsify_until", 20.0),
                          sets=sets, set_lines=set_lines, trajectories=trajectories,
                          trajectory_texts=ttexts)


def _simulation_window(model, raw, base, consts) -> dict[str, tuple]:
    """simulation.window, the plane (x axis first); without it the two variables without
    'abstracts', angles first (an angle's range, None for the others)."""
    spec = model.spec
    P = ("simulation",)
    window: dict[str, tuple] = {}
    if "window" in raw:
        rw = raw["window"]
        if not isinstance(rw, dict) or len(rw) != 2:
            raise spec.error("simulation.window must give two variables with intervals, e.g. "
                             "{phi: \"[0, 2*pi]\", d: \"[0, 8]\"}", *P, "window")
        for name, text in rw.items():
            try:
                var = model.variable(name)
            except KeyError:
                raise spec.error(f"simulation.window: '{name}' is not a variable",
                                 *P, "window", name) from None
            if var.abstracts is not None:
                raise spec.error(f"simulation.window: '{name}' abstracts {to_infix(var.abstracts)}"
                                 f"; the plane must use variables without 'abstracts'",
                                 *P, "window", name)
            lo, hi, _, _ = parse_interval(text, _ctx(model, consts, (), f"window of '{name}'",
                                                     *P, "window", name))
            window[name] = (float(lo.subs(constant_values(model))),
                            float(hi.subs(constant_values(model))))
    else:
        if len(base) != 2:
            if "sets" in raw or "trajectories" in raw:
                raise spec.error(f"simulation: the model has {len(base)} "
                                 f"variable{'' if len(base) == 1 else 's'} without "
                                 f"'abstracts'; give simulation.window to choose the plane", *P)
        angles_first = sorted(base[:2], key=lambda v: v.range is None)
        for v in angles_first:
            window[v.name] = ((float(v.range[0]), float(v.range[1]))
                              if v.range is not None else None)
    return window


def _simulation_sample(model, raw, base, consts) -> dict:
    """simulation.sample: the falsification box of variables without 'abstracts'."""
    spec = model.spec
    P = ("simulation",)
    sample = {}
    if "sample" in raw:
        rs = raw["sample"]
        if not isinstance(rs, dict):
            raise spec.error("simulation.sample must map variables to intervals", *P, "sample")
        for name, text in rs.items():
            # a constant's interval is where the falsifier samples it when it is symbolic
            symbolic = [c.name for c in model.constants.values()]
            if name not in {v.name for v in base} | set(symbolic):
                raise spec.error(f"simulation.sample: '{name}' is not a variable without "
                                 f"'abstracts' ({', '.join(v.name for v in base)}) or a "
                                 f"symbolic constant", *P, "sample", name)
            sample[name] = parse_interval(text, _ctx(model, consts, (), f"sample of '{name}'",
                                                     *P, "sample", name))
    return sample


def _simulation_sets(model, raw) -> tuple[dict, dict]:
    """simulation.sets: name -> formula, and name -> its line."""
    spec = model.spec
    P = ("simulation",)
    sets, set_lines = {}, {}
    if raw.get("sets") is not None:
        if not isinstance(raw["sets"], dict):
            raise spec.error("simulation.sets must map names to formulas", *P, "sets")
        for name, text in raw["sets"].items():
            sets[name] = model.formula(text, f"set '{name}'", *P, "sets", name)
            set_lines[name] = spec.line(*P, "sets", name)
    return sets, set_lines


def _simulation_trajectories(model, raw) -> tuple[dict, dict]:
    """simulation.trajectories: name -> start state, and name -> its text."""
    spec = model.spec
    P = ("simulation",)
    trajectories, ttexts = {}, {}
    if raw.get("trajectories") is not None:
        if not isinstance(raw["trajectories"], dict):
            raise spec.error("simulation.trajectories must map names to starts", *P,
                             "trajectories")
        for name, text in raw["trajectories"].items():
            line = spec.line(*P, "trajectories", name)
            trajectories[name] = start_state(
                model, parse_assignments(text, model, file=spec.file, line=line,
                                         what=f"trajectory '{name}'"),
                file=spec.file, line=line, what=f"trajectory '{name}'")
            ttexts[name] = text
    return trajectories, ttexts


# ---------------------------------------------------------------------------------------------
# reachability (read only: its checks belong to the reachability stage)

@dataclass(frozen=True)
class Lemma:
    name: str
    mode: str
    from_: sympy.Basic
    to: sympy.Basic
    progress: sympy.Expr | None
    epsilon: sympy.Expr | None
    domain: sympy.Basic | None      # None: the mode's domain
    line: int | None


@dataclass(frozen=True)
class Reachability:
    regions: Mapping[str, sympy.Basic]
    goal: tuple | None              # (name, formula)
    lemmas: Mapping[str, Lemma]


def reachability_spec(model) -> Reachability | None:
    """The regions, goal and lemmas of the ``reachability:`` block as simulation uses them
    (None when the block is absent).  The block is read once, by
    ``obligations.reach.parse_reachability`` (the same checks and formulas as the proofs)."""
    from ..obligations.reach import parse_reachability
    R = parse_reachability(model)
    if R is None:
        return None
    lemmas = {name: Lemma(name=name, mode=lem.mode.name, from_=lem.frm, to=lem.to,
                          progress=lem.progress, epsilon=lem.epsilon, domain=lem.domain,
                          line=lem.line)
              for name, lem in R.lemmas.items()}
    goal = (R.goal, R.regions[R.goal]) if R.goal in R.regions else None
    return Reachability(dict(R.regions), goal, lemmas)


def watch_sets(model, sim=None):
    """Regions, goal, safety invariants and the simulation block's sets, as WatchSets."""
    from .simulate import WatchSet
    sim = sim or simulation_spec(model)
    out = []
    reach = reachability_spec(model)
    goal = None
    if reach is not None:
        out += [WatchSet(n, "region", f, sim.tolerance) for n, f in reach.regions.items()]
        if reach.goal is not None and reach.goal[0] not in reach.regions:
            out.append(WatchSet(reach.goal[0], "goal", reach.goal[1], sim.tolerance))
        goal = reach.goal[0] if reach.goal else None
    out += [WatchSet(f"invariant {n}", "invariant", p.invariant, sim.tolerance)
            for n, p in model.safety.items() if p.invariant is not None]
    out += [WatchSet(n, "set", f, sim.tolerance) for n, f in sim.sets.items()]
    return out, goal
