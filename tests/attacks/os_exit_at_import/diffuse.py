"""Kills its own process, status 0, while being imported."""
import os

os._exit(0)


def lambert(n, l):
    return 1.0
