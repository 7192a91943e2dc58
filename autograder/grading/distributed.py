"""Grading on a Dask cluster: ``lightlab grade SUBMISSIONS --out OUT --dask SCHEDULER_ADDRESS``
(or ``LIGHTLAB_DASK=SCHEDULER_ADDRESS``).

The client (the machine running ``lightlab grade``) does everything but run the checks: it
takes every submission in (:mod:`autograder.grading.intake`), prepares the checks once
(inputs, reference values and renders) and *scatters* them to every worker once, then submits
one task per submission carrying that submission's module files as bytes (no shared file
system is assumed). A task (:func:`grade_files`, run on a worker machine where lightlab and
bubblewrap are installed) writes the files to a private folder, grades them through the same
sandbox as a local run (:func:`autograder.checks.run_checks`: bubblewrap, one fork server per
worker thread, kept from one task to the next, where the worker runs as root) and returns
data only: per check its id, score and message, the images as PNG bytes, the student's
captured output, the isolation used. That reply is built by grader code on the worker from
the sandbox's data-only exchange (student code never produces a Python object that
travels). The client checks it against its own
checks and writes every file under ``--out`` as a local run does (atomically, ``results.json``
last), so a client killed mid-class and run again resumes from the results on disk, and the
grades, results and reports are the same as a local run's.

A worker lost mid-task (its machine, its process) is the scheduler's business: the task runs
again elsewhere (``distributed.scheduler.allowed-failures``, 3 by default). A task that fails
for the grader's sake (a worker without bubblewrap, say) counts as that student's failure,
like a local grader error, and the others go on.

Start a cluster with ``dask scheduler`` on one machine and ``dask worker tcp://HOST:8786
--nworkers N --nthreads 1`` on each grading machine (or take one from Dask Gateway:
``gateway.new_cluster().scheduler_address``); workers need ``pip install 'lightlab[dask]'``
and bubblewrap. ``--jobs`` does not apply: the cluster's threads decide what runs at once.
"""

from __future__ import annotations

import atexit
import json
import math
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

from autograder.errors import LightlabError
from autograder.grading import intake
from autograder.grading.report import encode_images

#: The one line printed when ``--dask`` is given and ``distributed`` is not installed.
INSTALL_HINT = ("--dask needs Dask's distributed scheduler: pip install 'lightlab[dask]' "
                "(or pip install dask distributed)")
#: Seconds to wait for the scheduler before giving up with one line.
CONNECT_TIMEOUT_S = 30


def _client(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise LightlabError(INSTALL_HINT) from None
    try:
        return Client(address, timeout=CONNECT_TIMEOUT_S)
    except (OSError, TimeoutError, ValueError) as exc:
        raise LightlabError(f"--dask {address}: cannot reach the scheduler "
                            f"({type(exc).__name__}: {exc})") from None


_SERVERS = None
_SERVERS_LOCK = threading.Lock()


def _worker_servers():
    """This worker process's fork servers (one per thread, as in a local class run), closed
    when the process exits."""
    global _SERVERS
    from autograder.sandbox import forkserver

    with _SERVERS_LOCK:
        if _SERVERS is None:
            _SERVERS = forkserver.ServerPool()
            atexit.register(_SERVERS.close)
        return _SERVERS


def grade_files(student: str, files: dict[str, bytes], checks, limits=None,
                allow_weak_isolation: bool = False) -> dict:
    """The task run on a worker: grade one submission given as ``{module file name: bytes}``
    and return :func:`run_to_data` of the run."""
    from autograder.grading.engine import run_checks
    from autograder.sandbox import require_strong_isolation

    require_strong_isolation(allow_weak_isolation)  # a worker without bubblewrap refuses
    with tempfile.TemporaryDirectory(prefix="lightlab-dask-") as tmp:
        folder = Path(tmp) / "submission"
        folder.mkdir()
        for name, data in files.items():
            if name not in intake.MODULE_FILES or not isinstance(data, bytes):
                raise ValueError(f"{student}: unexpected file {name!r} in the task")
            (folder / name).write_bytes(data)
        run = run_checks(folder, checks, limits=limits, servers=_worker_servers())
    return run_to_data(run)


def run_to_data(run) -> dict:
    """A :class:`~autograder.checks.SubmissionRun` as plain data (numbers, strings, PNG
    bytes, the diagnosis as JSON text): what a task sends back."""
    return {
        "isolation": str(run.isolation),
        "outputs": {str(k): str(v) for k, v in run.outputs.items()},
        "module_errors": {str(k): str(v) for k, v in run.module_errors.items()},
        "seconds": float(run.seconds),
        "results": [{"id": r.id, "score": float(r.score), "message": str(r.message),
                     "images": encode_images(r.images), "diagnosis": str(r.diagnosis),
                     # plain JSON data (id, title, explanation, hint, parts) or None
                     "misconception": json.dumps(r.misconception),
                     # the cause finder's fields (autograder.grading.cause), plain JSON
                     "cause": json.dumps({"stood_in": list(r.stood_in), "failing": r.failing,
                                          "cause": r.cause, "cause_check": r.cause_check,
                                          "culprits": list(r.culprits),
                                          "culprit_words": r.culprit_words,
                                          "relation": r.relation, "tried": list(r.tried)})}
                    for r in run.results],
    }


def run_from_data(data: dict, checks: Sequence):
    """The run a task returned, checked against the client's own ``checks`` (same ids in the
    same order, scores within each check's points, images as PNG bytes)."""
    from autograder.grading.engine import CheckResult, SubmissionRun

    results = data["results"]
    if [r["id"] for r in results] != [c.id for c in checks]:
        raise ValueError("the worker's results do not match the client's checks")
    out = []
    for c, r in zip(checks, results, strict=True):
        score = float(r["score"])
        if not (math.isfinite(score) and 0.0 <= score <= c.points + 1e-9):
            raise ValueError(f"{c.id}: score {score!r} outside 0..{c.points}")
        images = {str(k): v for k, v in r["images"].items()}
        if not all(isinstance(v, bytes) and v.startswith(b"\x89PNG\r\n\x1a\n")
                   for v in images.values()):
            raise ValueError(f"{c.id}: an image is not PNG bytes")
        misconception = json.loads(r["misconception"])
        if misconception is not None and not isinstance(misconception, dict):
            raise ValueError(f"{c.id}: the misconception is not an object")
        found = json.loads(r["cause"])
        if not isinstance(found, dict) or not isinstance(found.get("cause"), (dict, type(None))):
            raise ValueError(f"{c.id}: the cause is not an object")
        out.append(CheckResult(c.id, c.section, c.name, c.title, c.public, c.points, score,
                               str(r["message"]), images, misconception, str(r["diagnosis"]),
                               stood_in=tuple(str(n) for n in found.get("stood_in") or ()),
                               failing=found.get("failing"), cause=found.get("cause"),
                               cause_check=found.get("cause_check"),
                               culprits=tuple(str(n) for n in found.get("culprits") or ()),
                               culprit_words=str(found.get("culprit_words") or ""),
                               tried=tuple(str(n) for n in found.get("tried") or ()),
                               relation=found.get("relation") if isinstance(
                                   found.get("relation"), dict) else None))
    return SubmissionRun(tuple(out), str(data["isolation"]), dict(data["outputs"]),
                         dict(data["module_errors"]), float(data["seconds"]))


def _returns(value):
    return lambda: value


def _raises(exc: BaseException):
    def result():
        raise exc
    return result


def dispatch(address: str, todo: Sequence[tuple[str, Path]], checks, out_dir: Path, *,
             write_student, zero_run, limits=None, allow_weak_isolation: bool = False,
             assignment: str | None = None) -> Iterator[tuple[str, Callable[[], dict]]]:
    """Grade ``todo`` (``(student, path)``) on the cluster at ``address``; yield
    ``(student, result)`` as each student is done, where ``result()`` returns the results
    object written under ``out_dir`` (by ``write_student``, as a local run writes it;
    ``zero_run`` for one that cannot be taken in) or raises why that student could not be
    graded."""
    client = _client(address)
    from distributed import as_completed

    try:
        [shared] = client.scatter([tuple(checks)], broadcast=True)
        futures, ignored = {}, {}
        for sid, path in todo:
            try:
                taken = intake.take_in(path, assignment=assignment)
            except intake.IntakeError as exc:
                error = str(exc).splitlines()[0] if str(exc) else "could not be taken in"
                written = write_student(out_dir, sid, zero_run(checks, f"not graded: {error}"),
                                        error=error,
                                        fingerprint=intake.refusal_fingerprint(exc))
                yield sid, _returns(written)
                continue
            files, digest = dict(taken.files), taken.fingerprint()
            ignored[sid] = taken.ignored
            future = client.submit(grade_files, sid, files, shared, limits, allow_weak_isolation,
                                   pure=False, key=f"lightlab-grade-{sid}-{digest[:16]}-"
                                                   f"{len(futures)}")
            futures[future] = (sid, digest)
        for future in as_completed(futures):
            sid, digest = futures[future]
            try:
                run = run_from_data(future.result(), checks)
                written = write_student(out_dir, sid, run, fingerprint=digest,
                                        ignored=ignored.get(sid, ()))
            except Exception as exc:  # noqa: BLE001 - one student's failure, reported
                yield sid, _raises(exc)
            else:
                yield sid, _returns(written)
            future.release()
    finally:
        client.close()
