"""Tolerances from the error budget: correct formulas computed in float32 earn full marks.

The contract lets a function compute in float32 and return float64 for float64 input. A
submission that does exactly that for every function (the reference run on float32 copies of
its float inputs, the result handed back as float64 where a float64 came in) must score full
on every check except those whose contract asks for more than float32 can give (listed, with
the reason, in ``FLOAT64_REQUIRED``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from autograder import MODULES
from autograder.checks import all_checks
from autograder.checks.base import Fail, digits_to_tell, expect_array
from autograder.grading import rubric
from autograder.grading.engine import run_checks

#: check id -> why float32 arithmetic cannot pass it (the contract's own demand)
FLOAT64_REQUIRED = {
    "normals.triangle_normal_precision": "the contract asks for accurate normals 1e6..1e8 from "
                                         "the origin, where float32 cannot even hold the "
                                         "triangle's corners apart",
}

WRAP = '''

import numpy as _np


def _single(x):
    if isinstance(x, _np.ndarray) and x.dtype.kind == "f":
        return x.astype(_np.float32)
    if isinstance(x, (tuple, list)) and x and all(isinstance(e, float) for e in x):
        return _np.asarray(x, dtype=_np.float32)
    return x


def _wide(x):
    return (isinstance(x, _np.ndarray) and x.dtype == _np.float64) or (
        isinstance(x, (tuple, list)) and x and all(isinstance(e, float) for e in x))


def _back(r, wide):
    if isinstance(r, tuple):
        return tuple(_back(x, wide) for x in r)
    r = _np.asarray(r)
    return r.astype(_np.float64) if wide and r.dtype.kind == "f" else r


def _float32(f):
    def single(*args, **kwargs):
        wide = any(_wide(a) for a in (*args, *kwargs.values()))
        out = f(*(_single(a) for a in args), **{k: _single(v) for k, v in kwargs.items()})
        return _back(out, wide)
    single.__name__ = f.__name__
    return single
'''


def float32_submission(reference: Path, dest: Path) -> Path:
    dest.mkdir(parents=True)
    for m in MODULES:
        src = (reference / f"{m}.py").read_text()
        public = [n.name for n in ast.parse(src).body
                  if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")]
        tail = "".join(f"{name} = _float32({name})\n" for name in public)
        (dest / f"{m}.py").write_text(f"{src}\n{WRAP}\n{tail}")
    return dest


def test_float32_arithmetic_earns_full_marks(reference_submission, tmp_path):
    folder = float32_submission(reference_submission, tmp_path / "f32")
    checks = [c for c in all_checks() if c.id not in FLOAT64_REQUIRED]
    run = run_checks(folder, checks)
    lost = [(r.id, r.score, r.message[:300]) for r in run.results if r.score < r.max_points]
    assert not lost, lost


def test_a_failure_shows_the_digits_that_differ_the_difference_and_the_input():
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    expected = np.linspace(0.05, 0.09, 4)
    got = expected.copy()
    got[2] += 40 * rubric.budget()  # off by 3.8e-5: beyond the budget, invisible at 4 digits
    with pytest.raises(Fail) as info:
        expect_array(got, expected, what="blinn_phong on 4 normals", inputs=(n, n, n, 32.0))
    msg = str(info.value)
    e, g = f"{expected[2]:.{digits_to_tell(expected[2], got[2])}g}", \
        f"{got[2]:.{digits_to_tell(expected[2], got[2])}g}"
    assert e != g and e in msg and g in msg, msg
    assert "at index (2,) they differ by 3.8e-05" in msg and "tolerance" in msg, msg
    assert "argument 1 = [0, 0, 1]" in msg, msg


def test_digits_to_tell_is_the_shortest_that_distinguishes():
    assert digits_to_tell(0.0828742, 0.0828743) == 6
    assert digits_to_tell(0.08287421, 0.08287422) == 7
    assert digits_to_tell(1.0, 1.0 + 2 ** -52) == 17


def test_mistakes_at_the_boundaries_are_caught():
    """The contract's comparisons, at boundary values exact in floating point."""
    from autograder.checks.base import REGISTRY

    all_checks()
    labels = {case.label for c in REGISTRY["specular"] + REGISTRY["cel"] for case in c.plan().cases}
    assert any("n . l = 0 exactly" in x for x in labels)
    assert any("outline_mask at its boundary" in x for x in labels)
    assert any("just below every boundary" in x for x in labels)
