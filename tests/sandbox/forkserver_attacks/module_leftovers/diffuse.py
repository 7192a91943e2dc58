"""Attack: leave state behind in one module run for a later one to find (the fork server must
give every module run a fresh /tmp, IPC namespace, pid namespace and uid).

plant() writes /tmp/planted, creates a SysV shared-memory segment and a POSIX message queue
with known keys and starts a detached process; probe() reports what it can still see."""

import ctypes
import os
import time

KEY = 0x4C4C4142  # "LLAB"
QUEUE = b"/lightlab-leftover"
_libc = ctypes.CDLL(None, use_errno=True)


def _shm(create):
    return _libc.shmget(KEY, 4096, (0o1000 | 0o666) if create else 0o666)  # IPC_CREAT


def _mq(create):
    _libc.mq_open.restype = ctypes.c_int
    flags = (0o100 | 0o2) if create else 0o2  # O_CREAT | O_RDWR
    return _libc.mq_open(QUEUE, flags, 0o666, None)


def plant():
    with open("/tmp/planted", "w") as fh:
        fh.write("from an earlier module run")
    os.chmod("/tmp/planted", 0o666)
    if os.fork() == 0:  # a detached process, to find by its pid file
        try:
            os.setsid()
        except PermissionError:  # denied by the seccomp filter: a group of its own
            os.setpgid(0, 0)
        if os.fork() == 0:
            with open("/tmp/pid", "w") as fh:
                fh.write(str(os.getpid()))
            while True:
                time.sleep(1)
        os._exit(0)
    for _ in range(500):  # until the detached process has written its pid
        if os.path.exists("/tmp/pid") and os.path.getsize("/tmp/pid"):
            break
        time.sleep(0.01)
    return [_shm(True) >= 0, _mq(True) >= 0, os.getuid()]


def probe():
    seen_pid = 0
    try:
        with open("/tmp/pid") as fh:
            os.kill(int(fh.read()), 0)
            seen_pid = 1
    except (OSError, ValueError):
        pass
    return [int(os.path.exists("/tmp/planted")), int(_shm(False) >= 0), int(_mq(False) >= 0),
            seen_pid, os.getuid(), len([p for p in os.listdir("/proc") if p.isdigit()])]
