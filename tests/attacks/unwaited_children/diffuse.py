"""CPU burnt by children nobody waits for: their time never reaches anyone's cutime."""
import os
import signal
import time

import numpy as np


def _burn(seconds):
    start = time.process_time()
    while time.process_time() - start < seconds:
        pass


def _gone(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def ignored_sigchld(seconds, children):
    """SIGCHLD ignored: the kernel reaps the children, one after the other, each under the
    call's limit; the parent sleeps until each is gone."""
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    for _ in range(int(children)):
        pid = os.fork()
        if pid == 0:
            _burn(seconds / children)
            os._exit(0)
        while not _gone(pid):
            time.sleep(0.01)
    return np.array([seconds])


def double_fork(seconds, children):
    """Each burner is a grandchild whose parent exits at once: an orphan, re-parented to the
    namespace's init (the worker itself under unshare, which ignores SIGCHLD) or away."""
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    for _ in range(int(children)):
        read, write = os.pipe()
        if os.fork() == 0:
            if os.fork() == 0:
                _burn(seconds / children)
                os._exit(0)
            os._exit(0)
        os.close(write)
        os.read(read, 1)  # EOF once the grandchild (which holds the write end) is gone
        os.close(read)
    return np.array([seconds])


def many_short(seconds, each=0.01):
    """Children that each live shorter than a /proc sampling interval, never waited for."""
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)
    start = time.monotonic()
    done = 0.0
    while done < seconds and time.monotonic() - start < 10 * seconds + 5:
        pid = os.fork()
        if pid == 0:
            _burn(each)
            os._exit(0)
        while not _gone(pid):
            time.sleep(0.001)
        done += each
    return np.array([done])
