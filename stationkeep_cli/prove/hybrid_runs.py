"""Counterexample runs that jump (issue 13): flow in a mode until a transition's guard holds,
apply its reset, flow on in the target mode, ... until the postcondition fails.

A run is found in floating point (the polynomial closed form of each mode's flow, runs.py,
evaluated at a float state; its events are the real roots in ``t`` of the atoms of the domain,
the guards and the postcondition) and then *certified exactly* by two closed formulas that a
decision procedure must prove valid (:meth:`JumpingRun.conditions`):

* ``jumps``: each jump time is a root ``tau_k`` of an exact polynomial ``P_k(t)`` (its
  coefficients exact in the initial state and the earlier jump times) inside a rational interval
  ``(lo_k, hi_k)``, and ``P_k(lo_k) * P_k(hi_k) < 0`` for every admissible earlier jump time: a
  root exists there (intermediate values), so the facts ``P_k(tau_k) = 0 & lo_k < tau_k < hi_k``
  are satisfiable one after the other.  A jump inside an open cell of the guard is taken at a
  rational time (no root needed);
* ``run``: for every jump times satisfying those facts, each segment stays in its mode's domain
  on the whole of ``[0, duration]`` (``s_k`` universally quantified), the guard holds at its end,
  and the last segment violates the postcondition at a rational time.

So the jump times may be algebraic (``sqrt(2)`` for a ball dropped from ``h = 1`` with
``g = 1``) and the state after a jump is exact in them; nothing is rounded.  When the conditions
are not proved the run is evidence only ("violated in simulation"), never a verdict.

The search is depth first: in each segment the violation if there is one, else each jump in the
order of time, the earliest first (at most ``OPTIONS`` per segment, ``BUDGET`` segments per
initial state); the loop may also end right after a jump (a last segment of duration 0, no
flow, so no domain).  Only modes with a polynomial closed form (nilpotent / triangular fields
such as ``h' = v, v' = -g`` or a timer) are followed; a ``'*'`` reset takes the value 0 (any
value gives a run).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Generator, Mapping, Sequence

import sympy
from sympy.core.relational import Relational

from ..backends.base import Verdict
from ..maths.truth import truth
from ..obligation import Obligation, Provenance
from .invariance import Attempt
from .runs import TIME, RunCounterexample, closed_form, sample_states, simplest_between

__all__ = ["JumpingRun", "Segment", "HybridMode", "jumping_run", "jumping_refutation"]

MAX_JUMPS = 12                # a run with more jumps is not looked for (Zeno runs among them)
OPTIONS = 4                   # jumps tried per segment (the earliest first)
BUDGET = 200                  # segments followed per initial state
EXACT_TIMES = 3               # jump times written in radicals in the report (then: ~ decimals)
HORIZON = 50.0                # the longest flow of one segment
ROOT_WIDTH = 1e-7             # half-width of a jump time's rational interval (relative)
NUMERIC_TOLERANCE = 1e-9      # |atom| below this (scaled) at an event: on the boundary


@dataclass(frozen=True)
class HybridMode:
    """What a run needs of one mode: its field, its domain (with coherence), its transitions."""

    name: str
    field: Mapping
    domain: object
    transitions: tuple = ()


@dataclass
class Segment:
    """One flow of the run: in ``mode`` from ``start`` (exact, in the earlier jump times) for
    ``duration`` (a jump-time symbol or a rational), then ``transition`` (None: the last)."""

    mode: str
    start: dict
    duration: object
    approx: float
    transition: object = None
    root: tuple | None = None           # (P(t) exact, lo, hi) when the duration is a root of P


@dataclass
class JumpingRun:
    initial: dict                       # generator -> Rational (constants included)
    first_mode: str
    segments: list = field(default_factory=list)

    @property
    def jump_count(self) -> int:
        return len(self.segments) - 1

    @property
    def total_time(self) -> float:
        return sum(s.approx for s in self.segments)

    def facts(self, upto: int | None = None):
        """What defines the jump times of the segments before ``upto``."""
        out = []
        for s in self.segments[:upto]:
            if s.root is not None:
                poly, lo, hi = s.root
                out += [sympy.Eq(poly.xreplace({TIME: s.duration}), 0),
                        sympy.Lt(lo, s.duration), sympy.Lt(s.duration, hi)]
        return sympy.And(*out)

    def conditions(self, modes: Mapping[str, HybridMode], post) -> list:
        """(name, formula) pairs, each to be proved valid (free symbols universally quantified):
        then the run exists exactly as described (module docstring)."""
        exists = []
        for k, s in enumerate(self.segments):
            if s.root is not None:
                poly, lo, hi = s.root
                if not 0 < lo < hi:      # a negative or empty bracket would certify no run
                    raise ValueError(f"bad bracket ({lo}, {hi}) of a jump time")
                change = sympy.expand(poly.xreplace({TIME: lo}) * poly.xreplace({TIME: hi})) < 0
                exists.append(sympy.Implies(self.facts(k), change))
        run = []
        last = len(self.segments) - 1
        for k, s in enumerate(self.segments):
            if k == last and s.duration == 0:    # the loop ends right after the last jump
                run.append(sympy.Not(post.xreplace(s.start)))
                break
            mode = modes[s.mode]
            sol = _flow_from(mode, s.start)
            sk = sympy.Symbol(f"s{k}", real=True)
            along = {x: e.xreplace({TIME: sk}) for x, e in sol.items()}
            end = {x: e.xreplace({TIME: s.duration}) for x, e in sol.items()}
            run.append(sympy.Implies(sympy.And(sk >= 0, sk <= s.duration),
                                     mode.domain.xreplace(along)))
            if k < last:
                run.append(s.transition.guard.xreplace(end))
            else:
                run.append(sympy.Not(post.xreplace(end)))
        return [("jumps", sympy.And(*exists)),
                ("run", sympy.Implies(self.facts(), sympy.And(*run)))]

    def durations(self) -> list:
        """Each segment's duration as an exact number where sympy can write its root in
        radicals (for the report only; the proof is ``conditions``), else None."""
        known: dict = {}
        out = []
        for s in self.segments:
            if s.root is None:
                out.append(s.duration)
                continue
            poly, lo, hi = s.root
            value = None
            small = len(known) < EXACT_TIMES and sympy.degree(poly, TIME) <= 2
            if small and all(sym in known for sym in poly.free_symbols - {TIME}):
                try:
                    roots = sympy.roots(sympy.Poly(poly.xreplace(known), TIME))
                except (sympy.PolynomialError, NotImplementedError, ValueError):
                    roots = {}
                near = [r for r in roots if r.is_real and lo < sympy.N(r, 30) < hi]
                value = sympy.radsimp(near[0]) if len(near) == 1 else None
            if value is not None:
                known[s.duration] = value
            out.append(value)
        return out

    def time_text(self) -> str:
        """The violating time from the start of the run: exact when every duration is, else
        approximate."""
        ds = self.durations()
        if all(d is not None for d in ds):
            return sympy.sstr(sympy.radsimp(sympy.Add(*ds)))
        return f"~{self.total_time:.6g}"

    def text(self) -> str:
        """The run in words: the modes, the jump times and the violating time."""
        parts = [f"starts in mode {self.first_mode}"]
        clock, exact = 0.0, sympy.Integer(0)
        for s, d in zip(self.segments[:-1], self.durations()):
            clock += s.approx
            exact = None if exact is None or d is None else exact + d
            if exact is not None:
                when = f"t = {sympy.sstr(exact)}"
            else:
                poly = sympy.sstr(sympy.expand(s.root[0])).replace(str(TIME), "t")
                when = (f"t ~ {clock:.6g} ({s.root[1]} < t - t_prev < {s.root[2]} with "
                        f"{poly} = 0, t_prev the previous jump)")
            parts.append(f"jumps {s.transition.source} -> {s.transition.target} at {when}")
        final = self.segments[-1]
        parts.append(f"violates the postcondition in mode {final.mode} {final.duration} after "
                     f"the last jump, at t = {self.time_text()}")
        return "; ".join(parts)


# ------------------------------------------------------------------------------ the search

def _flow_from(mode: HybridMode, start: Mapping) -> dict:
    sol = mode.field                     # the closed form, kept in HybridMode.field by the search
    return {x: sympy.expand(e.xreplace(start)) for x, e in sol.items()}


class _Numeric:
    """One mode's flow in floats: the atoms of its domain, guards and the postcondition as
    polynomials in t whose coefficients are functions of the state, the closed form and the
    resets (compiled once per mode)."""

    def __init__(self, mode: HybridMode, gens: tuple, post):
        atoms = set(mode.domain.atoms(Relational)) | set(post.atoms(Relational))
        for t in mode.transitions:
            atoms |= t.guard.atoms(Relational)
        self.gens = gens
        self.coeffs = {}
        for a in atoms:
            p = sympy.Poly(sympy.expand((a.lhs - a.rhs).xreplace(mode.field)), TIME)
            self.coeffs[a] = sympy.lambdify(gens, p.all_coeffs(), "math")
        self.flow = sympy.lambdify((TIME,) + gens, [mode.field[x] for x in gens], "math")
        self.resets = [sympy.lambdify(gens, [t.reset.get(x, x) if t.reset.get(x, x) is not None
                                             else sympy.Integer(0) for x in gens], "math")
                       for t in mode.transitions]

    def events(self, state: tuple) -> "_Events":
        return _Events({a: [float(c) for c in f(*state)] for a, f in self.coeffs.items()})

    def jump(self, k: int, state: tuple, duration: float) -> tuple:
        """The state after flowing ``duration`` and taking the mode's ``k``-th transition."""
        return tuple(float(v) for v in self.resets[k](*self.flow(duration, *state)))


class _Events:
    """The atoms of one segment as float polynomials in t: their roots and signs."""

    def __init__(self, coeffs: Mapping):
        import numpy as np
        self.np = np
        self.coeffs = coeffs

    def value(self, atom, t: float) -> float:
        return float(self.np.polyval(self.coeffs[atom], t))

    def roots(self, horizon: float) -> list:
        out = []
        for c in self.coeffs.values():
            while c and c[0] == 0:
                c = c[1:]
            if len(c) < 2:
                continue
            for r in self.np.roots(c):
                if abs(r.imag) <= 1e-9 * (1 + abs(r.real)) and 1e-12 < r.real < horizon:
                    out.append(float(r.real))
        out.sort()
        merged = []
        for r in out:
            if not merged or r - merged[-1] > 1e-9 * (1 + r):
                merged.append(r)
        return merged

    def holds(self, f, t: float, boundary: bool) -> bool:
        """Float truth at t; ``boundary``: an atom that nearly vanishes counts as 0."""
        def sign(a):
            v = self.value(a, t)
            scale = NUMERIC_TOLERANCE * (1 + sum(abs(c) for c in self.coeffs[a])) * (1 + t) ** 4
            return 0 if boundary and abs(v) <= scale else (v > 0) - (v < 0)
        return _truth_by_sign(f, sign)


def _truth_by_sign(f, sign) -> bool:
    def atom(rel):
        s = sign(rel)
        return {sympy.Eq: s == 0, sympy.Ne: s != 0, sympy.Lt: s < 0, sympy.Le: s <= 0,
                sympy.Gt: s > 0, sympy.Ge: s >= 0}[type(rel)]
    return truth(f, atom)


def _rational_in(lo: float, hi: float) -> sympy.Rational:
    """A simple rational strictly inside (lo, hi), away from both ends."""
    a, b = lo + (hi - lo) / 4, hi - (hi - lo) / 4
    q = simplest_between(Fraction(a), Fraction(b))
    return sympy.Rational(q.numerator, q.denominator)


def _bracket(r: float) -> tuple:
    """Simple rationals 0 <= lo < r < hi close to r (lo >= 0: the facts of a jump time must
    not admit a negative root, which would be no run at all)."""
    w = min(ROOT_WIDTH * (1 + abs(r)), r / 2)
    lo = simplest_between(Fraction(r - w), Fraction(r - w / 2))
    hi = simplest_between(Fraction(r + w / 2), Fraction(r + w))
    return sympy.Rational(lo.numerator, lo.denominator), sympy.Rational(hi.numerator, hi.denominator)


def _options(mode: HybridMode, ev: _Events, post, horizon: float) -> list:
    """What a segment can do, in the order of time: ("violate", rational time) (the last
    option), ("jump", transition, rational time or float root); the list ends where the flow
    leaves the domain, at the horizon, or after ``OPTIONS`` jumps."""
    out = []
    lo = 0.0
    for r in ev.roots(horizon) + [horizon]:
        mid = (lo + r) / 2            # lenient on the domain, strict on the violation
        if not ev.holds(mode.domain, mid, True):
            break
        if not ev.holds(post, mid, True):
            return out + [("violate", _rational_in(lo, r))]
        out += [("jump", t, _rational_in(lo, r)) for t in mode.transitions
                if ev.holds(t.guard, mid, False)]
        if r == horizon or not ev.holds(mode.domain, r, True):
            break
        out += [("jump", t, r) for t in mode.transitions if ev.holds(t.guard, r, True)]
        lo = r
    return out[:OPTIONS]


def _defining_atom(t, ev: _Events, r: float):
    """An atom of the guard that vanishes at r (it defines the jump time exactly)."""
    atoms = sorted(t.guard.atoms(Relational), key=lambda a: abs(ev.value(a, r)))
    return atoms[0] if atoms and abs(ev.value(atoms[0], r)) < 1e-6 * (1 + r) else None


def _after_jump(t, state: Mapping) -> dict:
    """The state after ``t``'s reset (a '*' variable takes 0)."""
    new = dict(state)
    for x, e in t.reset.items():
        new[x] = sympy.Integer(0) if e is None else sympy.expand(e.xreplace(state))
    return new


def _exact_root(poly, lo, hi):
    """The rational root of ``poly`` (in t alone) in (lo, hi), if it has one."""
    if poly.free_symbols - {TIME}:
        return None
    try:
        cands = sympy.Poly(poly, TIME).ground_roots()
    except (sympy.PolynomialError, NotImplementedError):
        return None
    near = [q for q in cands if q.is_Rational and lo < q < hi]
    return near[0] if len(near) == 1 else None


def _jump_segment(mode: HybridMode, exact: dict, t, when, atom, k: int):
    """The segment that ends with transition ``t`` at ``when``: a rational, or a float root of
    ``atom`` (one of the guard's atoms) made exact."""
    if atom is None:
        return Segment(mode.name, exact, when, float(when), t)
    poly = sympy.expand((atom.lhs - atom.rhs).xreplace(_flow_from(mode, exact)))
    lo, hi = _bracket(when)
    rational = _exact_root(poly, lo, hi)
    if rational is not None:
        return Segment(mode.name, exact, rational, float(rational), t)
    return Segment(mode.name, exact, sympy.Symbol(f"tau{k + 1}", real=True), when, t,
                   (poly, lo, hi))


class _Search:
    """A depth-first search for a violating run in floats: in each segment the violation if
    there is one, else each jump in the order of time (the earliest first), at most ``BUDGET``
    segments in all."""

    def __init__(self, modes: Mapping[str, HybridMode], numeric: Mapping, post,
                 deadline: float | None):
        self.modes, self.numeric, self.post, self.deadline = modes, numeric, post, deadline
        self.budget = BUDGET

    def run(self, first: str, point: dict) -> tuple | None:
        """(the jumps (mode, transition, time, the atom whose root the time is or None), the
        violating time of the last segment after them), or None."""
        gens = next(iter(self.numeric.values())).gens
        return self._explore(self.modes[first], tuple(float(point[x]) for x in gens), [])

    def _explore(self, mode: HybridMode, approx: tuple, steps: list) -> tuple | None:
        self.budget -= 1
        if self.budget < 0 or (self.deadline is not None and time.monotonic() > self.deadline):
            return None
        numeric = self.numeric[mode.name]
        ev = numeric.events(approx)
        for option in _options(mode, ev, self.post, HORIZON):
            if option[0] == "violate":
                return steps, option[1]
            if len(steps) >= MAX_JUMPS:
                return None
            _, t, when = option
            atom = _defining_atom(t, ev, when) if isinstance(when, float) else None
            if isinstance(when, float) and atom is None:
                continue
            after = numeric.jump(mode.transitions.index(t), approx, float(when))
            path = steps + [(mode, t, when, atom)]
            if not numeric.events(after).holds(self.post, 0.0, True):
                return path, sympy.Integer(0)     # the loop may stop right after the jump
            found = self._explore(self.modes[t.target], after, path) \
                if t.target in self.numeric else None
            if found is not None:
                return found
        return None


def _exact_run(first: str, point: dict, steps: list, violation) -> JumpingRun:
    """The run the search found, with its states exact (in the jump times)."""
    run = JumpingRun(dict(point), first)
    exact = dict(point)
    for k, (mode, t, when, atom) in enumerate(steps):
        seg = _jump_segment(mode, exact, t, when, atom, k)
        run.segments.append(seg)
        end = {x: sympy.expand(e.xreplace({TIME: seg.duration}))
               for x, e in _flow_from(mode, exact).items()}
        exact = _after_jump(t, end)
    last = steps[-1][1].target if steps else first
    run.segments.append(Segment(last, exact, violation, float(violation)))
    return run


def jumping_run(modes: Mapping[str, HybridMode], gens: Sequence, start, initial_modes,
                post, *, seed: int = 0, deadline: float | None = None,
                points: int = 8) -> tuple | None:
    """A run of the automaton from a state of ``start`` in one of ``initial_modes`` that jumps
    at least once and violates ``post`` (a candidate: certify it by its ``conditions``), with
    the modes it uses (their fields replaced by the closed forms); or None."""
    gens = tuple(gens)
    solved = {}
    for name, m in modes.items():
        sol = closed_form(m.field, gens, deadline=deadline)
        if sol is None or not all(e.is_polynomial(TIME) for e in sol.values()):
            continue
        solved[name] = HybridMode(name, sol, m.domain, tuple(
            t for t in m.transitions if t.target in modes))
    try:
        numeric = {n: _Numeric(m, gens, post) for n, m in solved.items()}
    except (sympy.PolynomialError, TypeError, ValueError):
        return None
    for first in initial_modes:
        if first not in solved:
            continue
        for point in sample_states(sympy.And(start, solved[first].domain), gens, seed=seed,
                                   limit=points, deadline=deadline):
            try:
                found = _Search(solved, numeric, post, deadline).run(first, point)
            except (OverflowError, ZeroDivisionError, ValueError):
                continue
            if found is not None and found[0]:
                return _exact_run(first, point, *found), solved
    return None


# ------------------------------------------------------------------------------ the claim

def jumping_refutation(model, prop, base: str, *, seconds: float = 3.0,
                       time_limit: float = 5.0) -> Generator:
    """A plan: look for a jumping run of ``model`` that violates ``prop``'s postcondition and
    certify it (its two conditions, decided like any obligation); returns (attempts,
    RunCounterexample or None).  The run is ``certified`` only when both are proved."""
    C = model.coherence
    gens = tuple(model.state) + tuple(model.constants)
    modes = {m.name: HybridMode(m.name, m.field, sympy.And(m.domain, C), m.transitions)
             for m in model.modes.values()}
    start = sympy.And(model.constant_facts, C, prop.init)
    try:
        found = jumping_run(modes, gens, start, model.initial_modes, prop.post,
                            deadline=time.monotonic() + seconds)
    except (ValueError, TypeError, sympy.PolynomialError):
        found = None
    if found is None:
        return [], None
    run, solved = found
    obs = [Obligation(
        id=f"{base}/refute/{name}", formula=formula,
        description=("the jump times of the run exist (a sign change around each)"
                     if name == "jumps" else "the run stays in each domain, meets each guard "
                     "and violates the postcondition at its end"),
        provenance=Provenance("safety", lemma=prop.name, premise=f"refute/{name}"),
        kind="refutation", time_limit=time_limit)
        for name, formula in run.conditions(solved, prop.post)]
    results = yield obs
    attempts = [Attempt(o, r, "refutation") for o, r in zip(obs, results)]
    certified = all(r.verdict is Verdict.PROVED for r in results)
    names = {x: x.name for x in gens}
    how = ("certified exactly" if certified else
           "seen in floating point only, not certified: " + "; ".join(
               f"{o.id} {r.verdict}" for o, r in zip(obs, results)
               if r.verdict is not Verdict.PROVED))
    reason = f"a run with {run.jump_count} jump(s) {run.text()} ({how})"
    if not certified:
        reason = "violated in simulation: " + reason
    for a in attempts:
        a.used = certified
    return attempts, RunCounterexample({names[x]: v for x, v in run.initial.items()},
                                       run.time_text(), certified, None, reason, "jumping run")
