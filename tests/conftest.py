from __future__ import annotations

import sys
from pathlib import Path

import pytest

# make tests/spectext.py importable from every test module (also in sub-folders)
sys.path.insert(0, str(Path(__file__).resolve().parent))


def pytest_configure(config):
    """The decision cache of the whole test session lives in a fresh temporary folder: tests
    never read a user's cache, and reruns inside the session are warm."""
    import os
    import tempfile
    if "SKVERIFY_CACHE_DIR" not in os.environ or not os.environ.get("SKVERIFY_TEST_KEEP_CACHE"):
        os.environ["SKVERIFY_CACHE_DIR"] = tempfile.mkdtemp(prefix="skverify-test-cache-")



@pytest.fixture(scope="session")
def default_model():
    """The default spec's model, one per test process: its reachability obligations are built
    once (seconds) and kept with it, for every test that only reads them."""
    from stationkeep_cli.spec.loader import load_spec
    from stationkeep_cli.spec.model import build_model
    return build_model(load_spec(None))


def mentions_qepcad(item, sources: dict) -> bool:
    """Does a test touch QEPCAD B: its id names it (a ``[qepcad]`` parameter, a
    ``test_qepcad_*`` name or module) or its source does (decorators included: a skip mark, a
    ``_need("qepcad")``), unless it is the case of another backend (``[z3]``)?"""
    import inspect
    if "qepcad" in item.nodeid.lower():
        return True
    params = getattr(getattr(item, "callspec", None), "params", {})
    if params.get("backend") not in (None, "qepcad"):
        return False
    function = getattr(item, "function", None)
    if function not in sources:
        try:
            sources[function] = "qepcad" in inspect.getsource(function).lower()
        except (OSError, TypeError):
            sources[function] = False
    return sources[function]


@pytest.hookimpl(tryfirst=True)      # before -m deselects by the markers
def pytest_collection_modifyitems(config, items):
    """The tests that touch QEPCAD B get the ``qepcad`` marker when a run selects by it:
    ``.ci/run`` runs them once more with QEPCAD B hidden (``-m qepcad``), where each must skip
    cleanly or pass without it (issue 11 item 1)."""
    if "qepcad" not in (config.getoption("markexpr", "") or ""):
        return                      # reading every test's source costs a second: only then
    sources: dict = {}
    for item in items:
        if mentions_qepcad(item, sources):
            item.add_marker(pytest.mark.qepcad)
