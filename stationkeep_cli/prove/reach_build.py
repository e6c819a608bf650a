"""The reachability obligations of a model: built once (``built_reach``), and, when the
whole spec is checked, in a thread beside the decisions of the other claims (``ReachBuild``,
``background_build``), then decided (``reach_plan``, a sub-plan of ``spec_claims.model_plan``).

The build (obligations/reach.py: LZZ conditions, existence proofs, the Darboux searches) takes
about a second in the main process; without the thread the workers wait for it.  With it, the
abstraction, coherence and safety claims' first batches are decided meanwhile on the other
core (bench/bench_check.py).  The thread runs the very call the plan would make, so the
obligations are the same; the decider's workers are forked before it starts
(``Decider.start``, called by ``plans.drive``), and a run that ends before it (Ctrl-C, an
error; ``drive`` closes the plan) kills its Darboux children (``ReachBuild.stop``, from
``spec_claims.model_plan``).
"""
from __future__ import annotations

from typing import Generator

from ..errors import Unsupported
from ..spec.model import HybridModel

__all__ = ["built_reach", "ReachBuild", "background_build", "reach_plan"]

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


def background_build(model: HybridModel, only: tuple) -> ReachBuild | None:
    """A thread building the reachability obligations, when the whole spec is checked and they
    are not built yet (with ``--only`` they are built first, to select the claims)."""
    hit = _REACH.get(id(model))
    if only or "reachability" not in (model.spec.data or {}) or (
            hit is not None and hit[0]() is model):
        return None
    return ReachBuild(model)


def reach_plan(model: HybridModel, wanted: set, build: ReachBuild | None) -> Generator:
    """The reachability obligations the wanted theorems rest on, decided; returns (theorems,
    obligations, results).  With a ``build`` in a thread: while it works, each batch is the
    obligations it has made since the last one (``obligations_so_far``: decided as they come,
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


def _while_built(model: HybridModel, build: ReachBuild, early: dict) -> Generator:
    """The obligations of a build at work, in batches as they are made, until it is done;
    their results go to ``early``."""
    from ..obligations.reach import obligations_so_far
    wait, seen = 0.0, set()
    while not build.done(wait):
        new = [o for o in obligations_so_far(model) if id(o) not in seen]
        if new:
            seen |= {id(o) for o in new}
            for o, r in zip(new, (yield new)):
                early[id(o)] = (o, r)
            wait = 0.0
        else:
            yield []
            wait = 0.01
    build.result()
