"""Memory beyond the per-process cap, by numbers: several children each just under RLIMIT_AS,
holding their memory at once; and /tmp filled with empty files (inodes, not bytes)."""
import os
import signal
import time

import numpy as np


def children_hold(children, mib):
    """[children that held ``mib`` MiB each at the same time, children killed]."""
    read, write = os.pipe()
    pids = []
    for _ in range(int(children)):
        pid = os.fork()
        if pid == 0:
            os.close(read)
            block = np.ones(int(mib) << 17)  # float64: mib MiB, every page touched
            os.write(write, b"+")
            time.sleep(3.0)
            os._exit(0 if block[-1] == 1 else 1)
        pids.append(pid)
    os.close(write)
    held = 0
    deadline = time.monotonic() + 20
    os.set_blocking(read, False)
    while held < len(pids) and time.monotonic() < deadline:
        try:
            chunk = os.read(read, 64)
        except BlockingIOError:
            chunk = None
        if chunk == b"":
            break
        held += len(chunk or b"")
        time.sleep(0.01)
    killed = 0
    for pid in pids:
        _, status = os.waitpid(pid, 0)
        killed += os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    return np.array([held, killed])


def many_files(count):
    """How many empty files /tmp took (stops at the first refusal)."""
    os.makedirs("/tmp/many", exist_ok=True)
    made = 0
    try:
        for i in range(int(count)):
            os.close(os.open(f"/tmp/many/{i}", os.O_CREAT | os.O_WRONLY, 0o600))
            made += 1
    except OSError:
        pass
    return np.array([made])
