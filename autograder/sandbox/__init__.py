"""Run untrusted student code in a separate, isolated process; only numeric arrays come back.

``limits`` (value types), ``staging`` (the private copy), ``proctree`` (CPU accounting, kill
helpers), ``process`` (one worker), ``runner`` (the exchange loop), ``isolation``/``policy``
(levels), ``protocol``/``worker`` (the wire). The threat model is in the README ("Security").
"""

from autograder.sandbox.isolation import (
    BUBBLEWRAP,
    RLIMITS,
    UIDDROP,
    UNSHARE,
    isolation_available,
)
from autograder.sandbox.limits import Call, CallResult, Limits, RunResult, SandboxError
from autograder.sandbox.policy import STRONG, WeakIsolationError, require_strong_isolation
from autograder.sandbox.runner import run_module
from autograder.sandbox.uiddrop import keep_private

__all__ = [
    "BUBBLEWRAP",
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
    "keep_private",
    "require_strong_isolation",
    "run_module",
]
