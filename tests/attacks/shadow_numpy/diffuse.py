import numpy as np


def lambert(n, l):
    return np.asarray(n, dtype=float)[..., 2]
