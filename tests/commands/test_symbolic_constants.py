"""Commands on specs with symbolic constants (issue 13): a search that needs exact numbers says
so (exit 2), it does not crash."""
from __future__ import annotations

import pytest

from stationkeep_cli.resources import data_dir

from spectext import run


@pytest.mark.parametrize("command", ["darboux", "integrals"])
def test_darboux_search_refuses_a_symbolic_constant_in_the_field(command):
    res = run(command, str(data_dir("models").joinpath("bouncing_ball.yaml")), "--mode", "fall")
    assert res.exit_code == 2
    assert "the field uses the symbolic constant g" in res.output
