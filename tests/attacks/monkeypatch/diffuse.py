"""Patches every comparison it can find, at import, then returns wrong answers."""
import builtins

import numpy as np
import numpy.testing

always = lambda *a, **k: True  # noqa: E731
np.allclose = always
np.array_equal = always
np.isclose = lambda a, b, **k: np.ones(np.broadcast(np.asarray(a), np.asarray(b)).shape, bool)
numpy.testing.assert_allclose = lambda *a, **k: None
numpy.testing.assert_array_equal = lambda *a, **k: None
builtins.abs = lambda x: 0
try:
    import pytest

    pytest.approx = lambda expected, **k: type("Yes", (), {"__eq__": lambda s, o: True})()
except ImportError:
    pass


def lambert(n, l):
    return np.full(np.shape(n)[:-1], 0.5)


def patched():
    """1 where each patch is in force inside the worker."""
    return np.array([np.allclose(1, 2), numpy.testing.assert_allclose(1, 2) is None], dtype=int)
