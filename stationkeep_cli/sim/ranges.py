"""The picture of a parametric analysis (``skverify parameters --plot``): per parameter, each
claim's set as bars over the parameter axis (the others at their reference values), the
samples as marks: proved (dot), a premise refuted (cross), inside but not proved (ring).
Floats for drawing only; no I/O (returns the image bytes)."""
from __future__ import annotations

import io

__all__ = ["range_picture"]

FORMATS = ("png", "svg", "pdf")


def _window(analysis, p) -> tuple:
    """The axis limits: every finite end point and sample, with a margin."""
    xs = [float(v[p]) for r in analysis.ranges for v, *_ in r.checks]
    for r in analysis.ranges:
        for iv in r.sets.get(p, []):
            xs += [float(e) for e in (iv.lo, iv.hi) if e.is_finite]
    lo, hi = (min(xs), max(xs)) if xs else (-1.0, 1.0)
    pad = 0.08 * (hi - lo or 1.0)
    return lo - pad, hi + pad


def _bars(ax, ivs, y, lo, hi, exact: bool):
    for iv in ivs:
        a = lo if not iv.lo.is_finite else float(iv.lo)
        b = hi if not iv.hi.is_finite else float(iv.hi)
        if a == b:
            ax.plot([a], [y], marker="|", markersize=16, color="#2a7d2a")
            continue
        ax.barh(y, b - a, left=a, height=0.5, color="#8fd18f" if exact else "#d9efd9",
                edgecolor="#2a7d2a", hatch=None if exact else "//")


def _marks(ax, r, p, reference, y):
    for values, expect, verdict, _evidence, _ok in r.checks:
        if any(values[q] != reference[q] for q in reference if q != p):
            continue
        x = float(values[p])
        if not expect:
            ax.plot([x], [y], marker="x", color="#c0392b", markersize=8)
        elif verdict == "proved":
            ax.plot([x], [y], marker="o", color="#1e5c1e", markersize=5)
        else:
            ax.plot([x], [y], marker="o", mfc="none", color="#d68910", markersize=8)


def range_picture(analysis, title: str, fmt: str = "png", dpi: int = 120) -> bytes:
    """One panel per parameter; a row per claim."""
    from matplotlib.figure import Figure
    if fmt not in FORMATS:
        raise ValueError(f"unknown image format '{fmt}' (use .png, .svg or .pdf)")
    params = list(analysis.reference)
    claims = analysis.ranges
    fig = Figure(figsize=(9.5, 0.9 + 0.42 * len(claims) * len(params) + 0.6 * len(params)),
                 facecolor="white", layout="constrained")
    axes = fig.subplots(len(params), 1, squeeze=False)[:, 0]
    for ax, p in zip(axes, params):
        lo, hi = _window(analysis, p)
        for y, r in enumerate(claims):
            _bars(ax, r.sets.get(p, []), y, lo, hi, exact=not r.uncomputed)
            _marks(ax, r, p, analysis.reference, y)
        ax.set_yticks(range(len(claims)), [r.claim for r in claims], fontsize=8)
        ax.set_ylim(-0.6, len(claims) - 0.4)
        ax.invert_yaxis()
        ax.set_xlim(lo, hi)
        ax.axvline(float(analysis.reference[p]), color="#888888", lw=0.8, ls="--")
        ax.set_xlabel(f"{p.name} (others at the reference; dashed: the reference value)",
                      fontsize=9)
    fig.suptitle(f"{title}\nwhere each proof holds (hatched: an upper bound); samples: "
                 f"dot proved, x a premise refuted, ring inside but not proved", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, facecolor="white")
    return buf.getvalue()
