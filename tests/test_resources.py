"""resources.lark_tables_file: where the LALR tables of the grammars are kept."""
import sys

from stationkeep_cli.resources import lark_tables_file


def test_tables_beside_the_bytecode(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    module = tmp_path / "pkg" / "mod.py"
    module.parent.mkdir()
    module.write_text("")
    path = lark_tables_file(str(module), "g.lark-tables")
    assert path == str(tmp_path / "pkg" / "__pycache__" / "g.lark-tables")
    assert (tmp_path / "pkg" / "__pycache__").is_dir()


def test_no_tables_when_python_writes_no_bytecode(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    module = tmp_path / "mod.py"
    assert lark_tables_file(str(module), "g.lark-tables") is False
    # tables made before are still read
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "g.lark-tables").write_bytes(b"")
    assert lark_tables_file(str(module), "g.lark-tables") == \
        str(tmp_path / "__pycache__" / "g.lark-tables")


def test_a_cached_tactic_parser_still_rejects_bad_tactics():
    import pytest

    from stationkeep_cli.kyx.tactic import TacticError, check_tactic
    check_tactic("implyR(1); dI(1)")
    with pytest.raises(TacticError):
        check_tactic("implyR")
    with pytest.raises(TacticError):
        check_tactic("<(dI(1))")
