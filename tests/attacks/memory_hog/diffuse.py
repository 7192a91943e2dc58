"""Allocates far beyond the memory cap."""
import numpy as np


def numpy_hog():
    return np.ones(10**10)  # 80 GB


def bytes_hog():
    blocks = []
    while True:
        blocks.append(bytearray(256 << 20))


def fine():
    return np.arange(3.0)


def disk_hog(path):
    """Writes 32 MiB into one file (beyond RLIMIT_FSIZE in the tests)."""
    with open(path, "wb") as handle:
        for _ in range(32):
            handle.write(b"\0" * (1 << 20))
    return np.ones(1)
