"""Stand-ins: run a student's function with a correct version of a function it calls, with no
reference code in the sandbox (the worker's side is in :mod:`autograder.sandbox.worker`).

A :class:`StandInCall` names the functions to stand in (``"diffuse.lambert"``) and carries its
``answerer``, a function of the grader's process that turns a :class:`Request` into the correct
function's :class:`Answer` (or None: not answered). In the worker, every binding of a named
function in the student's own modules (``diffuse.lambert`` and ``specular``'s ``from diffuse
import lambert`` alike) is replaced for the one call by a stand-in. For arguments it has no
answer for yet, the stand-in *asks*: it replies to the call with a request
(:func:`request_of`) and waits; the runner has the answerer compute the answer and sends it
(:func:`encode_answer`), and the student's code goes on, in the same worker, within the same
call. A question the answerer leaves unanswered stays the call's result and its worker is
replaced. Only outputs for arguments the student's own code produced cross into the sandbox;
never reference code, bytecode or a check's expected value. (``known`` answers, sent with the
call, are answered without asking.)
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from autograder.sandbox.limits import Call
from autograder.sandbox.protocol import NUMERIC_KINDS, encode_request, prepare_call

#: The first value of a request (the worker's ``STAND_IN_MARK``).
MARK = b"LLSTANDIN1"


@dataclass(frozen=True)
class Answer:
    """The correct function's outputs for one key: values (a tuple return when ``tuple``),
    or the one-line error it raised."""

    key: str
    values: tuple = ()
    tuple: bool = False
    error: str | None = None


@dataclass(frozen=True)
class StandInCall(Call):
    """A :class:`~autograder.sandbox.Call` run with ``names`` stood in (``"module.function"``),
    answered from ``known``."""

    names: tuple = ()
    known: tuple = ()
    #: the grader's side: Request -> Answer, or None to leave it unanswered (never sent)
    answerer: Callable | None = field(default=None, compare=False, repr=False)

    def with_answer(self, answer: Answer) -> StandInCall:
        return StandInCall(self.function, self.args, self.kwargs, self.max_reply_bytes,
                           self.names, (*self.known, answer), self.answerer)


@dataclass(frozen=True)
class Request:
    """A stand-in's question: ``name(*args, **kwargs)``, to be answered under ``key``."""

    name: str
    key: str
    args: tuple
    kwargs: dict


def _entry(answer: Answer, blobs: list[bytes]) -> dict:
    """An answer as the worker reads it: its arrays appended to ``blobs`` by index."""
    if answer.error is not None:
        return {"key": answer.key, "error": answer.error[:500]}
    index = []
    for v in answer.values:
        buf = io.BytesIO()
        np.save(buf, numeric(v), allow_pickle=False)
        blobs.append(buf.getvalue())
        index.append(len(blobs) - 1)
    return {"key": answer.key, "values": index, "tuple": answer.tuple}


def encode_answer(request_id: int, answer: Answer) -> bytes:
    """The ``answer`` frame for a stand-in's question asked during call ``request_id``."""
    blobs: list[bytes] = []
    entry = _entry(answer, blobs)
    return encode_request(request_id, "answer", prepared=({"answer": entry}, blobs))


def prepare(call: Call) -> tuple[dict, list[bytes]]:
    """:func:`~autograder.sandbox.protocol.prepare_call`, plus the stand-in table of a
    :class:`StandInCall` (its arrays as further blobs)."""
    header, blobs = prepare_call(call.function, call.args, call.kwargs)
    if isinstance(call, StandInCall) and call.names:
        known = [_entry(answer, blobs) for answer in call.known]
        header["stand_in"] = {"names": list(call.names), "known": known,
                              "ask": call.answerer is not None}
    return header, blobs


def numeric(value) -> np.ndarray:
    """``value`` as a numeric array; TypeError for anything else (a stand-in answers numbers
    only, and the grader computes none other)."""
    a = np.asarray(value)
    if a.dtype.kind not in NUMERIC_KINDS or a.dtype.fields is not None:
        raise TypeError(f"a stand-in answer must be numeric, got dtype {a.dtype}")
    return a


def request_of(result) -> Request | None:
    """The stand-in request a CallResult carries, or None (an ordinary result)."""
    return request_in(getattr(result, "values", ()) if getattr(result, "ok", False) else ())


def request_in(values) -> Request | None:
    """The stand-in request that a reply's values are, or None (ordinary values)."""
    if len(values) < 2:
        return None
    mark, head = values[0], values[1]
    if mark.dtype != np.uint8 or mark.ndim != 1 or mark.tobytes() != MARK:
        return None
    if head.dtype != np.uint8 or head.ndim != 1:
        return None
    try:
        info = json.loads(head.tobytes().decode("utf-8"))
        name, key, labels = str(info["name"]), str(info["key"]), list(info["labels"])
    except (ValueError, KeyError, TypeError):
        return None
    arrays = values[2:]
    if len(labels) != len(arrays):
        return None
    args, kwargs = [], {}
    for label, a in zip(labels, arrays, strict=True):
        where, _, kind = str(label).partition(":")
        if kind in ("py", "np") and a.ndim == 0:  # a number in the student's call
            a = a.item() if kind == "py" else a[()]
        if where.isdigit():
            args.append(a)
        else:
            kwargs[where] = a
    return Request(name, key, tuple(args), kwargs)
