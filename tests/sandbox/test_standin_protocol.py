"""Stand-ins answered within the call: the worker asks, the grader answers, the student's code
goes on in the same worker (:mod:`autograder.sandbox.standin`). Everything runs through the real
sandbox; the answers are computed here, by the test, from the reference."""

from __future__ import annotations

import time

import numpy as np
import pytest

from autograder.sandbox import Limits, run_module
from autograder.sandbox.standin import Answer, StandInCall, request_of
from solutions import diffuse as ref

PROBE = """
import os
from diffuse import lambert

CALLS = []

def twice(n, l):
    CALLS.append(1)
    return 2 * lambert(n, l)

def rows(n, l):
    # one question per row: distinct arguments each time
    return sum(lambert(n[i:i + 1], l[i:i + 1]) for i in range(len(n)))

def seen():
    return len(CALLS), os.getpid()
"""
WRONG_LAMBERT = "import numpy as np\n\ndef lambert(n, l):\n    return np.sum(n * l, axis=0)\n"


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "diffuse.py").write_text(WRONG_LAMBERT)
    (tmp_path / "probe.py").write_text(PROBE)
    return tmp_path


def _answerer(log, refuse_after=None, pause=0.0):
    def answer(q):
        if refuse_after is not None and len(log) >= refuse_after:
            return None
        time.sleep(pause)
        log.append(q)
        return Answer(q.key, (ref.lambert(*q.args, **q.kwargs),))
    return answer


def test_a_question_is_answered_in_the_same_call_and_worker(folder):
    rng = np.random.default_rng(5)
    n, l = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    log = []
    names = ("diffuse.lambert",)
    calls = [StandInCall("twice", (n, l), {}, None, names, answerer=_answerer(log)),
             StandInCall("rows", (n, l), {}, None, names, answerer=_answerer(log)),
             StandInCall("seen", (), {}, None, ())]
    rr = run_module(folder, "probe", calls)
    twice, rows, seen = rr.calls
    assert twice.ok and rows.ok and seen.ok
    np.testing.assert_allclose(twice.values[0], 2 * ref.lambert(n, l))
    np.testing.assert_allclose(rows.values[0], ref.lambert(n, l).sum())
    assert len(log) == 1 + len(n)  # one question per distinct argument set
    # all three calls ran in one worker: twice's module state is still there
    assert int(seen.values[0]) == 1


def test_an_unanswered_question_is_the_calls_result_and_the_next_call_runs(folder):
    rng = np.random.default_rng(6)
    n, l = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    log = []
    names = ("diffuse.lambert",)
    calls = [StandInCall("rows", (n, l), {}, None, names,
                         answerer=_answerer(log, refuse_after=2)),
             StandInCall("twice", (n, l), {}, None, names, answerer=_answerer([]))]
    rr = run_module(folder, "probe", calls)
    rows, twice = rr.calls
    asked = request_of(rows)
    assert asked is not None and asked.name == "diffuse.lambert" and len(log) == 2
    np.testing.assert_array_equal(asked.args[0], n[2:3])  # the third row's question
    # the worker that waited for an answer was replaced; the next call is whole
    assert twice.ok and not rr.tampered
    np.testing.assert_allclose(twice.values[0], 2 * ref.lambert(n, l))


def test_the_graders_time_answering_is_not_the_calls(folder):
    n, l = np.eye(3), np.eye(3)
    limits = Limits(call_timeout_s=1.0, total_timeout_s=30.0)
    log = []
    call = StandInCall("rows", (n, l), {}, None, ("diffuse.lambert",),
                       answerer=_answerer(log, pause=0.6))
    (rows,) = run_module(folder, "probe", [call], limits=limits).calls
    assert rows.ok, rows.error  # three answers of 0.6 s each, a call of 1 s
    np.testing.assert_allclose(rows.values[0], 3.0)


def test_a_call_without_an_answerer_ends_with_its_request(folder):
    n, l = np.eye(3), np.eye(3)
    calls = [StandInCall("twice", (n, l), {}, None, ("diffuse.lambert",)),
             StandInCall("seen", (), {}, None, ())]
    first, seen = run_module(folder, "probe", calls).calls
    assert request_of(first) is not None
    assert seen.ok and int(seen.values[0]) == 1  # same worker, nothing waited
