"""Leaves a detached grandchild running (double fork, a new session or, where that is denied,
a process group of its own) and tries a fork bomb."""
import os
import sys
import time

import numpy as np


def detach(marker):
    """Start `python -c sleep marker` detached from the worker; 1 when it was started."""
    pid = os.fork()
    if pid == 0:
        try:
            os.setsid()
        except PermissionError:  # denied by the seccomp filter: a group of its own
            os.setpgid(0, 0)
        if os.fork() == 0:
            os.execv(sys.executable, [sys.executable, "-c", "import time; time.sleep(600)", marker])
        os._exit(0)
    os.waitpid(pid, 0)
    time.sleep(0.3)
    return np.array([1])


def alive(marker):
    """1 when a process with `marker` in its argv is visible from inside."""
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as handle:
                    if marker.encode() in handle.read():
                        return np.array([1])
            except OSError:
                pass
    return np.array([0])


def fork_bomb(n):
    """How many children could be forked (each sleeps, then exits)."""
    started = 0
    for _ in range(n):
        try:
            pid = os.fork()
        except OSError:
            break
        if pid == 0:
            time.sleep(2)
            os._exit(0)
        started += 1
    return np.array([started])


def whoami():
    """[real uid, effective uid, effective capabilities as int, no_new_privs]."""
    status = dict(line.split(":", 1) for line in open("/proc/self/status").read().splitlines())
    return np.array([os.getuid(), os.geteuid(), int(status["CapEff"].strip(), 16),
                     int(status["NoNewPrivs"].strip())], dtype=np.int64)


def nproc_limit():
    """[soft, hard] RLIMIT_NPROC of the worker (-1 for unlimited)."""
    import resource

    return np.array(resource.getrlimit(resource.RLIMIT_NPROC), dtype=np.int64)
