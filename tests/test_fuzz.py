"""Structure-aware fuzzing of every input skverify reads (issue 11, "a harness that keeps it
fixed"): specs -- the default, the paper's and small ones, mutated at the data level (keys,
values, formulas) and at the text level (YAML structure, cut short, bytes) -- and .kyx archives
(small hand-written ones and the corpus's, mutated token by token).

For every input: an exit status in {0, 1, 2}, no traceback, exit 2 with exactly one
``FILE:LINE: error:`` line on stderr; the command runs in a worker process under a memory limit
and must answer (a hang or a memory blow-up fails the input).  See tests/fuzzing.py.

The short profile runs in the default test run (a few seconds); the long one is marked
``slow`` (``.ci/run`` runs it).  SKVERIFY_FUZZ_EXAMPLES=N scales the long profile,
SKVERIFY_FUZZ_RANDOM=1 makes it draw new inputs (both profiles are derandomized otherwise).
"""
from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, Phase, example, given, settings
from hypothesis import strategies as st

import fuzzing as F

LONG = int(os.environ.get("SKVERIFY_FUZZ_EXAMPLES", "200"))   # 800: a deeper run (1804 inputs)
# the long profile is derandomized too (CI sees the same inputs every run: a red run is
# reproducible); SKVERIFY_FUZZ_RANDOM=1 explores new inputs each run
RANDOM = os.environ.get("SKVERIFY_FUZZ_RANDOM", "") not in ("", "0")


def _settings(n: int, *, derandomize: bool):
    # no 'explain' phase: it imports libcst and re-runs the failing example many times
    return settings(max_examples=n, deadline=None, database=None, derandomize=derandomize,
                    suppress_health_check=list(HealthCheck), print_blob=True,
                    phases=[Phase.explicit, Phase.reuse, Phase.generate, Phase.shrink])


@pytest.fixture(scope="module")
def worker():
    w = F.Worker()
    yield w
    w.close()
    print(f"\nfuzz: {w.count} inputs run by the worker ({w.restarts} restarts)")


TALLY: dict = {}


def _run(worker, command, content, suffix, args=()):
    answer, path = worker.run(command, content, suffix, args)
    problems = F.violations(answer, path)
    key = f"{command} exit {answer.get('exit', 'crash')}"
    TALLY[key] = TALLY.get(key, 0) + 1
    shown = content if len(content) < 3000 else content[:3000] + "..."
    assert not problems, (f"skverify {command} {' '.join(args)} on this input:\n{shown!r}\n"
                          f"problems: {problems}\nanswer: {answer}")
    return answer


CHECK_ARGS = ["--timeout", "2", "-j", "1", "--no-cache", "--backend", "z3"]
SPEC_SEEDS = [F.default_spec_text(), F.paper_spec_text(), *F.SMALL_SPECS]
KYX_SEEDS = [*F.SMALL_KYX, *F.corpus_seeds()]



# -- the harness itself ------------------------------------------------------------------------

@pytest.mark.slow   # over ~2 s: run by .ci/run (pytest -m slow)
def test_the_harness_catches_what_it_must(worker):
    """The checks fire: a traceback, a wrong exit-2 message, a worker that dies."""
    assert F.violations({"exit": 2, "stdout": "", "stderr": "f.yaml:3: error: x\n"}, "f.yaml") == []
    assert F.violations({"exit": 2, "stdout": "", "stderr": "usage\nerror\n"}, "f.yaml")
    assert F.violations({"exit": 2, "stdout": "", "stderr": "f.yaml: error: x\n"}, "f.yaml")
    assert F.violations({"exit": 1, "stdout": "Traceback (most recent call last):\n",
                         "stderr": ""}, "f")
    assert F.violations({"exit": 3, "stdout": "", "stderr": ""}, "f")
    # the seeds themselves pass, through the real worker
    for text in SPEC_SEEDS:
        assert _run(worker, "frontend", text, ".yaml")["exit"] == 0
    assert _run(worker, "lint", F.SMALL_KYX[0], ".kyx")["exit"] == 0
    # the worker runs under the memory limit
    if os.path.exists("/proc/self/limits"):
        assert worker.address_space_limit() == F.MEMORY_LIMIT
    # a bomb is refused in the worker, within its memory limit
    answer = _run(worker, "frontend", "a: &a [*a]\nname: r\n", ".yaml")
    assert answer["exit"] == 2 and "recursive YAML alias" in answer["stderr"]


def _default_with(old, new):
    text = F.default_spec_text()
    assert old in text
    return text.replace(old, new, 1)


# inputs the fuzzer found: (command, input, arguments, exit status, text on stdout+stderr); each
# was a traceback or a malformed exit-2 message before its fix
ROTATED = F.SMALL_SPECS[2].replace("  h: g\n", "  h: 1/2^100\n")
FOUND = [
    ("frontend", b"\x00", ["--full"], 2, "the character U+0000 is not allowed"),  # 2 lines, no line
    ("frontend", 'name: r\n"\\x1e": 1\n"\\x1e": 1\n', ["--full"], 2,
     r"duplicate key '\x1e'"),                                                  # broke the line
    ("frontend", _default_with("- {region: R1,", "- {region: [],"), ["--full"], 2,
     "unknown region"),                                                           # TypeError
    ("frontend", _default_with("lemma: reach2,", "lemma: {a: 1},"), ["--full"], 2, "unknown lemma"),
    ("lint", b"\x80", [], 2, "not UTF-8"),                                       # went to stdout
    # a rational coefficient in a Lie derivative: a Groebner basis over ZZ could not reduce it
    # (CoercionFailed in lzz.is_invariant_ideal); now decided: the abstraction link h = sin(phi)
    # and the coherence g^2 + h^2 = 1 are false (from g = 0, h = 1 the flow leaves the circle)
    ("check", ROTATED, CHECK_ARGS, 1, "FALSE"),
    # sqrt(x^2) is sympy's Abs(x), which to_infix could not print (ValueError in the message)
    ("frontend", F.SMALL_SPECS[0].replace("  x: -x\n", "  x: 1 + sqrt(x^2^1/2)\n"), [], 2,
     "sqrt(2)*sqrt(x^2)/2 + 1 is not polynomial"),
    # 1/s in a field (s = sqrt(2)): a PolynomialError in the LZZ procedure; now s/2, exactly
    ("check", F.SMALL_SPECS[2].replace("  g: -h\n", "  g: -h/s\n").replace("  h: g\n", "  h: g/s\n"),
     CHECK_ARGS, 1, "claims proved"),
]


@pytest.mark.parametrize("command, content, args, status, message", FOUND,
                         ids=[f"{c}-{i}" for i, (c, *_) in enumerate(FOUND)])
def test_inputs_the_fuzzer_found(worker, command, content, args, status, message):
    answer = _run(worker, command, content, ".kyx" if command == "lint" else ".yaml", args)
    assert answer["exit"] == status and message in answer["stdout"] + answer["stderr"], answer


@pytest.mark.slow
def test_the_harness_bounds_the_time_of_an_input():
    """An input that does not answer in time is a failure of that input, and the next input
    gets a fresh worker."""
    w = F.Worker(input_limit_s=1.0)
    try:
        answer, path = w.run("_sleep", "", ".yaml", ["30"])
        assert "no answer within 1 s" in answer["crash"] and F.violations(answer, path)
        assert w.restarts == 1
        w.input_limit_s = F.INPUT_LIMIT_S
        answer, _ = w.run("frontend", F.SMALL_SPECS[0], ".yaml")
        assert answer["exit"] == 0, answer
    finally:
        w.close()


# -- short profile (default run) ------------------------------------------------------------------

@_settings(20, derandomize=True)      # 50 ms an input (a model built); the long profile: 200
@given(text=F.spec_inputs(SPEC_SEEDS))
def test_fuzz_spec_front_end(worker, text):
    _run(worker, "frontend", text, ".yaml")


@_settings(40, derandomize=True)
@given(text=F.kyx_inputs(KYX_SEEDS))
def test_fuzz_kyx_lint(worker, text):
    _run(worker, "lint", text, ".kyx")


@_settings(4, derandomize=True)
@given(text=F.kyx_inputs(F.SMALL_KYX))
@example(text=F.SMALL_KYX[1])
def test_fuzz_kyx_import(worker, text, tmp_path_factory):
    _run(worker, "import", text, ".kyx", ["-o", str(tmp_path_factory.mktemp("imp"))])


@_settings(2, derandomize=True)
@given(text=F.spec_inputs(F.SMALL_SPECS[:2]))
@example(text=F.SMALL_SPECS[1].replace("x^2 + y^2 <= 1\n", "x <= 1/4\n"))   # a false claim
def test_fuzz_check_small_specs(worker, text):
    _run(worker, "check", text, ".yaml", CHECK_ARGS)


# -- long profile (.ci/run) ------------------------------------------------------------------------

@pytest.mark.slow
@_settings(LONG, derandomize=not RANDOM)
@given(text=F.spec_inputs(SPEC_SEEDS))
def test_fuzz_spec_front_end_long(worker, text):
    _run(worker, "frontend", text, ".yaml", ["--full"])


@pytest.mark.slow
@_settings(LONG, derandomize=not RANDOM)
@given(text=F.kyx_inputs(KYX_SEEDS))
def test_fuzz_kyx_lint_long(worker, text):
    _run(worker, "lint", text, ".kyx")


@pytest.mark.slow
@_settings(max(LONG // 10, 1), derandomize=not RANDOM)
@given(text=F.kyx_inputs(KYX_SEEDS))
def test_fuzz_kyx_import_long(worker, text, tmp_path_factory):
    _run(worker, "import", text, ".kyx", ["-o", str(tmp_path_factory.mktemp("imp"))])


@pytest.mark.slow
@_settings(max(LONG // 50, 1), derandomize=not RANDOM)
@given(text=F.spec_inputs(F.SMALL_SPECS), only=st.sampled_from([(), ("--only", "safety/")]))
def test_fuzz_check_long(worker, text, only):
    _run(worker, "check", text, ".yaml", [*CHECK_ARGS, *only])


@pytest.mark.slow
@_settings(max(LONG // 8, 1), derandomize=not RANDOM)
@given(case=F.small_spec_commands())
def test_fuzz_other_spec_commands_long(worker, case):
    command, text, args = case
    _run(worker, command, text, ".yaml", args)


@pytest.mark.slow
@_settings(max(LONG // 100, 1), derandomize=not RANDOM)
@given(text=F.kyx_inputs(F.SMALL_KYX))
def test_fuzz_check_kyx_long(worker, text):
    _run(worker, "check-kyx", text, ".kyx", ["--timeout", "2", "-j", "1"])


def test_zz_tally(worker):
    """Not a check: prints how many inputs each command got (run with -s to see it)."""
    print(f"\nfuzz tally: {TALLY}; worker inputs: {worker.count}, restarts: {worker.restarts}")
