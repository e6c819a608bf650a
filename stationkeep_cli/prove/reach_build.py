"""The reachability obligations of a model: built once (``built_reach``), and, when the
whole spec is checked, in a forked child process (``ReachChild``; a thread, ``ReachBuild``,
where the system cannot fork) beside the decisions of the other claims (``background_build``),
then decided (``reach_plan``, a sub-plan of ``spec_claims.model_plan``).

The build (obligations/reach.py: LZZ conditions, existence proofs, the Darboux searches) takes
most of a second; without it beside them the workers would wait for it.  With it, the
abstraction, coherence and safety claims' first batches are decided meanwhile, and the build's
obligations as they are made (bench/bench_check.py).  The child or thread runs the very call
the plan would make, so the obligations are the same; the decider's workers are forked before
it starts (``Decider.start``, called by ``plans.drive``), and a run that ends before it
(Ctrl-C, an error; ``drive`` closes the plan) stops it and its Darboux children (``stop``,
from ``spec_claims.model_plan``).

The child (``ReachChild``) makes the same call on the same model in a process of its own, so
that it does not share the interpreter lock with the plans of the other claims and the
handling of their results (with a thread the main process did 1.8 s of CPU on one core).
It sends each obligation as it is made, then the build's order, theorems and lemma summaries
(``backends/wire``: rebuilt as sent, ``==`` and the same ``srepr``); the main process adopts
them as its own build (``reach.keep_build``).  The child is contained (``backends/procs``: its
own process group, a subreaper, its Darboux children in its tree) and ended with them on any
early end; when it fails (a spec error, a crash) the build runs again here, for the same
answer or error.
"""
from __future__ import annotations

from typing import Generator

from ..errors import Unsupported
from ..spec.model import HybridModel

__all__ = ["built_reach", "ReachBuild", "ReachChild", "background_build", "start_build",
           "reach_plan"]

_REACH: dict = {}      # id(model) -> (weak reference to the model, (obligations, theorems))


def built_reach(model: HybridModel):
    """(obligations, theorems, why not) of the model's reachability block, built once per
    model; ``why not``: None, or the reason it cannot be built here (symbolic constants)."""
    import weakref

    from ..obligations.reach import reachability_obligations, reachability_theorems
    hit = _REACH.get(id(model))
    if hit is not None and hit[0]() is model:
        return hit[1]
    try:
        built = (reachability_obligations(model), reachability_theorems(model), None)
    except Unsupported as exc:    # the block cannot be built here: one claim, unknown
        built = ([], [], str(exc))
    _REACH[id(model)] = (weakref.ref(model), built)
    return built


class ReachBuild:
    """The model's reachability obligations built in a thread (``built_reach``), while the other
    claims' first batches are decided: the workers decide them on the other core instead of
    waiting for the build.  The build is the same call as without the thread (the same
    obligations); an exception in it (a spec error) is raised again by ``result``."""

    def __init__(self, model: HybridModel):
        import threading
        self.model = model
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, name="reachability build", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        try:
            built_reach(self.model)
        except BaseException as exc:  # noqa: BLE001 - raised again in the plan (result)
            self.error = exc

    def done(self, timeout: float) -> bool:
        self.thread.join(timeout)
        return not self.thread.is_alive()

    def stop(self) -> None:
        """Kill the build's Darboux children (the thread itself is left to die with the
        process, or to finish its now childless work)."""
        from ..obligations.reach import stop_searches
        stop_searches(self.model)

    def result(self):
        self.thread.join()
        if self.error is not None:
            raise self.error
        return built_reach(self.model)

    def made(self) -> list:
        """The obligations made so far (final as made; take new ones by identity)."""
        from ..obligations.reach import obligations_so_far
        return obligations_so_far(self.model)


_FRAME = 8        # bytes of a frame's length, before the frame (backends/wire's bytes)


class ReachChild:
    """The build of ``ReachBuild`` in a forked contained child process: ``done``, ``made``,
    ``result`` and ``stop`` as there.  The child streams ("made", [obligations]) frames as the
    build makes them, then ("done", order, theorems, why_not, summaries) or ("error",)."""

    def __init__(self, model: HybridModel):
        import os

        from ..backends import procs
        self.model = model
        self.received: list = []     # the obligations sent so far, in the order sent
        self.final = None
        self._buf = bytearray()
        self._eof = False
        r, w = os.pipe()
        try:
            pid = procs.fork()
        except KeyboardInterrupt:
            os.close(r)
            os.close(w)
            raise
        if pid == 0:  # pragma: no cover - runs in the child
            os.close(r)
            _child_build(model, w)
        os.close(w)
        try:
            os.setpgid(pid, pid)
        except OSError:
            pass
        self.pid, self.fd, self._alive = pid, r, True

    def done(self, timeout: float) -> bool:
        self._read(timeout)
        return self.final is not None or self._eof

    def made(self) -> list:
        return list(self.received)

    def _read(self, timeout: float) -> None:
        """Read what the child sends within ``timeout`` seconds (at once when 0)."""
        import os
        import select
        import time
        deadline = time.monotonic() + timeout
        while self.final is None and not self._eof:
            left = max(0.0, deadline - time.monotonic())
            if not select.select([self.fd], [], [], left)[0]:
                return
            data = os.read(self.fd, 1 << 20)
            if not data:
                self._eof = True
                return
            self._buf += data
            self._frames()

    def _frames(self) -> None:
        from ..backends import wire
        while len(self._buf) >= _FRAME:
            n = int.from_bytes(self._buf[:_FRAME], "little")
            if len(self._buf) < _FRAME + n:
                return
            frame = wire.loads(bytes(self._buf[_FRAME:_FRAME + n]))
            del self._buf[:_FRAME + n]
            if frame[0] == "made":
                self.received.extend(frame[1])
            else:
                self.final = frame

    def result(self):
        import weakref

        from ..obligations.reach import keep_build
        while not self.done(1.0):
            pass
        self._end()
        if self.final is None or self.final[0] != "done":
            return built_reach(self.model)       # here: the same answer, or the same error
        _, order, theorems, why_not, summaries = self.final
        obligations = [self.received[i] for i in order]
        if why_not is None:
            keep_build(self.model, obligations, summaries)
        _REACH[id(self.model)] = (weakref.ref(self.model), (obligations, theorems, why_not))
        return built_reach(self.model)

    def _end(self) -> None:
        """After the answer the child kills its descendants, closes the pipe and exits: wait
        for that (at most a second), then reap it; else kill its tree."""
        import os
        import time
        deadline = time.monotonic() + 1.0
        while not self._eof and time.monotonic() < deadline:
            if _readable(self.fd, 0.01):
                self._eof = not os.read(self.fd, 1 << 16)   # nothing comes after the answer
        if not self._eof:
            self.stop()
            return
        self._alive = False
        os.close(self.fd)
        try:
            os.waitpid(self.pid, 0)
        except ChildProcessError:
            pass

    def stop(self) -> None:
        """End the child and its tree (its Darboux children); idempotent.  SIGTERM first: the
        child kills and reaps its children, then exits (killed from here, they would be left
        as zombies for init to collect); its whole tree is killed if it has not exited within
        0.5 s (it takes milliseconds, more on a loaded machine)."""
        import os
        import signal
        import time

        from ..backends import procs
        if not self._alive:
            return
        self._alive = False
        try:
            os.kill(self.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
        deadline = time.monotonic() + 0.5
        while os.waitpid(self.pid, os.WNOHANG)[0] == 0:
            if time.monotonic() > deadline:
                procs.kill_tree(self.pid)
                os.waitpid(self.pid, 0)
                break
            time.sleep(0.002)
        os.close(self.fd)


def _readable(fd: int, timeout: float) -> bool:
    import select
    return bool(select.select([fd], [], [], timeout)[0])


def _child_build(model: HybridModel, fd: int) -> None:  # pragma: no cover - runs in the child
    """The child's work: the build in a thread here (``ReachBuild``), its obligations sent as
    they are made (polled every 5 ms), then the answer; never returns."""
    import os
    import signal

    from ..backends import procs
    from ..obligations.reach import kept_build
    try:
        try:
            os.setpgid(0, 0)
        except OSError:
            pass
        procs.become_subreaper()
        signal.signal(signal.SIGTERM, _ended)     # ReachChild.stop
        build = ReachBuild(model)
        sent: dict = {}                  # id(obligation) -> its place in the stream
        while not build.done(0.005):
            _send_new(fd, build.made(), sent)
        try:
            obligations, theorems, why_not = build.result()
        except BaseException:  # noqa: BLE001 - the parent builds again, for the same error
            _send(fd, ("error",))
        else:
            _send_new(fd, obligations, sent)
            kept = kept_build(model) if why_not is None else None
            _send(fd, ("done", [sent[id(o)] for o in obligations], theorems, why_not,
                       kept[1] if kept else {}))
        procs.kill_descendants()         # before the end of the pipe: EOF means all done
    finally:
        os._exit(0)


def _ended(signum, frame) -> None:  # pragma: no cover - runs in the child
    import os

    from ..backends import procs
    procs.kill_tree(os.getpid(), include_root=False)
    while True:                        # each was sent SIGKILL: collect them as they die
        try:
            os.waitpid(-1, 0)
        except (ChildProcessError, InterruptedError):
            break
    os._exit(0)


def _send_new(fd: int, obligations: list, sent: dict) -> None:
    new = [o for o in obligations if id(o) not in sent]
    if new:
        for o in new:
            sent[id(o)] = len(sent)
        _send(fd, ("made", new))


def _send(fd: int, frame) -> None:  # pragma: no cover - runs in the child
    import os

    from ..backends import wire
    data = wire.dumps(frame)
    view = memoryview(len(data).to_bytes(_FRAME, "little") + data)
    while view:
        view = view[os.write(fd, view):]


def background_build(model: HybridModel, only: tuple) -> ReachChild | ReachBuild | None:
    """A child process (where the system forks; else a thread) building the reachability
    obligations, when the whole spec is checked and they are not built yet (with ``--only``
    they are built first, to select the claims); the one ``start_build`` started, if any."""
    early = _EARLY.pop(id(model), None)
    if early is not None and early[0]() is model:
        return early[1]
    hit = _REACH.get(id(model))
    if only or "reachability" not in (model.spec.data or {}) or (
            hit is not None and hit[0]() is model):
        return None
    import os
    return ReachChild(model) if hasattr(os, "fork") else ReachBuild(model)


_EARLY: dict = {}     # id(model) -> (weak reference to the model, its build): start_build


def start_build(model: HybridModel) -> None:
    """Start the whole spec's build now, before the proof search's own imports and workers
    (``check``: the build is the longest part of a cold run, so it starts as soon as the model
    is loaded); ``model_plan`` takes it over (``background_build``).  One not taken over by
    the end of the process is stopped then (an error or Ctrl-C before the proof search)."""
    import atexit
    import weakref
    if id(model) in _EARLY:
        return
    _shared_work(model)
    build = background_build(model, ())
    if build is not None:
        if not _EARLY:
            atexit.register(_stop_early_builds)
        _EARLY[id(model)] = (weakref.ref(model), build)


def _shared_work(model: HybridModel) -> None:
    """What the build and this process's plans both compute, done once here before the fork
    (the child inherits it): the reachability block read (``parse_reachability``; the plans'
    non-vacuity obligations read it too) and the invariant ideal of each lemma's mode
    (``mode_ideal``; the safety plans use it).  Both are kept per model; a block that cannot
    be read raises its error later, where it did (in the child's build and in the plans).
    And z3's bindings (backends/queries: the build's questions; the deciders here): imported
    once, not in both processes (~0.1 s)."""
    from ..backends import queries  # noqa: F401 - imported for both processes
    from ..obligations.flows import mode_ideal
    from ..obligations.reach import parse_reachability
    try:
        reach = parse_reachability(model)
    except Exception:  # noqa: BLE001 - the build and the plans read it again and report it
        return
    for name in dict.fromkeys(lem.mode.name for lem in (reach.lemmas.values() if reach else ())):
        try:
            mode_ideal(model, model.modes[name])
        except Exception:  # noqa: BLE001 - asked again where it is used
            return


def _stop_early_builds() -> None:
    for _ref, build in list(_EARLY.values()):
        build.stop()
    _EARLY.clear()


def reach_plan(model: HybridModel, wanted: set, build) -> Generator:
    """The reachability obligations the wanted theorems rest on, decided; returns (theorems,
    obligations, results).  With a ``build`` at work (a child or a thread): meanwhile, each
    batch is the obligations it has made since the last one (``build.made``: decided as they come,
    beside the other plans' batches; an empty batch waits at most 10 ms, no spinning); then
    the rest.  An obligation's result is used only if the finished build has that very
    obligation and a theorem rests on it (the others were decided for nothing)."""
    early: dict = {}                     # id(obligation) -> (obligation, result)
    if build is not None:
        yield from _while_built(model, build, early)
    if not any(w.startswith("reachability") for w in wanted):
        return [], [], []
    reach_obs, theorems = built_reach(model)[:2]
    theorems = [t for t in theorems if t.id in wanted or build is not None]
    covered = [o for o in reach_obs if any(t.covers(o.id) for t in theorems)]
    todo = [o for o in covered if early.get(id(o), (None,))[0] is not o]
    late = dict(zip(map(id, todo), (yield todo))) if todo else {}
    results = [late[id(o)] if id(o) in late else early[id(o)][1] for o in covered]
    return theorems, covered, results


def _while_built(model: HybridModel, build, early: dict) -> Generator:
    """The obligations of a build at work, in batches as they are made, until it is done;
    their results go to ``early``."""
    wait, seen = 0.0, set()
    while not build.done(wait):
        new = [o for o in build.made() if id(o) not in seen]
        if new:
            seen |= {id(o) for o in new}
            for o, r in zip(new, (yield new)):
                early[id(o)] = (o, r)
            wait = 0.0
        else:
            yield []
            wait = 0.01
    build.result()
