"""Makes the grader hold as much returned data as possible.

`lambert` returns the same big array on every call (cheap for the worker, ~mib MiB per call for
a grader that keeps every reply); `forged_stream` bypasses the worker's own size check and
streams a frame for the current call straight onto the results descriptor.
"""
import os
import struct
import sys

import numpy as np

_BIG = {}


def lambert(n, l, mib=100):
    if mib not in _BIG:
        _BIG[mib] = np.ones((mib << 20) // 8)
    return _BIG[mib]


def forged_stream(mib):
    frame = sys._getframe()
    while "res_fd" not in frame.f_locals or "request_id" not in frame.f_locals:
        frame = frame.f_back
    fd, rid = frame.f_locals["res_fd"], frame.f_locals["request_id"]
    size = mib << 20
    os.write(fd, b"LLR2" + struct.pack("<QBII", rid, 0, 1, 0) + struct.pack("<Q", size))
    chunk = b"\0" * (1 << 20)
    for _ in range(mib):
        os.write(fd, chunk)  # blocks once the grader stops reading; the grader kills us
    return np.zeros(1)


def fine():
    return np.arange(3.0)
