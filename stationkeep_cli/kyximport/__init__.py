"""Import KeYmaera X archive entries (``pre -> [ODE | loop of guarded ODEs] post``) as skverify
specs, and decide them locally.

- :mod:`.to_sympy`: dL term/formula AST (``stationkeep_cli.kyx.ast``) -> sympy, exactly
  (``formula_to_sympy``, ``term_to_sympy``, ``definitions_table``; ``Unsupported`` otherwise).
- :mod:`.convert`: archive entry -> :class:`~.convert.Imported` (the problem as sympy, its
  invariant candidates, the spec YAML) or :class:`~.convert.Skipped` with the reason.
- :mod:`.convert` also reads the other entries of dL's box fragment (assignments, tests,
  choices, loops, nested boxes, ``\forall``) as :class:`~.convert.BoxProblem`;
  :mod:`.boxcheck` decides them by prove/programs.py (its ``invariant_candidates`` is the one
  place where loop and ODE invariant candidates are made); :mod:`.automaton` writes those
  that are a loop of one ODE and its jumps as a spec with ``transitions:``.
- :mod:`.check`: the verdict of an entry (proved / false / not proved / unknown / unsupported /
  error) as a plan of tasks; :func:`~.check.check_archive`.
- :mod:`.entry_cache`: verdicts kept for a rerun (by the entry's text, and by its problem
  whatever its name), salted by skverify's code and the options.
- :mod:`.runner`: worker processes with hard per-task time limits that interleave many plans.
- :mod:`.tasks`: what the workers run (backend checks, the invariance search of a mode,
  short-run refutation, counterexample runs).
- :mod:`.cli`: ``skverify import`` and ``skverify check-kyx``.
"""
