import lightlab_helpers_that_do_not_exist  # noqa: F401
import numpy as np


def lambert(n, l):
    return np.zeros(1)
