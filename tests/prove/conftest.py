from __future__ import annotations

import pytest

from stationkeep_cli.backends.z3backend import Z3Backend
from stationkeep_cli.prove.plans import drive


class InProcessZ3:
    """Decides each obligation with the z3 backend in this process (no workers: unit tests of
    the rules should not pay for process start-up; the Decider has its own tests)."""

    def __init__(self, timeout_s: float = 20.0):
        self.backend = Z3Backend()
        self.timeout_s = timeout_s
        self.decided = 0

    def decide(self, obligations):
        self.decided += len(obligations)
        return [self.backend.check(ob, min(self.timeout_s, ob.time_limit or self.timeout_s))
                for ob in obligations]


@pytest.fixture
def run_plan():
    decider = InProcessZ3()
    return lambda plan: drive(plan, decider)


@pytest.fixture(scope="session")
def default_safety_claims():
    """The default spec's safety claim and the claims it rests on (abstraction, coherence) by
    proof search, once per test process, for the tests that only read them: claim id -> claim."""
    from stationkeep_cli.prove.spec_claims import model_plan
    from stationkeep_cli.spec.loader import load_spec
    from stationkeep_cli.spec.model import build_model
    model = build_model(load_spec(None))
    return model, {c.id: c for c in drive(model_plan(model, ("safety/",)), InProcessZ3())}
