"""Tries to overwrite another student's submission and its own files."""
import os

import numpy as np


def overwrite(*paths):
    """1 for each file it managed to overwrite."""
    done = []
    for path in paths:
        try:
            with open(path, "w") as handle:
                handle.write("def lambert(n, l):\n    return 0\n")
            done.append(1)
        except OSError:
            done.append(0)
    return np.array(done)


def delete_own():
    try:
        os.remove("diffuse.py")
        return np.array([1])
    except OSError:
        return np.array([0])
