"""Worker processes with hard per-task time limits, driving many *plans* at once.

A plan is a generator: it yields a list of :class:`Task` objects (a batch: independent of each
other), receives the list of their values, and finally returns its outcome
(``StopIteration.value``).  :func:`run_plans` interleaves the batches of all plans over ``jobs``
worker processes, so one slow plan never holds up the others.  A task that runs past its limit is
not waited for: its worker is killed (SIGKILL -- z3's nlsat does not always honour its own
timeout) and replaced, and the task's value is ``task.on_timeout(limit)``.

Workers ignore SIGINT, so Ctrl-C reaches only the parent: :func:`run_plans` then kills every
worker and raises :class:`Interrupted` carrying the outcomes finished so far.
"""
from __future__ import annotations

import importlib
import multiprocessing
import os
import signal
import sys
import time
import traceback
from collections import deque
from dataclasses import dataclass, field, replace
from multiprocessing.connection import wait
from typing import Any, Callable

from ..prove.plans import parallel

__all__ = ["Task", "TaskFailed", "Interrupted", "run_plans", "parallel", "GRACE_S"]

GRACE_S = 2.0          # beyond a task's own limit, before its worker is killed
DECIDE_FN = "stationkeep_cli.kyximport.tasks:check"   # one obligation (see run_plans' decider)
SEARCH_FN = "stationkeep_cli.kyximport.tasks:invariance"   # one invariance search


@dataclass
class Task:
    """``module:function`` called with ``args`` in a worker; ``limit`` seconds of wall time."""

    fn: str
    args: tuple
    limit: float
    on_timeout: Callable[[float], Any] = field(default=lambda limit: TaskFailed("timeout", limit))
    label: str = ""
    memo_key: Any = field(default=None, compare=False, repr=False)   # see _known_key
    by_form: Any = field(default=False, compare=False, repr=False)   # see _answer_known
    known_seen: int = field(default=-1, compare=False, repr=False)   # see _answer_known


@dataclass
class TaskFailed:
    """The value of a task that crashed (``kind`` "error") or was killed ("timeout")."""

    kind: str
    detail: Any = None


class Interrupted(Exception):
    def __init__(self, outcomes: dict):
        super().__init__("interrupted")
        self.outcomes = outcomes


def _send(conn, obj) -> None:
    """A message through ``backends.wire`` (sympy formulas rebuilt as sent, not evaluated
    again: unpickling re-ran every comparison's assumption queries and every And's sorting,
    about 2 ms per obligation in a worker -- more than deciding most of them)."""
    from ..backends import wire
    conn.send_bytes(wire.dumps(obj))


def _recv(conn):
    from ..backends import wire
    return wire.loads(conn.recv_bytes())


def _call(fn: str, args: tuple):
    module, _, name = fn.partition(":")
    return getattr(importlib.import_module(module), name)(*args)


def _worker_main(conn):  # pragma: no cover - runs in the child
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.setpgrp()          # its own process group: a kill also reaches a backend's children
    except (AttributeError, OSError):
        pass
    parent = os.getppid()
    while True:
        try:
            # a parent killed without stopping its workers: other workers may hold copies of
            # this pipe's far end (fork), so EOF may never come -- check who the parent is
            while not conn.poll(1.0):
                if os.getppid() != parent:
                    _worker_exit()
                    return
            msg = _recv(conn)
        except (EOFError, OSError):
            _worker_exit()
            return
        if msg is None:
            _worker_exit()
            return
        task_id, fn, args = msg
        start, cpu = time.perf_counter(), time.process_time()
        try:
            value = _call(fn, args)
        except BaseException:  # noqa: BLE001 - report every failure to the parent
            value = TaskFailed("error", traceback.format_exc(limit=8))
        try:
            _send(conn, (task_id, value, time.perf_counter() - start, time.process_time() - cpu))
        except Exception:  # noqa: BLE001 - e.g. an unpicklable value
            _send(conn, (task_id, TaskFailed("error", traceback.format_exc(limit=8)),
                       time.perf_counter() - start, time.process_time() - cpu))


def _worker_exit():  # pragma: no cover - runs in the child
    """Release what tasks keep per worker (the deciders of tasks.py and their processes)."""
    mod = sys.modules.get("stationkeep_cli.kyximport.tasks")
    if mod is not None:
        try:
            mod.close_deciders()
        except Exception:  # noqa: BLE001
            pass


def _context():
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


class _Worker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe(duplex=True)
        # not a daemon: a backend may fork its own child (cvc5 runs in a killable child);
        # run_plans always stops or kills its workers, and a worker whose parent is gone sees
        # its pipe close and exits
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=False)
        from ..backends.procs import deferred_interrupts
        try:
            with deferred_interrupts():    # a Ctrl-C during the fork: raised after it, not lost
                self.proc.start()
        except KeyboardInterrupt:          # ... once the new worker (unknown to the caller) is gone
            if self.proc.pid is not None:
                self.proc.kill()
                self.proc.join()
            raise
        child.close()
        self.task = None          # (task_id, Task, deadline, started)

    def kill(self):
        # the whole tree: a backend's contained child (backends/procs.py) leads a process group
        # of its own, and QEPCAD B's Singular helpers make sessions of their own
        try:
            from ..backends.procs import kill_tree
            kill_tree(self.proc.pid)
        except Exception:  # noqa: BLE001 - fall back to the process group
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (AttributeError, OSError):
            pass
        try:
            self.proc.kill()
        except Exception:  # noqa: BLE001
            pass
        self.proc.join(timeout=5)
        try:
            self.conn.close()
        except Exception:  # noqa: BLE001
            pass

    def stop(self):
        try:
            _send(self.conn, None)
        except Exception:  # noqa: BLE001
            pass
        self.proc.join(timeout=1)
        if self.proc.is_alive():
            self.kill()
        else:
            self.conn.close()


class _Plans:
    """The plans under way: their pending batches, the queue of tasks, times and outcomes."""

    def __init__(self, plans: dict, on_done, on_crash, on_task):
        self.outcomes: dict = {}
        self.active: dict = {}      # key -> [batch, values, remaining]
        self.queue: deque = deque()
        self.seconds: dict = {k: 0.0 for k in plans}
        self.cpu: dict = {k: 0.0 for k in plans}
        self.gens = dict(plans)
        self.on_done, self.on_crash, self.on_task = on_done, on_crash, on_task

    def start(self):
        """Run every plan up to its first batch (or its end)."""
        for key in self.gens:
            self.advance(key, None)

    def finish(self, key, value):
        """Record a plan's outcome and report it."""
        self.outcomes[key] = (value, self.seconds[key], self.cpu[key])
        self.active.pop(key, None)
        if self.on_done is not None:
            self.on_done(key, value, self.seconds[key], self.cpu[key])

    def advance(self, key, values):
        """Send a plan the values of its last batch; queue its next batch, or finish it."""
        gen = self.gens[key]
        while True:
            try:
                batch = gen.send(values) if values is not None else next(gen)
            except StopIteration as stop:
                self.finish(key, stop.value)
                return
            except Exception:  # noqa: BLE001 - a bug in one plan must not stop the others
                if self.on_crash is None:
                    raise
                self.finish(key, self.on_crash(key, traceback.format_exc(limit=12)))
                return
            if batch:
                self.active[key] = [batch, [None] * len(batch), len(batch)]
                for i, t in enumerate(batch):
                    self.queue.append((key, i, t))
                return
            values = []

    def deliver(self, key, i, value, elapsed, used=None, task=None):
        """The value of task ``i`` of ``key``'s batch; the plan goes on once its batch is done."""
        self.seconds[key] += elapsed
        self.cpu[key] += elapsed if used is None else used
        if self.on_task is not None and task is not None:
            self.on_task(key, task, value, elapsed, elapsed if used is None else used)
        slot = self.active[key]
        slot[1][i] = value
        slot[2] -= 1
        if slot[2] == 0:
            values = slot[1]
            del self.active[key]
            self.advance(key, values)


def _run_inline(plans: _Plans) -> dict:
    """Every task in this process, one after another, without time limits."""
    while plans.queue:
        key, i, t = plans.queue.popleft()
        start, used = time.perf_counter(), time.process_time()
        try:
            value = _call(t.fn, t.args)
        except Exception:  # noqa: BLE001
            value = TaskFailed("error", traceback.format_exc(limit=8))
        plans.deliver(key, i, value, time.perf_counter() - start, time.process_time() - used, t)
    return {k: v for k, v in plans.outcomes.items()}


class _Pool:
    """Up to ``jobs`` worker processes, each running at most one task with a deadline."""

    def __init__(self, jobs: int):
        self.ctx = _context()
        self.jobs = max(1, int(jobs))
        self.workers: list[_Worker] = []
        self.next_id = 0
        self.known: dict = {}     # decided obligations (see _answer_known)

    def busy(self) -> list:
        """The workers running a task."""
        return [w for w in self.workers if w.task is not None]

    def hand_out(self, queue: deque):
        """Start queued tasks on idle workers, starting new workers up to ``jobs``."""
        while queue:
            idle = [w for w in self.workers if w.task is None]
            if not idle:
                if len(self.workers) < self.jobs:
                    self.workers.append(_Worker(self.ctx))
                    continue
                break
            w = idle[0]
            key, i, t = queue.popleft()
            self.next_id += 1
            now = time.monotonic()
            w.task = (self.next_id, key, i, t, now + t.limit + GRACE_S, now)
            _send(w.conn, (self.next_id, t.fn, t.args))

    def collect(self, plans: _Plans):
        """Wait for a result or the first deadline; deliver results, kill overdue workers."""
        busy = self.busy()
        deadline = min(w.task[4] for w in busy)
        ready = wait([w.conn for w in busy], timeout=max(0.0, deadline - time.monotonic()))
        for w in busy:
            if w.conn in ready:
                self._receive(w, plans)
        self._kill_overdue(plans)

    def _receive(self, w: _Worker, plans: _Plans):
        """Deliver the result a worker sent (a worker that died is replaced: an error)."""
        try:
            task_id, value, elapsed, used = _recv(w.conn)
        except (EOFError, OSError):
            # the worker died (e.g. out of memory): replace it
            _, key, i, t, _, started = w.task
            w.kill()
            self.workers.remove(w)
            plans.deliver(key, i, TaskFailed("error", "worker process died"),
                          time.monotonic() - started, None, t)
            return
        _, key, i, t, _, _ = w.task
        w.task = None
        _remember(self.known, t, value)
        plans.deliver(key, i, value, elapsed, used, t)

    def _kill_overdue(self, plans: _Plans):
        """Kill every worker past its task's deadline; the task's value is its on_timeout."""
        now = time.monotonic()
        for w in list(self.workers):
            if w.task is not None and now >= w.task[4]:
                _, key, i, t, _, started = w.task
                w.kill()
                self.workers.remove(w)
                plans.deliver(key, i, t.on_timeout(t.limit), now - started, None, t)

    def kill_all(self):
        """Kill every worker at once (Ctrl-C)."""
        for w in self.workers:
            w.kill()
        self.workers = []

    def stop_all(self):
        """Stop the remaining workers (killed if they do not exit)."""
        for w in self.workers:
            w.stop()


def _decide_batch(plans: _Plans, pool: _Pool, decider):
    """The queued obligations go to ``decider`` in one batch, the other tasks to the workers."""
    mine = [q for q in plans.queue if q[2].fn == DECIDE_FN]
    rest = [q for q in plans.queue if q[2].fn != DECIDE_FN]
    plans.queue.clear()
    plans.queue.extend(rest)
    # the other tasks start first, so that they run while the decider works
    pool.hand_out(plans.queue)
    results = decider.decide([t.args[0] for _, _, t in mine])
    for (key, i, t), r in zip(mine, results):
        plans.deliver(key, i, r, r.seconds, None, t)


def _known_key(t: Task):
    """The memo key of an obligation task: its closed formula, backend and time limit; of an
    invariance search: the ODE, the invariant, backend, time limit and method (not its
    prefix, provenance or budget)."""
    if t.memo_key is None:
        if t.fn == SEARCH_FN:
            ode, inv, _prefix, _prov, backend, timeout, _budget, method = t.args
            field = tuple(sorted(ode.field.items(), key=lambda kv: str(kv[0])))
            t.memo_key = (SEARCH_FN, field, ode.domain, ode.context, ode.gens, ode.ideal,
                          ode.mode, inv, backend, timeout, method)
        else:
            ob, backend, timeout = t.args
            t.memo_key = (ob.closed_formula, backend, timeout)
    return t.memo_key


def _search_again(known: tuple, t: Task) -> dict:
    """A finished invariance search's summary (tasks.invariance) for the same search under
    ``t``'s prefix: the obligation ids (and the reasons naming them) renamed."""
    old, out = known
    new = t.args[2]

    def renamed(text):
        return text.replace(old + "/", new + "/") if isinstance(text, str) else text
    return {**out, "unknown_seconds": 0.0,
            "left_at": None if out["left_at"] is None else
            (renamed(out["left_at"][0]), out["left_at"][1]),
            "failures": [(rule, renamed(oid), verdict, renamed(reason), cex)
                         for rule, oid, verdict, reason, cex in out["failures"]]}


def _answer_known(plans: _Plans, known: dict) -> None:
    """Queued obligations whose formula a worker already proved or refuted (for another
    entry, or another candidate) get that answer at once, without a worker, and so do
    invariance searches a worker already finished (``_remember``); so do obligations true
    by their form alone (``tasks.exactly_true``: most of a box-fragment plan's premises, which
    cost a round trip to a worker each).  ``known`` only grows: a task looked up when it
    held as many answers as now is not looked up again (the queue is scanned on every turn
    of the runner's loop)."""
    from .tasks import exactly_true
    while True:
        hits = []
        for q in plans.queue:
            t = q[2]
            if t.fn not in (DECIDE_FN, SEARCH_FN) or t.known_seen == len(known):
                continue
            t.known_seen = len(known)
            r = known.get(_known_key(t))
            if r is not None and t.fn == SEARCH_FN:
                hits.append((q, _search_again(r, t)))
            elif t.fn == SEARCH_FN:
                continue
            elif r is not None:
                hits.append((q, replace(r, obligation_id=t.args[0].id, seconds=0.0,
                                        cached=True)))
            elif t.by_form is False:             # not looked at yet: once per task
                t.by_form = exactly_true(t.args[0]) if t.args[1] != "auto" else None
                if t.by_form is not None:
                    hits.append((q, t.by_form))
        if not hits:
            return
        for q, _ in hits:
            plans.queue.remove(q)
        for (key, i, t), r in hits:
            plans.deliver(key, i, r, 0.0, 0.0, t)


def _remember(known: dict, t: Task, value) -> None:
    """Keep a proved or refuted obligation, and an invariance search that ended without an
    unknown premise (proved, or every rule failed exactly: the same search answers the same;
    one that hit a time limit is run again)."""
    from ..backends.base import Result, Verdict
    if t.fn == DECIDE_FN and isinstance(value, Result) and \
            value.verdict in (Verdict.PROVED, Verdict.REFUTED):
        known[_known_key(t)] = value
    elif t.fn == SEARCH_FN and isinstance(value, dict) and not value.get("unknown") and \
            not value.get("unknown_seconds"):
        known[_known_key(t)] = (t.args[2], value)


def _run_workers(plans: _Plans, jobs: int, decider) -> dict:
    """Every task in worker processes (obligations by ``decider`` if given) until all plans end;
    an obligation decided before is answered from memory (``_answer_known``)."""
    pool = _Pool(jobs)
    try:
        while plans.queue or any(w.task for w in pool.workers):
            if decider is not None and any(q[2].fn == DECIDE_FN for q in plans.queue):
                _decide_batch(plans, pool, decider)
                continue
            _answer_known(plans, pool.known)
            pool.hand_out(plans.queue)
            if not pool.busy():
                continue
            pool.collect(plans)
    except KeyboardInterrupt:
        pool.kill_all()
        raise Interrupted(dict(plans.outcomes)) from None
    finally:
        pool.stop_all()
    return plans.outcomes


def run_plans(plans: dict, jobs: int = 1, *, on_done: Callable | None = None,
              on_crash: Callable[[Any, str], Any] | None = None, inline: bool = False,
              on_task: Callable | None = None, decider=None) -> dict:
    """key -> plan  ==>  key -> (outcome, seconds, cpu), seconds the summed wall time of the
    plan's tasks, cpu their summed CPU time in the workers.  ``on_done(key, outcome, seconds,
    cpu)`` is called as plans finish; a plan that raises
    finishes with ``on_crash(key, traceback text)`` (or re-raises without ``on_crash``).

    ``on_task(key, task, value, seconds, cpu)`` is called for every finished task (a killed
    task's cpu is its wall time).

    ``decider`` (a ``backends.Decider``): the tasks that decide one obligation
    (:data:`DECIDE_FN`) are decided by it, batched across plans (its own workers, cache and time
    limit), the other tasks go to this module's workers as before.

    ``inline=True`` runs the tasks in this process, one after another, without time limits
    (for debugging)."""
    book = _Plans(plans, on_done, on_crash, on_task)
    book.start()
    if inline:
        return _run_inline(book)
    return _run_workers(book, jobs, decider)


def cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        return os.cpu_count() or 1
