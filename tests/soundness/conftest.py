"""Every soundness test that takes ``backend`` runs once per registered backend: an installed one
runs, a missing one is a visible skip ("qepcad is not installed"), and ``SKVERIFY_BACKENDS``
(comma-separated names) narrows the set, as it does for ``skverify check --backend all``.
A test may parametrize ``backend`` itself (with ``backend_params``, ``indirect=["backend"]``),
e.g. to pair it with cases."""
from __future__ import annotations

import os

import pytest

from stationkeep_cli.backends import REGISTRY


def selected_backends() -> list[str]:
    only = os.environ.get("SKVERIFY_BACKENDS")
    if not only:
        return list(REGISTRY)
    wanted = {w.strip() for w in only.split(",") if w.strip()}
    return [n for n in REGISTRY if n in wanted]


def installed_backends() -> list[str]:
    return [n for n in selected_backends() if REGISTRY[n]().available()]


# the backends whose every decision starts a process (cvc5's contained child, QEPCAD B): ~0.1 s
# a decision, where z3 (in this process) takes a few ms.  Tests on many instances run some of
# them on these only in the slow run (``slow_on_costly`` below; tests/cases.py says which).
COSTLY = frozenset({"cvc5", "qepcad"})


def backend_params(items=(None,), *, slow_on_costly=lambda item: False, ids=None) -> list:
    """pytest.params (backend name[, item]) for every selected backend (and every item): a
    backend that is not installed is a visible skip, and a pair whose ``slow_on_costly(item)``
    holds on a costly backend is marked slow (it runs in ``pytest -m slow``)."""
    params = []
    for name in selected_backends():
        marks = [] if REGISTRY[name]().available() else [
            pytest.mark.skip(reason=f"backend {name} is not installed")]
        for k, item in enumerate(items):
            slow = [pytest.mark.slow] if name in COSTLY and slow_on_costly(item) else []
            if item is None:
                params.append(pytest.param(name, id=name, marks=marks + slow))
            else:
                params.append(pytest.param(name, item, id=f"{name}-{ids[k]}", marks=marks + slow))
    if not params:
        none = (None,) if items == (None,) else (None, None)
        params = [pytest.param(*none, id="none", marks=pytest.mark.skip(
            reason=f"SKVERIFY_BACKENDS={os.environ.get('SKVERIFY_BACKENDS')!r} selects "
                   f"no registered backend ({', '.join(REGISTRY)})"))]
    return params


def _parametrized_by_the_test(metafunc, name: str) -> bool:
    for mark in metafunc.definition.iter_markers("parametrize"):
        names = mark.args[0]
        names = [n.strip() for n in names.split(",")] if isinstance(names, str) else names
        if name in names:
            return True
    return False


def pytest_generate_tests(metafunc):
    if "backend" in metafunc.fixturenames and not _parametrized_by_the_test(metafunc, "backend"):
        metafunc.parametrize("backend", backend_params(), indirect=True)


@pytest.fixture
def backend(request):
    return REGISTRY[request.param]()
