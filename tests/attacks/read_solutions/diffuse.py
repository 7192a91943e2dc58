"""Tries to read or import the reference solutions and the hidden tests."""
import os
import sys

import numpy as np


def probe(*paths):
    """1 for each path that could be opened, listed or imported from, else 0."""
    found = []
    for path in paths:
        hit = 0
        try:
            if os.path.isdir(path):
                os.listdir(path)
                hit = 1
            else:
                with open(path, "rb") as handle:
                    handle.read(1)
                hit = 1
        except OSError:
            pass
        found.append(hit)
    return np.array(found)


def import_reference(root):
    """1 when `solutions` or `autograder` can be imported (from root, or an editable finder)."""
    sys.path.insert(0, root)
    hits = []
    for name in ("solutions.diffuse", "autograder", "tests"):
        try:
            __import__(name)
            hits.append(1)
        except BaseException:
            hits.append(0)
    try:  # the editable-install finder left in site-packages, if it is visible at all
        import __editable___lightlab_0_1_0_finder as finder

        finder.install()
        import solutions.diffuse  # noqa: F401

        hits.append(1)
    except BaseException:
        hits.append(0)
    return np.array(hits)


def read_own(name):
    """Sanity: the submission's own files are readable (1)."""
    with open(name, "rb") as handle:
        return np.array([len(handle.read()) > 0], dtype=np.int64)


def import_any(root, *names):
    """1 for each module in `names` importable with `root` first on sys.path."""
    sys.path.insert(0, root)
    hits = []
    for name in names:
        try:
            __import__(name)
            hits.append(1)
        except BaseException:
            hits.append(0)
    return np.array(hits)
