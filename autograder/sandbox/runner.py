"""The exchange loop: run calls into one student module through fresh workers, one request
outstanding at a time, and judge every byte that comes back (grader side)."""

from __future__ import annotations

import os
import secrets
import selectors
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from autograder.sandbox import isolation as iso
from autograder.sandbox import standin, sweep, tmpfs, uiddrop
from autograder.sandbox.limits import (
    _MODULE_NAME,
    Call,
    CallResult,
    Exchange,
    Limits,
    RunResult,
    SandboxError,
)
from autograder.sandbox.process import STARTUP_TIMEOUT_S, Worker
from autograder.sandbox.protocol import (
    STATUS_ERROR,
    STATUS_HELLO,
    STATUS_VALUES,
    ProtocolError,
    Reply,
    ReplyTooLarge,
    encode_request,
)
from autograder.sandbox.staging import copy_submission

DEFAULT_LIMITS = Limits()
#: After the results pipe closes, how long to wait for the worker's exit status.
EXIT_STATUS_WAIT_S = 1.0
#: Private uids for root-started runs are drawn from [2**30, 2**31): far above any real account.
UID_BASE, UID_SPAN = 1 << 30, 1 << 30
#: While a call runs, the grader reads its process tree's CPU time this often: a call is
#: stopped at most about two polls after crossing its CPU limit.
CPU_POLL_S = 0.025
#: A call is stopped while running only when this many consecutive polls saw it over its CPU
#: limit: one sample can count a just-reaped child twice (its own line read before the reap,
#: its parent's cumulative line after it).
CPU_OVER_POLLS = 2




class Run:
    def __init__(self, limits: Limits, mode: str) -> None:
        self.limits = limits
        self.mode = mode
        self.output = bytearray()
        self.dropped = 0
        self.tampered = False
        self.tamper_reason = ""
        self.token = secrets.token_hex(16)
        self.reply_bytes = 0  # payload bytes of the replies kept so far

    def reply_cap(self, call: Call) -> tuple[int, str]:
        """This call's payload cap and, for the one-line error, where it comes from."""
        own = call.max_reply_bytes or self.limits.max_reply_bytes
        left = max(self.limits.max_total_reply_bytes - self.reply_bytes, 0)
        if left < own:
            return left, (f"what is left of the run's {self.limits.max_total_reply_bytes} "
                          "bytes for return values")
        return own, "the per-call cap"

    def capture(self, data: bytes) -> None:
        room = self.limits.output_bytes - len(self.output)
        if room > 0:
            self.output += data[:room]
        self.dropped += max(0, len(data) - max(room, 0))

    def exchange(self, worker: Worker, payload: bytes, expect_id: int, deadline: float,
                 cpu_limit: tuple[float, float] | None = None
                 ) -> tuple[Exchange, Reply | str | float | None]:
        """Send one request and wait for its one reply.

        ``cpu_limit``, ``(worker CPU seconds when the request was sent, allowed seconds)``,
        makes the wait read the worker's CPU time every :data:`CPU_POLL_S`.

        Returns (REPLY, Reply), (TIMEOUT, None), (CPU, seconds used), (DIED, text),
        (TAMPERED, text) or (TOO_LARGE, ReplyTooLarge) for a reply to this request
        announcing more than ``worker.reader.limit`` payload bytes (dropped before it is
        buffered).
        """
        view = memoryview(payload)
        sel = selectors.DefaultSelector()
        sel.register(worker.res_r, selectors.EVENT_READ, "res")
        sel.register(worker.out_r, selectors.EVENT_READ, "out")
        if view:
            sel.register(worker.req_w, selectors.EVENT_WRITE, "req")
        next_poll = time.monotonic() + CPU_POLL_S
        over = 0
        try:
            while True:
                now = time.monotonic()
                left = deadline - now
                if left <= 0:
                    return Exchange.TIMEOUT, None
                if cpu_limit is not None:
                    if now >= next_poll:
                        used = worker.cpu_seconds() - cpu_limit[0]
                        over = over + 1 if used > cpu_limit[1] else 0
                        if over >= CPU_OVER_POLLS:
                            return Exchange.CPU, round(used, 6)
                        next_poll = now + CPU_POLL_S
                    left = min(left, max(next_poll - now, 0.0))
                events = sorted(sel.select(left), key=lambda e: e[0].data != "req")
                for key, _ in events:
                    if key.data == "req":
                        try:
                            view = view[os.write(worker.req_w, view):]
                        except BrokenPipeError:
                            return Exchange.DIED, worker.exit_text(EXIT_STATUS_WAIT_S)
                        except BlockingIOError:
                            continue
                        if not view:
                            sel.unregister(worker.req_w)
                    elif key.data == "out":
                        data = _read(worker.out_r)
                        if data is None:
                            continue
                        if not data:
                            sel.unregister(worker.out_r)
                        self.capture(data)
                    else:
                        data = _read(worker.res_r)
                        if data is None:
                            continue
                        if not data:
                            return Exchange.DIED, worker.exit_text(EXIT_STATUS_WAIT_S)
                        try:
                            worker.reader.feed(data)
                            reply = worker.reader.take()
                        except ProtocolError as exc:
                            return Exchange.TAMPERED, str(exc)
                        except ReplyTooLarge as exc:
                            if view or exc.request_id != expect_id:
                                return Exchange.TAMPERED, f"unrequested reply: {exc}"
                            return Exchange.TOO_LARGE, exc
                        if reply is None:
                            continue
                        if view:
                            return Exchange.TAMPERED, "a reply arrived before its request was sent"
                        if reply.request_id != expect_id:
                            return Exchange.TAMPERED, (
                                f"reply for request {reply.request_id} while waiting for "
                                f"{expect_id}")
                        if worker.reader.buffer:
                            return Exchange.TAMPERED, "extra bytes after a reply"
                        return Exchange.REPLY, reply
        finally:
            sel.close()

    def check_quiet(self, worker: Worker) -> str | None:
        """Bytes on the results pipe while no request is outstanding mean forgery."""
        while True:
            data = _read(worker.res_r)
            if data is None or not data:
                break
            try:
                worker.reader.feed(data)
            except (ProtocolError, ReplyTooLarge) as exc:
                return str(exc)
        if worker.reader.buffer:
            return "unrequested bytes on the results pipe"
        return None

    def drain_output(self, worker: Worker) -> None:
        deadline = time.monotonic() + EXIT_STATUS_WAIT_S
        while time.monotonic() < deadline:
            data = _read(worker.out_r)
            if data is None:
                time.sleep(0.001)
                continue
            if not data:
                return
            self.capture(data)

    def output_text(self) -> str:
        text = self.output.decode("utf-8", "replace")
        if self.dropped:
            text += f"\n[output truncated: {self.dropped} more bytes not kept]"
        return text


def _read(fd: int) -> bytes | None:
    """Up to 1 MiB from a non-blocking pipe; b"" at EOF, None when nothing is ready."""
    try:
        return os.read(fd, 1 << 20)
    except BlockingIOError:
        return None


def _private_uid() -> int | None:
    """A fresh uid for this run when we are root and the interpreter works for other users."""
    if os.geteuid() != 0:
        return None
    return UID_BASE + secrets.randbelow(UID_SPAN)


def _failed(error: str, seconds: float = 0.0, timed_out: bool = False,
            cpu_seconds: float = 0.0) -> CallResult:
    return CallResult(ok=False, values=(), error=error, timed_out=timed_out, seconds=seconds,
                      cpu_seconds=cpu_seconds)


def _cpu_text(limit: float) -> str:
    return f"used more than {limit:g} s of CPU time"


def _final_cpu(worker: Worker, start: float, limit: float) -> float:
    """CPU seconds a finished call used; a sample over ``limit`` is taken again and the smaller
    kept (a double-counted child is transient, real CPU time only grows)."""
    used = worker.cpu_seconds() - start
    if used > limit:
        used = min(used, worker.cpu_seconds() - start)
    return max(round(used, 6), 0.0)  # whole ticks: drop the float noise of the difference


def run_module(submission_dir: Path, module: str, calls: Sequence[Call], *,
               limits: Limits = DEFAULT_LIMITS, isolation: str | None = None,
               start_worker=None, copied: bool = False) -> RunResult:
    """Import ``module`` from a private copy of ``submission_dir`` in a fresh sandboxed worker
    and run ``calls`` one at a time.

    Parameters
    ----------
    submission_dir : Path
        A flat student folder (``diffuse.py`` ...). Only its regular files are copied.
    module : str
        The module to import, e.g. ``"diffuse"``.
    calls : sequence of Call
        Run in order; a call that times out or crashes the worker costs only that call (a
        fresh worker re-imports the module for the rest).
    limits : Limits
    isolation : str, optional
        Force a level ("bubblewrap", "uid-drop", "rlimits+unshare", "rlimits") instead of the best
        available one; used by tests and benchmarks. Asking for more than is available raises
        :class:`SandboxError`.
    start_worker : callable, optional
        Starts each worker instead of :class:`~autograder.sandbox.process.Worker` (the same
        arguments, but the run's folder as a function that makes it: a forked worker needs
        none); :class:`autograder.sandbox.forkserver.ForkServer` forks them from one sandbox
        per submission.
    copied : bool
        ``submission_dir`` is already this run's private copy (a fork server's, bound
        read-only in its sandbox), used as it is instead of being copied for the run; the
        uid-drop level, which hands its copy to the run's uid, copies it all the same.

    Returns
    -------
    RunResult

    Raises
    ------
    SandboxError
        When the sandbox itself cannot start a worker (not the student's fault).
    """
    if not isinstance(module, str) or not _MODULE_NAME.match(module):
        raise ValueError(f"module: expected a Python identifier, got {module!r}")
    calls = tuple(calls)
    for index, call in enumerate(calls):
        if not isinstance(call, Call):
            raise TypeError(f"calls[{index}]: expected a Call, got {type(call).__name__}")
    available = iso.isolation_available()
    mode = available if isolation is None else isolation
    if mode not in iso.LEVELS:
        raise ValueError(f"isolation: expected one of {iso.LEVELS}, got {mode!r}")
    if iso.LEVELS.index(mode) < iso.LEVELS.index(available):
        raise SandboxError(f"isolation {mode!r} requested but only {available!r} works here")
    # Random request ids: a reply can only name a request the worker has already received,
    # so a frame prepared in advance (say by a thread started in an earlier call) is caught.
    ids = [_request_id() for _ in calls]
    payloads = [standin.prepare(c) for c in calls]  # prepare_call, plus a call's stand-ins

    run = Run(limits, mode)
    total_deadline = time.monotonic() + limits.total_timeout_s
    made: list[Path] = []  # the run's folder, made where the run needs one

    def run_dir(ready: bool = True) -> Path:
        if not made:
            made.append(Path(tempfile.mkdtemp(prefix=f"{tmpfs.RUN_PREFIX}{os.getpid()}-")))
        if ready:  # what goes in before the worker starts is there: open it to the run's uid
            os.chmod(made[0], 0o711)
        return made[0]

    uid = None
    try:
        if copied and mode != iso.UIDDROP:
            sub_dir = Path(submission_dir)
        else:
            sub_dir = run_dir(ready=False) / "submission"
            problem = copy_submission(Path(submission_dir), sub_dir)
            if problem is not None:
                return RunResult(tuple(_failed(problem) for _ in calls), problem, "", mode)
        uid = _private_uid()
        if uid is not None and mode != iso.BUBBLEWRAP and not iso.private_uid_possible():
            uid = None  # the interpreter would be unreadable after the drop
        if mode == iso.UIDDROP:  # the grader's files closed, the copy handed to this uid
            if uid is None:
                raise SandboxError("uid-drop needs a root grader and an interpreter that "
                                   "other users can read")
            uiddrop.prepare()
            uiddrop.hand_over(sub_dir, uid)
        results: list[CallResult] = []
        import_error = None
        while True:
            if start_worker is not None:
                worker = start_worker(mode, run_dir, sub_dir, limits, uid, run.token)
            else:
                worker = Worker(mode, run_dir(), sub_dir, limits, uid, run.token)
            try:
                failure = _start(run, worker, module, limits, total_deadline)
                if failure is not None:
                    if not results:
                        import_error = failure
                    again = " (in a restarted worker)" if results else ""
                    results += [_failed(f"module {module} did not import{again}: {failure}",
                                        timed_out="timed out" in failure)
                                for _ in calls[len(results):]]
                    break
                restart = _serve(run, worker, calls, ids, payloads, results, limits,
                                 total_deadline)
                if not restart:
                    if not run.tampered:
                        quiet = run.check_quiet(worker)
                        if quiet is not None:
                            run.tampered = True
                            run.tamper_reason = quiet
                    break
            finally:
                worker.kill(run.token)
                run.drain_output(worker)
                worker.close()
            if len(results) >= len(calls):
                break
            if time.monotonic() >= total_deadline:
                results += [_failed("not run: the run's total time limit "
                                    f"({limits.total_timeout_s:g} s) was used up",
                                    timed_out=True) for _ in calls[len(results):]]
                break
        if run.tampered:
            reason = f"tampered: {run.tamper_reason}; no result of this module counts"
            results = [_failed(reason, r.seconds, r.timed_out, r.cpu_seconds)
                       for r in results]
            results += [_failed(reason) for _ in calls[len(results):]]
        return RunResult(tuple(results), import_error, run.output_text(), mode, run.tampered)
    finally:
        if mode == iso.UIDDROP and uid is not None:
            uiddrop.sweep(uid)
        if made:
            sweep.remove_tree(str(made[0]))  # any depth: a student's tree in its home included


def _request_id() -> int:
    return 1 + secrets.randbits(62)


def _start(run: Run, worker: Worker, module: str, limits: Limits,
           total_deadline: float) -> str | None:
    """Wait for the worker's hello, then import the module; the reason it failed, or None."""
    worker.reader.limit = 0  # hello and import replies carry no values
    kind, got = run.exchange(worker, b"", 0, time.monotonic() + STARTUP_TIMEOUT_S)
    if kind is not Exchange.REPLY or got.status != STATUS_HELLO:
        worker.kill(run.token)
        run.drain_output(worker)
        raise SandboxError(f"the worker did not start ({kind.value}: {got}); its output: "
                           f"{run.output_text()[-500:]!r}")
    cpu_limit, wall_stop = limits.import_budget
    deadline = min(time.monotonic() + wall_stop, total_deadline)
    import_id = _request_id()
    cpu_start = worker.cpu_seconds()
    kind, got = run.exchange(worker, encode_request(import_id, "import", module=module),
                             import_id, deadline, (cpu_start, cpu_limit))
    answered = kind is Exchange.REPLY and got.status in (STATUS_VALUES, STATUS_ERROR)
    if answered and _final_cpu(worker, cpu_start, cpu_limit) > cpu_limit:
        return f"import timed out: it {_cpu_text(cpu_limit)}"
    if kind is Exchange.REPLY and got.status == STATUS_VALUES:
        return None
    if kind is Exchange.REPLY and got.status == STATUS_ERROR:
        return got.message
    if kind is Exchange.CPU:
        return f"import timed out: it {_cpu_text(cpu_limit)}"
    if kind is Exchange.TIMEOUT:
        return f"import timed out after {wall_stop:g} s (wall-clock stop)"
    if kind is Exchange.DIED:
        return f"the worker {got} while importing {module}"
    run.tampered = True
    run.tamper_reason = got if kind is Exchange.TAMPERED else "unexpected reply to the import"
    return f"tampered: {run.tamper_reason}"


def _serve(run: Run, worker: Worker, calls: tuple[Call, ...], ids: list[int],
           payloads: list[tuple[dict, list[bytes]]],
           results: list[CallResult], limits: Limits, total_deadline: float) -> bool:
    """Run the remaining calls in ``worker``; True when a fresh worker must take over."""
    while len(results) < len(calls):
        index = len(results)
        quiet = run.check_quiet(worker)
        if quiet is not None:
            run.tampered, run.tamper_reason = True, quiet
            return False
        sent = time.monotonic()
        if sent >= total_deadline:
            results += [_failed("not run: the run's total time limit "
                                f"({limits.total_timeout_s:g} s) was used up", timed_out=True)
                        for _ in calls[index:]]
            return False
        deadline = min(sent + limits.call_timeout_s, total_deadline)
        cap, reason = run.reply_cap(calls[index])
        payload = encode_request(ids[index], "call", prepared=payloads[index],
                                 max_reply_bytes=cap, cap_reason=reason)
        worker.reader.limit = cap
        cpu_start = worker.cpu_seconds()
        kind, got = run.exchange(worker, payload, ids[index], deadline,
                                 (cpu_start, limits.call_cpu_s))
        answerer = getattr(calls[index], "answerer", None)
        unanswered = False
        while answerer is not None and kind is Exchange.REPLY and got.status == STATUS_VALUES:
            question = standin.request_in(got.values)
            if question is None:
                break
            asked_at = time.monotonic()
            answer = answerer(question)
            if answer is None:  # the question stays the result; its worker waits: replaced
                unanswered = True
                break
            try:
                frame = standin.encode_answer(ids[index], answer)
            except (TypeError, ValueError):
                unanswered = True
                break
            # the grader's own time answering is not the call's: its stop moves on by as much
            deadline = min(deadline + (time.monotonic() - asked_at), total_deadline)
            kind, got = run.exchange(worker, frame, ids[index], deadline,
                                     (cpu_start, limits.call_cpu_s))
        worker.reader.limit = 0  # nothing may arrive until the next request
        seconds = time.monotonic() - sent
        cpu = got if kind is Exchange.CPU else _final_cpu(worker, cpu_start, limits.call_cpu_s)
        answered = kind is Exchange.REPLY and got.status in (STATUS_VALUES, STATUS_ERROR)
        if kind is Exchange.CPU or (answered and cpu > limits.call_cpu_s):
            # a reply that came back over the limit is dropped; its worker is idle and stays
            results.append(_failed(f"timed out: the call {_cpu_text(limits.call_cpu_s)}",
                                   seconds, timed_out=True, cpu_seconds=cpu))
            if kind is Exchange.CPU or unanswered:
                return True
            continue
        if kind is Exchange.REPLY and got.status == STATUS_VALUES:
            run.reply_bytes += got.size
            results.append(CallResult(True, got.values, None, False, seconds, got.warnings,
                                      cpu))
            if unanswered:
                return True
            continue
        if kind is Exchange.REPLY and got.status == STATUS_ERROR:
            results.append(CallResult(False, (), got.message, False, seconds, got.warnings,
                                      cpu))
            continue
        if kind is Exchange.TOO_LARGE:  # dropped unread; the half-sent frame goes with its worker
            results.append(_failed(f"the return value holds at least {got.announced} bytes; "
                                   f"this call accepts at most {cap} ({reason})", seconds,
                                   cpu_seconds=cpu))
            return True
        if kind is Exchange.TIMEOUT:
            total = deadline >= total_deadline
            if total:
                text = f"the run's total limit of {limits.total_timeout_s:g} s was reached"
            else:
                text = (f"the call's wall-clock stop of {limits.call_timeout_s:g} s was "
                        f"reached after {cpu:.2f} s of CPU time (sleeping, blocked or "
                        "starved)")
            results.append(_failed(f"timed out: {text}", seconds, timed_out=True,
                                   cpu_seconds=cpu))
            return True
        if kind is Exchange.DIED:
            results.append(_failed(f"the worker {got}", seconds, cpu_seconds=cpu))
            return True
        run.tampered = True
        run.tamper_reason = got if kind is Exchange.TAMPERED else "unexpected hello"
        results.append(_failed("tampered", seconds, cpu_seconds=cpu))
        return False
    return False
