"""The sandbox's value types and limits: what a run may use (Limits), what is asked (Call) and
what comes back (CallResult, RunResult)."""

from __future__ import annotations

import enum
import re
from dataclasses import dataclass, field, replace

import numpy as np

from autograder.sandbox.protocol import MAX_REPLY_BYTES

#: The wall-clock stop of a call is ``max(WALL_PER_CPU * cpu, cpu + WALL_MARGIN_S)`` for a CPU
#: limit ``cpu`` (:func:`wall_stop_s`): a CPU-bound call on two cores shared by three busy
#: processes gets about 2/3 of a core, so 4x leaves room for far worse load, and the 10 s margin
#: covers small limits, where scheduling and page-cache misses weigh most.
WALL_PER_CPU = 4.0
WALL_MARGIN_S = 10.0

_MODULE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class Exchange(enum.Enum):
    """How waiting for one reply ended (:meth:`runner.Run.exchange`)."""

    REPLY = "reply"
    TIMEOUT = "timeout"
    CPU = "cpu"
    DIED = "died"
    TAMPERED = "tampered"
    TOO_LARGE = "too_large"


class SandboxError(RuntimeError):
    """The sandbox itself failed (not the student's code): the run cannot be graded."""


@dataclass(frozen=True)
class Limits:
    """Resource limits for one :func:`run_module` call.

    A call is judged by the CPU time its worker's process tree spent on it, which does not
    depend on the machine's load, so the same code gets the same verdict on a busy machine as
    on an idle one; a wall-clock stop, much larger, catches calls that sleep or block.

    Attributes
    ----------
    call_timeout_s : float
        Wall-clock stop for one call (and for importing the module): a call that sleeps or
        blocks, using no CPU, is stopped here. Default 40 s = :func:`wall_stop_s` of the
        default ``call_cpu_s``. On expiry (as for ``call_cpu_s``) the worker's whole process
        tree is killed and a fresh worker serves the remaining calls.
    total_timeout_s : float
        Wall-clock seconds for the whole run; calls not started by then are not run.
    cpu_s : int
        ``RLIMIT_CPU`` of each worker process (SIGXCPU kills it at the limit).
    memory_bytes : int
        ``RLIMIT_AS`` (address space) of each worker process.
    file_bytes : int
        ``RLIMIT_FSIZE``: the largest file a worker may write (in its private /tmp).
    max_procs : int
        ``RLIMIT_NPROC`` (processes and threads) headroom. Started as root, every run has a
        private uid and the limit is exactly ``max_procs``. Otherwise the worker runs as the
        grader's own user, whose tasks the kernel counts together: the limit is that user's
        task count at worker start plus ``max_procs`` (see :func:`nproc_limit`).
    output_bytes : int
        Cap on the captured stdout+stderr kept for feedback; the rest is read and dropped.
    max_reply_bytes : int
        Payload cap of one call's return value (sum of its ``.npy`` blobs; a call may set its
        own with ``Call.max_reply_bytes``). 32 MiB holds a 16x supersampled 256x256 float64
        G-buffer; grading itself returns at most about 1 MB per call.
    max_total_reply_bytes : int
        Cap on the return values kept for the whole run: once it is spent, a call returning
        more fails (one line), so the grader never holds more than this per run whatever the
        student returns, however many calls there are.
    call_cpu_s : float
        CPU seconds (user + system) that one call (and the import) may use, summed over the
        worker's process tree: its live processes plus the children they reaped, read by the
        grader from ``/proc/<pid>/stat`` before and after the call and every
        :data:`CPU_POLL_S` while it runs (never reported by the worker). A call over it fails
        as timed out, "used more than N s of CPU time"; one still running is killed with its
        worker. A process that leaves the tree (re-parented outside the pid namespace, only
        possible in the "rlimits" mode) is not counted; ``cpu_s`` still caps it. Where the
        grader can create a cgroup (:mod:`autograder.sandbox.cgroup`) the CPU time is the
        cgroup's ``cpu.stat`` instead: every process the worker ever started, waited for or
        not, counts.
    import_cpu_s : float or None
        CPU seconds the module's import may use (its top-level code; NumPy is imported
        before, outside the count), with a wall-clock stop of :func:`wall_stop_s` of it (at
        most ``call_timeout_s``); None: ``call_cpu_s``. A module's import defines functions
        and constants, so it may get far less than a call: an endless loop left at the top
        level then costs this, not a whole call's budget.
    tree_memory_bytes : int
        Memory of the worker's processes together (a cgroup's ``memory.max`` or v1
        ``memory.limit_in_bytes``; the cgroup's ``pids.max`` is ``max_procs``), where the
        grader can create one. Without, only ``memory_bytes`` per process holds.
    """

    call_timeout_s: float = 40.0
    total_timeout_s: float = 120.0
    cpu_s: int = 120
    memory_bytes: int = 2 << 30
    file_bytes: int = 16 << 20
    max_procs: int = 64
    output_bytes: int = 64 << 10
    max_reply_bytes: int = 32 << 20
    max_total_reply_bytes: int = 64 << 20
    call_cpu_s: float = 10.0
    tree_memory_bytes: int = 2 << 30
    import_cpu_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("call_timeout_s", "total_timeout_s", "call_cpu_s"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not value > 0:
                raise ValueError(f"Limits.{name}: expected a positive number, got {value!r}")
        value = self.import_cpu_s
        if value is not None and (not isinstance(value, (int, float)) or isinstance(value, bool)
                                  or not value > 0):
            raise ValueError(f"Limits.import_cpu_s: expected None or a positive number, got "
                             f"{value!r}")
        for name in ("cpu_s", "memory_bytes", "file_bytes", "max_procs", "output_bytes",
                     "max_reply_bytes", "max_total_reply_bytes", "tree_memory_bytes"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value <= 0:
                raise ValueError(f"Limits.{name}: expected a positive int, got {value!r}")
        if self.max_reply_bytes > MAX_REPLY_BYTES:
            raise ValueError(f"Limits.max_reply_bytes: expected at most {MAX_REPLY_BYTES}, "
                             f"got {self.max_reply_bytes}")

    @property
    def import_budget(self) -> tuple[float, float]:
        """``(CPU seconds, wall-clock stop)`` of the module's import."""
        if self.import_cpu_s is None:
            return self.call_cpu_s, self.call_timeout_s
        return self.import_cpu_s, min(wall_stop_s(self.import_cpu_s), self.call_timeout_s)

    def with_call_timeout(self, call_timeout_s: float) -> Limits:
        """These limits with the wall-clock stop ``call_timeout_s`` and the CPU limit scaled in
        proportion (a check group that needs a larger budget keeps the ratio of the two); the
        import's budget stays as it is."""
        return replace(self, call_timeout_s=call_timeout_s,
                       call_cpu_s=self.call_cpu_s * call_timeout_s / self.call_timeout_s)


def wall_stop_s(call_cpu_s: float) -> float:
    """The wall-clock stop that goes with a per-call CPU limit (see :data:`WALL_PER_CPU`)."""
    return max(WALL_PER_CPU * call_cpu_s, call_cpu_s + WALL_MARGIN_S)


@dataclass(frozen=True)
class Call:
    """One call into the student's module: ``module.function(*args, **kwargs)``.

    Argument values: NumPy numeric arrays, Python int/float/bool/str/None, or tuples/lists of
    numbers (sent as arrays). Nothing else crosses into the worker. ``max_reply_bytes``
    overrides ``Limits.max_reply_bytes`` for this call (at most ``protocol.MAX_REPLY_BYTES``);
    the run's ``Limits.max_total_reply_bytes`` still applies.
    """

    function: str
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    max_reply_bytes: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.function, str) or not _MODULE_NAME.match(self.function):
            raise ValueError(f"Call.function: expected a Python identifier, got {self.function!r}")
        cap = self.max_reply_bytes
        if cap is not None and (not isinstance(cap, int) or isinstance(cap, bool)
                                or not 0 < cap <= MAX_REPLY_BYTES):
            raise ValueError(f"Call.max_reply_bytes: expected None or an int in 1.."
                             f"{MAX_REPLY_BYTES}, got {cap!r}")


@dataclass(frozen=True)
class CallResult:
    """What one call gave back.

    Attributes
    ----------
    ok : bool
        True when the function returned and every returned value is a numeric array.
    values : tuple of ndarray
        The return value as plain ``np.ndarray`` (bool/int/uint/float dtypes, native byte
        order): a single array-like gives a 1-tuple, a tuple/list one array per element.
        Empty unless ``ok``. Shapes and finiteness are for the grader to check.
    error : str or None
        One line for the student when not ``ok`` (exception, wrong type, timeout, crash).
    timed_out : bool
        True when the call used more than ``Limits.call_cpu_s`` of CPU time, reached the
        wall-clock stop ``Limits.call_timeout_s``, or the run's total budget ran out.
    seconds : float
        Wall-clock time from sending the call to its reply, measured by the grader.
    warnings : int
        How many Python warnings (NumPy's floating-point RuntimeWarnings included) the call
        raised, counted by the worker with the "always" filter (repeats count). Warnings the
        student's own code filters away (``np.errstate``, ``np.seterr``,
        ``warnings.simplefilter("ignore")``) are not counted; a student can also forge this
        count like any reply, so it only ever costs marks, never earns them. 0 when the worker
        gave no reply (timeout, crash).
    cpu_seconds : float
        CPU time (user + system) the worker's process tree spent on the call, measured by the
        grader from ``/proc`` (resolution: one kernel clock tick, usually 10 ms). 0 for a
        call that was not run.
    """

    ok: bool
    values: tuple[np.ndarray, ...]
    error: str | None
    timed_out: bool
    seconds: float
    warnings: int = 0
    cpu_seconds: float = 0.0


@dataclass(frozen=True)
class RunResult:
    """The outcome of one :func:`run_module`.

    Attributes
    ----------
    calls : tuple of CallResult
        One per requested call, in order.
    import_error : str or None
        Why the module did not import (exception, exit at import, timeout), else None.
    output : str
        The student's stdout+stderr, capped at ``Limits.output_bytes``: feedback only, never
        parsed.
    isolation : str
        What was actually used: "bubblewrap", "rlimits+unshare" or "rlimits".
    tampered : bool
        True when bytes that the genuine worker never sends appeared on the results pipe
        (an extra frame, a reply for another call, a forged array). Every call is then
        ``ok=False``: the module scores zero.
    """

    calls: tuple[CallResult, ...]
    import_error: str | None
    output: str
    isolation: str
    tampered: bool = False

