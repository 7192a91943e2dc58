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
