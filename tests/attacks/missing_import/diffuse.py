import numpy as np
import lightlab_helpers_that_do_not_exist  # noqa: F401


def lambert(n, l):
    return np.zeros(1)
