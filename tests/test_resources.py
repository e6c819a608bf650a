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


def test_the_user_cache_directory_when_python_writes_no_bytecode(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(tmp_path / "cache"))
    module = tmp_path / "mod.py"
    assert lark_tables_file(str(module), "g.lark-tables") == \
        str(tmp_path / "cache" / "lark" / "g.lark-tables")
    assert not (tmp_path / "__pycache__").exists()
    # tables made before beside the bytecode are still read
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "g.lark-tables").write_bytes(b"")
    assert lark_tables_file(str(module), "g.lark-tables") == \
        str(tmp_path / "__pycache__" / "g.lark-tables")


def test_no_tables_file_when_nothing_is_writable(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("SKVERIFY_CACHE_DIR", str(blocker / "cache"))    # under a file
    assert lark_tables_file(str(tmp_path / "mod.py"), "g.lark-tables") is False


def test_a_cached_tactic_parser_still_rejects_bad_tactics():
    import pytest

    from stationkeep_cli.kyx.tactic import TacticError, check_tactic
    check_tactic("implyR(1); dI(1)")
    with pytest.raises(TacticError):
        check_tactic("implyR")
    with pytest.raises(TacticError):
        check_tactic("<(dI(1))")
