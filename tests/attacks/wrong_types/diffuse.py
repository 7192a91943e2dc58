"""Returns everything but a numeric array."""
import numpy as np


def as_str():
    return "0.5"


def as_none():
    return None


def as_dict():
    return {"value": 0.5}


def as_strings():
    return ["a", "b"]


def as_complex():
    return np.array([1 + 2j])


def as_structured():
    return np.zeros(2, dtype=[("x", float), ("y", float)])


def as_nan():
    return np.array([np.nan, 1.0, np.inf])


def as_scalars():
    return 1, 2.5, True


def as_ragged():
    return np.array([[1.0, 2.0], [3.0]], dtype=object)


def too_many():
    return tuple(range(100))


def raises():
    raise ZeroDivisionError("student bug")


def exits():
    raise SystemExit(0)


def not_a_function():
    return np.zeros(1)


value = 3
