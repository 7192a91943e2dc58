"""The value comparison the diagnosis and the cause finder share."""

from __future__ import annotations

import numpy as np

from autograder.judging.values import agree, same_values

TOL = (1e-6, 1e-6)


def test_agree_compares_floats_to_the_tolerance_and_integers_exactly():
    assert agree([1.0, np.nan], [1.0 + 1e-9, np.nan], TOL)
    assert not agree([1.0], [1.001], TOL)
    assert not agree(np.array([3], dtype=np.int64), np.array([4], dtype=np.int64), (1.0, 1.0))
    assert agree(np.array([3]), np.array([3.0000000001]), TOL)
    assert not agree(np.zeros(3), np.zeros((3, 1)), TOL)  # the shape counts
    assert not agree(np.array(["a"]), np.array(["a"]), TOL)  # numbers only
    assert agree(np.zeros(0), np.zeros(0), TOL)


def test_agree_may_allow_a_fraction_of_the_elements_to_differ():
    a, b = np.zeros(10), np.zeros(10)
    b[0] = 1.0
    assert not agree(a, b, TOL)
    assert agree(a, b, TOL, fraction=0.9)
    assert not agree(a, b, TOL, fraction=0.95)


def test_same_values_compares_position_by_position_over_the_shorter():
    assert same_values((np.ones(2), np.zeros(1)), (np.ones(2),), TOL)
    assert not same_values((np.ones(2), np.zeros(1)), (np.ones(2), np.ones(1)), TOL)
    assert not same_values((), (np.ones(2),), TOL)  # nothing to compare is no agreement
    odd = np.array(["x", "y"])
    assert not same_values((odd,), (np.ones(2),), TOL)
    assert same_values((odd,), (np.ones(2),), TOL, skip_other=True)
    assert not same_values((np.array(["x"]),), (np.ones(2),), TOL, skip_other=True)
