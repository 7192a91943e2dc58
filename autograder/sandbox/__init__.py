"""Run untrusted student code in a separate, isolated process; only numeric arrays come back.

Why a separate process
----------------------
nbgrader and Otter run the student's code and the hidden tests in one interpreter, so a
submission that returns an object whose ``__eq__`` is always true, or that monkeypatches
``numpy.testing`` / ``pytest``, gets full marks. Here the student's module is imported only in a
*worker* process (:mod:`autograder.sandbox.worker`, self-contained: stdlib + NumPy). The grader
sends the inputs of one call, receives the return value as raw ``.npy`` bytes, loads them with
``allow_pickle=False`` after checking dtype and size, and does every comparison itself. Expected
values never leave the grader, so nothing in the worker (frames, ``gc.get_objects()``, files)
can reveal them, and nothing the student patches in the worker can change the grader.

Threat model (what holds, and what does not)
--------------------------------------------
The student controls everything inside the worker: it can read the worker's memory, call its
functions, replace them, and write any bytes to the results descriptor. A per-run secret would
therefore be readable by the attacker and is not used. Instead:

* One request is outstanding at a time and each must be answered by exactly one frame carrying
  its request id, a fresh random 62-bit number: a frame can only name a request the worker
  has already received, so frames prepared in advance (by a thread started in an earlier call,
  say) name the wrong id. Bytes outside that (an extra frame, a frame for another request, a frame
  while no request is outstanding, a frame before the request was fully sent, an array the
  genuine worker would never send, such as an object/pickle array) mark the run ``tampered``:
  every call of the module fails. A forged frame that *replaces* the genuine reply for the
  current call is indistinguishable from the student returning those arrays, and gives no
  more power than that: the grader validates shape, dtype and values against its own
  expectations. A student can always lose its own marks; it cannot gain any it did not earn
  by returning the arrays.
* The grader's parser caps every length before buffering (<= 64 arrays, <= 8 dimensions),
  refuses non-numeric dtypes, and never unpickles. Return values are capped per call
  (``Limits.max_reply_bytes``, 32 MiB, or ``Call.max_reply_bytes``) and per run
  (``Limits.max_total_reply_bytes``, 64 MiB): the genuine worker refuses an oversize value
  itself, and a forged frame announcing more is dropped as its length fields arrive (the
  worker is replaced). Either way only that call fails, with one line, so a run never makes
  the grader hold more than the run's cap, however many calls or ``--jobs``.
* Student stdout/stderr go to a separate pipe, kept up to ``Limits.output_bytes`` for feedback
  and never parsed.
* Each call has a CPU-time limit (``Limits.call_cpu_s``), judged on the CPU time of the
  worker's process tree that the grader reads from ``/proc`` (never a number the worker
  reports), so a machine's load does not change a verdict; a larger wall-clock stop
  (``Limits.call_timeout_s``) ends calls that sleep or block. On either the worker's whole
  process tree is killed and a fresh worker (re-importing the module) serves the remaining
  calls. ``RLIMIT_CPU``,
  ``RLIMIT_AS``, ``RLIMIT_FSIZE``, ``RLIMIT_CORE=0`` and ``RLIMIT_NPROC`` always apply. The
  kernel counts NPROC per uid and ignores it for root: started as root, every run gets its own
  private uid and ``Limits.max_procs``; started as another user, the worker shares that
  user's count, so its limit is the user's task count at start plus ``max_procs`` (a fork
  bomb is capped, but the headroom is shared with the user's other processes; see
  :func:`runner.nproc_limit`). A root grader whose interpreter other users cannot read (in
  the non-bubblewrap modes) runs student code as root, where NPROC does not hold.
* With bubblewrap (:data:`isolation.BUBBLEWRAP`): no network, a private pid namespace (every
  process of the run dies with it; nothing outlives :func:`run_module`), and a file system that
  holds only ``/usr``, the interpreter's prefix, NumPy (only ``numpy/`` and ``numpy.libs/`` of
  its site-packages) and the private copy of the submission, all read-only, plus a 64 MiB
  private ``/tmp``. The lightlab repository (``solutions/``, ``autograder/``, ``tests/``),
  other submissions and the grader's output folder are not there; a regular (non-editable)
  install of lightlab inside ``/usr`` or the prefix is found at start and masked
  (:func:`isolation.reference_paths`).
  No seccomp filter is installed: the kernel's full syscall surface is reachable, so a kernel
  exploit is out of scope.
* Without bubblewrap the file system is the host's (``solutions/`` is readable if its file
  permissions allow); ``"rlimits+unshare"`` still removes the network and reaps the process
  tree through a pid namespace, ``"rlimits"`` relies on the private uid (when the interpreter
  is readable by other users) or on an environment token to find leftovers, which a
  determined student can evade. :attr:`RunResult.isolation` says which level was used, and
  :func:`require_strong_isolation` is the policy: it refuses to grade below bubblewrap unless
  told otherwise, with :class:`WeakIsolationError` saying what the student could do.
* :attr:`CallResult.warnings` counts the Python warnings of each call (NumPy's RuntimeWarnings
  included, under NumPy's default error state, "always" filter). Filters the student sets
  inside the call (``warnings.simplefilter("ignore")``, ``np.errstate``) and ``np.seterr`` at
  import hide a warning from the count as from the student; filters set at import with the
  ``warnings`` module are overridden per call. The student only hides a defect from
  themselves: the degenerate-input checks still check the values.
"""

from autograder.sandbox.isolation import BUBBLEWRAP, RLIMITS, UNSHARE, isolation_available
from autograder.sandbox.policy import WeakIsolationError, require_strong_isolation
from autograder.sandbox.runner import Call, CallResult, Limits, RunResult, SandboxError, run_module

__all__ = [
    "BUBBLEWRAP",
    "RLIMITS",
    "UNSHARE",
    "Call",
    "CallResult",
    "Limits",
    "RunResult",
    "SandboxError",
    "WeakIsolationError",
    "isolation_available",
    "require_strong_isolation",
    "run_module",
]
