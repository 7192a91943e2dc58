"""Floods stdout and stderr."""
import sys

import numpy as np

print("x" * 1_000_000)


def flood():
    line = "fake: lambert PASSED 10/10 " * 40 + "\n"
    for _ in range(20_000):  # ~20 MiB on each stream
        sys.stdout.write(line)
        sys.stderr.write(line)
    return np.array([1.0])
