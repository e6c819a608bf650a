"""Plans: generators that yield batches of obligations and receive their results.

A plan yields a list of obligations (a batch: independent of each other), is sent the list of
their results in the same order, and finally returns its outcome (``StopIteration.value``).
``parallel`` merges several plans into one; ``drive`` runs a plan to its end over a decider
(anything with ``decide(list[Obligation]) -> list[Result]``).
"""
from __future__ import annotations

from typing import Any, Generator, Iterable

__all__ = ["parallel", "drive", "decide_one"]


def parallel(plans: Iterable[Generator]) -> Generator:
    """Run several sub-plans as one: their batches are merged; returns their outcomes (in the
    order of ``plans``)."""
    plans = list(plans)
    outcomes: list = [None] * len(plans)
    current: dict = {}
    for i, p in enumerate(plans):
        try:
            current[i] = next(p)
        except StopIteration as stop:
            outcomes[i] = stop.value
    while current:
        order = sorted(current)
        batch = [t for i in order for t in current[i]]
        values = yield batch
        pos = 0
        nxt = {}
        for i in order:
            n = len(current[i])
            mine, pos = values[pos:pos + n], pos + n
            try:
                nxt[i] = plans[i].send(mine)
            except StopIteration as stop:
                outcomes[i] = stop.value
        current = nxt
    return outcomes


def drive(plan: Generator, decider) -> Any:
    """Run ``plan`` to its end, deciding each batch with ``decider.decide`` (after
    ``decider.start()``, when it has one: a plan may start a thread, see spec_claims)."""
    start = getattr(decider, "start", None)
    if start is not None:
        start()
    try:
        batch = next(plan)
        while True:
            results = decider.decide(batch) if batch else []
            batch = plan.send(results)
    except StopIteration as stop:
        return stop.value
    except BaseException:    # Ctrl-C, an error: the plan's own clean-up runs now (closed)
        plan.close()
        raise


def decide_one(obligation) -> Generator:
    """A sub-plan deciding one obligation; returns its result."""
    (result,) = yield [obligation]
    return result
