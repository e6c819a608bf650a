"""The commands ``skverify simulate``, ``skverify plot`` and ``skverify areas``, and the
falsification step of ``skverify check --falsify N`` (wiring and printing only)."""
from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

import click

from .support import handle_errors, load_model, spec_argument, write_atomic
from ..errors import SpecError
from ..report import plural

__all__ = ["simulate_command", "plot_command", "areas_command", "run_falsification",
           "start_from"]

NOT_A_PROOF = "simulation uses floating point; it refutes claims by example and proves nothing"


# ---------------------------------------------------------------------------------------------
# shared pieces

def start_from(model, text: str | None, *, flag: str = "--from"):
    """The start state: ``--from`` text, else the spec's ``simulation.from``."""
    from ..sim.simspec import parse_assignments, simulation_spec, start_state
    if text is not None:
        return start_state(model, parse_assignments(text, model, file=flag, what=flag),
                           file=flag, what=flag), text
    sim = simulation_spec(model)
    if sim.start is None:
        base = ", ".join(f"{v.name}=..." for v in model.variables if v.abstracts is None)
        raise SpecError(f"no start state: give {flag} \"{base}\" (or simulation.from in the spec)",
                        file=flag)
    return sim.start, sim.start_text


CONSTANTS_HELP = ("Values of the spec's symbolic constants (c: {assume: ...}) for this run, e.g. "
                  "\"c=4/5, g=981/100\" (exact terms; each must satisfy its assumption); "
                  "overrides simulation.constants.")


def simulation_model_of(spec, constants: str | None):
    """The spec's model with its symbolic constants given their simulation values."""
    from ..sim.constants import simulation_model
    return simulation_model(load_model(spec), constants)


def _state_text(state, names) -> str:
    return ", ".join(f"{k}={state[k]:.6g}" for k in names if k in state)


def _intervals(iv) -> str:
    return " ".join(f"[{a:.4g}, {'end' if b is None else f'{b:.4g}'}]" for a, b in iv)


def render_trajectory(model, traj, start_text: str, goal: str | None, until: float) -> str:
    """The text report of one simulation."""
    base = [v.name for v in model.variables if v.abstracts is None]
    shown = list(traj.names) + [n for n in base if n not in traj.names] \
        if traj.coordinates == "cartesian" else base
    derived = [v.name for v in model.variables if v.abstracts is not None]
    completed = f" ({_state_text(traj.start, derived)})" if derived else ""
    where = (f"cartesian coordinates ({', '.join(traj.names)})"
             if traj.coordinates == "cartesian"
             else f"the model's coordinates ({', '.join(base)})")
    lines = [f"{model.source}: simulate from {start_text}{completed} in {where}, "
             f"until t={until:g}"]
    for ev in traj.events:
        if ev.kind == "end":
            continue
        lines.append(f"  t={ev.t:<10.6g} {ev.kind:<14} {ev.detail}  at "
                     f"{_state_text(ev.state, shown)}")
    regions = {k: v for k, v in traj.visits.items() if traj.watch_kinds.get(k) == "region"}
    if regions:
        visited = "; ".join(f"{k} {_intervals(v)}" for k, v in regions.items() if v)
        lines.append(f"  regions visited: {visited or 'none'}")
    if goal is not None:
        t_goal = traj.first_time(goal)
        lines.append(f"  goal {goal}: " + (f"reached at t={t_goal:.6g}" if t_goal is not None
                                           else "not reached"))
    for k, v in traj.visits.items():
        kind = traj.watch_kinds.get(k)
        if kind == "invariant":
            if not v:
                lines.append(f"  {k}: never entered")
            elif v[0][0] == 0.0 and v[0][1] is None:
                lines.append(f"  {k}: holds from the start and is never left")
            elif v[0][0] == 0.0:
                lines.append(f"  {k}: holds at the start and is LEFT at t={v[0][1]:.6g} "
                             f"(violated-in-simulation)")
            else:
                left = [b for a, b in v if b is not None]
                lines.append(f"  {k}: entered at t={v[0][0]:.6g}"
                             + (f", left at t={left[0]:.6g}" if left else ", never left"))
        elif kind == "set":
            lines.append(f"  set {k}: " + (_intervals(v) if v else "never entered"))
    for s in traj.sliding:
        to = s["to"] or {}
        lines.append(f"  sliding on {s['surface']} between {s['modes'][0]} and {s['modes'][1]}: "
                     f"t={s['t0']:.6g}..{s['t1'] if s['t1'] is None else format(s['t1'], '.6g')}, "
                     f"from {_state_text(s['from'], shown)} to {_state_text(to, shown)}")
    tols = sorted({v for v in traj.watch_tols.values() if v is not None})
    if tols:
        tol = "/".join(f"{v:.3g}" for v in tols)
        lines.append(f"  (set membership up to a tolerance of {tol} times the size of each "
                     f"comparison's terms: <= and = hold within it, < and != by more than it; an "
                     f"invariant is left only beyond it, and at least {tol} beyond)")
    moves = (f"{plural(traj.jumps, 'jump')}" if traj.hybrid else
             f"{plural(traj.switches, 'switch', 'switches')}, "
             f"{plural(len(traj.sliding), 'sliding interval')}")
    lines.append(f"  end: {traj.message}; {moves}, "
                 f"{plural(len(traj.t), 'sample')} in {traj.seconds:.3g} s; coherence drift "
                 f"{traj.coherence_drift:.2g}")
    lines.append(f"  ({NOT_A_PROOF})")
    return "\n".join(lines)


def _write_csv(path: Path, traj) -> None:
    header, rows = traj.rows()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    write_atomic(path, buf.getvalue())


# ---------------------------------------------------------------------------------------------
# simulate

@click.command("simulate", short_help="Simulate the hybrid program from one start (floats; no proof).")
@spec_argument
@click.option("--from", "start", metavar="ASSIGNMENTS",
              help="Start state in the model's base variables, e.g. \"d=10, phi=2\" (terms of the "
                   "spec grammar: 7*pi/4, s/2); g, h, e follow from the abstraction links. "
                   "Default: the spec's simulation.from.")
@click.option("--until", "until", type=click.FloatRange(min=0, min_open=True), metavar="T",
              help="Horizon (default: the spec's simulation.until, else 40).")
@click.option("--cartesian", is_flag=True,
              help="Integrate the spec's cartesian block (x, y, theta) instead of the model's own "
                   "state (polar for station keeping); crosses d = 0.")
@click.option("--json", "as_json", is_flag=True,
              help="Print the trajectory (events, visits, samples) as JSON, and nothing else.")
@click.option("--csv", "csv_file", type=click.Path(path_type=Path, dir_okay=False),
              help="Also write the samples (t, mode, variables) to this CSV file.")
@click.option("--constants", "constants", metavar="ASSIGNMENTS", help=CONSTANTS_HELP)
@handle_errors
def simulate_command(spec, start, until, cartesian, as_json, csv_file, constants):
    """Simulate SPEC's hybrid program numerically from one coherent start.

    Modes switch where their domains end (event detection on the switching surfaces); sliding
    along a surface where both modes push towards it is detected and followed (Filippov);
    chattering is bounded.  Reports mode switches, sliding intervals, the regions of the
    reachability block visited and when, the goal, and each safety invariant entered or left.
    Set membership is read with the spec's simulation.tolerance (default 1e-7), relative to the
    size of each comparison's terms: <= and = hold within it, < and != by more than it, so sets
    that share a boundary hand over at one time, in either coordinates.
    A run in the model's own coordinates stops at a finite-time blow-up (station keeping:
    e = 1/d as d -> 0, the paper's phi = 0 case); --cartesian crosses it.

    With transitions (an automaton) the run starts in initial_mode (else the first mode whose
    domain holds), takes a transition as soon as its guard holds (an event), applies its reset
    (x: '*' keeps the old value, and says so), and stops when the mode's flow leaves its domain
    with no transition enabled (blocked) or when jumps accumulate (a Zeno run, e.g. a bouncing
    ball with c < 1: 50 jumps within 0.001 time units; cut with a message).

    Exit status: 0 simulated; 1 a safety invariant that held at the start was left
    (violated-in-simulation); 2 bad input (unknown variable in --from, incoherent state, spec).
    Simulation uses floating point and proves nothing.
    """
    from ..sim.simspec import cartesian_spec, simulation_spec
    from ..sim.simulate import SimOptions, Simulator

    model = simulation_model_of(spec, constants)
    sim = simulation_spec(model)
    state, text = start_from(model, start)
    cs = cartesian_spec(model)
    if cartesian and cs is None:
        raise click.UsageError("--cartesian: the spec has no cartesian block")
    if cartesian and model.has_transitions:
        raise click.UsageError("--cartesian: a spec with transitions is simulated in the "
                               "model's own coordinates")
    from ..sim.simspec import watch_sets
    watch, goal = watch_sets(model, sim)
    options = SimOptions(until=until or sim.until, max_step=sim.max_step, tol=sim.tolerance)
    traj = Simulator(model, coordinates="cartesian" if cartesian else "polar", cartesian=cs,
                     watch=watch, options=options).run(state)
    if csv_file:
        _write_csv(csv_file, traj)
    if as_json:
        out = {"spec": model.source, "from": text, "goal": goal, **traj.to_json()}
        click.echo(json.dumps(out, indent=1))
    else:
        click.echo(render_trajectory(model, traj, text, goal, options.until))
    left = any(traj.watch_kinds.get(k) == "invariant" and v and v[0][0] == 0.0
               and v[0][1] is not None for k, v in traj.visits.items())
    sys.exit(1 if left else 0)


# ---------------------------------------------------------------------------------------------
# check --falsify

def run_falsification(model, n: int, seed: int, outdir: Path, *, only=()) -> tuple[str, list, bool]:
    """Run the falsifier; write each counterexample trajectory (CSV + JSON) under ``outdir``.
    Returns (text report, JSON-ready list, whether some claim was refuted)."""
    from ..sim.falsify import falsify
    results = falsify(model, n, seed=seed, only=only)
    lines = [f"falsify: {n} seeded samples per claim (seed {seed}); {NOT_A_PROOF}"]
    out = []
    refuted = False
    width = max((len(r.claim.id) for r in results), default=10)
    for r in results:
        entry = r.to_json()
        if r.first is not None:
            refuted = True
            stem = r.claim.id.replace("/", "-")
            csv_path = Path(outdir) / f"{stem}.csv"
            json_path = Path(outdir) / f"{stem}.json"
            _write_csv(csv_path, r.first.trajectory)
            write_atomic(json_path, json.dumps({"spec": model.source, **entry,
                                                "trajectory": r.first.trajectory.to_json()},
                                               indent=1))
            entry["files"] = [str(csv_path), str(json_path)]
            where = f"{model.source}:{r.claim.line}" if r.claim.line else model.source
            lines.append(f"violated-in-simulation  {r.claim.id:<{width}}  {r.counterexamples}/"
                         f"{r.samples} trajectories  {r.seconds:6.2f}s")
            lines.append(f"         {where}: {r.first.message}")
            lines.append(f"         trajectory: {csv_path} , {json_path}")
        else:
            extra = ""
            if r.worst_fraction is not None and r.samples:
                extra = f"; target reached within {r.worst_fraction:.0%} of p(x0)/epsilon at worst"
            lines.append(f"{'not falsified' if r.samples else 'no samples':<22} "
                         f"{r.claim.id:<{width}}  0/{r.samples} trajectories  {r.seconds:6.2f}s"
                         f"{extra}")
        for note in r.notes:
            lines.append(f"         note: {note}")
        out.append(entry)
    return "\n".join(lines), out, refuted


# ---------------------------------------------------------------------------------------------
# plot

@click.command("plot", short_help="Draw the phase plane: sets, sliding set, trajectories.")
@spec_argument
@click.option("-o", "--output", "output", type=click.Path(path_type=Path, dir_okay=False),
              help="Image file; the format follows the extension: .png, .svg or .pdf "
                   "(default: <spec name>.png).")
@click.option("--what", "what", metavar="PANELS",
              help="Comma-separated panels (default: all that the spec has data for): invariants (paper Fig. 3), regions "
                   "(Fig. 4, with a trajectory to the goal), attractor (Fig. 5: invariant, nested "
                   "set, sliding set, looping trajectory), jaulin or sets (Fig. 6), trajectories "
                   "(the vehicle's path in (x, y)).")
@click.option("--from", "start", metavar="ASSIGNMENTS",
              help="Start of the drawn trajectory (default: the spec's simulation.from).")
@click.option("--until", "until", type=click.FloatRange(min=0, min_open=True), metavar="T",
              help="Horizon of the drawn trajectories (default: the spec's simulation.until).")
@click.option("--grid", "grid", type=click.IntRange(50, 3000), default=500, show_default=True,
              help="Grid points along the plane's x axis on which the formulas are evaluated.")
@click.option("--constants", "constants", metavar="ASSIGNMENTS", help=CONSTANTS_HELP)
@handle_errors
def plot_command(spec, output, what, start, until, grid, constants):
    """Draw SPEC's phase plane (simulation.window, e.g. phi x d) with matplotlib.

    Every set is drawn from the spec's own formulas evaluated on a grid (safety invariants,
    reachability regions, simulation.sets): filled where its margin is >= 0 and contoured at 0
    (smooth boundaries), with its formula typeset in the legend.  The sliding set is computed
    from the modes' fields on the switching surfaces; trajectories are simulated.  The figure
    is 7 in wide (two panels a row); two variables without a range are drawn at equal scale.
    Panels with nothing to draw are left out (noted); none left is exit 2.

    Window: simulation.window when the spec gives it; otherwise the plane is the spec's two
    variables without 'abstracts' (an angle on the x axis, over its range), and each other
    axis spans the bounds of the safety invariants and inits, the reachability regions and
    simulation.sets (their bounded sides) and the simulation starts, plus 10% on each side.
    Bounds are sampled on
    grids and decided where z3 proves a rounded one; a variable no set bounds gets [-10, 10]
    ([0, 10] when the coherence keeps it positive).  The note printed says which.

    Exit status: 0 image written; 2 bad input (spec, flag, nothing to draw).
    """
    from ..sim.plot import parse_what, render
    model = simulation_model_of(spec, constants)
    try:
        panels = parse_what(what, model)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="--what") from None
    output = output or Path(f"{model.name}.png")
    fmt = output.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg", "pdf"):
        raise click.BadParameter(f"'{output}': the extension must be .png, .svg or .pdf",
                                 param_hint="-o")
    state = start_from(model, start) if start is not None else None
    result = render(model, panels, fmt, grid=grid, start=state, until=until)
    write_atomic(output, result.data)
    click.echo(f"{output}: {', '.join(result.panels)} ({result.size[0]:g} x {result.size[1]:g} in)")
    for note in result.notes:
        click.echo(f"  note: {note}")


# ---------------------------------------------------------------------------------------------
# areas

@click.command("areas", short_help="Areas of the invariants, sets and regions, with error bounds.")
@spec_argument
@click.option("--depth", "depth", type=click.IntRange(0, 12), default=9, show_default=True,
              help="Refinements of the interval enclosure (each halves the cells; the bracket "
                   "width roughly halves).")
@click.option("--json", "as_json", is_flag=True, help="Print the areas as JSON, and nothing else.")
@click.option("--constants", "constants", metavar="ASSIGNMENTS", help=CONSTANTS_HELP)
@handle_errors
def areas_command(spec, depth, as_json, constants):
    """Measure the area, within the window, of each safety invariant, each
    simulation.sets entry and each reachability region.  The window is simulation.window, else
    chosen from the spec's sets as for plot (see skverify plot --help): the bounds of the
    safety invariants and inits, regions and simulation.sets, sampled and decided by z3 where it
    can, plus 10%.

    Two methods: (1) for each x (phi) the set's section in y (d) is exact (the real roots of the
    atoms, rational in d after g = cos(phi), h = sin(phi), e = 1/d, cut the window; the truth is
    read between them) and is integrated over x by adaptive Gauss-Kronrod quadrature (quad's
    error *estimate*); (2) a guaranteed enclosure [lower, upper] by interval arithmetic on cells
    refined DEPTH times (rounded outwards), whose width is a true error bound.  Floating point:
    a measurement, not a proof obligation.

    Exit status: 0 measured; 2 bad input.
    """
    from ..sim.areas import area
    from ..sim.phase import plane_of
    from ..sim.simspec import reachability_spec, simulation_spec
    model = simulation_model_of(spec, constants)
    sim = simulation_spec(model)
    plane = plane_of(model, sim)
    items = [(f"invariant {n}", "invariant", p.invariant) for n, p in model.safety.items()
             if p.invariant is not None]
    items += [(n, "set", f) for n, f in sim.sets.items()]
    reach = reachability_spec(model)
    if reach is not None:
        items += [(n, "region", f) for n, f in reach.regions.items()]
    results = [area(plane, n, k, f, depth=depth) for n, k, f in items]
    window = {plane.x: list(plane.xlim), plane.y: list(plane.ylim)}
    if as_json:
        click.echo(json.dumps({"spec": model.source, "window": window, "window_area": plane.area,
                               "window_source": plane.note,
                               "depth": depth, "areas": [r.to_json() for r in results]},
                              indent=1))
        return
    click.echo(f"{model.source}: areas in the window {plane.x} in [{plane.xlim[0]:.6g}, "
               f"{plane.xlim[1]:.6g}] x {plane.y} in [{plane.ylim[0]:.6g}, {plane.ylim[1]:.6g}] "
               f"(area {plane.area:.6g})")
    if plane.note != "simulation.window":
        click.echo(f"  (window {plane.note})")
    width = max(len(r.name) for r in results) if results else 10
    click.echo(f"  {'set':<{width}}  {'area (sections + quad)':>24}  {'quad err. est.':>14}  "
               f"rigorous enclosure (depth {depth})")
    for r in results:
        enc = (f"[{r.lower:.6f}, {r.upper:.6f}]  width {r.upper - r.lower:.2g}"
               if r.lower is not None else "n/a")
        click.echo(f"  {r.name:<{width}}  {r.value:>24.10f}  {r.quad_error:>14.2g}  {enc}"
                   + (f"  ({r.note})" if r.note else ""))
    invs = [r for r in results if r.kind == "invariant"]
    for r in results:
        if r.kind == "set" and invs and invs[0].value > 0:
            click.echo(f"  ratio {r.name} / {invs[0].name} = {r.value / invs[0].value:.4f}")
    click.echo("  (floating point: a measurement, not a proof)")
