"""The grader's half of the worker wire format (see :mod:`autograder.sandbox.worker`).

Everything that arrives from a worker is student-controlled bytes. The parser here therefore
checks every length against a cap *before* buffering, accepts only the reply layout, decodes
arrays with ``allow_pickle=False`` after checking the ``.npy`` header itself (numeric dtype, no
fields, byte count consistent with the shape), and never evaluates anything.
"""

from __future__ import annotations

import io
import json
import math
import struct
from dataclasses import dataclass

import numpy as np

REQUEST_MAGIC = b"LLQ1"
REPLY_MAGIC = b"LLR1"
STATUS_VALUES, STATUS_ERROR, STATUS_HELLO = 0, 1, 2

#: Most arrays accepted in one reply (the worker sends at most this many).
MAX_VALUES = 64
#: Largest reply accepted: a 16x supersampled 256x256 G-buffer in float64 is about 25 MiB, so
#: 256 MiB leaves room for several such buffers without letting a student exhaust our memory.
MAX_REPLY_BYTES = 256 << 20
#: Longest error message accepted (the worker truncates to 500 characters; utf-8 can be 4x).
MAX_MESSAGE_BYTES = 4096
#: Most dimensions accepted for a returned array.
MAX_NDIM = 8
#: dtype kinds accepted: bool, signed int, unsigned int, float.
NUMERIC_KINDS = "biuf"

_REPLY_HEAD = struct.Struct("<QBI")  # request id, status, count


class ProtocolError(Exception):
    """Bytes on the results pipe that the genuine worker would never send (forged or broken)."""


@dataclass(frozen=True)
class Reply:
    request_id: int
    status: int
    values: tuple[np.ndarray, ...] = ()
    message: str | None = None


def _encode_value(value, blobs, where):
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in NUMERIC_KINDS or value.dtype.fields is not None:
            raise TypeError(f"{where}: expected a numeric array, got dtype {value.dtype}")
        buf = io.BytesIO()
        np.save(buf, value, allow_pickle=False)
        blobs.append(buf.getvalue())
        return {"t": "a", "i": len(blobs) - 1}
    if value is None or isinstance(value, (bool, int, str)):  # bool before float: True is int
        return {"t": "v", "v": value}
    if isinstance(value, float):  # hex keeps every bit, NaN and inf included
        return {"t": "f", "v": value.hex()}
    if isinstance(value, np.generic):
        return _encode_value(np.asarray(value), blobs, where)
    if isinstance(value, (tuple, list)):
        array = np.asarray(value)
        if array.dtype.kind not in NUMERIC_KINDS:
            raise TypeError(f"{where}: expected a tuple/list of numbers, got {value!r:.60}")
        return _encode_value(array, blobs, where)
    raise TypeError(
        f"{where}: expected a numeric array, int, float, bool, str, None or a tuple of numbers, "
        f"got {type(value).__name__}"
    )


def encode_request(request_id: int, op: str, **fields) -> bytes:
    """One request frame. ``fields``: ``module`` for import; ``function, args, kwargs`` for call."""
    blobs: list[bytes] = []
    header = {"id": request_id, "op": op}
    if op == "import":
        header["module"] = fields["module"]
    else:
        header["function"] = fields["function"]
        header["args"] = [
            _encode_value(v, blobs, f"argument {i}") for i, v in enumerate(fields["args"])
        ]
        header["kwargs"] = {
            str(k): _encode_value(v, blobs, f"keyword argument {k!r}")
            for k, v in fields["kwargs"].items()
        }
    header["blobs"] = len(blobs)
    text = json.dumps(header, allow_nan=False).encode()
    parts = [REQUEST_MAGIC, struct.pack("<I", len(text)), text]
    for blob in blobs:
        parts += [struct.pack("<Q", len(blob)), blob]
    return b"".join(parts)


def decode_array(blob: bytes) -> np.ndarray:
    """A ``.npy`` blob as a native-byte-order numeric array; ValueError for anything else."""
    stream = io.BytesIO(blob)
    try:
        version = np.lib.format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
        else:
            raise ValueError(f"unsupported .npy version {version}")
    except ValueError:
        raise
    except Exception as exc:  # malformed header text: report, never propagate odd types
        raise ValueError(f"malformed .npy header ({type(exc).__name__})") from None
    if dtype.kind not in NUMERIC_KINDS or dtype.fields is not None or dtype.subdtype is not None:
        raise ValueError(f"dtype {dtype} is not numeric")
    if len(shape) > MAX_NDIM:
        raise ValueError(f"{len(shape)} dimensions (at most {MAX_NDIM})")
    count = math.prod(shape)
    if count * dtype.itemsize != len(blob) - stream.tell():
        raise ValueError("array data length does not match its header")
    stream.seek(0)
    array = np.load(stream, allow_pickle=False)
    if type(array) is not np.ndarray or array.dtype != dtype or array.shape != tuple(shape):
        raise ValueError("array does not match its header")
    if not array.dtype.isnative:
        array = array.astype(array.dtype.newbyteorder("="))
    return array


class ReplyReader:
    """Incremental parser for the results pipe: feed bytes, take complete replies.

    Lengths are checked as soon as their field arrives, so a hostile writer cannot make the
    grader buffer more than :data:`MAX_REPLY_BYTES` of one reply.
    """

    def __init__(self) -> None:
        self.buffer = bytearray()

    def feed(self, data: bytes) -> None:
        self.buffer += data
        self._check_partial()

    def _check_partial(self) -> None:
        buf = self.buffer
        if len(buf) >= 4 and buf[:4] != REPLY_MAGIC:
            raise ProtocolError("bad frame magic on the results pipe")
        if len(buf) > MAX_REPLY_BYTES + 4096:
            raise ProtocolError("reply larger than the cap")
        if len(buf) >= 4 + _REPLY_HEAD.size:
            _, status, count = _REPLY_HEAD.unpack_from(buf, 4)
            if status not in (STATUS_VALUES, STATUS_ERROR, STATUS_HELLO):
                raise ProtocolError(f"unknown reply status {status}")
            if count > MAX_VALUES or (status == STATUS_ERROR and count != 1) or (
                status == STATUS_HELLO and count != 0
            ):
                raise ProtocolError("reply value count out of range")

    def take(self) -> Reply | None:
        """The next complete reply (removed from the buffer), or None when incomplete."""
        buf = self.buffer
        pos = 4 + _REPLY_HEAD.size
        if len(buf) < pos:
            return None
        request_id, status, count = _REPLY_HEAD.unpack_from(buf, 4)
        blobs = []
        total = 0
        for _ in range(count):
            width = 4 if status == STATUS_ERROR else 8
            if len(buf) < pos + width:
                return None
            (size,) = struct.unpack_from("<I" if width == 4 else "<Q", buf, pos)
            total += size
            if status == STATUS_ERROR and size > MAX_MESSAGE_BYTES:
                raise ProtocolError("error message longer than the cap")
            if total > MAX_REPLY_BYTES:
                raise ProtocolError("reply larger than the cap")
            pos += width
            if len(buf) < pos + size:
                return None
            blobs.append(bytes(buf[pos : pos + size]))
            pos += size
        del buf[:pos]
        if status == STATUS_ERROR:
            return Reply(request_id, status, message=blobs[0].decode("utf-8", "replace"))
        values = []
        for index, blob in enumerate(blobs):
            try:
                values.append(decode_array(blob))
            except ValueError as exc:
                raise ProtocolError(f"value {index}: {exc}") from None
        return Reply(request_id, status, values=tuple(values))
