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
* The grader's parser caps every length before buffering (one reply <= 256 MiB, <= 64 arrays,
  <= 8 dimensions), refuses non-numeric dtypes, and never unpickles.
* Student stdout/stderr go to a separate pipe, kept up to ``Limits.output_bytes`` for feedback
  and never parsed.
* Each call has a wall-clock limit; on expiry the worker's whole process tree is killed and a
  fresh worker (re-importing the module) serves the remaining calls. ``RLIMIT_CPU``,
  ``RLIMIT_AS``, ``RLIMIT_FSIZE``, ``RLIMIT_CORE=0`` always apply; ``RLIMIT_NPROC`` applies
  when the grader runs as root, because then every run gets its own private uid (the kernel
  ignores NPROC for root and counts it per uid).
* With bubblewrap (:data:`isolation.BUBBLEWRAP`): no network, a private pid namespace (every
  process of the run dies with it; nothing outlives :func:`run_module`), and a file system that
  holds only ``/usr``, the interpreter, site-packages and the private copy of the submission,
  all read-only, plus a 64 MiB private ``/tmp``. The lightlab repository (``solutions/``,
  ``autograder/``, ``tests/``), other submissions and the grader's output folder are not there.
  No seccomp filter is installed: the kernel's full syscall surface is reachable, so a kernel
  exploit is out of scope.
* Without bubblewrap the file system is the host's (``solutions/`` is readable if its file
  permissions allow); ``"rlimits+unshare"`` still removes the network and reaps the process
  tree through a pid namespace, ``"rlimits"`` relies on the private uid (when the interpreter
  is readable by other users) or on an environment token to find leftovers, which a
  determined student can evade. :attr:`RunResult.isolation` says which level was used.
"""

from .isolation import BUBBLEWRAP, RLIMITS, UNSHARE, isolation_available
from .runner import Call, CallResult, Limits, RunResult, SandboxError, run_module

__all__ = [
    "BUBBLEWRAP",
    "RLIMITS",
    "UNSHARE",
    "Call",
    "CallResult",
    "Limits",
    "RunResult",
    "SandboxError",
    "isolation_available",
    "run_module",
]
