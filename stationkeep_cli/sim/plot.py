"""Pictures of a spec (no file I/O: returns the image bytes).  matplotlib's object API with the
Agg renderer; no pyplot, no global state.

Panels, each drawn from the spec's own formulas evaluated on a grid of the phase plane
(``simulation.window``, else a window chosen from the spec's sets: ``phase.WINDOW_RULE``), never
from hand-coded shapes.  A set is filled where its margin (``CompiledFormula.margin``: -e for
e <= 0, min over &, max over |; continuous) is >= 0, contoured at 0, so its boundary is the
interpolated zero set, not grid cells.  Legends typeset the formulas with matplotlib's
mathtext; the figure is 7 in wide; titles cite the paper's figures only for the paper's spec:

* ``invariants``   the safety invariants                                       (paper Fig. 3)
* ``regions``      the reachability regions, and a simulated trajectory from
                   ``simulation.from`` to the goal                              (Fig. 4)
* ``attractor``    the invariants, the ``simulation.sets`` that lie inside them
                   (V <= -1/2), the sliding set of the switching surfaces (computed from the
                   modes' fields), and the ``simulation.trajectories``         (Fig. 5)
* ``jaulin``       every ``simulation.sets`` entry against the invariants and
                   the nested sets (alias: ``sets``)                            (Fig. 6)
* ``trajectories`` the vehicle's path in the Cartesian plane (needs the spec's
                   ``cartesian`` block)

With transitions, ``invariants`` also draws the run from ``simulation.from`` (or ``--from``),
each jump a dashed segment from the state before the reset to the state after it, a cross where
the guard was met; ``PlotResult.jumps`` lists them.

One piece (about 620 lines): the painter and its panels share the grid, its caches and the
legend style.
"""
from __future__ import annotations

import io
import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["PANELS", "PlotResult", "render", "math_label", "is_papers_spec", "WIDTH"]

PANELS = ("invariants", "regions", "attractor", "jaulin", "trajectories")
ALIASES = {"sets": "jaulin", "all": None}
FORMATS = ("png", "svg", "pdf")

_GREEK = {"phi": r"$\varphi$", "theta": r"$\theta$", "alpha": r"$\alpha$", "psi": r"$\psi$"}
_REGION_COLORS = ["#fdb863", "#b2abd2", "#80cdc1", "#5e3c99", "#e66101", "#1b7837", "#c51b7d"]
_INVARIANT = "#6a3d9a"      # purple
_NESTED = "#33a02c"         # green
_OTHER = "#9e9e9e"          # gray
_FIG3 = "#1f78b4"           # blue
WIDTH = 7.0                 # inches: the figure fits a page
_LINE = 46                  # characters of formula per legend line
_TITLES = {   # panel -> (title, the paper's figure)
    "invariants": ("Safety invariants", "Fig. 3"),
    "regions": ("Reachability regions and a trajectory to the goal", "Fig. 4"),
    "attractor": ("Invariants, nested sets, sliding set, trajectories", "Fig. 5"),
    "jaulin": ("Sets compared", "Fig. 6"),
    "trajectories": ("The path in the Cartesian plane", None),
}


@dataclass
class PlotResult:
    data: bytes
    panels: list
    notes: list = field(default_factory=list)
    size: tuple = (0, 0)         # inches
    jumps: list = field(default_factory=list)   # the jumps marked: panel, t, before, after (x, y)


def _label(name: str) -> str:
    return _GREEK.get(name, name)


def _angle_ticks(ax, lim, axis="x"):
    lo, hi = lim
    step = math.pi / 4
    k0, k1 = math.ceil(lo / step - 1e-9), math.floor(hi / step + 1e-9)
    ticks = [k * step for k in range(k0, k1 + 1)]
    if len(ticks) < 2 or len(ticks) > 17:
        return
    names = []
    for k in range(k0, k1 + 1):
        frac = k / 4
        if k == 0:
            names.append("0")
        elif frac == int(frac):
            names.append(r"$\pi$" if frac == 1 else rf"${int(frac)}\pi$")
        elif (2 * frac) == int(2 * frac):
            n = int(2 * frac)
            names.append(rf"$\pi/2$" if n == 1 else rf"${n}\pi/2$")
        else:
            names.append(rf"$\pi/4$" if k == 1 else rf"${k}\pi/4$")
    (ax.set_xticks if axis == "x" else ax.set_yticks)(ticks)
    (ax.set_xticklabels if axis == "x" else ax.set_yticklabels)(names)


def is_papers_spec(model) -> bool:
    """The spec is one of the bundled station-keeping specs (the paper's system, sets and
    regions; name, title and description aside): only then do titles cite the paper."""
    from ..spec.loader import load_spec
    from ..resources import data_dir
    ignore = {"name", "title", "description"}
    mine = {k: v for k, v in (model.spec.data or {}).items() if k not in ignore}
    for name in ("station_keeping.yaml", "station_keeping_paper.yaml"):
        if name not in _BUNDLED:
            try:
                path = data_dir("models") / name
                data = load_spec(path).data if name != "station_keeping.yaml" else \
                    load_spec(None).data
            except Exception:          # pragma: no cover - a broken installation
                data = None
            _BUNDLED[name] = None if data is None else \
                {k: v for k, v in data.items() if k not in ignore}
        if _BUNDLED[name] is not None and _BUNDLED[name] == mine:
            return True
    return False


_BUNDLED: dict = {}


def _tex_term(e) -> str:
    import sympy
    return sympy.latex(e, fold_short_frac=True, symbol_names=_TEX_NAMES.get("map", {}))


_TEX_NAMES: dict = {}
_TEX_REL = {"<": "<", "<=": r"\leq", ">": ">", ">=": r"\geq", "==": "=", "!=": r"\neq"}


def _tex_parts(f):
    """(connective, [(tex, width)]) of a formula's top level; width ~ its printed length."""
    import sympy
    from ..spec.formula import to_infix
    if isinstance(f, (sympy.And, sympy.Or)):
        conn = r"\wedge" if isinstance(f, sympy.And) else r"\vee"
        parts = []
        for a in f.args:
            t = _tex(a)
            if isinstance(a, (sympy.And, sympy.Or)):
                t = r"\left(" + t + r"\right)"
            parts.append((t, len(to_infix(a)) + 2))
        return conn, parts
    return None, [(_tex(f), len(to_infix(f)))]


def _tex(f) -> str:
    import sympy
    if f is sympy.true:
        return r"\mathrm{true}"
    if f is sympy.false:
        return r"\mathrm{false}"
    if isinstance(f, sympy.Not):
        return r"\neg\left(" + _tex(f.args[0]) + r"\right)"
    if isinstance(f, sympy.core.relational.Relational):
        return f"{_tex_term(f.lhs)} {_TEX_REL[f.rel_op]} {_tex_term(f.rhs)}"
    if isinstance(f, (sympy.And, sympy.Or)):
        conn, parts = _tex_parts(f)
        return f" {conn} ".join(t for t, _ in parts)
    return _tex_term(f)


def _mathtext_ok(text: str) -> bool:
    from matplotlib.mathtext import MathTextParser
    try:
        MathTextParser("path").parse(text)
        return True
    except Exception:
        return False


def math_label(name: str, formula, model=None, width: int = _LINE) -> str:
    """``name: $formula$`` typeset with mathtext, broken at the top-level connectives into
    lines of about ``width`` characters (never cut short).  Falls back to the spec's infix text
    (wrapped) where mathtext cannot parse a piece."""
    import textwrap
    from ..spec.formula import to_infix
    if model is not None:
        _TEX_NAMES["map"] = {v.symbol: _GREEK_TEX[v.name] for v in model.variables
                             if v.name in _GREEK_TEX}
    try:
        conn, parts = _tex_parts(formula)
        lines, cur, size = [], [], 0
        for t, w in parts:
            if cur and size + w > width:
                lines.append(cur)
                cur, size = [], 0
            cur.append(t)
            size += w
        if cur:
            lines.append(cur)
        joiner = f" {conn} " if conn else ""
        texts = []
        for k, ln in enumerate(lines):
            body = joiner.join(ln)
            if k > 0 and conn:
                body = f"{conn} " + body
            texts.append(f"${body}$")
        if all(_mathtext_ok(t) for t in texts):
            head = f"{name}: " if name else ""
            return head + "\n".join(texts)
    except Exception:                 # pragma: no cover - a construct the printer lacks
        pass
    plain = to_infix(formula).replace("$", "")
    return "\n".join(textwrap.wrap(f"{name}: {plain}" if name else plain, width + 8))


_GREEK_TEX = {"phi": r"\varphi", "theta": r"\theta", "alpha": r"\alpha", "psi": r"\psi"}


class _Painter:
    def __init__(self, model, grid: int, until: float | None = None):
        from .phase import plane_of
        from .simspec import simulation_spec
        self.model = model
        self.sim = simulation_spec(model)
        self.plane = plane_of(model, self.sim)
        (x0, x1), (y0, y1) = self.plane.xlim, self.plane.ylim
        # equal scale for Cartesian-like planes (no angle, spans of one order: a circle is a
        # circle); a height against a velocity (spans 6 and 24) would be drawn as a sliver
        self.equal = (all(model.variable(v).range is None for v in (self.plane.x, self.plane.y))
                      and 1 / 3 <= (y1 - y0) / (x1 - x0) <= 3)
        if self.equal:                 # square cells on an equal-scale plane
            ny = max(50, int(round(grid * (y1 - y0) / (x1 - x0))))
        else:
            ny = max(50, int(grid * 0.8))
        self.X, self.Y = self.plane.grid(grid, ny)
        self.until = until
        self.paper = is_papers_spec(model)
        self.title_width = 80
        self._cache = {}
        self._margins = {}
        self._watch = None
        self._simulators = {}
        self.jumps = []              # the jumps marked on the panels (PlotResult.jumps)

    def mask(self, formula):
        key = id(formula)
        if key not in self._cache:
            self._cache[key] = (formula, self.plane.mask(formula, self.X, self.Y))
        return self._cache[key][1]

    def margin(self, formula):
        """The formula's margin on the grid (>= 0 inside; continuous), NaN -> far outside."""
        from .numeric import CompiledFormula, constant_values
        key = id(formula)
        if key not in self._margins:
            f = CompiledFormula(formula, self.model.state, constant_values(self.model))
            with np.errstate(all="ignore"):
                m = np.asarray(f.margin(*self.plane.columns(self.X, self.Y)), dtype=float)
            m = np.where(np.isfinite(m), m, np.where(m > 0, 1e300, -1e300))
            self._margins[key] = (formula, m)
        return self._margins[key][1]

    def title(self, panel: str) -> str:
        import textwrap
        text, fig = _TITLES[panel]
        text = f"{text} (cf. paper {fig})" if self.paper and fig else text
        return "\n".join(textwrap.wrap(text, self.title_width))

    def axes(self, ax, panel, ylim=None):
        p = self.plane
        ax.set_facecolor("white")
        ax.set_xlim(*p.xlim)
        ax.set_ylim(*(ylim or p.ylim))
        ax.set_xlabel(_label(p.x), fontsize=8)
        ax.set_ylabel(_label(p.y), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.set_title(self.title(panel), fontsize=9)
        if self.model.variable(p.x).range is not None:
            _angle_ticks(ax, p.xlim)
        if self.equal:
            ax.set_aspect("equal", adjustable="box")
        ax.set_axisbelow(True)
        ax.grid(True, color="#dddddd", linewidth=0.5)

    def fill(self, ax, formula, color, label, alpha=0.55, handles=None, edge=True):
        from matplotlib.patches import Patch
        inside = self.mask(formula)
        if inside.any():
            m = self.margin(formula)
            top = float(np.max(m))
            if top > 0:
                ax.contourf(self.X, self.Y, m, levels=[0.0, max(top, 1e-300) * 2 + 1.0],
                            colors=[color], alpha=alpha)
                if edge and float(np.min(m)) < 0:
                    # a ridge where the margin only touches 0 (two parts of a union meeting
                    # on a grid line) is inside: no edge there
                    ridge = np.abs(m) <= 1e-12 * max(1.0, top)
                    ax.contour(self.X, self.Y, np.where(ridge, 1e-12 * max(1.0, top), m),
                               levels=[0.0], colors=[color], linewidths=1.0)
        if handles is not None:
            handles.append(Patch(facecolor=color, edgecolor=color, alpha=alpha,
                                 label=label + ("" if inside.any() else "\n(empty in window)")))

    def outline(self, ax, formula, label, handles):
        """The boundary of a set, dashed (e.g. a safety init inside its invariant)."""
        from matplotlib.lines import Line2D
        if not self.mask(formula).any():
            return
        m = self.margin(formula)
        if float(np.min(m)) < 0 < float(np.max(m)):
            ax.contour(self.X, self.Y, m, levels=[0.0], colors=["black"], linewidths=1.0,
                       linestyles="dashed")
            handles.append(Line2D([], [], color="black", linewidth=1.0, linestyle="dashed",
                                  label=label))

    def zoom(self, formulas):
        """A y-range that shows the given sets (they may be small in a big window)."""
        if self.equal:                 # an equal-scale plane keeps its window
            return None
        top = None
        for f in formulas:
            m = self.mask(f)
            if m.any():
                ymax = float(self.Y[m].max())
                top = ymax if top is None else max(top, ymax)
        lo, hi = self.plane.ylim
        if top is None or top > 0.6 * hi:
            return None
        return (lo, min(hi, top * 1.3 + 0.05 * (hi - lo)))

    def line(self, ax, traj, label, color="black", stop_at=None, handles=None, panel=None):
        x = traj.column(self.plane.x).copy()
        y = traj.column(self.plane.y).copy()
        t = traj.t
        if stop_at is not None:
            keep = t <= stop_at + 1e-12
            x, y, t = x[keep], y[keep], t[keep]
        if traj.hybrid and len(x) > 1:
            x, y = self.mark_jumps(ax, t, x, y, color, handles, panel)
        if self.model.variable(self.plane.x).range is not None and len(x) > 1:
            period = 0.5 * (self.plane.xlim[1] - self.plane.xlim[0])
            jumps = np.flatnonzero(np.abs(np.diff(x)) > period) + 1
            x = np.insert(x, jumps, np.nan)
            y = np.insert(y, jumps, np.nan)
        (ln,) = ax.plot(x, y, color=color, linewidth=1.2, label=label)
        ax.plot([x[0]], [y[0]], "o", color=color, markersize=4)
        fin = np.flatnonzero(np.isfinite(x))
        if fin.size:
            ax.plot([x[fin[-1]]], [y[fin[-1]]], "s", color=color, markersize=3)
        if handles is not None:
            handles.append(ln)

    def mark_jumps(self, ax, t, x, y, color, handles, panel):
        """Break the line where a transition jumped (two samples at one time), draw each jump
        as a dashed segment from the state before to the state after, and a cross at the
        state before; the jumps are recorded in ``self.jumps``."""
        from matplotlib.lines import Line2D
        at = np.flatnonzero((np.diff(t) == 0) & ((np.diff(x) != 0) | (np.diff(y) != 0))) + 1
        for i in at:
            self.jumps.append({"panel": panel, "t": float(t[i]),
                               "before": (float(x[i - 1]), float(y[i - 1])),
                               "after": (float(x[i]), float(y[i]))})
            ax.plot([x[i - 1], x[i]], [y[i - 1], y[i]], linestyle=(0, (2, 2)), color=color,
                    linewidth=0.8, alpha=0.8)
        if at.size:
            ax.plot(x[at - 1], y[at - 1], "x", color="#d62728", markersize=4, mew=1.0, zorder=6)
            if handles is not None:
                handles.append(Line2D([], [], color="#d62728", marker="x", linestyle=(0, (2, 2)),
                                      markersize=4, label=f"jump ({at.size}: dashed from before "
                                                          f"to after the reset)"))
        return np.insert(x, at, np.nan), np.insert(y, at, np.nan)

    def label(self, name, formula):
        return math_label(name, formula, self.model)

    def nested_sets(self):
        """simulation.sets that lie inside some safety invariant (on the grid)."""
        invs = [f for _, f in _invariants(self.model)]
        out = []
        for name, f in self.sim.sets.items():
            m = self.mask(f)
            if m.any() and any(not (m & ~self.mask(inv)).any() for inv in invs):
                out.append(name)
        return out


def _simulate(pt, state, cartesian=False):
    """One trajectory, with the painter's compiled pieces (watch sets, Cartesian block)."""
    from .simspec import cartesian_spec
    from .simulate import SimOptions, Simulator
    from .simspec import watch_sets
    if pt._watch is None:
        pt._watch = watch_sets(pt.model, pt.sim)
    key = "cartesian" if cartesian else "model"
    if key not in pt._simulators:
        opts = SimOptions(until=pt.until or pt.sim.until, max_step=pt.sim.max_step,
                          tol=pt.sim.tolerance)
        pt._simulators[key] = Simulator(pt.model, coordinates=key,
                                        cartesian=cartesian_spec(pt.model) if cartesian else None,
                                        watch=pt._watch[0], options=opts)
    return pt._simulators[key].run(state), pt._watch[1]


def _invariants(model) -> list:
    """(name, invariant) of the safety properties that give one (else it is to be generated)."""
    return [(n, p.invariant) for n, p in model.safety.items() if p.invariant is not None]


def _panel_invariants(pt, ax, notes, start=None):
    """The invariants and inits; for a spec with transitions also the run from the start,
    its jumps marked (a dashed segment from the state before to the state after, a cross
    where the guard was met)."""
    handles = []
    invs = _invariants(pt.model)
    for name, inv in invs:
        pt.fill(ax, inv, _FIG3, pt.label(name, inv), handles=handles)
    for name, prop in pt.model.safety.items():
        if prop.init != prop.invariant:
            pt.outline(ax, prop.init, pt.label(f"init of {name}", prop.init), handles)
    if start is not None and pt.model.has_transitions:
        traj, _ = _simulate(pt, start[0])
        pt.line(ax, traj, f"run from {start[1]}: {traj.jumps} jump"
                          f"{'' if traj.jumps == 1 else 's'}", handles=handles, panel="invariants")
        if traj.status != "until":
            notes.append(f"invariants: the run from {start[1]} ended at t={traj.t_end:.6g}: "
                         f"{traj.message}")
    pt.axes(ax, "invariants", pt.zoom([f for _, f in invs]))
    _legend(ax, handles)


def _panel_regions(pt, ax, notes, start):
    from .simspec import reachability_spec
    handles = []
    reach = reachability_spec(pt.model)
    for i, (name, f) in enumerate(reach.regions.items()):
        pt.fill(ax, f, _REGION_COLORS[i % len(_REGION_COLORS)], pt.label(name, f),
                alpha=0.6, handles=handles)
    if start is not None:
        traj, goal = _simulate(pt, start[0])
        t_goal = traj.first_time(goal) if goal else None
        stop = t_goal if t_goal is not None else None
        label = f"trajectory from {start[1]}" + (f",\nreaches {goal} at t={t_goal:.3g}"
                                                 if t_goal is not None else "")
        pt.line(ax, traj, label, stop_at=stop, handles=handles)
        if goal and t_goal is None:
            notes.append(f"regions: the trajectory from {start[1]} does not reach {goal} by "
                         f"t={traj.t_end:g}")
    pt.axes(ax, "regions")
    _legend(ax, handles)


def _panel_attractor(pt, ax, notes):
    from .phase import sliding_set
    handles = []
    invs = [f for _, f in _invariants(pt.model)]
    for name, inv in _invariants(pt.model):
        pt.fill(ax, inv, _INVARIANT, pt.label(name, inv), alpha=0.35, handles=handles)
    nested = pt.nested_sets()
    for name in nested:
        f = pt.sim.sets[name]
        pt.fill(ax, f, _NESTED, pt.label(name, f), alpha=0.6, handles=handles)
    arcs = sliding_set(pt.plane, nx=300, ny=800, tol=pt.sim.tolerance)
    for i, arc in enumerate(arcs):
        (ln,) = ax.plot(arc.points[:, 0], arc.points[:, 1], color="red", linewidth=3, zorder=5,
                        label=(f"sliding set: {_label(pt.plane.y)} in "
                               f"[{arc.ylo:.4g}, {arc.yhi:.4g}]" if i < 3 else None))
        if i < 3:
            handles.append(ln)
    colors = ["black", "#444444", "#8c510a", "#01665e"]
    for i, (name, state) in enumerate(pt.sim.trajectories.items()):
        traj, _ = _simulate(pt, state)
        extra = f", slides {len(traj.sliding)}x" if traj.sliding else ""
        pt.line(ax, traj, f"trajectory '{name}' ({pt.sim.trajectory_texts[name]}){extra}",
                color=colors[i % len(colors)], handles=handles)
    pt.axes(ax, "attractor", pt.zoom(invs + [pt.sim.sets[n] for n in nested]))
    _legend(ax, handles)


def _panel_jaulin(pt, ax, notes):
    handles = []
    nested = set(pt.nested_sets())
    others = [n for n in pt.sim.sets if n not in nested]
    for name in others:
        f = pt.sim.sets[name]
        pt.fill(ax, f, _OTHER, f"{name} (simulation.sets)", alpha=0.55, handles=handles)
    for name, inv in _invariants(pt.model):
        pt.fill(ax, inv, _INVARIANT, pt.label(name, inv), alpha=0.7, handles=handles)
    for name in nested:
        f = pt.sim.sets[name]
        pt.fill(ax, f, _NESTED, pt.label(name, f), alpha=0.8, handles=handles)
    pt.axes(ax, "jaulin")
    _legend(ax, handles)


def _panel_xy(pt, ax, notes, start):
    from .simspec import cartesian_spec
    cs = cartesian_spec(pt.model)
    ax.set_facecolor("white")
    ax.set_title(pt.title("trajectories"), fontsize=9)
    names = list(cs.names)
    starts = ([("from", start[0], start[1])] if start is not None else []) + \
        [(n, s, pt.sim.trajectory_texts[n]) for n, s in pt.sim.trajectories.items()]
    colors = ["black", "#d95f02", "#1b9e77", "#7570b3"]
    for i, (name, state, text) in enumerate(starts):
        traj, _ = _simulate(pt, state, cartesian=True)
        x, y = traj.column(names[0]), traj.column(names[1])
        ax.plot(x, y, color=colors[i % len(colors)], linewidth=1.2, label=f"from {text}")
        ax.plot([x[0]], [y[0]], "o", color=colors[i % len(colors)], markersize=4)
    ax.plot([0], [0], "+", color="red", markersize=10, mew=2,
            label="origin (the beacon)" if pt.paper else "origin")
    ax.set_xlabel(_label(names[0]), fontsize=8)
    ax.set_ylabel(_label(names[1]), fontsize=8)
    ax.tick_params(labelsize=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, color="#dddddd", linewidth=0.5)
    _legend(ax, ax.get_legend_handles_labels()[0])


def _legend(ax, handles):
    """Below the axes (it never hides the sets), in as many columns as fit."""
    if handles:
        ax.legend(handles=handles, fontsize=6.5, loc="upper center", frameon=False,
                  bbox_to_anchor=(0.5, -0.2), ncol=1, handlelength=1.6, borderaxespad=0.0)


def _txt(f) -> str:
    from ..spec.formula import to_infix
    return to_infix(f)


def _empty(model, panel: str, start) -> str | None:
    """Why a panel would be empty (it is then left out), or None."""
    from .simspec import reachability_spec, simulation_spec
    sim = simulation_spec(model)
    if panel == "invariants":
        return None if model.safety else "the spec has no safety property"
    if panel == "regions":
        reach = reachability_spec(model)
        return None if reach is not None and reach.regions else \
            "the spec has no reachability.regions"
    if panel == "attractor":
        if not model.safety:
            return "the spec has no safety property"
        return None if (sim.sets or sim.trajectories) else \
            "the spec has no simulation.sets or simulation.trajectories"
    if panel == "jaulin":
        return None if sim.sets else "the spec has no simulation.sets"
    if model.spec.data.get("cartesian") is None:
        return "the spec has no cartesian block"
    if start is None and not sim.trajectories:
        return "no start to simulate (simulation.from, --from or simulation.trajectories)"
    return None


def available_panels(model) -> list:
    """The panels the spec has something for (the default of --what)."""
    from .simspec import simulation_spec
    sim = simulation_spec(model)
    start = (sim.start, sim.start_text) if sim.start is not None else None
    return [p for p in PANELS if _empty(model, p, start) is None]


def parse_what(text: str | None, model=None) -> list:
    if not text:
        return available_panels(model) if model is not None else list(PANELS)
    out = []
    for part in text.split(","):
        p = part.strip().lower()
        if not p:
            continue
        if p in ALIASES:
            if ALIASES[p] is None:
                return available_panels(model) if model is not None else list(PANELS)
            p = ALIASES[p]
        if p not in PANELS:
            raise ValueError(f"unknown panel '{part.strip()}' (choose from "
                             f"{', '.join(PANELS)}, sets, all)")
        if p not in out:
            out.append(p)
    if not out:
        raise ValueError("no panel chosen")
    return out


def render(model, what: list, fmt: str = "png", *, grid: int = 500, start=None,
           until: float | None = None, dpi: int = 150) -> PlotResult:
    """Draw the panels; ``start`` is (state, text) for the trajectory panels (default: the
    spec's simulation.from); ``until`` the trajectories' horizon (default simulation.until).
    A panel with nothing to draw is left out (with a note); none left is a SpecError."""
    from matplotlib.figure import Figure
    from ..errors import SpecError
    if fmt not in FORMATS:
        raise ValueError(f"unknown image format '{fmt}' (use .png, .svg or .pdf)")
    from .simspec import simulation_spec
    sim = simulation_spec(model)
    if start is None and sim.start is not None:
        start = (sim.start, sim.start_text)
    notes, drawn, empty = [], [], []
    for panel in what:
        why = _empty(model, panel, start)
        if why is None:
            drawn.append(panel)
        else:
            notes.append(f"{panel}: left out ({why})")
            empty.append(f"{panel}: {why}")
    if not drawn:
        why = ("; ".join(empty) if empty else "the spec has no safety property, "
               "reachability.regions, simulation.sets or cartesian block")
        raise SpecError(f"nothing to draw ({why})", file=model.source)
    pt = _Painter(model, grid, until)
    pt.title_width = 80 if len(drawn) == 1 else 44
    if pt.plane.note != "simulation.window":
        notes.append(f"window {pt.plane.note}")
    n = len(drawn)
    cols = 1 if n == 1 else 2
    rows = math.ceil(n / cols)
    size = (WIDTH, 5.6 if n == 1 else 3.45 * rows + 0.35)
    fig = Figure(figsize=size, facecolor="white", layout="constrained")
    fig.get_layout_engine().set(h_pad=0.06, w_pad=0.06, hspace=0.02, wspace=0.04)
    gs = fig.add_gridspec(rows, 2 * cols)
    for k, panel in enumerate(drawn):
        r, c = divmod(k, cols)
        if cols == 2 and k == n - 1 and n % 2:       # the last of an odd count: centred
            ax = fig.add_subplot(gs[r, 1:3])
        else:
            ax = fig.add_subplot(gs[r, 2 * c:2 * c + 2])
        if panel == "invariants":
            _panel_invariants(pt, ax, notes, start)
        elif panel == "regions":
            _panel_regions(pt, ax, notes, start)
        elif panel == "attractor":
            _panel_attractor(pt, ax, notes)
        elif panel == "jaulin":
            _panel_jaulin(pt, ax, notes)
        else:
            _panel_xy(pt, ax, notes, start)
    fig.suptitle(model.title, fontsize=11)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, facecolor="white")
    return PlotResult(buf.getvalue(), list(drawn), notes, size, pt.jumps)
