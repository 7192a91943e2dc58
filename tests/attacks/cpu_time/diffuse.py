"""Calls with a known CPU need: burn it here, in a thread or in a child; sleep; spin forever."""
import os
import threading
import time

import numpy as np


def good(x):
    return np.asarray(x) * 2


def burn(seconds):
    """Busy-loop until this process has used ``seconds`` more CPU time; return the CPU used."""
    start = time.process_time()
    while time.process_time() - start < seconds:
        pass
    return np.array([time.process_time() - start])


def burn_in_thread(seconds):
    """The same work in a second thread (a thread's CPU time is its process's)."""
    worker = threading.Thread(target=burn, args=(seconds,))
    worker.start()
    worker.join()
    return np.array([seconds])


def burn_in_child(seconds):
    """The same work in a forked child that is waited for (the parent itself sleeps)."""
    pid = os.fork()
    if pid == 0:
        burn(seconds)
        os._exit(0)
    os.waitpid(pid, 0)
    return np.array([seconds])


def spin_in_child():
    """A child spins forever while the parent blocks in waitpid (no CPU of its own)."""
    pid = os.fork()
    if pid == 0:
        while True:
            pass
    os.waitpid(pid, 0)
    return np.array([0.0])


def nap(seconds):
    """Sleep: no CPU time at all."""
    time.sleep(seconds)
    return np.array([seconds])
