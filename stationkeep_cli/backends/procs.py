"""Contained child processes: every process a decision starts is gone when it ends.

A decision that starts processes (cvc5's solver child, QEPCAD B and the ``Singular`` helpers
that QEPCAD B starts -- each in a session of its own, so a process-group kill does not reach
them) runs in a forked *contained child*:

* the child is the leader of its own process group and a *child subreaper*
  (``prctl(PR_SET_CHILD_SUBREAPER)``, Linux): a descendant whose parent dies is re-parented to
  the child, not to init, so the child's process tree stays whole, whatever sessions or groups
  its members make;
* ``kill_tree(pid)`` stops the whole tree (``SIGSTOP``, repeated until no new member appears,
  so nothing forks while it is being killed), then kills every member (``SIGKILL``) and the
  child's process group;
* the child kills its own descendants before it exits, and the parent kills the child's tree
  at the deadline, after the answer, and on ``KeyboardInterrupt``.

The tree is read from ``/proc/<pid>/stat`` (parent pids).  Without ``/proc`` (not Linux) only
the process group is killed.
"""
from __future__ import annotations

import ctypes
import os
import pickle
import select
import signal
import threading
import time
from contextlib import contextmanager

__all__ = ["become_subreaper", "descendants", "kill_tree", "kill_descendants", "Child",
           "contained_call", "bounded_call", "await_child", "reap", "deferred_interrupts",
           "fork"]

PR_SET_CHILD_SUBREAPER = 36


def become_subreaper() -> bool:
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return False


def _parents() -> dict[int, int]:
    """pid -> parent pid of every process (from /proc)."""
    out = {}
    try:
        names = os.listdir("/proc")
    except OSError:  # pragma: no cover - no /proc
        return out
    for name in names:
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", "rb") as fh:
                text = fh.read()
        except OSError:
            continue
        # "pid (comm) state ppid ...": comm may hold spaces and parentheses
        rest = text[text.rfind(b")") + 2:].split()
        if len(rest) >= 2:
            out[int(name)] = int(rest[1])
    return out


def descendants(pid: int, parents: dict[int, int] | None = None) -> list[int]:
    """Every process below ``pid`` (children, their children, ...)."""
    parents = _parents() if parents is None else parents
    children: dict[int, list[int]] = {}
    for p, pp in parents.items():
        children.setdefault(pp, []).append(p)
    out, todo = [], [pid]
    while todo:
        for c in children.get(todo.pop(), ()):
            if c not in out and c != pid:
                out.append(c)
                todo.append(c)
    return out


def _signal(pid: int, sig) -> None:
    try:
        os.kill(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def kill_tree(pid: int, *, include_root: bool = True) -> None:
    """Stop, then kill, ``pid`` (unless ``include_root`` is false) and all its descendants, and
    the process group ``pid`` leads."""
    stopped: list[int] = []
    for _ in range(50):
        tree = ([pid] if include_root else []) + descendants(pid)
        new = [p for p in tree if p not in stopped]
        if not new:
            break
        for p in new:
            _signal(p, signal.SIGSTOP)
            stopped.append(p)
    for p in stopped:
        _signal(p, signal.SIGKILL)
    if include_root:
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError, OSError):
            pass


def kill_descendants() -> None:
    """Kill every descendant of this process (and reap the ones that are its children)."""
    kill_tree(os.getpid(), include_root=False)
    reap()


def reap() -> None:
    """Collect finished children (zombies), without blocking."""
    while True:
        try:
            pid, _status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return


@contextmanager
def deferred_interrupts():
    """A Ctrl-C (SIGINT) that arrives in the main thread inside the block is held back and
    raised as KeyboardInterrupt when the block ends (elsewhere: nothing changes).  A child
    forked inside the block leaves it with SIGINT ignored, and raises nothing.

    For forks: CPython runs Python at-fork handlers around ``os.fork()`` (logging's takes its
    module lock before and releases it after) and swallows an exception raised in them as
    unraisable.  A Ctrl-C landing there was lost -- the run went on and exited 0 -- and could
    leave logging's lock held, so that the next fork (the reachability build's, in a thread)
    waited for it forever: ``check`` hung after Ctrl-C."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGINT) is None:    # a handler Python cannot restore
        yield
        return
    pid = os.getpid()
    pending: list = []
    try:
        old = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum))
    except (ValueError, OSError):  # pragma: no cover - no signals here
        yield
        return
    try:
        yield
    finally:
        forked = os.getpid() != pid
        signal.signal(signal.SIGINT, signal.SIG_IGN if forked else old)
    if pending and callable(old) and not forked:
        old(signal.SIGINT, None)       # the handler it would have run (default: KeyboardInterrupt)


def fork() -> int:
    """``os.fork()`` that loses no Ctrl-C (``deferred_interrupts``).  The child starts with
    SIGINT ignored (every child here is stopped by its parent, never by Ctrl-C).  When a
    Ctrl-C came during the fork, the parent kills the new child before raising
    KeyboardInterrupt: its caller never learns its pid, so nothing else could."""
    pid = -1
    try:
        with deferred_interrupts():
            pid = os.fork()
    except KeyboardInterrupt:
        if pid > 0:
            _signal(pid, signal.SIGKILL)
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass
        raise
    if pid == 0:
        signal.signal(signal.SIGINT, signal.SIG_IGN)   # also outside the main thread
    return pid


SPAWNED = 0     # contained children started by this process (so far)


class Child:
    """``fn(*args)`` in a contained child process; its picklable return value comes back."""

    def __init__(self, fn, *args):
        global SPAWNED
        SPAWNED += 1
        r, w = os.pipe()
        try:
            pid = fork()
        except KeyboardInterrupt:
            os.close(r)
            os.close(w)
            raise
        if pid == 0:  # pragma: no cover - runs in the child
            try:
                os.close(r)
                try:
                    os.setpgid(0, 0)
                except OSError:
                    pass
                signal.signal(signal.SIGINT, signal.SIG_IGN)
                become_subreaper()
                try:
                    out = ("ok", fn(*args))
                except BaseException as exc:  # noqa: BLE001 - reported to the parent
                    out = ("exc", f"{type(exc).__name__}: {exc}")
                try:
                    data = pickle.dumps(out)
                except Exception as exc:  # noqa: BLE001
                    data = pickle.dumps(("exc", f"result not picklable: {exc}"))
                view = memoryview(data)
                while view:
                    n = os.write(w, view)
                    view = view[n:]
                kill_descendants()      # before the end of the answer: EOF means all done
                os.close(w)
            finally:
                os._exit(0)
        os.close(w)
        try:
            os.setpgid(pid, pid)
        except OSError:
            pass
        self.pid = pid
        self.fd = r
        self.done = False
        self._buf = bytearray()
        self._alive = True

    def fileno(self) -> int:
        return self.fd

    def read_some(self) -> None:
        """Read what is available (call when select says the pipe is readable)."""
        try:
            data = os.read(self.fd, 1 << 16)
        except OSError:
            data = b""
        if data:
            self._buf += data
        else:
            self.done = True

    def result(self):
        """("ok", value) | ("exc", message), once ``done``."""
        if not self._buf:
            return ("exc", "the child process died without an answer")
        try:
            return pickle.loads(bytes(self._buf))
        except Exception as exc:  # noqa: BLE001
            return ("exc", f"unreadable answer from the child process: {exc}")

    def kill(self) -> None:
        """Kill the child and everything it started; idempotent."""
        if not self._alive:
            return
        self._alive = False
        if self.done and self._buf:
            # it answered and killed its descendants before closing the pipe: it is exiting
            try:
                os.waitpid(self.pid, 0)
            except ChildProcessError:
                pass
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError, OSError):
                pass
            os.close(self.fd)
            return
        kill_tree(self.pid)
        try:
            os.close(self.fd)
        except OSError:
            pass
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass


def contained_call(fn, args: tuple, timeout_s: float):
    """("ok", value) | ("timeout",) | ("exc", message): ``fn(*args)`` in a contained child that is
    killed (with everything it started) at ``timeout_s`` or when the answer is in."""
    return await_child(Child(fn, *args), timeout_s)


class _Overtime(BaseException):
    """Raised by ``bounded_call``'s timer (a BaseException: no ``except Exception`` of the
    interrupted code swallows it)."""


def bounded_call(fn, args: tuple, timeout_s: float):
    """``contained_call``'s answer, computed in this process when it can be stopped here: in
    the main thread, with no other use of SIGALRM or of the real-time interval timer, ``fn``
    runs under that timer and is interrupted (``_Overtime``) at ``timeout_s``; elsewhere it
    runs in a contained child.

    For pure-Python work that cannot keep a deadline itself (a sympy Groebner basis) and
    usually ends in milliseconds: a fork costs several milliseconds of system time, more than
    such a call.  ``fn`` must leave nothing half-done when interrupted between any two
    bytecodes (memo entries written only once computed), and must not start processes or
    threads.  A Ctrl-C is raised as usual; any other exception comes back as ("exc", why)."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGALRM) is not signal.SIG_DFL \
            or signal.getitimer(signal.ITIMER_REAL)[0] > 0:
        return contained_call(fn, args, timeout_s)
    armed = [True]

    def overtime(signum, frame):
        if armed[0]:
            raise _Overtime

    old = signal.signal(signal.SIGALRM, overtime)
    try:
        try:
            signal.setitimer(signal.ITIMER_REAL, max(timeout_s, 1e-3))
            try:
                answer = ("ok", fn(*args))
            except Exception as exc:  # noqa: BLE001 - reported like a child's failure
                answer = ("exc", f"{type(exc).__name__}: {exc}")
            finally:
                armed[0] = False       # from here a late tick does nothing
        except _Overtime:              # also a tick that lands in the handler above
            answer = ("timeout",)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
    finally:
        signal.signal(signal.SIGALRM, old)
    return answer


def await_child(child: Child, timeout_s: float):
    """contained_call's answer from a child started earlier (it worked meanwhile): waits at
    most ``timeout_s``, then kills the child's tree (also on KeyboardInterrupt)."""
    deadline = time.monotonic() + timeout_s
    try:
        while not child.done:
            left = deadline - time.monotonic()
            if left <= 0:
                return ("timeout",)
            ready, _, _ = select.select([child.fd], [], [], left)
            if ready:
                child.read_some()
        return child.result()
    finally:
        child.kill()
