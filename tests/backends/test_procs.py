"""Contained children (backends/procs.py): a Ctrl-C that lands while a child is forked."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

# CPython runs Python at-fork handlers around os.fork() and swallows what they raise: a Ctrl-C
# landing there is lost.  An at-fork handler that interrupts its own process is that moment.
PROBE = r"""
import os, signal, sys
# Python's own Ctrl-C handler, whatever the parent left: a background job (CI run with `&`)
# starts with SIGINT ignored, and then neither fork can see the probe's Ctrl-C at all
signal.signal(signal.SIGINT, signal.default_int_handler)
from stationkeep_cli.backends import procs
armed = []
def before():
    if armed:
        armed.pop()
        os.kill(os.getpid(), signal.SIGINT)
os.register_at_fork(before=before)
for name, fork in (("os.fork", os.fork), ("procs.fork", procs.fork)):
    armed.append(1)
    try:
        pid = fork()
        if pid == 0:
            os._exit(0)
        os.waitpid(pid, 0)
        print(name, "lost", flush=True)
    except KeyboardInterrupt:
        print(name, "raised", flush=True)
    except ChildProcessError:
        print(name, "raised, child gone", flush=True)
print("children left", procs.descendants(os.getpid()), flush=True)
"""


def test_a_ctrl_c_during_a_fork_is_raised_after_it_not_lost():
    r = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=60,
                       cwd=Path(__file__).resolve().parents[2])
    lines = r.stdout.splitlines()
    assert r.returncode == 0, r.stdout + r.stderr
    # the premise: a plain fork loses it (printed as an ignored exception)
    assert "os.fork lost" in lines, r.stdout + r.stderr
    # procs.fork raises it once the fork is done, and kills the child its caller never saw
    assert "procs.fork raised" in lines, r.stdout + r.stderr
    assert "children left []" in lines, r.stdout
