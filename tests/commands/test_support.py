"""commands/support: the atomic writer."""
import os
import stat

from stationkeep_cli.commands.support import write_atomic


def test_write_atomic_follows_a_symlink_and_keeps_it(tmp_path):
    target = tmp_path / "real" / "out.kyx"
    target.parent.mkdir()
    target.write_text("old\n")
    link = tmp_path / "link.kyx"
    link.symlink_to(target)
    write_atomic(link, "new\n")
    assert link.is_symlink()
    assert target.read_text() == "new\n"
    assert [p.name for p in target.parent.iterdir()] == ["out.kyx"]   # no temporary left


def test_write_atomic_gives_a_new_file_the_plain_open_mode(tmp_path):
    old = os.umask(0o022)
    try:
        write_atomic(tmp_path / "a.txt", b"x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == 0o644
