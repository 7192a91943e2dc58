"""Relations: what a wrong result has to do with the right one, found from the arrays alone.

When no catalogued misconception explains a difference, the grader still holds the student's
output, the expected output and the inputs of every call a check compared. :func:`describe`
looks for one simple relation between the two outputs (the student's is the expected one
negated, scaled by one factor, unclamped, right except where ``n·l < 0`` ...) from the
vocabulary :data:`VOCABULARY` (documented in ``docs/feedback-relations.md``).

A relation is reported only when it holds on *every* compared value to the check's own
tolerance, never as a guess; a relation whose one parameter would be fitted to a single value,
or that holds of any answer on these inputs (the expected values are all equal, so any constant
is "scaled" and "offset" at once), is not reported. Where nothing simple fits, the answer says
so and states what differs, naming the parameters as the student's function does
(``c8[1] = [12, 40, 200]``), never by position.

A student's output that does not vary while the expected one does is ``constant`` whatever
else it might coincide with: an answer of zeros is never "negated" or "clamped".
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

#: The relations, each with the one-line meaning the documentation gives it.
VOCABULARY: dict[str, str] = {
    "crash": "the call raised an error or ran out of time, so there is no value to compare",
    "dtype_or_shape": "the result has the wrong shape or the wrong kind of number "
                      "(integer, boolean, floating point)",
    "nonfinite": "the result holds NaN or inf where the expected value is finite",
    "constant": "the result does not vary where the expected one does (the same value "
                "everywhere, or an input handed back unchanged)",
    "negated": "every value has the opposite sign",
    "scaled": "every value is the expected one times one constant factor",
    "offset": "every value is the expected one plus one constant",
    "power": "every value is the expected one raised to one constant power",
    "unnormalized": "every vector points the right way but has the wrong length",
    "clamp_missing": "right where the expected value lies inside its range, but not clamped "
                     "to it elsewhere",
    "clamp_extra": "right except that the result is clamped where the expected value is not",
    "swapped_arguments": "the result is what the right function gives with two arguments "
                         "exchanged",
    "permuted_channels": "the right values in another order along the last axis (channels "
                         "or coordinates)",
    "flipped_axis": "the right values in reverse order along one axis",
    "transposed": "the right values with two axes exchanged",
    "shifted": "the right image moved by one pixel or half a pixel along a row or column",
    "rounding": "integer results off by at most one (a rounding rule)",
    "wrong_threshold": "a step function whose steps fall at other input values",
    "region": "right except where a named condition on the inputs holds",
}

#: Inputs the grader can name a threshold at, with the words for it.
_NAMED_VALUES = (
    (0.0, ""),
    (0.04045, " (the sRGB knee)"),
    (0.0031308, " (the knee of linear light)"),
    (1.0, ""),
    (-1.0, ""),
    (0.5, ""),
)

_AXES = "xyzw"


@dataclass(frozen=True)
class Relation:
    """What a failing result has to do with the right one.

    ``kind`` is ``"relation"`` (found by :func:`describe`, ``name`` from :data:`VOCABULARY`, or
    None when nothing simple fits) or ``"misconception"`` (``name`` is a catalogued
    misconception's id, see :func:`autograder.grading.diagnose.diagnose`).
    """

    #: the vocabulary's name (or the misconception's id); None: nothing simple fits
    name: str | None
    #: the input condition under which the result is wrong, in the student's words
    #: (``"where n·l < 0"``); None where it is wrong everywhere or no condition fits
    where: str | None
    #: one sentence for the student
    words: str
    kind: str = "relation"
    #: the fitted parameters, e.g. (("factor", 2.0),); also other relations that fit as well
    detail: tuple = field(default_factory=tuple)

    def to_json(self) -> dict:
        """A plain-JSON record: kind, name, where, words (and detail where there is one)."""
        out = {"kind": self.kind, "name": self.name, "where": self.where, "words": self.words}
        if self.detail:
            out["detail"] = {k: _plain(v) for k, v in self.detail}
        return out


def _plain(v):
    if isinstance(v, (np.floating, float)):
        return float(v)
    if isinstance(v, (np.integer, int)) and not isinstance(v, bool):
        return int(v)
    if isinstance(v, (tuple, list)):
        return [_plain(x) for x in v]
    return v


@dataclass(frozen=True)
class Comparison:
    """One compared value: the student's output, the expected one, the named inputs.

    ``inputs`` maps the function's parameter names to the values sent (arrays or scalars), in
    the function's parameter order. ``reference`` (optional) computes the expected output from
    inputs given by keyword; with it, :func:`describe` can test ``swapped_arguments``.
    """

    got: object
    expected: object
    inputs: Mapping[str, object] = field(default_factory=dict)
    tolerance: tuple[float, float] = (1e-6, 1e-6)
    reference: Callable | None = None
    #: named conditions on the inputs that the check computed with them, each a bool mask
    #: over the output's elements (or over all but its last axis), its name the words
    #: (``"at equal depths"``): conditions no field of the inputs expresses elementwise (a
    #: pixel where two triangles meet at one depth), tried beside the fields' thresholds
    conditions: Mapping[str, object] | None = None


def crash(error: str, *, what: str = "the call") -> Relation:
    """The relation of a call that gave no value: ``crash``, with its last error line."""
    lines = (error or "").strip().splitlines()
    return Relation("crash", None, f"{what} gave no value: {lines[-1] if lines else 'it failed'}")


def describe(got, expected, *, inputs: Mapping[str, object] | None = None,
             tolerance: tuple[float, float] = (1e-6, 1e-6), reference: Callable | None = None,
             what: str = "your result") -> Relation:
    """The relation between one output ``got`` and the ``expected`` one (see the module
    docstring); ``inputs`` names the values the function was given, ``tolerance`` is the
    check's ``(rtol, atol)``, ``what`` names the output in the words (``"lambert"``)."""
    return describe_all([Comparison(got, expected, dict(inputs or {}), tuple(tolerance),
                                    reference)], what=what)


# --------------------------------------------------------------------------------------------
# helpers on arrays
# --------------------------------------------------------------------------------------------


def _numeric(x) -> np.ndarray | None:
    try:
        a = np.asarray(x)
    except Exception:  # noqa: BLE001 - a value that is no array is not numeric
        return None
    return a if a.dtype.kind in "biuf" else None


def _close(a, b, tol) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        return np.isclose(a, b, rtol=tol[0], atol=tol[1])


def is_constant(x, tol: tuple[float, float] = (0.0, 0.0)) -> bool:
    """True when every element of ``x`` is the same (to ``tol``), or every vector along the
    last axis is (an array of one repeated colour or direction). Empty and one-element arrays
    count as constant; NaN counts as constant only where it is everywhere."""
    a = _numeric(x)
    if a is None:
        return False
    if a.size <= 1:
        return True
    f = a.astype(np.float64)
    if np.all(np.isnan(f)):
        return True
    rows = f.reshape(-1, f.shape[-1]) if f.ndim >= 2 else f.reshape(-1, 1)
    with np.errstate(invalid="ignore", over="ignore"):
        return bool(np.all(np.isclose(rows, rows[:1], rtol=tol[0], atol=tol[1])))


def _fmt(x) -> str:
    a = np.asarray(x)
    if a.ndim == 0:
        v = a.item()
        if isinstance(v, (bool, np.bool_)):
            return str(bool(v))
        if isinstance(v, (int, np.integer)):
            return str(int(v))
        v = float(v)
        return "0" if v == 0 else f"{v:.6g}"
    if a.size > 6:
        return f"an array of shape {a.shape}"
    return "[" + ", ".join(_fmt(e) for e in a) + "]"


def _index(idx: tuple) -> str:
    return "[" + ", ".join(str(int(i)) for i in idx) + "]"


def inputs_at(inputs: Mapping[str, object], idx: tuple, shape: tuple) -> str:
    """The inputs that produced element ``idx`` of an output of ``shape``, named as the
    function names them: ``n[3] = [0, 0, 1], l[3] = [0.6, 0, 0.8]`` (an input whose leading
    axes are the output's, indexed the same way) and the scalar parameters (``k = 2``)."""
    parts = []
    for name, x in inputs.items():
        a = _numeric(x)
        if a is None or isinstance(x, bool):
            continue
        if a.ndim == 0:
            parts.append(f"{name} = {_fmt(a)}")
            continue
        if not idx:
            continue
        for k in range(len(idx), 0, -1):
            if a.ndim >= k and a.shape[:k] == tuple(shape[:k]) and a.ndim <= k + 1:
                parts.append(f"{name}{_index(idx[:k])} = {_fmt(a[tuple(idx[:k])])}")
                break
    return ", ".join(parts)


# --------------------------------------------------------------------------------------------
# conditions on the inputs (for "region" and for "where" of the other relations)
# --------------------------------------------------------------------------------------------


def _broadcast(*shapes) -> tuple | None:
    try:
        return tuple(np.broadcast_shapes(*shapes))
    except ValueError:
        return None


def _fields(c: Comparison, shape: tuple) -> dict[str, np.ndarray]:
    """Scalar fields over the elements of an output of ``shape``, each broadcast to ``shape``:
    the inputs themselves, their lengths, components and pairwise dot products, and the
    expected value. Keys are the words naming them (``n·l``, ``|v|``, ``c``).

    Two readings of the inputs are tried, each used where it explains the output's shape:
    inputs whose last axis has 2 to 4 entries are vectors (their leading axes, broadcast with
    the other inputs, give the output's shape, or the output's shape without its last axis);
    and every input is elementwise (all broadcast to the output's shape)."""
    out: dict[str, np.ndarray] = {}
    shape = tuple(shape)
    arrays = {}
    for name, x in c.inputs.items():
        a = _numeric(x)
        if a is not None and a.ndim >= 1 and a.dtype.kind != "b":
            arrays[name] = a.astype(np.float64)
    vectors = {n: a for n, a in arrays.items() if a.shape[-1] in (2, 3, 4)}
    others = [a.shape for n, a in arrays.items() if n not in vectors]
    lead = _broadcast(*(a.shape[:-1] for a in vectors.values()), *others) if vectors else None
    if lead is not None and (shape == lead or shape[:-1] == lead and len(shape) >= 1):
        per_row = shape != lead

        def put(label, f):
            f = np.broadcast_to(np.asarray(f, dtype=np.float64), lead)
            out[label] = np.broadcast_to(f[..., None], shape) if per_row else f

        with np.errstate(invalid="ignore", over="ignore"):
            for name, a in vectors.items():
                put(f"|{name}|", np.sqrt(np.sum(a * a, axis=-1)))
            for (p, a), (q, b) in itertools.combinations(vectors.items(), 2):
                if a.shape[-1] == b.shape[-1] and _broadcast(a.shape, b.shape) is not None:
                    d = np.sum(a * b, axis=-1)
                    put(f"|{p} + {q}|", np.sqrt(np.sum((a + b) ** 2, axis=-1)))
                    put(f"{p}·{q}", d)
                    put(f"|{p}·{q}|", np.abs(d))
            for name, a in vectors.items():
                for k in range(a.shape[-1]):
                    put(f"{name}.{_AXES[k]}", a[..., k])
    if arrays and _broadcast(*(a.shape for a in arrays.values())) == shape:
        for name, a in arrays.items():
            out[name] = np.broadcast_to(a, shape)
    e = _numeric(c.expected)
    if e is not None and e.shape == shape:
        out["the expected value"] = e.astype(np.float64)
    return out


def _threshold_words(label: str, lower: bool, v: float, inclusive: bool, note: str) -> str:
    op = ("≤" if inclusive else "<") if lower else ("≥" if inclusive else ">")
    if " − " in label and v == 0.0:  # a field against a parameter: "|n·v| ≥ width"
        field, param = label.rsplit(" − ", 1)
        return f"where {field} {op} {param}"
    if label.startswith("|") and label.endswith("|") and v == 0.0 and lower:
        inner = label[1:-1]  # a length (or an absolute value) at most 0: it is 0
        if "·" in inner:
            return f"where {inner} = 0"
        return f"where {inner} is zero" if "+" in inner else f"where {inner} is the zero vector"
    return f"where {label} {op} {v:g}{note}"


#: A condition leaves out at least this share of the elements (where the result is right).
MIN_RIGHT = 0.02


def condition(mask, fields: Mapping[str, np.ndarray], values: Sequence[tuple] = ()
              ) -> str | None:
    """See :func:`_condition` (this is its words alone)."""
    found = _condition(mask, fields, values)
    return found[1] if found else None


def _condition(mask, fields: Mapping[str, np.ndarray], values: Sequence[tuple] = (), *,
               zero_only: bool = False) -> tuple | None:
    """A condition on the inputs that holds where ``mask`` (bool, the fields' shape) is True,
    as (rank, words), e.g. ``"where n·l < 0"``; None where nothing fits (docs/feedback-
    relations.md, "Conditions"). Either one exact value, worth naming, of a derived field
    shared by the masked elements alone ("where n·l = 0"), or a threshold at a value worth
    naming (0, 1, -1, 0.5, the sRGB knees for an input itself, ``values``: ``(value, words)``
    pairs such as the call's scalar parameters) that covers every masked element, leaves out
    at least two elements and MIN_RIGHT of all, and covers unmasked elements only between the
    masked ones and the threshold (near a knee, where two curves meet); a threshold needs two
    distinct masked values of a field that varies by more than rounding. Of several, the exact
    one, then one on the inputs over the expected value, then the one that covers fewest.
    ``zero_only``: the field is already a difference from a parameter (threshold 0 only)."""
    mask = np.asarray(mask, dtype=bool)
    n_in, n_out = int(mask.sum()), int((~mask).sum())
    if n_in == 0 or n_out == 0:
        return None
    best = None
    for label, f in fields.items():
        if f.shape != mask.shape or not np.all(np.isfinite(f)):
            continue
        fin, fout = f[mask], f[~mask]
        rank = 1 if label == "the expected value" else 0  # the inputs' words first
        raw = not any(ch in label for ch in "·|.− ")  # an input itself, not a derived field
        named = [(0.0, "")] if zero_only else \
            [(v, note) for v, note in _NAMED_VALUES if raw or not note]
        # one exact value worth naming, e.g. "where n·l = 0" (any other value shared by the
        # wrong elements may just be one input row's, e.g. its length)
        derived = any(t in label for t in ("·", "+", " − ")) or label.startswith("|")
        if n_in >= 2 and derived and np.all(fin == fin[0]) and not np.any(fout == fin[0]) and \
                any(fin[0] == v for v, _ in (*named, *values)):
            words = _threshold_words(label, True, 0.0, True, "") \
                if label.startswith("|") and fin[0] == 0 else f"where {label} = {_fmt(fin[0])}"
            if " − " in label:
                words = f"where {label.replace(' − ', ' = ')}"
            if best is None or (False, rank, n_in) < best[0]:
                best = ((False, rank, n_in), words)
            continue
        lo, hi = fin.min(), fin.max()
        if lo == hi or np.ptp(f) <= 1e-6 * max(1.0, float(np.abs(f).max())):
            # a threshold under one wrong value (or one row's) is any field's coincidence; one
            # on a field that barely varies (the lengths of unit vectors) splits rounding noise
            continue
        # Every threshold below is judged on two counts of the field, the elements under v
        # and those under or at it (a pass each: cheaper than sorting the field for the few
        # thresholds there are), and a threshold that covers every wrong element also covers
        # every right element between them and the wrong ones' extreme, so "right elements
        # inside lie beyond the wrong ones" holds for all thresholds of one side or for none.
        flat = f.reshape(-1)
        n, room = flat.size, max(2, MIN_RIGHT * f.size)
        right_among_low = fout.min() <= hi  # for "where f < v" (fout is never empty)
        right_among_high = fout.max() >= lo  # for "where f > v"
        thresholds = (*named, *values)
        at = np.asarray([v for v, _ in thresholds],
                        dtype=f.dtype if f.dtype.kind == "f" else np.float64)
        below = [int(np.count_nonzero(flat < u)) for u in at]  # elements < v
        upto = [int(np.count_nonzero(flat <= u)) for u in at]  # elements <= v
        for (v, note), u, b, w in zip(thresholds, at, below, upto, strict=True):
            for lower, inclusive in ((True, False), (True, True), (False, False),
                                     (False, True)):
                if lower:
                    covers_wrong = hi <= u if inclusive else hi < u
                    n_cover = w if inclusive else b
                else:
                    covers_wrong = lo >= u if inclusive else lo > u
                    n_cover = n - b if inclusive else n - w
                # it leaves out a part where the result is right: two elements at least and
                # MIN_RIGHT of them (a condition that covers all but one element says nothing)
                if not covers_wrong or n - n_cover < room:
                    continue
                if inclusive and w == b:
                    continue  # no element at v: "<" says the same with fewer words
                # elements inside that are right must lie between the wrong ones and the
                # threshold (near a knee two segments meet), never among the wrong ones
                if right_among_low if lower else right_among_high:
                    continue
                key = (n_cover != n_in, rank, n_cover)  # exact first, then the inputs' words
                if best is None or key < best[0]:
                    best = (key, _threshold_words(label, lower, v, inclusive, note))
    return best


def where_differs(got, expected, *, inputs: Mapping[str, object] | None = None,
                  tolerance: tuple[float, float] = (1e-6, 1e-6)) -> str | None:
    """The condition on the inputs under which ``got`` differs from ``expected`` (see
    :func:`condition`); None where they differ everywhere or no condition fits."""
    return _where([Comparison(got, expected, dict(inputs or {}), tuple(tolerance))])


def _bad(c: Comparison) -> np.ndarray:
    g = np.asarray(c.got, dtype=np.float64)
    e = np.asarray(c.expected, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):
        same = np.isclose(g, e, rtol=c.tolerance[0], atol=c.tolerance[1], equal_nan=True)
    return ~same


def where_all(comparisons: Sequence[Comparison]) -> str | None:
    """The condition on the inputs under which got differs from expected, over every
    comparison at once (see :func:`condition`)."""
    return _where(list(comparisons))


def _where(cs: Sequence[Comparison], masks: Sequence[np.ndarray] | None = None, *,
           inputs_only: bool = False) -> str | None:
    """The condition under which ``masks`` (default: where got and expected differ) hold,
    over every comparison at once (fields named alike in each); ``inputs_only`` leaves the
    expected value out of the conditions (a region is a region of the inputs)."""
    if masks is None:
        if any(_numeric(c.got) is None or np.shape(c.got) != np.shape(c.expected) for c in cs):
            return None
        masks = [_bad(c) for c in cs]
    fields = [_fields(c, np.shape(c.expected)) for c in cs]
    masks = [np.asarray(m, dtype=bool) for m in masks]
    found = _where_masks(cs, masks, fields, inputs_only)
    if found is not None:
        return found
    # a vector output is wrong at an element when any of its components is
    rows = []
    for c, m in zip(cs, masks, strict=True):
        shape = np.shape(c.expected)
        if len(shape) >= 1 and shape[-1] in (2, 3, 4) and m.ndim == len(shape):
            m = np.broadcast_to(np.any(m, axis=-1)[..., None], shape)
        rows.append(m)
    if all(np.array_equal(a, b) for a, b in zip(rows, masks, strict=True)):
        return None
    return _where_masks(cs, rows, fields, inputs_only)


def _mask_for(condition, shape: tuple) -> np.ndarray | None:
    """A named condition's mask over an output of ``shape`` (one given over all but the last
    axis holds for the whole vector); None where its shape fits neither."""
    m = np.asarray(condition, dtype=bool)
    if m.shape == tuple(shape):
        return m
    if len(shape) >= 1 and m.shape == tuple(shape[:-1]):
        return np.broadcast_to(m[..., None], shape)
    return None


def named_condition(wrong: Sequence[np.ndarray], conditions: Sequence[Mapping[str, object]]
                    ) -> tuple | None:
    """The named condition (of those every comparison has) that holds wherever ``wrong``
    does, as (rank, words) like :func:`_condition`'s: it covers every wrong element, some
    element is wrong, and it leaves out two elements at least and MIN_RIGHT of them (where
    the result is right); of several, the one that covers fewest, then the first named."""
    wrong = [np.asarray(w, dtype=bool) for w in wrong]
    total = sum(w.size for w in wrong)
    if not wrong or not any(w.any() for w in wrong):
        return None
    names = [n for n in (conditions[0] or {}) if all(n in (c or {}) for c in conditions)]
    best = None
    for order, name in enumerate(names):
        masks = [_mask_for(c[name], w.shape) for c, w in zip(conditions, wrong, strict=True)]
        if any(m is None for m in masks):
            continue
        if any(np.any(w & ~m) for w, m in zip(wrong, masks, strict=True)):
            continue
        covered = sum(int(m.sum()) for m in masks)
        if total - covered < max(2, MIN_RIGHT * total):
            continue
        n_wrong = sum(int(w.sum()) for w in wrong)
        key = (covered != n_wrong, 0, covered, order)
        if best is None or key < best[0]:
            best = (key, name)
    return None if best is None else (best[0][:3], best[1])


def region_of(wrong: Sequence[np.ndarray], conditions: Sequence[Mapping[str, object]], *,
              what: str = "your result") -> Relation | None:
    """``region`` for results judged by their properties, not compared element by element
    (the pieces of a clipped triangle): ``wrong`` marks, per compared call, the elements the
    check found wrong (one source triangle each), ``conditions`` the check's named conditions
    over the same elements. None where no named condition holds exactly there (see
    :func:`named_condition`)."""
    found = named_condition(wrong, conditions)
    if found is None:
        return None
    n = sum(int(np.sum(w)) for w in wrong)
    size = sum(int(np.size(w)) for w in wrong)
    return Relation("region", found[1], f"{what} is right except {found[1]} ({n} of the "
                                         f"{size} judged are wrong, all of them there).")


def _where_masks(cs, masks, fields, inputs_only) -> str | None:
    per = list(zip(masks, fields, strict=True))
    # a field must exist where something is masked; a comparison without that field and
    # without a masked element is left out for it
    needed = [f for m, f in per if m.any()]
    if not needed:
        return None
    labels = [k for k in needed[0] if all(k in f for f in needed)
              and not (inputs_only and k == "the expected value")]
    values = _scalar_values(cs)
    params = [n for n, x in cs[0].inputs.items()
              if (a := _numeric(x)) is not None and a.ndim == 0 and a.dtype.kind in "iuf"
              and all(n in c.inputs and np.ndim(c.inputs[n]) == 0 for c in cs)]
    best = None
    for k in labels:
        use = [(m, f[k], c) for (m, f), c in zip(per, cs, strict=True) if k in f]
        mask = np.concatenate([m.reshape(-1) for m, _, _ in use])
        field = np.concatenate([f.reshape(-1) for _, f, _ in use])
        found = _condition(mask, {k: field}, values)
        if found is not None and (best is None or found[0] < best[0]):
            best = found
        if "·" not in k:
            continue  # a parameter bounds a dot product (|n·v| < width), not a length
        # against a parameter of the call: "where |n·v| ≥ width", whatever width was
        for p in params:
            rel = np.concatenate([(f - float(c.inputs[p])).reshape(-1) for _, f, c in use])
            found = _condition(mask, {f"{k} − {p}": rel}, (), zero_only=True)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
    if all(c.conditions for c in cs):  # the check's own named conditions on its inputs
        found = named_condition(masks, [c.conditions for c in cs])
        if found is not None and (best is None or found[0] < best[0]):
            best = found
    return best[1] if best else None


def _scalar_values(cs: Sequence[Comparison]) -> list[tuple]:
    """The scalar parameters every comparison was given with one value, as thresholds worth
    naming: ``[(0.2, " (width)")]``."""
    out = []
    for name, x in cs[0].inputs.items():
        a = _numeric(x)
        if a is None or a.ndim != 0 or a.dtype.kind == "b":
            continue
        v = float(a)
        if all(name in c.inputs and _numeric(c.inputs[name]) is not None and
               np.ndim(c.inputs[name]) == 0 and float(c.inputs[name]) == v for c in cs):
            out.append((v, f" ({name})"))
    return out


# --------------------------------------------------------------------------------------------
# the relations
# --------------------------------------------------------------------------------------------


class _Ctx:
    """The comparisons as float arrays, with what every detector needs."""

    def __init__(self, cs: Sequence[Comparison], what: str):
        self.cs = list(cs)
        self.what = what
        self.g = [np.asarray(c.got, dtype=np.float64) for c in self.cs]
        self.e = [np.asarray(c.expected, dtype=np.float64) for c in self.cs]
        self.tol = [tuple(c.tolerance) for c in self.cs]
        self.G = np.concatenate([x.reshape(-1) for x in self.g])
        self.E = np.concatenate([x.reshape(-1) for x in self.e])

    def all_close(self, fn) -> bool:
        """fn(g, e, c) -> candidate of g's shape; does it equal g on every value?"""
        for g, e, c, tol in zip(self.g, self.e, self.cs, self.tol, strict=True):
            cand = fn(g, e, c)
            if cand is None or np.shape(cand) != g.shape or not np.all(_close(g, cand, tol)):
                return False
        return True

    def differs(self, fn) -> bool:
        """Does the candidate differ from the expected value somewhere (a relation that changes
        nothing on these inputs is no relation)?"""
        for e, c, tol in zip(self.e, self.cs, self.tol, strict=True):
            cand = fn(None, e, c)
            if cand is not None and np.shape(cand) == e.shape and not np.all(_close(e, cand, tol)):
                return True
        return False


def _first_bad(ctx: _Ctx) -> str:
    """What differs, at the largest difference: expected, got, and the inputs there."""
    best = None
    for g, e, c, tol in zip(ctx.g, ctx.e, ctx.cs, ctx.tol, strict=True):
        with np.errstate(invalid="ignore", over="ignore"):
            bad = ~np.isclose(g, e, rtol=tol[0], atol=tol[1], equal_nan=True)
            diff = np.where(bad, np.nan_to_num(np.abs(g - e), nan=np.inf, posinf=np.inf), -1.0)
        if not bad.any():
            continue
        flat = int(np.argmax(diff))
        d = float(diff.reshape(-1)[flat])
        if best is None or d > best[0]:
            best = (d, g, e, c, np.unravel_index(flat, g.shape) if g.ndim else (), int(bad.sum()))
    if best is None:
        return f"{ctx.what} differs from the expected values"
    _, g, e, c, idx, nbad = best
    idx = tuple(int(i) for i in idx)
    shape = e.shape
    # a vector (or colour) output is shown a vector at a time, with the inputs of that row
    rowwise = len(shape) >= 2 and shape[-1] in (2, 3, 4)
    key = idx[:-1] if rowwise else idx
    at = inputs_at(c.inputs, key, shape[:-1] if rowwise else shape)
    where = f"{ctx.what}{_index(key)}" if key else ctx.what
    exp_v, got_v = (e[key], g[key]) if key else (e, g)
    count = f"{nbad} of {e.size} values differ; " if e.size > 1 else ""
    return (f"{count}{where} should be {_fmt(exp_v)}, yours is {_fmt(got_v)}"
            + (f" (for {at})" if at else ""))


def is_input(value, *inputs) -> bool:
    """Is ``value`` one of ``inputs`` (any number of iterables of them) unchanged, or broadcast
    to ``value``'s shape (a direction handed back for every point)?"""
    v = _numeric(value)
    if v is None:
        return False
    for group in inputs:
        for x in group:
            a = None if isinstance(x, (str, bool)) or x is None else _numeric(x)
            if a is None:
                continue
            try:
                b = np.broadcast_to(a, v.shape)
            except ValueError:
                continue
            if np.array_equal(b.astype(np.float64), v.astype(np.float64), equal_nan=True):
                return True
    return False


def _handed_back(ctx: _Ctx) -> str | None:
    """The name of an input every call returned unchanged (or broadcast), if one did."""
    names = None
    for g, c in zip(ctx.g, ctx.cs, strict=True):
        here = {name for name, x in c.inputs.items() if is_input(g, [x])}
        names = here if names is None else names & here
    return sorted(names)[0] if names else None


def _fit_one(G, E, mask) -> float | None:
    """The least-squares factor k of G ≈ k E on ``mask``."""
    den = float(np.sum(E[mask] ** 2))
    return float(np.sum(G[mask] * E[mask]) / den) if den > 0 else None


def _nice(x: float) -> str:
    for d in range(1, 8):
        if abs(float(f"{x:.{d}g}") - x) <= 1e-9 * max(1.0, abs(x)):
            return f"{x:.{d}g}"
    return f"{x:.6g}"


def _detect(ctx: _Ctx) -> list[tuple[str, str, tuple]]:
    """Every relation that holds on every value: (name, words, detail), in order of
    preference."""
    found = []
    G, E = ctx.G, ctx.E
    w = ctx.what
    finite = np.all(np.isfinite(E))
    e_constant = all(is_constant(e, t) for e, t in zip(ctx.e, ctx.tol, strict=True))
    if not finite or e_constant:
        return found  # expected values that are all alike fit every one-parameter relation

    # negated
    if ctx.all_close(lambda g, e, c: -e):
        found.append(("negated", f"{w} has the opposite sign of the expected values "
                                 f"everywhere", ()))
    # scaled: one factor for every value
    nz = np.abs(E) > 0
    if nz.sum() >= 2:
        k = _fit_one(G, E, nz)
        if k is not None and np.isfinite(k) and not np.isclose(k, 1.0, rtol=1e-6) and \
                not np.isclose(k, -1.0, rtol=1e-6) and abs(k) > 1e-9 and \
                ctx.all_close(lambda g, e, c: k * e):
            found.append(("scaled", f"{w} is the expected value times {_nice(k)} everywhere",
                          (("factor", k),)))
    # offset: one constant added to every value
    c0 = float(np.mean(G - E))
    if np.isfinite(c0) and not np.isclose(c0, 0.0, atol=max(t[1] for t in ctx.tol)) and \
            ctx.all_close(lambda g, e, c: e + c0):
        found.append(("offset", f"{w} is the expected value {'plus' if c0 > 0 else 'minus'} "
                                f"{_nice(abs(c0))} everywhere", (("offset", c0),)))
    # power: G = E ** p on non-negative values
    if np.all(E >= 0) and np.all(G >= 0):
        use = (E > 1e-3) & (np.abs(E - 1.0) > 1e-3) & (G > 0)
        if use.sum() >= 2:
            with np.errstate(divide="ignore", invalid="ignore"):
                ps = np.log(G[use]) / np.log(E[use])
            p = float(np.median(ps))
            if np.isfinite(p) and p > 0 and not np.isclose(p, 1.0, rtol=1e-4):
                def pw(g, e, c, p=p):
                    with np.errstate(all="ignore"):
                        return np.power(e, p)
                if ctx.all_close(pw):
                    found.append(("power", f"{w} is the expected value raised to the power "
                                           f"{_nice(p)} everywhere", (("power", p),)))
    # unnormalized: right direction, wrong length
    if all(e.ndim >= 1 and e.shape[-1] in (2, 3, 4) for e in ctx.e) and \
            all(g.shape == e.shape for g, e in zip(ctx.g, ctx.e, strict=True)):
        def direction(g, e, c):
            if g is None:
                return None
            ng = np.linalg.norm(g, axis=-1, keepdims=True)
            ne = np.linalg.norm(e, axis=-1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                return np.where(ne > 0, e / np.where(ne > 0, ne, 1.0) * ng, 0.0)
        lengths = [np.linalg.norm(g, axis=-1).reshape(-1) for g in ctx.g]
        exp_len = [np.linalg.norm(e, axis=-1).reshape(-1) for e in ctx.e]
        unit = all(np.all(_close(b, 1.0, t) | (b == 0)) for b, t in
                   zip(exp_len, ctx.tol, strict=True))
        wrong_len = unit and any(np.any(~_close(a, b, t)) for a, b, t in
                                 zip(lengths, exp_len, ctx.tol, strict=True))
        if wrong_len and ctx.all_close(direction):
            nonzero = np.concatenate([a[b > 0] for a, b in zip(lengths, exp_len, strict=True)])
            span = (f" (your lengths run from {_fmt(nonzero.min())} to {_fmt(nonzero.max())}"
                    f" where 1 is expected)" if nonzero.size else "")
            found.append(("unnormalized", f"{w} points the right way but has the wrong "
                                          f"length{span}", ()))
    # clamps
    for lo, hi in ((0.0, None), (None, 1.0), (0.0, 1.0), (-1.0, 1.0)):
        def clip_g(g, e, c, lo=lo, hi=hi):
            return None if g is None else np.clip(g, lo, hi)

        ok = True
        outside = False
        for g, e, t in zip(ctx.g, ctx.e, ctx.tol, strict=True):
            if not np.all(_close(np.clip(g, lo, hi), e, t)):
                ok = False
                break
            outside = outside or bool(np.any(~_close(np.clip(g, lo, hi), g, t)))
        if ok and outside:
            rng = {(0.0, None): "at 0", (None, 1.0): "at 1", (0.0, 1.0): "to [0, 1]",
                   (-1.0, 1.0): "to [-1, 1]"}[(lo, hi)]
            found.append(("clamp_missing", f"{w} is right where the expected value lies inside "
                                           f"its range, but is not clamped {rng}",
                          (("range", (lo, hi)),)))
            break
    for lo, hi in ((0.0, None), (None, 1.0), (0.0, 1.0), (-1.0, 1.0)):
        if ctx.all_close(lambda g, e, c, lo=lo, hi=hi: np.clip(e, lo, hi)) and \
                ctx.differs(lambda g, e, c, lo=lo, hi=hi: np.clip(e, lo, hi)):
            rng = {(0.0, None): "at 0", (None, 1.0): "at 1", (0.0, 1.0): "to [0, 1]",
                   (-1.0, 1.0): "to [-1, 1]"}[(lo, hi)]
            found.append(("clamp_extra", f"{w} is clamped {rng} where the expected value is "
                                         f"not", (("range", (lo, hi)),)))
            break
    # structure: permutations, flips, transposes, shifts
    same_shapes = all(g.shape == e.shape for g, e in zip(ctx.g, ctx.e, strict=True))
    if same_shapes:
        k = ctx.e[0].shape[-1] if ctx.e[0].ndim else 0
        if 2 <= k <= 4 and all(e.ndim >= 1 and e.shape[-1] == k for e in ctx.e):
            for perm in itertools.permutations(range(k)):
                if perm == tuple(range(k)):
                    continue
                def f(g, e, c, perm=perm):
                    return e[..., list(perm)]
                if ctx.differs(f) and ctx.all_close(f):
                    order = ", ".join(_AXES[i] if k != 3 else "RGB"[i] for i in perm)
                    found.append(("permuted_channels", f"{w} holds the right values in the "
                                                       f"order ({order}) along the last axis",
                                  (("order", perm),)))
                    break
        nd = ctx.e[0].ndim
        if all(e.ndim == nd for e in ctx.e):
            channel = 1 if nd >= 2 and ctx.e[0].shape[-1] in (2, 3, 4) else 0
            for ax in range(nd - channel):
                def f(g, e, c, ax=ax):
                    return np.flip(e, axis=ax)
                if all(e.shape[ax] >= 2 for e in ctx.e) and ctx.differs(f) and ctx.all_close(f):
                    found.append(("flipped_axis", f"{w} holds the right values in reverse "
                                                  f"order along axis {ax}", (("axis", ax),)))
                    break
            for a, b in itertools.combinations(range(nd), 2):
                def f(g, e, c, a=a, b=b):
                    return np.swapaxes(e, a, b)
                if all(e.shape[a] == e.shape[b] >= 2 for e in ctx.e) and ctx.differs(f) and \
                        ctx.all_close(f):
                    found.append(("transposed", f"{w} holds the right values with axes {a} "
                                                f"and {b} exchanged (transposed)",
                                  (("axes", (a, b)),)))
                    break
            if nd - channel >= 2 and all(min(e.shape[:2]) >= 4 for e in ctx.e):
                shift = _shift(ctx)
                if shift is not None:
                    found.append(shift)
    # swapped arguments
    swap = _swapped(ctx)
    if swap is not None:
        found.append(swap)
    # wrong threshold: a step function of one input whose steps moved
    step = _threshold(ctx)
    if step is not None:
        found.append(step)
    # rounding: integers off by at most one
    ints = all(c.expected is not None and np.asarray(c.expected).dtype.kind in "iu"
               for c in ctx.cs) and all(np.all(g == np.round(g)) for g in ctx.g)
    if ints and same_shapes and np.all(np.abs(G - E) <= 1) and np.any(G != E):
        n = int(np.sum(G != E))
        way = "one too low" if np.all(G <= E) else "one too high" if np.all(G >= E) else \
            "one off"
        found.append(("rounding", f"{w} is off by one at {n} of {G.size} values, all of them "
                                  f"{way}: a rounding rule", ()))
    return found


def _shift(ctx: _Ctx):
    """A grid moved by one pixel (or half a pixel) along its rows or its columns, judged on
    the interior (the row or column that wraps around is left out)."""
    for ax in (0, 1):
        for s in (1, -1):
            for half in (False, True):
                ok = True
                moved = False
                for g, e, t in zip(ctx.g, ctx.e, ctx.tol, strict=True):
                    r = np.roll(e, s, axis=ax)
                    cand = (e + r) / 2 if half else r
                    inner = [slice(None)] * e.ndim
                    inner[ax] = slice(1, -1)
                    inner = tuple(inner)
                    if not np.all(_close(g[inner], cand[inner], t)):
                        ok = False
                        break
                    moved = moved or bool(np.any(~_close(e[inner], cand[inner], t)))
                if ok and moved:
                    dirn = ("down" if s > 0 else "up") if ax == 0 else \
                        ("right" if s > 0 else "left")
                    amount = "half a pixel" if half else "one pixel"
                    return ("shifted", f"{ctx.what} is the right image moved {amount} {dirn}",
                            (("axis", ax), ("by", s * (0.5 if half else 1.0))))
    return None


def _swapped(ctx: _Ctx):
    """Two inputs exchanged: the reference run with them swapped gives the student's values."""
    if any(c.reference is None for c in ctx.cs):
        return None
    def arrays(c):
        return {n for n, x in c.inputs.items()
                if (a := _numeric(x)) is not None and a.ndim >= 1 and a.dtype.kind != "b"}

    common = set.intersection(*(arrays(c) for c in ctx.cs))
    names = [n for n in ctx.cs[0].inputs if n in common]
    for p, q in itertools.combinations(names, 2):
        def swapped(g, e, c, p=p, q=q):
            kw = dict(c.inputs)
            if np.shape(kw[p]) != np.shape(kw[q]):
                return None
            kw[p], kw[q] = kw[q], kw[p]
            try:
                with np.errstate(all="ignore"):
                    out = c.reference(**kw)
            except Exception:  # noqa: BLE001 - a swap the reference refuses is no candidate
                return None
            out = np.asarray(out[0] if isinstance(out, tuple) else out)
            return out.astype(np.float64) if out.dtype.kind in "biuf" else None
        if all(np.shape(c.inputs.get(p)) == np.shape(c.inputs.get(q)) for c in ctx.cs) and \
                ctx.differs(swapped) and ctx.all_close(swapped):
            return ("swapped_arguments", f"{ctx.what} is what the right function gives with {p} "
                                         f"and {q} exchanged", (("arguments", (p, q)),))
    return None


def _threshold(ctx: _Ctx):
    """A step function (booleans or a few integer levels) of one input field whose steps fall
    elsewhere: in every comparison, the student's and the expected values are both monotone
    in that field (the same way), the student's take only the expected levels, and somewhere
    they change level at another place."""
    if not all(g.shape == e.shape for g, e in zip(ctx.g, ctx.e, strict=True)):
        return None
    levels = np.unique(ctx.E)
    if levels.size < 2 or levels.size > 16 or not np.all(ctx.E == np.round(ctx.E)):
        return None
    if not set(np.unique(ctx.G)) <= set(levels):
        return None
    per = [_fields(c, e.shape) for c, e in zip(ctx.cs, ctx.e, strict=True)]
    differs = [bool(np.any(g != e)) for g, e in zip(ctx.g, ctx.e, strict=True)]
    needed = [f for f, d in zip(per, differs, strict=True) if d]
    if not needed:
        return None
    labels = [k for k in needed[0] if k != "the expected value" and all(k in f for f in needed)]
    boolean = all(np.asarray(c.expected).dtype.kind == "b" for c in ctx.cs)

    def show(x):
        return _fmt(bool(x)) if boolean else _fmt(x)

    for label in labels:
        for sign in (1, -1):
            example = None
            for f, g, e in zip(per, ctx.g, ctx.e, strict=True):
                if label not in f:
                    continue  # no difference here (see needed)
                s_ = f[label].reshape(-1)
                if not np.all(np.isfinite(s_)):
                    break
                order = np.argsort(s_, kind="stable")[::sign]
                es, gs, ss = e.reshape(-1)[order], g.reshape(-1)[order], s_[order]
                # monotone along the field, with ties in the field given one value
                if not (np.all(np.diff(es) >= 0) and np.all(np.diff(gs) >= 0)):
                    break
                if np.any((np.diff(ss) == 0) & ((np.diff(es) != 0) | (np.diff(gs) != 0))):
                    break
                if example is None and np.any(gs != es):
                    k = int(np.argmax(gs != es))
                    example = (ss[k], es[k], gs[k])
            else:
                if example is None:
                    continue
                at, ev, gv = example
                return ("wrong_threshold", f"{ctx.what} steps at other values of {label}: at "
                                           f"{label} = {_fmt(at)} the expected value is "
                                           f"{show(ev)}, yours {show(gv)}",
                        (("field", label),))
    return None


def describe_all(comparisons: Sequence[Comparison], *, what: str = "your result") -> Relation:
    """The one relation that holds on every comparison at once (every call a check compared);
    see the module docstring. ``what`` names the function in the words."""
    cs = list(comparisons)
    if not cs:
        raise ValueError("describe_all: expected at least one comparison, got none")
    # the kind and the shape of the values first: nothing else is comparable without them
    for c in cs:
        g, e = _numeric(c.got), _numeric(c.expected)
        if g is None:
            return Relation("dtype_or_shape", None, f"{what} is not an array of numbers")
        if e is None:
            raise ValueError("describe_all: the expected value is not numeric")
        if g.shape != e.shape:
            return Relation("dtype_or_shape", None,
                            f"{what} has shape {g.shape}; the expected shape is {e.shape}")
        kinds = {"b": "boolean", "i": "integer", "u": "integer", "f": "floating point"}
        if kinds[g.dtype.kind] != kinds[e.dtype.kind]:
            return Relation("dtype_or_shape", None,
                            f"{what} holds {kinds[g.dtype.kind]} values ({g.dtype}); "
                            f"{kinds[e.dtype.kind]} values are expected")
    ctx = _Ctx(cs, what)
    if not np.any(np.concatenate([_bad(c).reshape(-1) for c in cs])):
        return Relation(None, None, f"{what} matches the expected values")
    # NaN or inf where a finite value belongs
    masks = [~np.isfinite(g) & np.isfinite(e) for g, e in zip(ctx.g, ctx.e, strict=True)]
    if any(m.any() for m in masks):
        n = sum(int(m.sum()) for m in masks)
        where = _where(cs, masks)
        return Relation("nonfinite", where, f"{what} holds NaN or inf at {n} value(s) where "
                                            f"a finite value is expected"
                        + (f" ({where})" if where else ""))
    # an answer that does not vary never gets another name
    expected_varies = not all(is_constant(e, t) for e, t in zip(ctx.e, ctx.tol, strict=True))
    if expected_varies and all(is_constant(g, t) for g, t in zip(ctx.g, ctx.tol, strict=True)):
        vals = sorted({_fmt(g.reshape(-1, g.shape[-1])[0] if g.ndim >= 2 else
                            g.reshape(-1)[0]) if g.size else "nothing" for g in ctx.g})
        return Relation("constant", None, f"{what} is {' or '.join(vals)} whatever the input, "
                                          f"but the expected value changes with it")
    back = _handed_back(ctx)
    if back is not None and expected_varies:
        return Relation("constant", None, f"{what} hands its input {back} back unchanged")
    if all(c.conditions for c in cs):
        # the check's own conditions come first: its values are labels or buffers (face ids,
        # depths) where arithmetic on them says nothing ("off by one" between face 0 and 1)
        named = named_condition([_bad(c) for c in cs], [c.conditions for c in cs])
        if named is not None:
            return Relation("region", named[1], f"{what} is right except {named[1]}: "
                                                f"{_first_bad(ctx)}.")
    found = _detect(ctx)
    if found:
        name, words, detail = found[0]
        others = tuple(n for n, _, _ in found[1:] if n != name)
        where = _where(cs) if name in ("clamp_missing", "clamp_extra", "rounding") else None
        if others:
            detail = detail + (("also", others),)
        return Relation(name, where, words + (f" ({where})" if where else "") + ".", detail=detail)
    where = _where(cs, inputs_only=True)
    if where is not None:
        return Relation("region", where, f"{what} is right except {where}: "
                                         f"{_first_bad(ctx)}.")
    return Relation(None, None, f"nothing simple fits: {_first_bad(ctx)}.")
