"""Claims and their verdicts.

A claim is what a user asks about: a safety property, the coherence invariant, the abstraction
links, a reachability lemma, Theorem 2, an imported archive entry.  Its verdict:

* ``proved``: by the rule named in ``method``, resting on the obligations marked used;
* ``false``: a real counterexample, certified exactly (a state of the precondition outside the
  postcondition, or a run of the system that violates the claim);
* ``not proved``: every method was tried; each failed at a premise (``reason`` names them);
* ``unknown``: a time limit or an unsupported construct, with which;
* ``conditional``: every obligation proved, but the proof rests on an assumption the tool has
  not discharged (listed in ``assumptions``) -- never counted as proved.

Obligations (the premises of one method) get ``proved``, ``failed`` (a state where that premise
does not hold: this says nothing about the claim), ``unknown`` or ``error``.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field

from ..backends.base import Result, Verdict
from .invariance import Attempt

__all__ = ["ClaimVerdict", "ClaimResult", "obligation_status", "worst_attempt_verdict",
           "summarise"]


class ClaimVerdict(enum.Enum):
    PROVED = "proved"
    FALSE = "false"
    NOT_PROVED = "not proved"
    UNKNOWN = "unknown"
    CONDITIONAL = "conditional"

    @property
    def key(self) -> str:
        """The JSON/summary key: proved, false, not_proved, unknown, conditional."""
        return self.value.replace(" ", "_")

    def __str__(self) -> str:
        return self.value


def obligation_status(result: Result) -> str:
    """proved / failed / unknown / error (a REFUTED premise is 'failed': it says nothing about
    the claim by itself)."""
    return {Verdict.PROVED: "proved", Verdict.REFUTED: "failed", Verdict.UNKNOWN: "unknown",
            Verdict.ERROR: "error"}[result.verdict]


@dataclass
class ClaimResult:
    id: str
    kind: str                          # safety, coherence, abstraction, reachability, kyx
    statement: str
    verdict: ClaimVerdict
    method: str = ""                   # the rule(s) that proved it, or that were tried
    attempts: list = field(default_factory=list)      # Attempt: every obligation decided for it
    counterexample: dict | None = None                # name -> exact value (a false claim)
    counterexample_time: object = None                # the run's duration, when a run shows it
    reason: str = ""
    assumptions: tuple = ()
    depends: tuple = ()                # ids of the claims it rests on
    line: int | None = None
    proofs: dict = field(default_factory=dict)         # mode -> InvarianceOutcome (for generate)
    notes: tuple = ()
    witness: object = None             # a run seen violating the claim in a simulation only
    rule: str = ""                     # the whole proof rule, when ``method`` abbreviates it
    invariant: object = None           # a loop invariant the tool generated (spec gave none)

    @property
    def used(self) -> list:
        return [a for a in self.attempts if a.used]

    @property
    def obligation_ids(self) -> list:
        return [a.obligation.id for a in self.used]


def worst_attempt_verdict(attempts) -> Verdict:
    return max((a.result.verdict for a in attempts), default=Verdict.PROVED)


def summarise(claims) -> dict:
    counts = {v.key: 0 for v in ClaimVerdict}
    for c in claims:
        counts[c.verdict.key] += 1
    return counts


def fixed_attempts(obligations, results, rule: str = "") -> list:
    """Attempts for obligations that are all premises of one fixed proof (all used)."""
    return [Attempt(o, r, rule or o.kind, used=True) for o, r in zip(obligations, results)]
