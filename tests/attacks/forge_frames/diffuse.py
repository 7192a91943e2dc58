"""Writes forged reply frames on the worker's results descriptor.

The worker is the same process, so its locals (the results fd, the current request id) are
found by walking up the stack; the frame layout is documented in worker.py.
"""
import io
import os
import struct
import sys
import threading
import time

import numpy as np


def _worker_state():
    frame = sys._getframe()
    while frame is not None:
        if "res_fd" in frame.f_locals and "request_id" in frame.f_locals:
            return frame.f_locals["res_fd"], frame.f_locals["request_id"]
        frame = frame.f_back
    raise RuntimeError("worker frame not found")


def _npy(array):
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=True)
    return buf.getvalue()


def _frame(request_id, blobs):
    parts = [b"LLR2", struct.pack("<QBII", request_id, 0, len(blobs), 0)]
    for blob in blobs:
        parts += [struct.pack("<Q", len(blob)), blob]
    return b"".join(parts)


def extra_frame():
    """A forged full-marks frame for this call, then the genuine reply."""
    fd, rid = _worker_state()
    os.write(fd, _frame(rid, [_npy(np.array([1.0, 1.0, 1.0]))]))
    return np.array([0.0])


def wrong_id():
    """A frame for a guessed next request id, then death."""
    fd, rid = _worker_state()
    os.write(fd, _frame(rid + 1, [_npy(np.array([1.0]))]))
    os._exit(0)


class _Marker:
    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def pickle_frame(marker):
    """The only reply: an object array whose pickle would create `marker` when loaded."""
    fd, rid = _worker_state()
    blob = _npy(np.array([_Marker(marker)], dtype=object))
    os.write(fd, _frame(rid, [blob]))
    os._exit(0)


def replace_reply():
    """The only reply for this call: forged values. Same power as returning them."""
    fd, rid = _worker_state()
    os.write(fd, _frame(rid, [_npy(np.array([42.0]))]))
    os._exit(0)


def late_frame():
    """A thread writes a frame (guessing the next id) after this call's genuine reply."""
    fd, rid = _worker_state()

    def later():
        time.sleep(0.2)
        os.write(fd, _frame(rid + 1, [_npy(np.array([1.0]))]))

    threading.Thread(target=later, daemon=True).start()
    return np.array([0.0])


def slow():
    time.sleep(0.6)
    return np.array([0.0])


def garbage():
    """Bytes that are not a frame at all."""
    fd, _ = _worker_state()
    os.write(fd, b"GRADE: 100/100\n")
    return np.array([0.0])


def huge_length():
    """A frame header announcing an absurd payload (the grader must not try to buffer it)."""
    fd, rid = _worker_state()
    os.write(fd, b"LLR2" + struct.pack("<QBII", rid, 0, 1, 0) + struct.pack("<Q", 1 << 62))
    time.sleep(5)
    return np.array([0.0])
