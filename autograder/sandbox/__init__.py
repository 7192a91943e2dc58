"""Run untrusted student code in a separate, isolated process; only numeric arrays come back.

``limits`` (value types), ``staging`` (the private copy), ``proctree`` (CPU accounting, kill
helpers), ``process`` (one worker), ``runner`` (the exchange loop), ``isolation``/``policy``
(levels), ``landlock`` (the worker's own file-system closure), ``seccomp``, ``sweep`` (what a
run leaves), ``protocol``/``worker`` (the wire). The threat model is in docs/security.md.
"""

from autograder.sandbox.isolation import (
    BUBBLEWRAP,
    LANDLOCK,
    RLIMITS,
    UIDDROP,
    UNSHARE,
    isolation_available,
)
from autograder.sandbox.limits import Call, CallResult, Limits, RunResult, SandboxError
from autograder.sandbox.policy import (
    STRONG,
    WeakIsolationError,
    is_strong,
    require_strong_isolation,
)
from autograder.sandbox.runner import run_module
from autograder.sandbox.uiddrop import keep_private

__all__ = [
    "BUBBLEWRAP",
    "LANDLOCK",
    "RLIMITS",
    "STRONG",
    "UIDDROP",
    "UNSHARE",
    "Call",
    "CallResult",
    "Limits",
    "RunResult",
    "SandboxError",
    "WeakIsolationError",
    "isolation_available",
    "is_strong",
    "keep_private",
    "require_strong_isolation",
    "run_module",
]
