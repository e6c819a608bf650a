"""The phase plane of a spec (no I/O): two variables without ``abstracts`` (phi, d), the rest of
the state through the abstraction links; formulas evaluated on grids; the sliding set of the
switching surfaces.  Floating point throughout: pictures and measurements, not proofs."""
from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np
import sympy

from ..errors import SpecError
from .numeric import CompiledFormula, CompiledTerm, constant_values, derive_state, state_columns

__all__ = ["Plane", "plane_of", "auto_window", "SlidingArc", "sliding_set", "WINDOW_RULE"]

WINDOW_RULE = ("without simulation.window, the plane is the spec's two variables without "
               "'abstracts' (an angle on the x axis, over its range); each other axis spans the "
               "bounds of the safety invariants and inits, the reachability regions and "
               "simulation.sets (their bounded sides), and the simulation starts, plus 10% on "
               "each side.  Bounds are "
               "sampled on grids and, where z3 proves a rounded bound, decided; a variable no "
               "set bounds gets [-10, 10] ([0, 10] when the coherence keeps it positive)")


@dataclass(frozen=True)
class Plane:
    model: object
    x: str
    y: str
    xlim: tuple
    ylim: tuple
    note: str = ""        # how the window was chosen

    def columns(self, X, Y) -> list:
        """The full state (model order) at plane points X, Y (arrays)."""
        values = derive_state(self.model, {self.x: np.asarray(X, float),
                                           self.y: np.asarray(Y, float)})
        missing = [v.name for v in self.model.variables if v.name not in values]
        if missing:
            raise SpecError(f"the plane ({self.x}, {self.y}) does not determine "
                            f"{', '.join(missing)}; choose simulation.window accordingly",
                            file=self.model.source)
        shape = np.broadcast_shapes(np.shape(X), np.shape(Y))
        return [c if c.shape == shape else np.broadcast_to(c, shape)
                for c in state_columns(self.model, values)]

    def grid(self, nx: int, ny: int):
        """Cell centres of an nx x ny grid of the window (never on its edges, e.g. d = 0)."""
        (x0, x1), (y0, y1) = self.xlim, self.ylim
        xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
        ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
        return np.meshgrid(xs, ys)

    def mask(self, formula, X, Y, tol: float = 0.0):
        f = formula if isinstance(formula, CompiledFormula) else \
            CompiledFormula(formula, self.model.state, constant_values(self.model))
        return np.asarray(f.holds(*self.columns(X, Y), tol=tol), dtype=bool)

    def substituted(self, expr):
        """expr with the abstracted variables replaced by their terms (in the plane's
        variables) and the constants by their values."""
        model = self.model
        subs = {}
        for v in model.variables:
            if v.abstracts is not None:
                subs[v.symbol] = v.abstracts
        out = sympy.sympify(expr, strict=True)
        for _ in range(len(subs) + 1):
            new = out.subs(subs)
            if new == out:
                break
            out = new
        return out.subs(constant_values(model))

    @property
    def area(self) -> float:
        return (self.xlim[1] - self.xlim[0]) * (self.ylim[1] - self.ylim[0])


_WINDOWS: dict = {}


def plane_of(model, sim=None) -> Plane:
    from .simspec import simulation_spec
    sim = sim or simulation_spec(model)
    if len(sim.window) != 2:
        raise SpecError("the phase plane needs two variables without 'abstracts' (or "
                        "simulation.window)", file=model.source)
    (x, xl), (y, yl) = list(sim.window.items())
    if xl is not None and yl is not None:
        return Plane(model, x, y, tuple(xl), tuple(yl), "simulation.window")
    hit = _WINDOWS.get(id(model))
    if hit is None or hit[0] is not model:
        hit = (model, auto_window(model, sim))
        if len(_WINDOWS) > 16:
            _WINDOWS.clear()
        _WINDOWS[id(model)] = hit
    (x, xl), (y, yl), note = hit[1]
    return Plane(model, x, y, xl, yl, note)


# ---------------------------------------------------------------------------------------------
# the window of a spec without simulation.window

_MARGIN = 0.1          # of the extent, on each side
_SCALES = (1e3, 1e2, 1e1, 1.0, 1e-1, 1e-2)


def _window_sets(model, sim) -> list:
    """(label, formula) of the sets the window must show."""
    from .simspec import reachability_spec
    out = []
    for name, prop in model.safety.items():
        if prop.invariant is not None:          # none given: to be generated
            out.append((f"invariant {name}", prop.invariant))
        out.append((f"init {name}", prop.init))
    reach = reachability_spec(model)
    if reach is not None:
        out += [(f"region {n}", f) for n, f in reach.regions.items()]
    out += [(f"set {n}", f) for n, f in sim.sets.items()]
    return out


def _sampled_bounds(model, x, y, fixed, formula):
    """Sampled bounds {var: (lo, hi, cell)} of a set in the plane: the extreme grid points
    inside it (so lo, hi lie within the set's bounds, by less than a cell); a side that reaches
    the largest box is None (unbounded as far as sampled).  ``fixed`` holds the window of an
    angle axis (searched over its range only).  None when no grid point is inside."""
    f = CompiledFormula(sympy.And(model.coherence, formula), model.state,
                        constant_values(model))
    free = [v for v in (x, y) if v not in fixed]
    n = 241

    def scan(lims):
        plane = Plane(model, x, y, lims[x], lims[y])
        X, Y = plane.grid(n, n)
        inside = plane.mask(f, X, Y)
        if not inside.any():
            return None
        return {v: (float(A[inside].min()), float(A[inside].max()),
                    (lims[v][1] - lims[v][0]) / n) for v, A in ((x, X), (y, Y)) if v in free}
    for R in _SCALES:
        lims = {v: fixed.get(v, (-R, R)) for v in (x, y)}
        found = scan(lims)
        if found is None:
            continue
        open_ = {v: (R == _SCALES[0] and found[v][0] <= lims[v][0] + found[v][2],
                     R == _SCALES[0] and found[v][1] >= lims[v][1] - found[v][2]) for v in free}
        out = {}
        for v in free:
            ends = []
            for side in (0, 1):
                if open_[v][side]:
                    ends.append(None)
                    continue
                edge, cell = found[v][side], found[v][2]
                box = {w: fixed[w] if w in fixed else
                       (found[w][0] - 2 * found[w][2], found[w][1] + 2 * found[w][2])
                       for w in (x, y)}
                for _ in range(4):          # refine on a thin box around this side
                    box[v] = (edge - 2 * cell, edge + 2 * cell)
                    again = scan(box)
                    if again is None:
                        break
                    edge, cell = again[v][side], again[v][2]
                ends.append((edge, cell))
            cells = [e[1] for e in ends if e is not None]
            out[v] = (None if ends[0] is None else ends[0][0],
                      None if ends[1] is None else ends[1][0], max(cells) if cells else 0.0)
        return out
    return None


def _nice(value: float, up: bool):
    """Rationals near value on its outer side (the first is the tightest), for z3 to prove."""
    import math
    from fractions import Fraction
    out = []
    for den in (1, 2, 4, 10, 100):
        f = Fraction(value).limit_denominator(den)
        if (f >= value) if up else (f <= value):
            out.append(sympy.Rational(f))
    if value != 0:
        mag = 10 ** math.floor(math.log10(abs(value)))
        for k in (100, 10):
            step = mag / k
            r = (math.ceil(value / step) if up else math.floor(value / step)) * step
            out.append(sympy.Rational(Fraction(r).limit_denominator(10 ** 6)))
    seen, res = set(), []
    for c in sorted(out, key=lambda c: float(c), reverse=not up):
        if c not in seen:
            seen.add(c)
            res.append(c)
    return res[:4]


def _decided(model, formula, var, bound, up: bool, decider):
    """The tightest candidate near ``bound`` that z3 proves is a bound of var on the set, or
    None (decided through the deciders' front door, backends.decide.Decider)."""
    from ..backends import Verdict
    from ..obligation import Obligation, Provenance
    if decider is None:
        return None
    sym = model.symbols[var]
    hyp = sympy.And(model.coherence, formula)
    cands = _nice(bound, up)
    obs = [Obligation(id=f"window/{var}/{'upper' if up else 'lower'}/{k}",
                      formula=sympy.Implies(hyp, sympy.Le(sym, c) if up else sympy.Ge(sym, c)),
                      description=f"a bound of {var} on a set drawn by plot",
                      provenance=Provenance(theorem="window"), kind="bound",
                      context=model.constant_facts)
           for k, c in enumerate(cands)]
    try:
        results = decider.decide(obs)
    except Exception:           # an unsupported construct: the sampled bound stands
        return None
    for c, res in zip(cands, results):
        if res.verdict == Verdict.PROVED:
            return c
    return None


def auto_window(model, sim):
    """((x, xlim), (y, ylim), note): the plane and window of a spec without
    simulation.window (the rule is ``WINDOW_RULE``)."""
    (x, xl), (y, yl) = list(sim.window.items())
    fixed = {v: lim for v, lim in ((x, xl), (y, yl)) if lim is not None}
    lows = {v: [] for v in (x, y) if v not in fixed}
    highs = {v: [] for v in lows}
    how = {v: [] for v in lows}
    sampled = [(f, _sampled_bounds(model, x, y, fixed, f))
               for _, f in _window_sets(model, sim)]
    sampled = [(f, b) for f, b in sampled if b is not None]
    with contextlib.ExitStack() as stack:
        decider = None
        if lows and sampled:
            from ..backends.decide import Decider
            try:
                decider = stack.enter_context(Decider("z3", timeout_s=2.0, jobs=1))
            except ValueError:          # z3 is not installed: sampled bounds only
                decider = None
        for f, b in sampled:
            for v in lows:
                a, c, cell = b[v]
                if a is not None:
                    d = _decided(model, f, v, a, False, decider)
                    lows[v].append(float(d) if d is not None else a - cell)
                    how[v].append("decided" if d is not None else "sampled")
                if c is not None:
                    d = _decided(model, f, v, c, True, decider)
                    highs[v].append(float(d) if d is not None else c + cell)
                    how[v].append("decided" if d is not None else "sampled")
    starts = ([sim.start] if sim.start else []) + list(sim.trajectories.values())
    notes = []
    lims = dict(fixed)
    for v in lows:
        pts = [float(st[v]) for st in starts if v in st]
        lo_b, hi_b = lows[v], highs[v]
        positive = _positive(model, x, y, fixed, v)
        if not lo_b and not hi_b:
            lo, hi = (0.0, 10.0) if positive else (-10.0, 10.0)
            lo, hi = min([lo] + pts), max([hi] + pts)
            lims[v] = (lo, hi)
            notes.append(f"{v} in [{lo:g}, {hi:g}] (no set bounds it)")
            continue
        slo, shi = min(lo_b or hi_b), max(hi_b or lo_b)       # the sets' hull
        if not lo_b:
            slo = min(slo, shi - 10.0)
        if not hi_b:
            shi = max(shi, slo + 10.0)
        if positive:                # the coherence keeps v > 0: a sampled -1e-7 is 0
            slo = max(slo, 0.0)
        lo, hi = min([slo] + pts), max([shi] + pts)
        pad = _MARGIN * (hi - lo) if hi > lo else max(1.0, abs(lo))
        wlo, whi = lo - pad, hi + pad
        if positive and wlo < 0 <= lo:
            wlo = 0.0
        lims[v] = (wlo, whi)
        kind = ("decided" if how[v] and all(h == "decided" for h in how[v])
                else "sampled" if not any(h == "decided" for h in how[v]) else "decided/sampled")
        extra = ("" if (lo, hi) == (slo, shi) else
                 f", the simulation starts in [{min(pts):.4g}, {max(pts):.4g}]")
        if not lo_b:
            extra += f"; no set bounds {v} below: 10 below its upper bound"
        if not hi_b:
            extra += f"; no set bounds {v} above: 10 above its lower bound"
        notes.append(f"{v} in [{wlo:.4g}, {whi:.4g}] (the sets' bounds [{slo:.4g}, {shi:.4g}], "
                     f"{kind}{extra}, plus 10%)")
    note = "chosen from the spec's sets: " + "; ".join(notes)
    return (x, tuple(lims[x])), (y, tuple(lims[y])), note


def _positive(model, x, y, fixed, v) -> bool:
    """The coherence keeps v positive (sampled: no coherent state with v < 0 in a box)."""
    coh = CompiledFormula(model.coherence, model.state, constant_values(model))
    lims = {w: fixed.get(w, (-10.0, 10.0)) for w in (x, y)}
    plane = Plane(model, x, y, lims[x], lims[y])
    X, Y = plane.grid(80, 80)
    inside = plane.mask(coh, X, Y)
    A = X if v == x else Y
    return bool(inside.any()) and not bool((A[inside] < 0).any())


# ---------------------------------------------------------------------------------------------
# the sliding set

@dataclass(frozen=True)
class SlidingArc:
    surface: str
    modes: tuple          # (A, B): A's domain atom is the surface
    points: np.ndarray    # k x 2 plane points, ordered along y
    ylo: float
    yhi: float
    xlo: float
    xhi: float

    def describe(self, plane: Plane) -> str:
        if self.xhi - self.xlo < 1e-9 * max(1.0, abs(self.xhi)):
            where = f"{plane.x} = {self.xlo:.6g}, {plane.y} in [{self.ylo:.6g}, {self.yhi:.6g}]"
        else:
            where = (f"{plane.x} in [{self.xlo:.6g}, {self.xhi:.6g}], "
                     f"{plane.y} in [{self.ylo:.6g}, {self.yhi:.6g}]")
        return f"sliding on {self.surface} ({self.modes[0]} | {self.modes[1]}): {where}"


class _Sliding:
    """Filippov's condition on the surfaces of the modes' domain atoms, vectorised."""

    def __init__(self, plane: Plane, tol: float):
        self.plane = plane
        self.model = plane.model
        self.tol = tol
        self.consts = constant_values(self.model)
        self.doms = {n: CompiledFormula(m.domain, self.model.state, self.consts)
                     for n, m in self.model.modes.items()}
        self._lies = {}

    def lie(self, mode: str, expr):
        """The Lie derivative of expr along the mode's field, compiled."""
        key = (mode, sympy.srepr(expr))
        if key not in self._lies:
            field = self.model.modes[mode].field
            lie = sum(sympy.diff(expr, x) * field[x] for x in self.model.state)
            self._lies[key] = CompiledTerm(lie, self.model.state, self.consts)
        return self._lies[key]

    def slides(self, A, B, ia, X, Y):
        cols = self.plane.columns(X, Y)
        dA, dB = self.doms[A], self.doms[B]
        expr = dA.atoms[ia].expr
        with np.errstate(all="ignore"):
            la = -self.lie(A, expr)(*cols)     # d sigma/dt along f_A; sigma = -expr >= 0 in A
            lb = -self.lie(B, expr)(*cols)
            inside = dA.holds(*cols, tol=self.tol) & dB.holds(*cols, tol=self.tol)
            # B leaves its own domain there: one of its atoms is active and B's flow raises it
            exits = np.zeros(np.shape(X), bool)
            for ib, b in enumerate(dB.atoms):
                if b.rel in ("<", "<="):
                    vb = dB._terms[ib](*cols)
                    exits |= (np.abs(vb) <= 1e-6) & (self.lie(B, b.expr)(*cols) > 0)
        return inside & exits & (la < 0) & (lb > 0)

    def surface_x(self, term, lo, hi, y, iters: int = 60):
        """Bisection for the surface term = 0 in x in [lo, hi] at heights y (arrays)."""
        lo, hi, y = (np.array(v, dtype=float) for v in (lo, hi, y))
        flo = term(*self.plane.columns(lo, y))
        for _ in range(iters):
            mid = (lo + hi) / 2
            fm = term(*self.plane.columns(mid, y))
            left = np.sign(fm) == np.sign(flo)
            lo = np.where(left, mid, lo)
            flo = np.where(left, fm, flo)
            hi = np.where(left, hi, mid)
        return (lo + hi) / 2


def sliding_set(plane: Plane, *, nx: int = 400, ny: int = 1200, tol: float = 1e-7) -> list:
    """Points of the switching surfaces where two modes meet and each one's flow leaves its
    own domain (L_A sigma < 0 < L_B sigma, sigma the margin of A's atom): Filippov sliding.
    Surface points are found on an nx x ny grid (sign changes along x, refined by bisection);
    the two ends of each arc are refined by bisection along the surface."""
    sl = _Sliding(plane, tol)
    xs = np.linspace(*plane.xlim, nx)
    ys = np.linspace(*plane.ylim, ny)[1:-1]
    X, Y = np.meshgrid(xs, ys)
    cols = plane.columns(X, Y)
    arcs = []
    for A, dA in sl.doms.items():
        for ia, atom in enumerate(dA.atoms):
            if atom.rel not in ("<", "<="):
                continue
            term = dA._terms[ia]
            V = term(*cols)
            sgn = np.sign(V)
            rows, cs = np.nonzero((sgn[:, :-1] * sgn[:, 1:] < 0) & np.isfinite(V[:, :-1])
                                  & np.isfinite(V[:, 1:]))
            if rows.size == 0:
                continue
            yv = ys[rows]
            xr = sl.surface_x(term, xs[cs], xs[cs + 1], yv)
            for B in sl.doms:
                if B == A:
                    continue
                ok = sl.slides(A, B, ia, xr, yv)
                if ok.any():
                    for arc in _arcs(sl, A, B, ia, term, atom, xs, ys, xr, yv, cs, ok):
                        if not any(_same(arc, other) for other in arcs):
                            arcs.append(arc)
    return arcs


def _same(a: "SlidingArc", b: "SlidingArc") -> bool:
    """The same piece of surface seen from the other mode's atom."""
    return (set(a.modes) == set(b.modes) and abs(a.ylo - b.ylo) < 1e-6
            and abs(a.yhi - b.yhi) < 1e-6 and abs(a.xlo - b.xlo) < 1e-6)


def _arcs(sl, A, B, ia, term, atom, xs, ys, xr, yv, cs, ok):
    """Group sliding points into arcs (same x bracket, consecutive rows); refine the ends by
    bisection along the surface, all ends at once."""
    order = np.lexsort((yv, cs))
    xr, yv, cs, ok = xr[order], yv[order], cs[order], ok[order]
    dy = ys[1] - ys[0]
    runs, run = [], []
    for i in range(len(xr)):
        contiguous = (run and abs(int(cs[i]) - int(cs[run[-1]])) <= 1
                      and abs(yv[i] - yv[run[-1]]) <= 1.5 * dy)
        if ok[i] and contiguous:
            run.append(i)
        else:
            if run:
                runs.append(run)
            run = [i] if ok[i] else []
    if run:
        runs.append(run)
    if not runs:
        return []
    # each end: the last sliding row (a) and the next row beyond it (b), in the same bracket
    col = np.array([cs[r[k]] for r in runs for k in (0, -1)])
    a = np.array([yv[r[k]] for r in runs for k in (0, -1)])
    b = a + np.tile([-dy, dy], len(runs))
    ylo, yhi = sl.plane.ylim
    live = (b > ylo) & (b < yhi)

    def sliding(y):
        x = sl.surface_x(term, xs[col], xs[col + 1], y, iters=48)
        return sl.slides(A, B, ia, x, y)
    live &= ~sliding(np.where(live, b, a))
    for _ in range(48):
        mid = (a + b) / 2
        inside = sliding(mid)
        a = np.where(live & inside, mid, a)
        b = np.where(live & ~inside, mid, b)
    ends = np.where(live, (a + b) / 2, a)
    out = []
    for k, r in enumerate(runs):
        idx = np.array(r)
        pts = np.column_stack([xr[idx], yv[idx]])
        out.append(SlidingArc(atom.surface, (A, B), pts, float(ends[2 * k]),
                              float(ends[2 * k + 1]), float(pts[:, 0].min()),
                              float(pts[:, 0].max())))
    return out
