"""An interrupted ``check`` lists the claims it can name without building anything more: the
reachability claims only once their obligations are built (commands/check.py ``_listable``;
listing them used to build them first, seconds of CPU after Ctrl-C)."""
from __future__ import annotations

import pytest

from stationkeep_cli.commands.check import _listable
from stationkeep_cli.commands.support import load_model
from stationkeep_cli.obligations.reach import obligations_built
from stationkeep_cli.prove.spec_claims import claim_ids


@pytest.mark.slow
def test_an_interrupted_run_lists_reachability_claims_only_once_they_are_built(default_model):
    model = load_model(None)                  # a fresh model: nothing built yet
    assert not obligations_built(model)
    early = _listable(model, ())
    assert early and not any(c.startswith("reachability") for c in early)
    assert set(early) == set(claim_ids(model, reachability=False))
    assert _listable(model, ("safety/",)) == tuple(c for c in early if c.startswith("safety/"))
    assert _listable(model, ("reachability",)) == ("-",)
    # the default model of this test process (tests/conftest.py): built once, here or before
    claim_ids(default_model)
    assert obligations_built(default_model)
    assert _listable(default_model, ()) == ()


def test_ctrl_c_before_the_proof_search_is_exit_130(monkeypatch):
    """Ctrl-C while the spec is loaded (before check's own handler is reached) is exit 130
    with one line, not click's "Aborted!" and exit 1."""
    from click.testing import CliRunner

    import stationkeep_cli.commands.check as check_module
    from stationkeep_cli.cli import cli

    def interrupted(spec):
        raise KeyboardInterrupt
    monkeypatch.setattr(check_module, "load_model", interrupted)
    r = CliRunner().invoke(cli, ["check", "--no-cache"])
    assert r.exit_code == 130
    assert "interrupted" in r.output and "Aborted" not in r.output
