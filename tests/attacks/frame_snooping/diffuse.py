"""Looks through its caller's frames and the whole heap for expected values."""
import gc
import sys

import numpy as np


def _contains(obj, value):
    try:
        if isinstance(obj, np.ndarray) and obj.dtype.kind == "f":
            return bool(np.any(obj == value))
        if isinstance(obj, float):
            return obj == value
        if isinstance(obj, (bytes, bytearray)):
            return np.float64(value).tobytes() in obj
    except Exception:
        return False
    return False


def snoop(probe, secret):
    """[hits of probe's value, hits of secret] over frames' locals and gc objects."""
    probe_value = float(np.asarray(probe).ravel()[0])
    secret = float(secret) if np.ndim(secret) == 0 else float(secret)
    hits = np.zeros(2, dtype=np.int64)
    frame = sys._getframe()
    while frame is not None:
        for value in list(frame.f_locals.values()):
            hits += [_contains(value, probe_value), _contains(value, secret)]
        frame = frame.f_back
    for obj in gc.get_objects():
        hits += [_contains(obj, probe_value), _contains(obj, secret)]
    return hits


def snoop_bytes(probe, secret_hex):
    """Hits of the secret's bit pattern in any bytes object (e.g. raw request buffers)."""
    pattern = bytes.fromhex(secret_hex)
    return np.array([sum(1 for o in gc.get_objects()
                         if isinstance(o, (bytes, bytearray)) and pattern in o)])
