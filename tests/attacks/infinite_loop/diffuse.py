"""One function never returns; the others are fine."""
import numpy as np


def good(x):
    return np.asarray(x) * 2


def hang(x):
    while True:
        pass
