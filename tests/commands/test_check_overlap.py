"""``check`` decides the other claims while it builds the reachability obligations
(commands/check.py ``_decide_claims``): the recorder serves an obligation decided before from
its answer, and an interrupted run lists only claims it can name without building them."""
from __future__ import annotations

import sympy

from stationkeep_cli.backends.base import Result, Verdict
from stationkeep_cli.commands.check import Recorder, _listable
from stationkeep_cli.commands.support import load_model
from stationkeep_cli.obligation import Obligation, Provenance
from stationkeep_cli.obligations.reach import obligations_built
from stationkeep_cli.prove.spec_claims import claim_ids

x = sympy.Symbol("x", real=True)


class _Counting:
    def __init__(self):
        self.asked = []

    def decide(self, obs):
        self.asked += [o.id for o in obs]
        return [Result(o.id, "z3", Verdict.PROVED) for o in obs]


def _ob(name, formula, limit=None):
    return Obligation(id=name, formula=formula, description="", provenance=Provenance("t"),
                      kind="implication", time_limit=limit)


def test_the_recorder_decides_an_obligation_once():
    d = _Counting()
    rec = Recorder(d)
    a, b = _ob("a", x ** 2 >= x), _ob("b", x ** 2 + 1 > x)
    assert [r.obligation_id for r in rec.decide([a, b])] == ["a", "b"]
    again = rec.decide([b, _ob("c", x ** 4 >= x), a])
    assert [r.obligation_id for r in again] == ["b", "c", "a"]
    assert d.asked == ["a", "b", "c"]
    assert [o.id for o, _ in rec.decided] == ["a", "b", "c"]
    # the same id with another formula or time limit is another obligation
    rec.decide([_ob("a", x ** 2 + 2 >= x), _ob("b", x ** 2 + 1 > x, limit=5.0)])
    assert d.asked == ["a", "b", "c", "a", "b"]


def test_an_interrupted_run_lists_reachability_claims_only_once_they_are_built():
    model = load_model(None)
    assert not obligations_built(model)
    early = _listable(model, ())
    assert early and not any(c.startswith("reachability") for c in early)
    assert set(early) == set(claim_ids(model, reachability=False))
    assert _listable(model, ("reachability",)) == ("-",)
    claim_ids(model)                          # builds them
    assert obligations_built(model)
    assert _listable(model, ()) == ()
