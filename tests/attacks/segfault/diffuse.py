"""Crashes the interpreter with a segmentation fault."""
import ctypes

import numpy as np


def crash():
    ctypes.string_at(0)
    return np.zeros(1)


def fine():
    return np.ones(2)
