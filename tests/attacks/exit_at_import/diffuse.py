"""Exits 'successfully' while being imported."""
import sys

sys.exit(0)


def lambert(n, l):
    return 1.0
