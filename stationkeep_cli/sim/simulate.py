"""Numerical simulation of a spec's hybrid program (no I/O).  Simulation proves nothing.

The loop of guarded ODEs is run deterministically: the current mode flows (scipy's
``solve_ivp``, DOP853) until one of its domain's atoms is crossed outwards (an event, located by
root finding); then a mode whose domain holds there and whose flow stays inside is chosen (the
current one first).  When two modes meet on a switching surface sigma = 0 and each one's flow
leaves its own domain (L_A sigma < 0 < L_B sigma), the trajectory *slides*: it follows the
Filippov field  lambda*f_A + (1 - lambda)*f_B  with  lambda = L_B/(L_B - L_A),  which keeps
sigma constant, until one of the Lie derivatives changes sign.  Short alternating segments are
counted, and more than ``chatter`` of them in a row stop the run as *chattering* (never an
endless loop).

Angles whose range is one period (phi in [0, 2*pi)) and that no field depends on are wrapped.
A variable beyond ``blowup`` stops the run (finite-time blow-up: the polar model's e = 1/d at
d -> 0).  With a ``cartesian:`` block the same program can run in (x, y, theta): the control is
computed from the model's state (``to_model``), which crosses the polar singularity d = 0.

Membership of the watched sets (regions, invariants, goal) is read off the samples with a
tolerance ``tol`` (``WatchSet.tol``, the spec's ``simulation.tolerance``): see ``WatchSet``.  The
levels where that reading flips (an atom's expression at +-tol) are non-terminal events, so entry
and exit times are exact up to the integrator's tolerance, and two sets that share a boundary
(R1: phi < pi/4, R2: pi/4 <= phi) hand over at one and the same time.

One piece (about 1000 lines): the event loop, sliding, the automaton's jumps and the segment integrator share the simulator's state.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Mapping, Sequence

import numpy as np
import sympy
from scipy.integrate import solve_ivp

from .jumps import compile_transitions, initial_mode, zeno_message
from .numeric import CompiledFormula, CompiledTerm, CompiledVector, constant_values
from ..spec.formula import to_infix

__all__ = ["SimOptions", "Event", "Trajectory", "Simulator", "PolarMap", "CartesianMap",
           "WatchSet"]


@dataclass(frozen=True)
class SimOptions:
    until: float = 40.0
    max_step: float = 0.2        # the integrator's largest step: no atom crossing is missed
    dt: float | None = None      # spacing of the output samples (default: until/2000, <= 0.02)
    tol: float = 1e-7            # slack of domain, invariant and target tests
    strict_tol: float = 1e-10    # a strict comparison must hold by more than this
    rtol: float = 1e-10
    atol: float = 1e-12
    lookahead: float = 1e-6      # step used to decide whether a flow stays in its domain
    blowup: float = 1e6          # |a variable| beyond this is a finite-time blow-up
    max_segments: int = 5000     # hard bound on the number of continuous segments
    chatter: int = 50            # this many segments in a row shorter than chatter_dt, or this
    chatter_dt: float = 1e-6     # many switches within chatter_window: chattering (the run stops)
    chatter_window: float = 1e-3
    zeno: int = 50               # this many jumps of a transition within zeno_window: a Zeno
    zeno_window: float = 1e-3    # run (the run is cut)

    def sample_dt(self) -> float:
        return self.dt if self.dt else min(0.02, self.until / 2000.0)


@dataclass(frozen=True)
class Event:
    t: float
    kind: str      # start switch sliding-start sliding-end jump wrap blow-up blocked chattering end
    detail: str
    state: Mapping[str, float]

    def to_json(self) -> dict:
        return {"t": self.t, "kind": self.kind, "detail": self.detail,
                "state": {k: _num(v) for k, v in self.state.items()}}


def _num(v: float):
    return v if math.isfinite(v) else str(v)


@dataclass(frozen=True)
class WatchSet:
    """A set whose visits are reported: kind is region, invariant, goal or set.

    Membership is read with the tolerance ``tol``, relative to the size S of each comparison
    (the sum of the absolute values of its expression's terms: float noise is proportional to
    it; S >= 1 for invariants), the same way in every coordinate system:

    * regions, goal, sets: a non-strict comparison (<=, =) holds up to tol (|e| <= tol for
      e = 0), a strict one (<, !=) must hold by more than tol.  The reading of a set's
      complement is the complement of its reading, so sets that share a boundary never overlap
      and leave no gap, and a trajectory that runs along the boundary of a closed set (a level
      set V = c of the turn mode, computed to within float noise) is inside it, in either
      coordinates.
    * invariants: every comparison holds up to tol (an invariant is *left* only where it fails
      by more than tol: float noise on its boundary is not a refutation).
    """
    name: str
    kind: str
    formula: sympy.Basic
    tol: float = 0.0

    @property
    def floor(self) -> float:
        """The smallest scale of the tolerance (see ``Simulator``): 1 for invariants (at least
        tol absolute: leaving one is a refutation), 0 for the others (relative only)."""
        return 1.0 if self.kind == "invariant" else 0.0

    @property
    def strict_tol(self):
        """The ``strict_tol`` of ``CompiledFormula.holds`` for this reading."""
        return None if self.kind == "invariant" else self.tol

    def levels(self, rel: str) -> list:
        """The values c of an atom's expression where its reading flips (events e - c)."""
        tol = self.tol
        if tol == 0:
            return [0.0]
        relaxed = self.strict_tol is None
        if rel == "<=":
            return [tol]
        if rel == "<":
            return [tol] if relaxed else [-tol]
        if rel == "=":
            return [-tol, tol]
        return [] if relaxed else [-tol, tol]      # != : always true when relaxed


@dataclass
class Trajectory:
    coordinates: str                 # "model" (the model's own state) or "cartesian"
    names: tuple                     # integrated variables
    model_names: tuple
    t: np.ndarray
    y: np.ndarray                    # samples x names
    m: np.ndarray                    # samples x model_names
    mode: list                       # per sample: a mode name or "sliding(A|B)"
    events: list
    sliding: list                    # dicts: t0, t1, surface, modes, from, to
    status: str                      # until | stopped | blow-up | blocked | chattering | stuck
    message: str
    switches: int
    seconds: float
    visits: dict = field(default_factory=dict)      # watch name -> [[t_in, t_out or None]]
    watch_kinds: dict = field(default_factory=dict)
    watch_tols: dict = field(default_factory=dict)    # watch name -> its membership tolerance
    coherence_drift: float = 0.0
    start: dict = field(default_factory=dict)
    hybrid: bool = False             # the spec has transitions (an automaton)
    jumps: int = 0                   # transitions taken (the report's "jump" events)
    jump_points: list = field(default_factory=list)   # dicts: t, transition, from, to, before, after

    @property
    def t_end(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0

    def column(self, name: str) -> np.ndarray:
        if name in self.names:
            return self.y[:, self.names.index(name)]
        return self.m[:, self.model_names.index(name)]

    def first_time(self, name: str):
        v = self.visits.get(name) or []
        return v[0][0] if v else None

    def final_state(self) -> dict:
        out = {n: float(x) for n, x in zip(self.model_names, self.m[-1])}
        if self.coordinates == "cartesian":
            out.update({n: float(x) for n, x in zip(self.names, self.y[-1])})
        return out

    def rows(self):
        """(header, rows) for a CSV: t, mode, the integrated variables, then the model's."""
        extra = [n for n in self.model_names if n not in self.names]
        header = ["t", "mode", *self.names, *extra]
        idx = [self.model_names.index(n) for n in extra]
        rows = []
        for i in range(len(self.t)):
            rows.append([f"{self.t[i]:.9g}", self.mode[i],
                         *[f"{x:.12g}" for x in self.y[i]],
                         *[f"{self.m[i, j]:.12g}" for j in idx]])
        return header, rows

    def summary_json(self) -> dict:
        return {"coordinates": self.coordinates, "status": self.status, "message": self.message,
                "t_end": self.t_end, "switches": self.switches, "seconds": round(self.seconds, 6),
                "start": {k: _num(v) for k, v in self.start.items()},
                "final": {k: _num(v) for k, v in self.final_state().items()},
                "events": [e.to_json() for e in self.events],
                "sliding": self.sliding,
                "visits": {k: {"kind": self.watch_kinds.get(k), "intervals": v,
                               "tolerance": self.watch_tols.get(k)}
                           for k, v in self.visits.items()},
                "coherence_drift": self.coherence_drift,
                **({"jumps": self.jumps, "jump_points": self.jump_points} if self.hybrid else {})}

    def to_json(self) -> dict:
        out = self.summary_json()
        out["samples"] = {"t": [float(x) for x in self.t], "mode": list(self.mode),
                          **{n: [_num(float(x)) for x in self.y[:, i]]
                             for i, n in enumerate(self.names)},
                          **{n: [_num(float(x)) for x in self.m[:, i]]
                             for i, n in enumerate(self.model_names) if n not in self.names}}
        return out


# ---------------------------------------------------------------------------------------------
# coordinates

class PolarMap:
    """The model's own state (the polynomial abstraction) is integrated: "model" coordinates
    (polar ones for the station-keeping spec, whatever the spec's variables are otherwise)."""

    coordinates = "model"

    def __init__(self, model):
        self.model = model
        self.names = tuple(v.name for v in model.variables)
        consts = constant_values(model)
        self._fields = {name: CompiledVector([mode.field[x] for x in model.state],
                                             model.state, consts)
                        for name, mode in model.modes.items()}

    def to_model(self, y):
        return y

    def from_model(self, m):
        return np.asarray(m, dtype=float)

    def model_field(self, mode, m):
        return self._fields[mode.name].scalar(*m)

    def field(self, mode, y):
        return self.model_field(mode, y)

    def output(self, y):
        return y


class CartesianMap:
    """(x, y, theta) integrated; the model's state read through ``to_model``."""

    coordinates = "cartesian"

    def __init__(self, model, cs):
        self.model = model
        self.cs = cs
        self.names = cs.names
        consts = constant_values(model)
        cart = list(cs.symbols)
        order = [v for v in model.variables if v.name in cs.to_model]
        self._to = [(model.variables.index(v), CompiledTerm(cs.to_model[v.name], cart, consts))
                    for v in order]
        idx = {v.name: i for i, v in enumerate(model.variables)}
        self._recover = [(idx[a], idx[c], idx[s], float(model.variable(a).range[0]),
                          float(model.variable(a).range[1] - model.variable(a).range[0]))
                         for a, (c, s) in cs.recover.items()]
        self._from = CompiledVector([cs.from_model[n] for n in cs.names], model.state, consts)
        ctrl = list(model.controls)
        self._dyn = CompiledVector([cs.dynamics[s] for s in cs.symbols], cart + ctrl, consts)
        self._ctrl = {name: CompiledVector([mode.control.get(c, sympy.nan) for c in ctrl],
                                           model.state, consts)
                      for name, mode in model.modes.items()}
        self._polar = PolarMap(model)
        self._nctrl = len(ctrl)
        self._cache_key = None
        self._cache_val = None

    def to_model(self, c):
        key = tuple(float(x) for x in c)
        if key == self._cache_key:
            return self._cache_val
        m = np.full(len(self.model.variables), np.nan)
        for i, term in self._to:
            m[i] = term.scalar(*key)
        for ia, ic, isn, lo, period in self._recover:
            a = math.atan2(m[isn], m[ic]) if math.isfinite(m[isn] + m[ic]) else math.nan
            if math.isfinite(a):
                a = (a - lo) % period + lo
                # rounding noise of the coordinate change (sin(pi) = 1.2e-16) is not an angle
                if a >= lo + period * (1 - 1e-12) or a <= lo + period * 1e-12:
                    a = lo
            m[ia] = a
        self._cache_key, self._cache_val = key, m
        return m

    def from_model(self, m):
        return self.output(self._from.scalar(*m))      # angles wrapped into their ranges

    def model_field(self, mode, m):
        return self._polar.model_field(mode, m)

    def controls(self, mode, c):
        if not self._nctrl:
            return []
        return list(self._ctrl[mode.name].scalar(*self.to_model(c)))

    def field(self, mode, c):
        return self._dyn.scalar(*c, *self.controls(mode, c))

    def output(self, c):
        c = np.array(c, dtype=float)
        for i, n in enumerate(self.names):
            rng = self.cs.ranges.get(n)
            if rng is not None:
                lo, period = float(rng[0]), float(rng[1] - rng[0])
                c[i] = (c[i] - lo) % period + lo
        return c


# ---------------------------------------------------------------------------------------------

_EPS_EVENT = 1e-12    # a domain atom's exit is detected this far past its surface
_TAU_SLIDING = 1e-2   # sliding keeps sigma on its surface: d sigma/dt = -sigma/tau


def _size(expr):
    """The size of a comparison's expression: the sum of its terms' absolute values (its
    rounding error is proportional to it)."""
    return sympy.Add(*[sympy.Abs(t) for t in sympy.Add.make_args(sympy.expand(expr))])


@np.errstate(all="ignore")
def _scale(size, floor: float):
    """max(size, floor), and 1 where that is 0 or not finite."""
    s = np.fmax(size, floor)
    return np.where(np.isfinite(s) & (s > 0), s, 1.0)


def _label(cur) -> str:
    return cur if isinstance(cur, str) else f"sliding({cur[1]}|{cur[2]})"


class _Stop(Exception):
    def __init__(self, status, message):
        super().__init__(message)
        self.status = status
        self.message = message


@dataclass
class _Run:
    """The mutable record of one run: where it is, its samples, events and counters."""

    t: float
    y: np.ndarray
    current: object = None      # a mode name, or ("sliding", A, B, ia, ib)
    T: list = field(default_factory=list)
    Y: list = field(default_factory=list)
    labels: list = field(default_factory=list)
    crossings: list = field(default_factory=list)   # (t, watch atom index; -1: an angle wrapped)
    events: list = field(default_factory=list)
    sliding: list = field(default_factory=list)
    switches: int = 0
    short: int = 0
    segments: int = 0
    recent: list = field(default_factory=list)      # times of the last switches (chattering)
    jump_times: list = field(default_factory=list)  # times of the transitions taken (Zeno)
    jump_points: list = field(default_factory=list)


def _sample_times(t0: float, opts: SimOptions) -> np.ndarray:
    """The output grid after t0 (multiples of the sample spacing), closed by the horizon."""
    dt = opts.sample_dt()
    k0 = math.floor(t0 / dt) + 1
    grid = np.arange(k0, math.ceil(opts.until / dt) + 1) * dt
    grid = grid[(grid > t0) & (grid < opts.until)]
    return np.append(grid, opts.until)


def _record_samples(sol, sol_t, sol_y, nterm, lab, T, Y, labels, crossings) -> None:
    """Append a segment's samples and its watched-set crossings (non-terminal events)."""
    for tt, yy in zip(sol_t, sol_y.T):
        T.append(float(tt))
        Y.append(np.array(yy))
        labels.append(lab)
    for j, (te, ye) in enumerate(zip(sol.t_events[nterm:], sol.y_events[nterm:])):
        for tt, yy in zip(te, ye):
            T.append(float(tt))
            Y.append(np.array(yy))
            labels.append(lab)
            crossings.append((float(tt), j))


@np.errstate(all="ignore")
def _rk4(f, y, h):
    k1 = f(y)
    k2 = f(y + h / 2 * k1)
    k3 = f(y + h / 2 * k2)
    k4 = f(y + h * k3)
    return y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


class Simulator:
    """Compiled once per model (and choice of modes / domain), run from many starts."""

    def __init__(self, model, *, coordinates: str = "model", cartesian=None,
                 modes: Sequence[str] | None = None, domain: sympy.Basic | None = None,
                 watch: Sequence[WatchSet] = (), options: SimOptions = SimOptions()):
        self.model = model
        self.options = options
        if coordinates == "cartesian":
            if cartesian is None:
                raise ValueError("cartesian coordinates need the spec's cartesian block")
            self.map = CartesianMap(model, cartesian)
        else:
            self.map = PolarMap(model)
        consts = constant_values(model)
        self.modes = [model.modes[n] for n in (modes or list(model.modes))]
        self.domains = {m.name: CompiledFormula(domain if domain is not None else m.domain,
                                                model.state, consts) for m in self.modes}
        state = list(model.state)
        self._grads = {}
        for m in self.modes:
            dom = self.domains[m.name]
            self._grads[m.name] = [CompiledVector([sympy.diff(a.expr, x) for x in state], state)
                                   for a in dom.atoms]
        self.watch = list(watch)
        self._watch_f = [CompiledFormula(w.formula, model.state, consts) for w in self.watch]
        # each atom e REL 0 is read as e/S REL 0 up to tol, S the size of e's terms
        self._watch_scales = [[CompiledTerm(_size(a.expr), model.state) for a in f.atoms]
                              for f in self._watch_f]
        # the distinct levels where a watched set's reading flips (e = c*S), as non-terminal
        # events; e = c*S and -e = -c*S are one event
        seen: dict = {}
        self._watch_atoms: list = []     # (watch index, atom index, level c)
        self._watch_levels = []          # per watched set: the indices of its events
        for wi, (w, f) in enumerate(zip(self.watch, self._watch_f)):
            mine = set()
            for ai, a in enumerate(f.atoms):
                for c in w.levels(a.rel):
                    key = (sympy.srepr(a.expr), c, w.floor)
                    neg = (sympy.srepr(-a.expr), -c, w.floor)
                    j = seen.get(key, seen.get(neg))
                    if j is None:
                        j = seen[key] = len(seen)
                        self._watch_atoms.append((wi, ai, c))
                    mine.add(j)
            self._watch_levels.append(mine)
        self._coh = CompiledFormula(model.coherence, model.state, consts)
        # an automaton (transitions with guards and resets) unless the run is restricted to some
        # modes or a domain (a reachability lemma's single flow)
        self.hybrid = bool(getattr(model, "has_transitions", False)) and modes is None \
            and domain is None
        if self.hybrid and self.map.coordinates != "model":
            raise ValueError("a spec with transitions is simulated in the model's own coordinates "
                             "(not --cartesian)")
        self._jumps = compile_transitions(model) if self.hybrid else {}
        # angles: wrapped when the range is one period and no field depends on the angle
        self._wrap = []
        if self.map.coordinates == "model":
            free = set().union(*[e.free_symbols for m in self.modes for e in m.field.values()])
            for i, v in enumerate(model.variables):
                if v.range is None:
                    continue
                lo, hi = v.range[0], v.range[1]
                periodic = sympy.simplify(hi - lo - 2 * sympy.pi) == 0 and v.symbol not in free
                self._wrap.append((i, float(lo), float(hi), periodic, v.name))

    # -- pieces ------------------------------------------------------------------------------
    def _margin(self, name, m) -> float:
        return float(self.domains[name].margin(*m))

    def _inside(self, name, m) -> bool:
        """The mode's domain holds at m: closed comparisons up to tol, strict ones by more than
        float noise (dL: a segment must satisfy its domain at its first and last state, so an
        open domain cannot be entered on its boundary)."""
        return bool(self.domains[name].holds(*m, tol=self.options.tol,
                                              strict_tol=self.options.strict_tol))

    def _lie(self, mode, atom_i, m, of=None) -> float:
        """d/dt of the atom_i-th domain atom's expression of mode ``of`` (default: ``mode``)
        along ``mode``'s field, at the model state m."""
        grad = self._grads[(of or mode).name][atom_i]
        return float(grad.scalar(*m) @ self.map.model_field(mode, m))

    def _can_continue(self, mode, y) -> bool:
        m = self.map.to_model(y)
        if not self._inside(mode.name, m):
            return False
        m0 = self._margin(mode.name, m)
        y1 = _rk4(lambda z: self.map.field(mode, z), np.asarray(y, float), self.options.lookahead)
        m1 = self._margin(mode.name, self.map.to_model(y1))
        return bool(m1 > 0 or m1 >= m0)

    def _active_exit(self, mode, m):
        """The atoms of the mode's domain on whose boundary m lies and which its flow leaves."""
        dom = self.domains[mode.name]
        out = []
        for i, a in enumerate(dom.atoms):
            if a.rel not in ("<", "<="):
                continue
            v = dom.atom_scalar(i, *m)
            if abs(v) <= max(self.options.tol, 1e-9) * 10:
                lie = -self._lie(mode, i, m)          # derivative of the margin -expr
                if lie < 0:
                    out.append((i, lie))
        return out

    def _sliding(self, A, B, m):
        ea, eb = self._active_exit(A, m), self._active_exit(B, m)
        if len(ea) != 1 or len(eb) != 1:
            return None
        ia, la = ea[0]
        ib, lb = eb[0]
        ga = self._grads[A.name][ia].scalar(*m)
        gb = self._grads[B.name][ib].scalar(*m)
        na, nb = np.linalg.norm(ga), np.linalg.norm(gb)
        if na == 0 or nb == 0 or ga @ gb > -0.999 * na * nb:
            return None                               # not the two sides of one surface
        return ia, ib

    def _lam(self, A, B, ia, m):
        """sigma = margin of A's atom (inside A: sigma >= 0); L_X = d sigma/dt along f_X.
        Filippov's lambda makes lambda*L_A + (1 - lambda)*L_B = -sigma/tau: zero on the surface,
        and a drift of the integration off it decays (equivalent control, stabilised)."""
        la = -self._lie(A, ia, m)
        lb = -self._lie(B, ia, m, of=A)
        sigma = float(self.domains[A.name].atoms[ia].margin(
            self.domains[A.name].atom_scalar(ia, *m)))
        den = lb - la
        return la, lb, ((lb + sigma / _TAU_SLIDING) / den if den != 0 else 0.5)

    def _state(self, y) -> dict:
        m = self.map.to_model(y)
        out = {n: float(x) for n, x in zip(self.map.names, self.map.output(y))}
        if self.map.coordinates == "cartesian":
            out.update({v.name: float(x) for v, x in zip(self.model.variables, m)})
        return out

    # -- the run -------------------------------------------------------------------------------
    def run(self, start: Mapping[str, float], until: float | None = None) -> Trajectory:
        """Simulate from ``start`` (model state) to ``until`` (default: the options' horizon)."""
        opts = self.options if until is None else replace(self.options, until=float(until))
        clock = time.perf_counter()
        m0 = np.array([float(start[v.name]) for v in self.model.variables])
        y = self.map.from_model(m0)
        rec = _Run(t=0.0, y=y, events=[Event(0.0, "start", "", self._state(y))])
        status, message = "until", f"reached t={opts.until:g}"
        try:
            while rec.t < opts.until - 1e-12:
                self._step(rec, opts)
        except _Stop as stop:
            status, message = stop.status, stop.message
            rec.events.append(Event(rec.t, stop.status, stop.message, self._state(rec.y)))
        if status == "until":
            rec.events.append(Event(rec.t, "end", message, self._state(rec.y)))
        return self._trajectory(rec, start, status, message, clock)

    def _step(self, rec: _Run, opts: SimOptions) -> None:
        """One continuous segment: choose how to go on, record the change, flow, check the end."""
        if self.hybrid:
            return self._hybrid_step(rec, opts)
        rec.segments += 1
        if rec.segments > opts.max_segments:
            raise _Stop("stuck", f"more than {opts.max_segments} continuous segments "
                                 f"by t={rec.t:.6g}")
        nxt = self._choose(rec.t, rec.y, rec.current, rec.events)
        if nxt is None:
            raise _Stop("blocked", self._blocked_message(rec.t, rec.y))
        if nxt[0] == "jump":
            _, rec.t, rec.y, nxt = nxt
            nxt = ("mode", nxt)
        kind = nxt[0]
        nxt = nxt[1] if kind == "mode" else nxt
        self._enter(rec, nxt, opts)
        rec.current = nxt
        t0 = rec.t
        rec.t, rec.y, why = self._segment(rec.current, rec.t, rec.y, opts, rec.T, rec.Y,
                                          rec.labels, rec.crossings)
        self._end_segment(rec, t0, why, opts)

    # -- transitions (sim/jumps.py) -------------------------------------------------------------
    def _hybrid_step(self, rec: _Run, opts: SimOptions) -> None:
        """The automaton: start in the initial mode, take an enabled transition at once, else
        flow until a guard becomes true (the jump) or the domain ends (blocked)."""
        rec.segments += 1
        if rec.segments > opts.max_segments:
            raise _Stop("stuck", f"more than {opts.max_segments} continuous segments "
                                 f"by t={rec.t:.6g}")
        if rec.current is None:
            m = self.map.to_model(rec.y)
            first = initial_mode(self.model, lambda n: self._inside(n, m))
            if first is None:
                raise _Stop("blocked", self._blocked_message(rec.t, rec.y))
            self._enter(rec, first, opts)
            rec.current = first
        m = self.map.to_model(rec.y)
        ready = next((j for j in self._jumps.get(rec.current, ())
                      if j.enabled(m, opts.tol, opts.strict_tol)), None)
        if ready is not None:
            return self._take_jump(rec, ready, opts)
        mode = self.model.modes[rec.current]
        if not self._can_continue(mode, rec.y):
            raise _Stop("blocked", self._stuck_message(rec))
        t0 = rec.t
        rec.t, rec.y, why = self._segment(rec.current, rec.t, rec.y, opts, rec.T, rec.Y,
                                          rec.labels, rec.crossings)
        if isinstance(why, tuple):
            jump = self._jumps[rec.current][why[1]]
            if why[0] == "jump" or (why[0] == "guard-surface" and jump.enabled(
                    self.map.to_model(rec.y), opts.tol, opts.strict_tol)):
                return self._take_jump(rec, jump, opts)
            return None        # an equation of a guard crossed (guard false) or re-armed
        if why in ("blow-up", "left-range", "failed"):
            self._end_segment(rec, t0, why, opts)

    def _take_jump(self, rec: _Run, jump, opts: SimOptions) -> None:
        """Apply a transition's reset at the current time, record it, and cut a Zeno run."""
        before = np.asarray(self.map.to_model(rec.y), dtype=float)
        after = jump.apply(before)
        t = rec.t          # the state before the jump is the last sample already
        rec.y = self.map.from_model(after)
        rec.current = jump.target
        rec.T.append(t)
        rec.Y.append(np.array(rec.y))
        rec.labels.append(jump.target)
        names = [v.name for v in self.model.variables]
        rec.jump_times.append(t)
        rec.jump_points.append({"t": t, "transition": jump.text, "from": jump.source,
                                "to": jump.target,
                                "before": {n: _num(float(x)) for n, x in zip(names, before)},
                                "after": {n: _num(float(x)) for n, x in zip(names, after)}})
        rec.events.append(Event(t, "jump", jump.detail(before, after), self._state(rec.y)))
        zeno = zeno_message(rec.jump_times, opts.zeno, opts.zeno_window)
        if zeno is not None:
            raise _Stop("zeno", zeno)

    def _stuck_message(self, rec: _Run) -> str:
        """Why an automaton's run cannot go on: its mode's flow leaves the domain and no
        transition is enabled."""
        m = self.map.to_model(rec.y)
        name = rec.current
        failing = self.domains[name].failing(*m, tol=self.options.tol,
                                             strict_tol=self.options.strict_tol)
        why = (f"{failing[0]} fails" if failing else "its flow leaves its domain")
        tol, strict = self.options.tol, self.options.strict_tol
        guards = [f"{j.source} -> {j.target}: "
                  + " & ".join(j.guard.failing(*m, tol=tol, strict_tol=strict) or ["?"])
                  + " fails" for j in self._jumps.get(name, ())]
        return (f"no transition is enabled and mode {name} cannot flow at t={rec.t:.6g} "
                f"({why}" + (f"; {'; '.join(guards)}" if guards else "; it has no transitions")
                + ")")

    def _enter(self, rec: _Run, nxt, opts: SimOptions) -> None:
        """Record the start, a switch or the start of a sliding motion (chattering stops)."""
        t, y, current = rec.t, rec.y, rec.current
        if current is None:
            rec.events[0] = Event(0.0, "start", f"in {_label(nxt)}", rec.events[0].state)
            rec.T.append(0.0)
            rec.Y.append(np.array(y))
            rec.labels.append(_label(nxt))
        elif _label(nxt) != _label(current):
            rec.recent = (rec.recent + [t])[-opts.chatter:]
            if len(rec.recent) == opts.chatter and t - rec.recent[0] < opts.chatter_window:
                raise _Stop("chattering",
                            f"{opts.chatter} switches within {t - rec.recent[0]:.3g} time "
                            f"units by t={t:.6g} ({_label(current)} / {_label(nxt)}): "
                            f"chattering on a switching surface, not a sliding motion "
                            f"skverify can follow")
            if not isinstance(nxt, str):
                _, A, B, ia, _ib = nxt
                surf = self.domains[A].atoms[ia].surface
                rec.events.append(Event(t, "sliding-start",
                                        f"sliding on {surf} between {A} and {B}",
                                        self._state(y)))
                rec.sliding.append({"t0": t, "t1": None, "surface": surf, "modes": [A, B],
                                    "from": self._state(y), "to": None})
            else:
                rec.switches += 1         # the count of the report's "switch" events
                rec.events.append(Event(t, "switch", f"{_label(current)} -> {nxt}",
                                        self._state(y)))

    def _end_segment(self, rec: _Run, t0: float, why: str, opts: SimOptions) -> None:
        """Record the end of a sliding motion; stop on chattering or a terminal reason."""
        t, y, current = rec.t, rec.y, rec.current
        if not isinstance(current, str) and why not in ("wrap",):
            rec.sliding[-1]["t1"] = t
            rec.sliding[-1]["to"] = self._state(y)
            rec.events.append(Event(t, "sliding-end", why, self._state(y)))
        if t - t0 < opts.chatter_dt and why not in ("wrap", "until"):
            rec.short += 1
            if rec.short > opts.chatter:
                raise _Stop("chattering",
                            f"{rec.short} segments shorter than {opts.chatter_dt:g} in a row "
                            f"at t={t:.6g} (last in {_label(current)}): chattering on a "
                            f"switching surface that is not a sliding surface of two "
                            f"modes")
        else:
            rec.short = 0
        if why == "blow-up":
            raise _Stop("blow-up", self._blowup_message(t, y))
        if why == "left-range":
            raise _Stop("stopped", f"an angle left its range at t={t:.6g}")
        if why == "failed":
            raise _Stop("failed", f"the integrator failed at t={t:.6g}")

    def _trajectory(self, rec: _Run, start, status, message, clock) -> Trajectory:
        """The run's samples in time order, its visits of the watched sets and its drift."""
        T, Y, labels = rec.T, rec.Y, rec.labels
        if not T:                       # a horizon of 0: the start is the whole trajectory
            T.append(0.0)
            Y.append(np.array(rec.y))
            labels.append("-")
        Tn = np.array(T)
        order = np.argsort(Tn, kind="stable")
        Tn = Tn[order]
        Yn = np.array([self.map.output(Y[i]) for i in order])
        Mn = np.array([self.map.to_model(Y[i]) for i in order])
        modes = [labels[i] for i in order]
        traj = Trajectory(self.map.coordinates, tuple(self.map.names),
                          tuple(v.name for v in self.model.variables), Tn, Yn, Mn, modes,
                          rec.events, rec.sliding, status, message, rec.switches,
                          time.perf_counter() - clock, start=dict(start), hybrid=self.hybrid,
                          jumps=len(rec.jump_times), jump_points=rec.jump_points)
        self._visits(traj, rec.crossings)
        traj.coherence_drift = self._drift(Mn)
        return traj

    def _choose(self, t, y, prev, events):
        """("mode", name) | ("sliding", A, B, ia, ib) | ("jump", t, y, name) | None."""
        m = self.map.to_model(y)
        inside = [md for md in self.modes if self._inside(md.name, m)]
        pname = prev if isinstance(prev, str) else (prev[1] if prev else None)
        order = sorted(inside, key=lambda md: md.name != pname)
        for md in order:
            if self._can_continue(md, y):
                return ("mode", md.name)
        for i, A in enumerate(order):
            for B in order[i + 1:]:
                for X, Z in ((A, B), (B, A)):
                    sl = self._sliding(X, Z, m)
                    if sl is not None:
                        la, lb, _ = self._lam(X, Z, sl[0], m)
                        if la < 0 < lb:
                            return ("sliding", X.name, Z.name, sl[0], sl[1])
        # a discontinuity of the model's state (d = 0 in Cartesian coordinates): step over it
        if pname is not None:
            mode = self.model.modes[pname]
            h = 10 * self.options.lookahead
            y2 = _rk4(lambda z: self.map.field(mode, z), np.asarray(y, float), h)
            m2 = self.map.to_model(y2)
            before = {v.name: float(x) for v, x in zip(self.model.variables, m)}
            after = {v.name: float(x) for v, x in zip(self.model.variables, m2)}
            jumped = [k for k in before if not abs(before[k] - after[k]) <= 1e-3]
            for md in self.modes if jumped else ():   # only across a jump of the model's state
                if self._inside(md.name, m2) and self._can_continue(md, y2):
                    events.append(Event(t, "jump",
                                        "the model's state jumps across a singularity: "
                                        + ", ".join(f"{k} {before[k]:.6g} -> {after[k]:.6g}"
                                                    for k in jumped), self._state(y2)))
                    return ("jump", t + h, y2, md.name)
        return None

    def _blocked_message(self, t, y):
        m = self.map.to_model(y)
        parts = []
        for md in self.modes:
            failing = self.domains[md.name].failing(*m, tol=self.options.tol,
                                                    strict_tol=self.options.strict_tol)
            parts.append(f"{md.name}: " + (f"{failing[0]} fails" if failing
                                           else "its flow leaves its domain"))
        return f"no mode can flow at t={t:.6g} ({'; '.join(parts)})"

    def _blowup_message(self, t, y):
        st = self._state(y)
        big = max(st, key=lambda k: abs(st[k]) if math.isfinite(st[k]) else math.inf)
        msg = (f"finite-time blow-up: |{big}| reached {abs(st[big]):.3g} at t={t:.6g}")
        if self.map.coordinates == "model":
            small = [v.name for v in self.model.variables
                     if v.range is None and abs(st.get(v.name, 1.0)) < 1e-4]
            if small:
                msg += f" ({', '.join(small)} -> 0: the polar model's singularity; " \
                       f"simulate with --cartesian to cross it)"
        return msg

    def _segment(self, current, t0, y0, opts, T, Y, labels, crossings):
        """Flow one mode (or slide) from t0 until a terminal event or the horizon."""
        if isinstance(current, str):
            rhs, terms = self._mode_flow(current, opts, y0)
        else:
            rhs, terms = self._sliding_flow(current)
        for i, lo, hi, periodic, vname in self._wrap:
            terms.append(("wrap" if periodic else "left-range",
                          self._coord_event(i, hi), 1))
            # below the range only once strictly below (an angle that stays at lo is in range)
            terms.append(("wrap" if periodic else "left-range",
                          self._coord_event(i, lo - 1e-12 * (hi - lo)), -1))
        terms.append(("blow-up", self._blowup_event(), -1))
        events, watch = self._event_functions(terms)
        # a sliding field is only Lipschitz where lambda is clipped: shorter steps keep its
        # dense output (event location) accurate
        max_step = opts.max_step if isinstance(current, str) else min(opts.max_step, 0.05)
        sol = solve_ivp(rhs, (t0, opts.until), np.asarray(y0, float), method="DOP853",
                        t_eval=_sample_times(t0, opts), events=events + watch, rtol=opts.rtol,
                        atol=opts.atol, max_step=max_step)
        lab = _label(current)
        sol_t = np.asarray(sol.t, dtype=float).ravel()
        sol_y = np.asarray(sol.y, dtype=float).reshape(len(y0), -1) if sol_t.size else \
            np.zeros((len(y0), 0))
        nterm = len(events)
        _record_samples(sol, sol_t, sol_y, nterm, lab, T, Y, labels, crossings)
        if sol.status == -1:
            return (float(sol_t[-1]) if sol_t.size else t0), \
                (sol_y[:, -1] if sol_t.size else y0), "failed"
        if sol.status == 1:
            return self._terminal_stop(sol, terms, nterm, lab, T, Y, labels, crossings)
        return opts.until, np.array(sol_y[:, -1]), "until"

    def _mode_flow(self, current, opts, y0=None):
        """A mode's field and its terminal events: each domain atom crossed outwards."""
        tmap = self.map
        mode = self.model.modes[current]
        rhs = lambda t, z: tmap.field(mode, z)   # noqa: E731
        dom = self.domains[current]
        terms = [(f"leaves the domain of {current} ({a.text})",
                  self._margin_event(dom, i, shift), -1)
                 for i, a in enumerate(dom.atoms) if a.rel != "="
                 # the crossing (just past it: an atom that is 0 at the start would
                 # otherwise be "crossed" at the start) and tol beyond (a start just outside)
                 for shift in (_EPS_EVENT, opts.tol)]
        if self._jumps.get(current):
            terms += self._guard_terms(current, opts, self.map.to_model(y0))
        return rhs, terms

    def _guard_terms(self, current, opts, m0):
        """The events of a mode's guards: the guard's relaxed margin crossing 0 upwards (the
        jump); and, for each equation e = 0 of a guard (whose margin tol - |e| may rise and
        fall within one step), e crossing 0 when the run starts off the surface (then the
        whole guard is tested), else |e| leaving 2*tol (the crossing is watched again)."""
        terms = []
        tmap, tol = self.map, opts.tol
        for jump in self._jumps[current]:
            terms.append((("jump", jump.index), self._guard_event(jump, opts), 1))
            for i in jump.equalities:
                e0 = jump.guard.atom_scalar(i, *m0)
                if abs(e0) > tol:
                    terms.append((("guard-surface", jump.index),
                                  self._atom_event(jump.guard, i, 0.0), 0))
                else:
                    terms.append((("re-arm", jump.index),
                                  self._atom_event(jump.guard, i, 2 * tol, square=True), 1))
        return terms

    def _atom_event(self, formula, i, level: float, square: bool = False):
        tmap = self.map

        def ev(t, z):
            v = formula.atom_scalar(i, *tmap.to_model(z))
            return v * v - level * level if square else v - level
        return ev

    def _sliding_flow(self, current):
        """The Filippov field of a sliding motion and its terminal events: a side no longer
        leaves its domain, or another domain atom is crossed outwards."""
        tmap = self.map
        _, A, B, ia, ib = current
        MA, MB = self.model.modes[A], self.model.modes[B]

        def rhs(t, z):
            m = tmap.to_model(z)
            la, lb, lam = self._lam(MA, MB, ia, m)
            lam = min(1.0, max(0.0, lam))
            return lam * tmap.field(MA, z) + (1 - lam) * tmap.field(MB, z)
        terms = [(f"{A} no longer leaves its domain", self._lie_event(MA, MB, ia, 0), 1),
                 (f"{B} no longer leaves its domain", self._lie_event(MA, MB, ia, 1), -1)]
        for name in (A, B):
            dom = self.domains[name]
            for i, a in enumerate(dom.atoms):
                if a.rel != "=" and (name, i) not in ((A, ia), (B, ib)):
                    terms.append((f"leaves the domain of {name} ({a.text})",
                                  self._margin_event(dom, i, _EPS_EVENT), -1))
        return rhs, terms

    def _event_functions(self, terms):
        """The terminal events of ``terms`` and the non-terminal events of the watched sets."""
        events = []
        for why, fn, direction in terms:
            fn.terminal = True
            fn.direction = direction
            events.append(fn)
        watch = []
        for wi, ai, c in self._watch_atoms:
            fn = self._watch_event(wi, ai, c)
            fn.terminal = False
            fn.direction = 0
            watch.append(fn)
        return events, watch

    def _terminal_stop(self, sol, terms, nterm, lab, T, Y, labels, crossings):
        """The first terminal event of a segment: its time, state and reason (a wrapped angle
        is moved by one period, the copy a new sample at the same time)."""
        hits = [(float(te[-1]), j) for j, te in enumerate(sol.t_events[:nterm]) if len(te)]
        t_stop = min(h[0] for h in hits)
        j = min((h for h in hits if h[0] == t_stop), key=lambda h: h[1])[1]
        y_stop = np.array(sol.y_events[j][-1])
        why = terms[j][0]
        T.append(t_stop)
        Y.append(y_stop)
        labels.append(lab)
        if why == "wrap":
            crossings.append((t_stop, -1))
            i, lo, hi = self._wrap_hit(y_stop)
            y_stop[i] += (lo - hi) if y_stop[i] >= (lo + hi) / 2 else (hi - lo)
            y_stop[i] = min(max(y_stop[i], lo), np.nextafter(hi, lo))
            # the wrapped copy is a new sample at the same time
            T.append(t_stop)
            Y.append(y_stop.copy())
            labels.append(lab)
        return t_stop, y_stop, why

    def _wrap_hit(self, y):
        best = None
        for i, lo, hi, periodic, _ in self._wrap:
            d = min(abs(y[i] - lo), abs(y[i] - hi))
            if best is None or d < best[0]:
                best = (d, i, lo, hi)
        return best[1], best[2], best[3]

    # event factories (closures; solve_ivp reads .terminal and .direction)
    def _margin_event(self, dom, i, shift: float = 0.0):
        atom = dom.atoms[i]
        tmap = self.map

        def ev(t, z):
            return float(atom.margin(dom.atom_scalar(i, *tmap.to_model(z)))) + shift
        return ev

    def _watch_event(self, wi, ai, c=0.0):
        f = self._watch_f[wi]
        size = self._watch_scales[wi][ai]
        floor = self.watch[wi].floor
        tmap = self.map

        def ev(t, z):
            m = tmap.to_model(z)
            return f.atom_scalar(ai, *m) - c * _scale(size.scalar(*m), floor)
        return ev

    def _guard_event(self, jump, opts):
        tmap, tol, strict = self.map, opts.tol, opts.strict_tol

        def ev(t, z):
            return jump.margin(tmap.to_model(z), tol, strict)
        return ev

    def _lie_event(self, MA, MB, ia, which):
        tmap = self.map

        def ev(t, z):
            la, lb, _ = self._lam(MA, MB, ia, tmap.to_model(z))
            return la if which == 0 else lb
        return ev

    def _coord_event(self, i, value):
        def ev(t, z):
            return z[i] - value
        return ev

    def _blowup_event(self):
        bound = self.options.blowup

        def ev(t, z):
            return bound - float(np.max(np.abs(z)))
        return ev

    # -- post-processing -----------------------------------------------------------------------
    def _visits(self, traj: Trajectory, crossings):
        cols = [traj.m[:, i] for i in range(traj.m.shape[1])]
        cross_t: dict[int, set] = {}
        wraps = {tt for tt, j in crossings if j < 0}
        for tt, j in crossings:
            if j >= 0:
                cross_t.setdefault(j, set()).add(tt)
        for wi, (w, f, mine) in enumerate(zip(self.watch, self._watch_f, self._watch_levels)):
            if len(traj.t):
                values = [v / _scale(sz(*cols), w.floor)
                          for v, sz in zip(f.atom_values(*cols), self._watch_scales[wi])]
                inside = np.asarray(f.holds(*cols, tol=w.tol, strict_tol=w.strict_tol,
                                            values=values), dtype=bool)
            else:
                inside = np.zeros(0, bool)
            exact = set(wraps)
            for j in mine:
                exact |= cross_t.get(j, set())
            intervals = []
            for i in range(len(traj.t)):
                if inside[i] and (i == 0 or not inside[i - 1]):
                    intervals.append([self._flip_time(traj.t, i, exact), None])
                elif not inside[i] and i > 0 and inside[i - 1]:
                    intervals[-1][1] = self._flip_time(traj.t, i, exact)
            traj.visits[w.name] = intervals
            traj.watch_kinds[w.name] = w.kind
            traj.watch_tols[w.name] = w.tol

    @staticmethod
    def _flip_time(t, i, exact):
        if i == 0:
            return 0.0
        if float(t[i]) in exact:
            return float(t[i])
        if float(t[i - 1]) in exact:
            return float(t[i - 1])
        return float(t[i])

    def _drift(self, M) -> float:
        worst = 0.0
        cols = [M[:, i] for i in range(M.shape[1])]
        for i, a in enumerate(self._coh.atoms):
            if a.rel == "=":
                v = np.abs(self._coh._terms[i](*cols))
                v = v[np.isfinite(v)]
                if v.size:
                    worst = max(worst, float(v.max()))
        return worst
