"""Contained children (backends/procs.py): a Ctrl-C that lands while a child is forked, and
``bounded_call``'s limit in this process."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from stationkeep_cli.backends import procs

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


# -- bounded_call: in this process under a timer, else in a contained child -------------------
def _pid_and(x):
    return os.getpid(), x * 2


def _spin(seconds):
    end = time.monotonic() + seconds
    n = 0
    while time.monotonic() < end:      # pure Python: interruptible between bytecodes
        n += 1
    return n


def _fails():
    raise ValueError("no basis")


def test_bounded_call_answers_in_this_process_and_leaves_no_timer():
    before = signal.getsignal(signal.SIGALRM)
    assert procs.bounded_call(_pid_and, (21,), 5.0) == ("ok", (os.getpid(), 42))
    assert signal.getsignal(signal.SIGALRM) is before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    assert procs.bounded_call(_fails, (), 5.0) == ("exc", "ValueError: no basis")


def test_bounded_call_stops_a_call_past_its_limit():
    t0 = time.monotonic()
    assert procs.bounded_call(_spin, (30.0,), 0.2) == ("timeout",)
    assert time.monotonic() - t0 < 5.0
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    # a late tick cannot reach later code: the handler is the old one again
    assert signal.getsignal(signal.SIGALRM) is signal.SIG_DFL
    assert procs.bounded_call(_spin, (0.01,), 5.0)[0] == "ok"


def test_bounded_call_outside_the_main_thread_or_beside_a_timer_uses_a_child():
    out = []
    th = threading.Thread(target=lambda: out.append(procs.bounded_call(_pid_and, (1,), 5.0)))
    th.start()
    th.join(30)
    assert out and out[0][0] == "ok" and out[0][1][0] != os.getpid()
    old = signal.signal(signal.SIGALRM, lambda *a: None)      # someone else's SIGALRM
    try:
        kind, (pid, _) = procs.bounded_call(_pid_and, (1,), 5.0)
        assert kind == "ok" and pid != os.getpid()
        # and its timer is not touched; a child past its limit is killed
        assert procs.bounded_call(_spin, (30.0,), 0.2) == ("timeout",)
    finally:
        signal.signal(signal.SIGALRM, old)
