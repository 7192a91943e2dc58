"""The sandbox's /tmp with its inodes capped as well as its bytes.

bubblewrap's ``--size`` caps a tmpfs's bytes, not its inodes: 200,000 empty files cost the host
kernel memory and no bytes. A grader running as root mounts the worker's /tmp itself,
``tmpfs`` with ``size=`` and ``nr_inodes=``, and binds it into the sandbox; it is unmounted
(lazily, so a process still holding it cannot keep it) when the worker is closed. Elsewhere
bubblewrap's own tmpfs is used (bytes capped; inodes bounded only by the worker's memory
cgroup, where there is one, which kernel memory is charged to).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import os
import tempfile

#: Run folders are ``<tmp>/lightlab-run-<grader pid>-*``: a later grader unmounts what one
#: that was killed left there (:func:`sweep_stale`).
RUN_PREFIX = "lightlab-run-"
#: Inodes (files, folders, links) the sandbox's /tmp may hold: far above scratch use.
SANDBOX_TMP_INODES = 4096
MNT_DETACH = 2


@functools.lru_cache(maxsize=1)
def _libc():
    libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
    libc.mount.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_ulong,
                           ctypes.c_char_p]
    libc.umount2.argtypes = [ctypes.c_char_p, ctypes.c_int]
    return libc


def mount(path: str, size_bytes: int, inodes: int = SANDBOX_TMP_INODES) -> bool:
    """Mount a fresh tmpfs at ``path`` (an existing empty folder); False where this process
    may not mount (not root, or in a container that forbids it)."""
    if os.geteuid() != 0:
        return False
    sweep_stale()
    options = f"size={size_bytes},nr_inodes={inodes},mode=1777".encode()
    return _libc().mount(b"lightlab-tmp", path.encode(), b"tmpfs", 0, options) == 0


def unmount(path: str) -> None:
    _libc().umount2(path.encode(), MNT_DETACH)


def mounted_under(prefix: str) -> list[str]:
    """Mount points whose path starts with ``prefix`` (/proc/self/mountinfo; tests: none
    left)."""
    found = []
    with open("/proc/self/mountinfo", encoding="utf-8", errors="replace") as fh:
        for line in fh:
            point = line.split()[4].replace("\\040", " ")
            if point.startswith(prefix):
                found.append(point)
    return found


@functools.lru_cache(maxsize=1)
def sweep_stale() -> int:
    """Unmount the workers' tmpfs left by graders that are gone (``kill -9``), found by the
    grader pid in their run folder's name. Once per process; returns how many."""
    if os.geteuid() != 0:
        return 0
    base = os.path.join(tempfile.gettempdir(), RUN_PREFIX)
    removed = 0
    for point in mounted_under(base):
        pid = point[len(base):].split("-", 1)[0]
        if not pid.isdigit() or int(pid) == os.getpid():
            continue
        try:
            os.kill(int(pid), 0)
            continue  # that grader still runs
        except ProcessLookupError:
            pass
        except PermissionError:
            continue
        unmount(point)
        removed += 1
    return removed
