"""lightlab grade --dask: the sample class on a real LocalCluster (two worker processes) gives
the same grades.csv, results.json, images and reports as a local run; a worker killed while
grading still yields the whole class; a rerun resumes from the files on disk; and without
`distributed` installed, --dask says how to install it."""

from __future__ import annotations

import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path

import pytest

from autograder import EXAMPLES_DIR
from autograder.checks import all_checks, prepare
from autograder.errors import LightlabError
from autograder.grading import distributed, grade

distributed_pkg = pytest.importorskip("distributed")


def _files(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def checks():
    found = all_checks()
    prepare(found)
    return found


@pytest.fixture(scope="module")
def local(tmp_path_factory, checks):
    out = tmp_path_factory.mktemp("local") / "out"
    grade.grade_class(EXAMPLES_DIR / "class", out, jobs=2, checks=checks, progress=False,
                      warn=lambda msg: None)
    return out


@pytest.fixture(scope="module")
def cluster():
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=40) as found:
        yield found


@pytest.mark.slow
def test_the_cluster_grades_like_a_local_run_and_resumes(cluster, local, checks, tmp_path):
    out = tmp_path / "dask"
    counts = grade.grade_class(EXAMPLES_DIR / "class", out, checks=checks, progress=False,
                               dask=cluster.scheduler_address, warn=lambda msg: None)
    assert counts.graded == 6 and not counts.not_graded, counts
    ours, theirs = _files(out), _files(local)
    assert sorted(ours) == sorted(theirs)
    assert [name for name in ours if ours[name] != theirs[name]] == []
    again = grade.grade_class(EXAMPLES_DIR / "class", out, checks=checks, progress=False,
                              dask=cluster.scheduler_address, warn=lambda msg: None)
    assert again.graded == 0 and again.skipped == 6, again


@pytest.mark.slow
def test_a_worker_killed_while_grading_still_yields_the_whole_class(cluster, local, checks,
                                                                     tmp_path):
    from distributed import Client

    subs = tmp_path / "subs"
    for copy in range(3):
        for src in sorted((EXAMPLES_DIR / "class").iterdir()):
            if src.is_dir():
                shutil.copytree(src, subs / f"{src.name}-{copy}")
    out = tmp_path / "dask"
    counts = []
    thread = threading.Thread(target=lambda: counts.append(grade.grade_class(
        subs, out, checks=checks, progress=False, dask=cluster.scheduler_address,
        warn=lambda msg: None)))
    with Client(cluster.scheduler_address) as client:
        pids = client.run(os.getpid)
        thread.start()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # kill a worker while it has a submission
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy and len(list(out.glob("students/*/results.json"))) >= 1:
                break
            time.sleep(0.05)
        victim = busy[0]
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=600)
    assert not thread.is_alive()
    assert counts[0].graded == 18 and not counts[0].not_graded, counts
    graded = sorted(p.parent.name for p in out.glob("students/*/results.json"))
    assert len(graded) == 18
    want = {row.split(",", 1)[0]: row.split(",", 1)[1]
            for row in (local / "grades.csv").read_text().splitlines()[1:]}
    for row in (out / "grades.csv").read_text().splitlines()[1:]:
        student, rest = row.split(",", 1)
        assert rest == want[student.rsplit("-", 1)[0]], row


def test_dask_without_distributed_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    with pytest.raises(LightlabError, match=r"pip install 'lightlab\[dask\]'"):
        distributed._client("tcp://127.0.0.1:1")


def test_an_unreachable_scheduler_is_one_line():
    distributed.CONNECT_TIMEOUT_S, old = 1, distributed.CONNECT_TIMEOUT_S
    try:
        with pytest.raises(LightlabError, match="cannot reach the scheduler") as err:
            distributed._client("tcp://127.0.0.1:9")
    finally:
        distributed.CONNECT_TIMEOUT_S = old
    assert "\n" not in str(err.value)


def test_a_reply_that_does_not_fit_the_checks_is_refused(checks):
    run = grade.zero_run(checks, "x")
    data = distributed.run_to_data(run)
    assert distributed.run_from_data(data, checks).results == run.results
    wrong = dict(data, results=data["results"][1:])
    with pytest.raises(ValueError, match="do not match"):
        distributed.run_from_data(wrong, checks)
    high = dict(data, results=[dict(data["results"][0], score=1e9), *data["results"][1:]])
    with pytest.raises(ValueError, match="outside"):
        distributed.run_from_data(high, checks)
    fake = dict(data, results=[dict(data["results"][0], images={"student": b"GIF89a"}),
                               *data["results"][1:]])
    with pytest.raises(ValueError, match="not PNG"):
        distributed.run_from_data(fake, checks)
