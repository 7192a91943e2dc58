"""A fresh, empty session keyring for each worker, joined between fork and exec.

A process inherits its parent's session keyring; a worker that shares the grader's could read
and write keys every other worker (of every run) sees. ``keyctl(KEYCTL_JOIN_SESSION_KEYRING,
NULL)`` gives the calling process a new anonymous session keyring, which the kernel frees when
its last process exits: nothing of it survives the run. The seccomp filter
(:mod:`autograder.sandbox.seccomp`) then denies ``add_key``/``request_key``/``keyctl`` to the
student's code altogether; this keeps the worker apart where that filter cannot load.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import platform

#: ``keyctl``'s system call number per machine (no C library wraps it; libkeyutils does).
KEYCTL_NR = {"x86_64": 250, "aarch64": 219, "i686": 288, "armv7l": 311, "ppc64le": 312,
             "s390x": 280, "riscv64": 219}
KEYCTL_JOIN_SESSION_KEYRING = 1
KEYCTL_GET_KEYRING_ID = 0
KEY_SPEC_SESSION_KEYRING = -3


@functools.lru_cache(maxsize=1)
def _syscall():
    number = KEYCTL_NR.get(platform.machine())
    if number is None:
        return None
    libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    libc.syscall.restype = ctypes.c_long
    return number, libc.syscall


def prepare() -> None:
    """Load the C library before forking (a child must not load libraries between fork and
    exec)."""
    _syscall()


def join_fresh_session() -> bool:
    """Give the calling process a new, empty session keyring; False where the kernel has no
    keyrings (or the machine is unknown), which leaves the inherited one."""
    found = _syscall()
    if found is None:
        return False
    number, syscall = found
    return syscall(number, KEYCTL_JOIN_SESSION_KEYRING, None, 0, 0, 0) >= 0


def session_keyring_id() -> int | None:
    """The serial of the calling process's session keyring (tests), None without keyrings."""
    found = _syscall()
    if found is None:
        return None
    number, syscall = found
    serial = syscall(number, KEYCTL_GET_KEYRING_ID, KEY_SPEC_SESSION_KEYRING, 1, 0, 0)
    return int(serial) if serial >= 0 else None
