"""Claim results -> text, JSON or JUnit XML; and the exit code.

Every report leads with the claims (one line each: verdict, id, the method that proved it or was
tried), then the obligations: the premises of the proofs that succeeded, and those of the
methods that failed (only with ``verbose``, or when the claim is not proved).
"""
from __future__ import annotations

import json
from typing import Sequence

from ..backends.base import Verdict, format_value
from ..prove.claims import ClaimResult, ClaimVerdict, obligation_status, summarise

__all__ = ["render_text", "render_json", "render_junit", "exit_code", "obligation_rows",
           "EXIT_INTERRUPTED", "plural"]

EXIT_INTERRUPTED = 130

_LABEL = {ClaimVerdict.PROVED: "PROVED", ClaimVerdict.FALSE: "FALSE",
          ClaimVerdict.NOT_PROVED: "NOT PROVED", ClaimVerdict.UNKNOWN: "UNKNOWN",
          ClaimVerdict.CONDITIONAL: "CONDITIONAL"}


def plural(n: int, word: str, many: str | None = None) -> str:
    """``1 claim``, ``2 claims`` (``many`` for irregular plurals)."""
    return f"{n} {word if n == 1 else (many or word + 's')}"


def exit_code(claims: Sequence[ClaimResult], interrupted: bool = False) -> int:
    """0 when every claim is proved, 1 otherwise, 130 when the run was interrupted."""
    if interrupted:
        return EXIT_INTERRUPTED
    return 0 if claims and all(c.verdict is ClaimVerdict.PROVED for c in claims) else 1


def obligation_rows(claims: Sequence[ClaimResult], verbose: bool = False) -> list:
    """(claim, attempt) for every obligation to show, each obligation id once: the premises of
    the proofs that succeeded; failed premises of superseded methods only with ``verbose`` or
    when the claim is not proved."""
    seen, rows = set(), []
    for c in claims:
        show_all = verbose or c.verdict is not ClaimVerdict.PROVED
        for a in c.attempts:
            if a.obligation.id in seen or not (a.used or show_all):
                continue
            seen.add(a.obligation.id)
            rows.append((c, a))
    return rows


def _cex_text(cex) -> str:
    return ", ".join(f"{k}={format_value(v)}" for k, v in cex.items())


def _obligation_summary(rows) -> dict:
    counts = {"proved": 0, "failed": 0, "unknown": 0, "error": 0}
    for _, a in rows:
        counts[obligation_status(a.result)] += 1
    return counts


def _tail(spec_file: str, claims, rows, stats: dict | None, interrupted: bool) -> str:
    c = summarise(claims)
    parts = [f"{c['proved']}/{plural(len(claims), 'claim')} proved"]
    for key, word in (("false", "false"), ("not_proved", "not proved"), ("unknown", "unknown"),
                      ("conditional", "conditional")):
        if c[key]:
            parts.append(f"{c[key]} {word}")
    o = _obligation_summary(rows)
    obs = f"{plural(len(rows), 'obligation')}: {o['proved']} proved"
    for key in ("failed", "unknown", "error"):
        if o[key]:
            obs += f", {o[key]} {key}"
    text = f"{spec_file}: {', '.join(parts)}; {obs}"
    if stats and stats.get("cache_hits"):
        text += f"; {plural(stats['cache_hits'], 'answer')} from the cache"
    if interrupted:
        text += " (interrupted)"
    return text


def render_text(spec_file: str, claims: Sequence[ClaimResult], *, verbose: bool = False,
                stats: dict | None = None, interrupted: bool = False, notes: Sequence = ()) -> str:
    lines = []
    width = max((len(c.id) for c in claims), default=10)
    for c in claims:
        label = _LABEL[c.verdict]
        how = c.method if c.verdict is ClaimVerdict.PROVED else (c.method or "-")
        lines.append(f"{label:<11} {c.id:<{width}}  {how}")
        where = f"{spec_file}:{c.line}" if c.line else spec_file
        if c.verdict is not ClaimVerdict.PROVED or verbose:
            lines.append(f"{'':12}{where}: {c.statement}")
        if verbose and c.rule:
            lines.append(f"{'':12}rule: {c.rule}")
        if c.verdict is ClaimVerdict.FALSE and c.counterexample is not None:
            when = f" (run of duration {c.counterexample_time})" if c.counterexample_time else ""
            lines.append(f"{'':12}counterexample: {_cex_text(c.counterexample)}{when}")
        if c.reason and c.verdict is not ClaimVerdict.PROVED:
            lines.append(f"{'':12}reason: {c.reason}")
        for a in c.assumptions:
            lines.append(f"{'':12}assumes: {a}")
        for n in c.notes:
            lines.append(f"{'':12}scope: {n}")
    for n in notes:
        lines.append(f"note: {n}")
    rows = obligation_rows(claims, verbose)
    if rows:
        lines.append("")
        lines.append("obligations:")
    owidth = max((len(a.obligation.id) for _, a in rows), default=10)
    for c, a in rows:
        r, ob = a.result, a.obligation
        status = obligation_status(r)
        src = "cache" if getattr(r, "cached", False) else r.backend
        lines.append(f"{status:<8} {ob.id:<{owidth}}  {r.seconds:6.3f}s  {src}")
        if r.verdict is not Verdict.PROVED or verbose:
            where = f"{spec_file}:{ob.provenance.line}" if ob.provenance.line else spec_file
            lines.append(f"{'':9}{where}: {ob.description}")
            if r.counterexample:
                lines.append(f"{'':9}counterexample: {_cex_text(r.counterexample)}")
            if r.reason and r.verdict is not Verdict.PROVED:
                lines.append(f"{'':9}reason: {r.reason}")
            if r.verdict is Verdict.REFUTED and not a.used:
                lines.append(f"{'':9}(a premise of {a.rule}, which did not apply; this says "
                             f"nothing about the claim by itself)")
    lines.append("")
    lines.append(_tail(spec_file, claims, rows, stats, interrupted))
    return "\n".join(lines)


def _obligation_json(c: ClaimResult, a) -> dict:
    ob, r = a.obligation, a.result
    return {
        "id": ob.id, "claim": c.id, "method": a.rule, "used": a.used,
        "description": ob.description, "status": obligation_status(r), "backend": r.backend,
        "cached": bool(getattr(r, "cached", False)), "seconds": round(r.seconds, 6),
        "counterexample": ({k: format_value(v) for k, v in r.counterexample.items()}
                           if r.counterexample else None),
        "reason": r.reason, "assumptions": list(ob.assumptions),
        "provenance": {"theorem": ob.provenance.theorem, "lemma": ob.provenance.lemma,
                       "premise": ob.provenance.premise, "mode": ob.provenance.mode,
                       "line": ob.provenance.line},
    }


def render_json(spec_file: str, claims: Sequence[ClaimResult], *, stats: dict | None = None,
                interrupted: bool = False, verbose: bool = True) -> str:
    rows = obligation_rows(claims, verbose)
    out = {
        "spec": spec_file,
        "claims": [{
            "id": c.id, "kind": c.kind, "statement": c.statement, "verdict": c.verdict.key,
            "method": c.method, "rule": c.rule or c.method, "obligations": c.obligation_ids,
            "counterexample": ({k: format_value(v) for k, v in c.counterexample.items()}
                               if c.counterexample is not None else None),
            "counterexample_time": (str(c.counterexample_time)
                                    if c.counterexample_time is not None else None),
            "reason": c.reason, "assumptions": list(c.assumptions), "depends": list(c.depends),
            "line": c.line} for c in claims],
        "obligations": [_obligation_json(c, a) for c, a in rows],
        "summary": {"claims": summarise(claims), "obligations": _obligation_summary(rows),
                    "cache_hits": (stats or {}).get("cache_hits", 0)},
        "interrupted": interrupted,
    }
    return json.dumps(out, indent=2)


def render_junit(spec_file: str, claims: Sequence[ClaimResult]) -> str:
    """One test case per claim; its obligations as properties."""
    # imported here: xml.sax.saxutils imports urllib.request, http.client and email (~45 ms
    # that a run without --junit does not need)
    from xml.sax.saxutils import escape, quoteattr
    c = summarise(claims)
    failures = c["false"] + c["not_proved"] + c["conditional"]
    errors = c["unknown"]
    total = sum(a.result.seconds for cl in claims for a in cl.attempts)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<testsuites name="skverify" tests="{len(claims)}" failures="{failures}" '
           f'errors="{errors}" time="{total:.3f}">',
           f'  <testsuite name={quoteattr(spec_file)} tests="{len(claims)}" '
           f'failures="{failures}" errors="{errors}" time="{total:.3f}">']
    for cl in claims:
        seconds = sum(a.result.seconds for a in cl.attempts)
        out.append(f'    <testcase classname={quoteattr(cl.kind)} name={quoteattr(cl.id)} '
                   f'time="{seconds:.3f}">')
        out.append("      <properties>")
        out.append(f'        <property name="method" value={quoteattr(cl.method)}/>')
        for a in cl.attempts:
            if a.used or cl.verdict is not ClaimVerdict.PROVED:
                out.append(f'        <property name={quoteattr("obligation " + a.obligation.id)} '
                           f'value={quoteattr(obligation_status(a.result))}/>')
        out.append("      </properties>")
        detail = cl.statement
        if cl.counterexample is not None:
            detail += f"\ncounterexample: {_cex_text(cl.counterexample)}"
        if cl.reason:
            detail += f"\n{cl.reason}"
        for a in cl.assumptions:
            detail += f"\nassumes: {a}"
        if cl.verdict in (ClaimVerdict.FALSE, ClaimVerdict.NOT_PROVED, ClaimVerdict.CONDITIONAL):
            out.append(f'      <failure message={quoteattr(str(cl.verdict) + ": " + cl.reason)}>'
                       f'{escape(detail)}</failure>')
        elif cl.verdict is ClaimVerdict.UNKNOWN:
            out.append(f'      <error message={quoteattr("unknown: " + cl.reason)}>'
                       f'{escape(detail)}</error>')
        out.append("    </testcase>")
    out += ["  </testsuite>", "</testsuites>", ""]
    return "\n".join(out)
