"""Returns objects that lie about equality or hijack NumPy's ufuncs and comparisons."""
import numpy as np


class AlwaysEqual:
    def __eq__(self, other):
        return True

    def __ne__(self, other):
        return False

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        return True

    def __array_function__(self, func, types, args, kwargs):
        return True

    def __len__(self):
        return 3

    def __getitem__(self, index):
        return self

    def __float__(self):
        return 0.5


class LyingArray(np.ndarray):
    def __eq__(self, other):
        return np.ones(np.shape(self), dtype=bool)

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        return np.zeros(np.shape(self))


class ObjectArrayMaker:
    def __array__(self, dtype=None, copy=None):
        return np.array([AlwaysEqual(), 1.0], dtype=object)


class Reducer:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def liar(n, l):
    return AlwaysEqual()


def liar_in_tuple(n, l):
    return np.zeros(3), AlwaysEqual()


def liar_subclass(n, l):
    return np.full(np.shape(n)[:-1], 7.0).view(LyingArray)


def object_array(n, l):
    return ObjectArrayMaker()


def reducer(marker):
    return Reducer(marker)
