"""The sandbox worker: the one process in which student code runs.

Run by path as ``python -I -S -B worker.py CONFIG_JSON`` by :mod:`autograder.sandbox.runner`,
never imported by the grader. It is self-contained on purpose (standard library and NumPy only):
nothing of ``autograder`` must be importable, or even present, where student code runs.

Order of events, all before any student code runs:

1. drop from root to the run's private uid (root-started runs only), set no-new-privileges,
   close the file system with the grader's Landlock rules when the config carries them
   (``autograder/sandbox/landlock.py``; a failure ends the worker here), load the grader's
   seccomp filter when the config carries one (raw BPF built by
   ``autograder/sandbox/seccomp.py``; a failure to load it ends the worker here) and set the
   resource limits (``RLIMIT_NPROC`` last, since it counts per uid);
2. import NumPy from the site-packages directory named in the config, *before* the student's
   folder goes on ``sys.path`` (a student ``numpy.py`` cannot replace the worker's NumPy);
3. send a hello frame, then serve requests one at a time: ``import`` (module name), then ``call``
   (function name and arguments), each answered by exactly one reply frame.

Wire format (little endian; the grader's parser is :mod:`autograder.sandbox.protocol`)::

    request  = b"LLQ1" u32 header_len  header_json  { u64 blob_len  npy_bytes }*
    reply    = b"LLR2" u64 request_id  u8 status  u32 count  u32 warnings  payload
      status 0 (values): count x { u64 len  npy_bytes }      (np.save, allow_pickle=False)
      status 1 (error) : count = 1, { u32 len  utf-8 one-line message }
      status 2 (hello) : count = 0
    warnings: how many Python warnings (NumPy's RuntimeWarnings included) the call raised.

A call request carries ``max_reply_bytes``, the payload cap of that call: a larger return value
is refused here with a one-line error (the grader enforces the cap on its side as well).

Warnings are recorded per call with ``warnings.catch_warnings(record=True)`` and the
``"always"`` filter, then written to stderr (once per distinct warning) as Python would have
shown them; NumPy's error state is left as it is (its defaults warn on divide, overflow and
invalid). A warning the student's code filters away itself (``np.errstate``, ``np.seterr``,
``warnings.simplefilter("ignore")``) is not counted: it is hidden from the student too.

Student code runs in this very process, so it can read every variable here, write to the
results descriptor and replace these functions. Nothing here is a secret: the grader sends only
inputs, expects exactly one reply per request, and validates every byte it receives.
"""

import io
import json
import os
import re  # json imports it too
import resource
import struct
import sys
import warnings

REQUEST_MAGIC = b"LLQ1"
REPLY_MAGIC = b"LLR2"
STATUS_VALUES, STATUS_ERROR, STATUS_HELLO = 0, 1, 2
#: Longest error message sent back; the grader shows it to the student as one line.
MAX_MESSAGE_CHARS = 500
#: Most arrays one call may return (a tuple return gives one array per element).
MAX_VALUES = 64
#: dtype kinds that count as numeric: bool, signed, unsigned, float.
NUMERIC_KINDS = "biuf"


def _read_exact(fd, n):
    chunks = []
    while n > 0:
        chunk = os.read(fd, min(n, 1 << 20))
        if not chunk:
            raise EOFError("request pipe closed")
        chunks.append(chunk)
        n -= len(chunk)
    return b"".join(chunks)


def _write_all(fd, data):
    view = memoryview(data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _one_line(text):
    text = " ".join(str(text).split())
    return text if len(text) <= MAX_MESSAGE_CHARS else text[: MAX_MESSAGE_CHARS - 3] + "..."


#: The submission's folder; frames of files there are the student's own (set by main).
_STUDENT_DIR = [None]
#: Most of the student's own frames named in one error message (innermost last).
MAX_STUDENT_FRAMES = 3


def _student_frames(exc):
    """`` at diffuse.py line 12, in lambert: return n / 0`` for the innermost frames of the
    traceback that are in the student's own files (never the worker's or NumPy's)."""
    folder = _STUDENT_DIR[0]
    if folder is None or isinstance(exc, SyntaxError):  # a SyntaxError names its line itself
        return ""
    import linecache
    import traceback

    try:
        frames = [f for f in traceback.extract_tb(exc.__traceback__)
                  if not f.filename.startswith("<")  # <frozen importlib._bootstrap>
                  and os.path.dirname(os.path.realpath(f.filename)) == folder]
        parts = []
        for f in frames[-MAX_STUDENT_FRAMES:]:
            code = (f.line or linecache.getline(f.filename, f.lineno) or "").strip()
            parts.append(f"{os.path.basename(f.filename)} line {f.lineno}, in {f.name}"
                         + (f": {code}" if code else ""))
    except BaseException:  # a hostile traceback; the message stands without it
        return ""
    return f" (at {'; called from '.join(reversed(parts))})" if parts else ""


def _describe(exc):
    try:
        name = type(exc).__name__
        detail = str(exc)
    except BaseException:  # a hostile __str__; keep the worker alive
        return "exception (unprintable)"
    return _one_line((f"{name}: {detail}" if detail else name) + _student_frames(exc))


def _send(fd, request_id, status, blobs, warned=0):
    warned = min(max(int(warned), 0), 0xFFFFFFFF)
    parts = [REPLY_MAGIC, struct.pack("<QBII", request_id, status, len(blobs), warned)]
    for blob in blobs:
        if status == STATUS_ERROR:
            parts.append(struct.pack("<I", len(blob)))
        else:
            parts.append(struct.pack("<Q", len(blob)))
        parts.append(blob)
    _write_all(fd, b"".join(parts))


def _send_error(fd, request_id, message, warned=0):
    _send(fd, request_id, STATUS_ERROR, [_one_line(message).encode("utf-8", "replace")], warned)


def _show_warnings(caught):
    """Write the call's distinct warnings to stderr, as Python's default filter would have."""
    seen = set()
    for item in caught:
        try:
            key = (str(item.message), item.category, item.filename, item.lineno)
            if key in seen:
                continue
            seen.add(key)
            os.write(2, warnings.formatwarning(item.message, item.category, item.filename,
                                               item.lineno).encode("utf-8", "replace"))
        except BaseException:  # a hostile warning object; the count stands
            continue


_LIBC = []


def _libc():
    """The C library through ctypes, loaded once (a fork-server zygote loads it before it
    forks, so no module run pays for it)."""
    if not _LIBC:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_void_p, ctypes.c_ulong,
                               ctypes.c_ulong]
        libc.syscall.restype = ctypes.c_long
        _LIBC.append(libc)
    return _LIBC[0]


def _apply_limits(config):
    uid = config.get("uid")
    if uid is not None:
        os.setgroups([])
        os.setresgid(uid, uid, uid)
        os.setresuid(uid, uid, uid)
    try:  # no setuid binary or file capability can raise privileges again
        _libc().prctl(38, 1, None, 0, 0)  # PR_SET_NO_NEW_PRIVS
    except (OSError, AttributeError):
        pass
    if config.get("landlock"):
        _install_landlock(config["landlock"], config.get("landlock_fd"))
    if config.get("seccomp"):
        _install_seccomp(bytes.fromhex(config["seccomp"]))
    for name, value in config.get("rlimits", {}).items():
        limit = getattr(resource, name)
        soft, hard = (value, value) if isinstance(value, int) else value
        resource.setrlimit(limit, (soft, hard))


#: Landlock's file-system rights (ABI 1, then REFER from 2, TRUNCATE from 3), TCP rights (ABI 4)
#: and scopes (ABI 6: abstract unix sockets, signals).
_LL_EXECUTE, _LL_WRITE_FILE, _LL_READ_FILE, _LL_READ_DIR = 1, 2, 4, 8
_LL_ABI1_FS = (1 << 13) - 1
_LL_REFER, _LL_TRUNCATE = 1 << 13, 1 << 14
_LL_NET_ALL = 1 | 2  # BIND_TCP, CONNECT_TCP
_LL_SCOPE_ALL = 1 | 2  # ABSTRACT_UNIX_SOCKET, SIGNAL


def _landlock_ruleset(rules, per_run=True):
    """A Landlock ruleset (its descriptor) holding the grader's ``rules`` (the grader's side
    is autograder/sandbox/landlock.py): read ``read`` (and the devices), list ``list``, write
    only ``write``; with ABI 4 no TCP, with ABI 6 no abstract unix socket and no signal
    outside this run. ``per_run=False`` leaves out what differs per module run (the writable
    /tmp, /proc/self), for a fork-server zygote that builds the rest once."""
    import ctypes

    libc = _libc()
    abi = int(rules["abi"])
    handled = _LL_ABI1_FS | (_LL_REFER if abi >= 2 else 0) | (_LL_TRUNCATE if abi >= 3 else 0)
    values = [handled]
    if abi >= 4:
        values.append(_LL_NET_ALL)
    if abi >= 6:
        values.append(_LL_SCOPE_ALL)
    attr = struct.pack(f"<{len(values)}Q", *values)
    buf = ctypes.create_string_buffer(attr, len(attr))
    ruleset = libc.syscall(ctypes.c_long(444), buf, ctypes.c_size_t(len(attr)),
                           ctypes.c_uint32(0))
    if ruleset < 0:
        raise OSError(ctypes.get_errno(), "landlock_create_ruleset failed")
    read = _LL_EXECUTE | _LL_READ_FILE | _LL_READ_DIR
    write_file = _LL_WRITE_FILE | (_LL_TRUNCATE if abi >= 3 else 0)
    grants = ([(p, read) for p in rules.get("read", ())]
              + [(p, _LL_READ_DIR) for p in rules.get("list", ())]
              + [(p, _LL_READ_FILE) for p in rules.get("devices_ro", ())]
              + [(p, _LL_READ_FILE | write_file) for p in rules.get("devices_rw", ())])
    try:
        _landlock_grant(ruleset, rules, _landlock_run_grants(rules) if per_run else grants)
        if per_run:
            _landlock_grant(ruleset, rules, grants)
    except BaseException:
        os.close(ruleset)
        raise
    return ruleset


def _landlock_run_grants(rules):
    """What differs per module run: the writable /tmp and the worker's own /proc/self."""
    abi = int(rules["abi"])
    handled = _LL_ABI1_FS | (_LL_REFER if abi >= 2 else 0) | (_LL_TRUNCATE if abi >= 3 else 0)
    return ([(p, handled) for p in rules.get("write", ())]
            + [("/proc/self", _LL_READ_FILE | _LL_READ_DIR)])


def _landlock_grant(ruleset, rules, grants):
    import ctypes
    import stat

    libc = _libc()
    truncate = _LL_TRUNCATE if int(rules["abi"]) >= 3 else 0
    for path, rights in grants:
        try:
            fd = os.open(path, os.O_PATH | os.O_CLOEXEC)
        except OSError:
            continue  # gone since the grader listed it: nothing to grant
        try:
            if not stat.S_ISDIR(os.fstat(fd).st_mode):
                rights &= _LL_EXECUTE | _LL_WRITE_FILE | _LL_READ_FILE | truncate
            rule = struct.pack("<Qi", rights, fd)
            rbuf = ctypes.create_string_buffer(rule, len(rule))
            if libc.syscall(ctypes.c_long(445), ctypes.c_int(ruleset), ctypes.c_int(1),
                            rbuf, ctypes.c_uint32(0)) != 0:
                raise OSError(ctypes.get_errno(), f"landlock_add_rule {path!r} failed")
        finally:
            os.close(fd)


def _install_landlock(rules, ruleset=None):
    """Restrict this process and all it starts to ``rules``; ``ruleset``: the descriptor of
    one a zygote built without the per-run grants, which are added here. Any failure raises:
    the worker exits before student code runs."""
    import ctypes

    libc = _libc()
    if ruleset is None:
        ruleset = _landlock_ruleset(rules)
    else:
        _landlock_grant(ruleset, rules, _landlock_run_grants(rules))
    try:
        if libc.prctl(38, 1, None, 0, 0) != 0:  # PR_SET_NO_NEW_PRIVS, required
            raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS) failed")
        if libc.syscall(ctypes.c_long(446), ctypes.c_int(ruleset), ctypes.c_uint32(0)) != 0:
            raise OSError(ctypes.get_errno(), "landlock_restrict_self failed")
    finally:
        os.close(ruleset)


def _install_seccomp(program):
    """Load the grader's seccomp filter (raw BPF, see autograder/sandbox/seccomp.py).

    No-new-privileges first (the kernel requires it of an unprivileged process); any failure
    raises, so the worker exits before student code runs rather than running it unfiltered.
    """
    import ctypes

    class FProg(ctypes.Structure):
        _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_void_p)]

    buf = ctypes.create_string_buffer(program, len(program))
    prog = FProg(len(program) // 8, ctypes.cast(buf, ctypes.c_void_p))
    libc = _libc()
    if libc.prctl(38, 1, None, 0, 0) != 0:  # PR_SET_NO_NEW_PRIVS
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_NO_NEW_PRIVS) failed")
    if libc.prctl(22, 2, ctypes.byref(prog), 0, 0) != 0:  # PR_SET_SECCOMP, MODE_FILTER
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_SECCOMP) failed")


#: The header ``np.save`` writes for a numeric array in format 1.0, exactly (what the grader
#: sends; the grader's reader of replies, ``protocol._canonical_header``, knows formats 1 and 2).
_NPY_MAGIC = b"\x93NUMPY\x01\x00"
_NPY_HEADER = re.compile(rb"\{'descr': '([<>|][biuf][0-9]{1,2})', "
                         rb"'fortran_order': (False|True), 'shape': \(([0-9, ]*)\), \} *\n\Z")


def _load_array(blob, np):
    """An array the grader sent, as ``np.load`` gives it (dtype, shape, memory order, owned
    and writable), read without evaluating the header's text: NumPy's reader parses it with
    ``ast.literal_eval``, 40 us an array, where a module run decodes a few hundred. Any other
    header goes to ``np.load``."""
    if blob[:8] == _NPY_MAGIC and len(blob) >= 10:
        (size,) = struct.unpack_from("<H", blob, 8)
        match = _NPY_HEADER.match(blob, 10, 10 + size)
        if match is not None:
            descr, fortran, dims = match.groups()
            shape = tuple(int(d) for d in dims.split(b",") if d.strip())
            dtype = np.dtype(descr.decode("ascii"))
            count = 1
            for d in shape:
                count *= d
            if count * dtype.itemsize == len(blob) - 10 - size:
                flat = np.frombuffer(blob, dtype=dtype, count=count, offset=10 + size)
                order = "F" if fortran == b"True" else "C"
                return flat.reshape(shape, order=order).copy(order="K")
    return np.load(io.BytesIO(blob), allow_pickle=False)


def _decode_args(header, blobs, np):
    def value(spec):
        if spec["t"] == "a":
            return _load_array(blobs[spec["i"]], np)
        if spec["t"] == "f":
            return float.fromhex(spec["v"])
        return spec["v"]

    args = tuple(value(spec) for spec in header.get("args", []))
    kwargs = {key: value(spec) for key, spec in header.get("kwargs", {}).items()}
    return args, kwargs


#: Deepest nesting of lists/tuples accepted inside one returned value.
MAX_NESTING = 32


def _items(value):
    """The elements of a list/tuple (or subclass) read from its storage, not its methods."""
    base = tuple if issubclass(type(value), tuple) else list
    return tuple(base.__iter__(value))


def _plain(value, np, depth=0):
    """Whether ``value`` is made only of numbers, NumPy scalars/arrays and lists/tuples.

    Uses ``type()`` (which an object cannot fake, unlike ``__class__``) and never calls the
    value's own methods, so a hostile ``__len__``/``__getitem__``/``__array__`` is not run.
    """
    kind = type(value)
    if kind in (bool, int, float) or issubclass(kind, (np.generic, np.ndarray)):
        return True
    if issubclass(kind, (list, tuple)) and depth < MAX_NESTING:
        return all(_plain(item, np, depth + 1) for item in _items(value))
    return False


def _too_large(size, max_bytes, reason):
    because = f" ({reason})" if reason else ""
    return (f"the return value holds at least {size} bytes; this call accepts at most "
            f"{max_bytes}{because}")


def _to_blobs(result, np, max_bytes=None, reason=""):
    """The return value as .npy blobs, or a one-line reason why it is not numeric or is over
    ``max_bytes`` payload bytes (checked on the array sizes before anything is serialised)."""
    # A tuple is several return values (Python's convention: project -> xy, depth, w); a list
    # is one array-like (a correct normalize may well return v.tolist()).
    items = _items(result) if issubclass(type(result), tuple) else (result,)
    if len(items) > MAX_VALUES:
        return None, f"returned {len(items)} values; at most {MAX_VALUES} are accepted"
    blobs = []
    size = 0
    for index, item in enumerate(items):
        where = f"value {index}" if len(items) > 1 else "the return value"
        name = type(item).__name__
        if not _plain(item, np):
            return None, f"{where} ({name}) is not a numeric array"
        if issubclass(type(item), (list, tuple)):
            item = [*_items(item)]
        try:
            array = np.asarray(item)  # an ndarray subclass becomes a plain view of its data
        except BaseException as exc:
            return None, f"{where} ({name}) is not array-like: {_describe(exc)}"
        dtype = array.dtype
        if dtype.kind not in NUMERIC_KINDS or dtype.fields is not None or dtype.subdtype:
            return None, f"{where} ({name}, dtype {dtype}) is not a numeric array"
        size += array.nbytes
        if max_bytes is not None and size > max_bytes:
            return None, _too_large(size, max_bytes, reason)
        buf = io.BytesIO()
        np.lib.format.write_array(buf, array, allow_pickle=False)
        blobs.append(buf.getvalue())
    total = sum(len(blob) for blob in blobs)  # .npy headers included, as the grader counts
    if max_bytes is not None and total > max_bytes:
        return None, _too_large(total, max_bytes, reason)
    return blobs, None


# ---- stand-ins (the grader's side is autograder/sandbox/standin.py) -------------------------
#
# A call header may carry ``stand_in``: ``{"names": ["diffuse.lambert", ...], "ask": bool,
# "known": [{"key": KEY, "values": [blob index, ...], "tuple": bool} or {"key": KEY, "error":
# TEXT}, ...]}``. For that call only, every binding of those functions in the student's own
# modules is replaced by a stand-in that answers from ``known``: the grader's OUTPUTS of its
# correct version for the arguments the student's code passed (never its code). For arguments
# it has no answer for, the reply is a *request*: values ``(STAND_IN_MARK, json, *arguments)``.
# Without ``ask`` that request ends the call (it is the call's result). With ``ask`` it is a
# question: the stand-in then waits for one ``answer`` frame for the same call id (``{"id",
# "op": "answer", "blobs", "answer": {"key", "values": [blob index...], "tuple"} or {"key",
# "error"}}``) and the student's code goes on with it; a grader that will not answer (a name
# it does not stand in, too many questions) keeps the request as the call's result and ends
# the worker. The key is a checksum of the name and the arguments' dtypes, shapes and bytes,
# made here alone (the grader only echoes it).

STAND_IN_MARK = b"LLSTANDIN1"


class _StandInMissing(BaseException):
    """Raised by a stand-in without an answer (BaseException: student ``except Exception``
    clauses let it through)."""


def _stand_in_key(name, arrays, np):
    parts = [name]
    for label, array in arrays:
        data = np.frombuffer(np.ascontiguousarray(array).tobytes(), np.uint8).astype(np.uint64)
        weights = np.arange(1, data.size + 1, dtype=np.uint64) % np.uint64(65521) + np.uint64(1)
        parts.append(f"{label}:{array.dtype.str}:{array.shape}:{int(data.sum())}:"
                     f"{int((data * weights).sum())}")
    return "|".join(parts)


def _stand_in_modules():
    folder = _STUDENT_DIR[0]
    out = []
    for mod in list(sys.modules.values()):
        space = getattr(mod, "__dict__", None)
        path = space.get("__file__") if type(space) is dict else None
        if isinstance(path, str) and os.path.dirname(os.path.realpath(path)) == folder:
            out.append(space)
    return out


def _known_entry(entry, blobs, np):
    if "error" in entry:
        return ("error", str(entry["error"]))
    values = [_load_array(blobs[i], np) for i in entry["values"]]
    return ("values", values, bool(entry.get("tuple")))


def _install_stand_ins(spec, blobs, np, asked, undo, ask=None):
    """Bind the stand-ins of ``spec``, recording each replaced binding in ``undo`` as it goes
    (so that a failure halfway is undone too). A stand-in without an answer calls ``ask(name,
    key, arrays)`` for one (None: no answer will come); without ``ask``, or with no answer,
    ``asked`` collects the request and the call ends."""
    known = {}
    for entry in spec.get("known", []):
        known[entry["key"]] = _known_entry(entry, blobs, np)

    def make(name):
        def stand_in(*args, **kwargs):
            arrays = []
            for label, item in [(str(i), a) for i, a in enumerate(args)] + sorted(kwargs.items()):
                if not _plain(item, np):
                    raise TypeError(f"{name} was given a {type(item).__name__}; the grader's "
                                    f"version of it takes numbers and arrays only")
                kind = type(item)
                if issubclass(kind, (list, tuple)):
                    item = [*_items(item)]
                # how the grader hands it back: a Python number, a NumPy scalar or an array
                label += ":py" if kind in (bool, int, float) else (
                    ":np" if issubclass(kind, np.generic) else "")
                arrays.append((label, np.asarray(item)))
            key = _stand_in_key(name, arrays, np)
            answer = known.get(key)
            if answer is None and ask is not None:
                answer = ask(name, key, arrays)
                if answer is not None:
                    known[key] = answer
            if answer is None:
                if not asked:
                    asked.append((name, key, arrays))
                raise _StandInMissing(name)
            if answer[0] == "error":
                raise ValueError(answer[1])
            values = [v.copy() for v in answer[1]]
            return tuple(values) if answer[2] else values[0]

        stand_in.__name__ = name.rpartition(".")[2]
        return stand_in

    spaces = _stand_in_modules()
    for name in spec.get("names", []):
        module, _, function = name.rpartition(".")
        owner = sys.modules.get(module)
        space = getattr(owner, "__dict__", None)
        if type(space) is not dict or not any(space is s for s in spaces):
            continue  # not one of the student's modules, or not imported: nothing to replace
        original = space.get(function)
        if original is None:
            continue
        proxy = make(name)
        for s in spaces:
            for key, value in list(s.items()):
                if value is original:
                    undo.append((s, key, value))
                    s[key] = proxy


def _read_frame(req_fd):
    """One request frame: (header, blobs), None for a frame without the magic; EOFError once
    the pipe closes."""
    head = _read_exact(req_fd, 8)
    if head[:4] != REQUEST_MAGIC:
        return None
    (header_len,) = struct.unpack("<I", head[4:])
    header = json.loads(_read_exact(req_fd, header_len))
    blobs = []
    for _ in range(header.get("blobs", 0)):
        (size,) = struct.unpack("<Q", _read_exact(req_fd, 8))
        blobs.append(_read_exact(req_fd, size))
    return header, blobs


def _read_answer(req_fd, request_id, np):
    """The grader's answer to a stand-in's question (see above); a closed pipe or any other
    frame ends the worker: the grader does not answer, and nothing else may come."""
    try:
        frame = _read_frame(req_fd)
    except EOFError:
        os._exit(0)
    if frame is None or frame[0].get("op") != "answer" or frame[0].get("id") != request_id:
        os._exit(3)
    header, blobs = frame
    return _known_entry(header["answer"], blobs, np)


def _stand_in_request(asked, np):
    name, key, arrays = asked[0]
    head = json.dumps({"name": name, "key": key, "labels": [label for label, _ in arrays]})
    return (np.frombuffer(STAND_IN_MARK, np.uint8).copy(),
            np.frombuffer(head.encode(), np.uint8).copy(), *[a for _, a in arrays])


def main(argv):
    config = json.loads(argv[1])
    if config.get("zygote"):
        return _zygote(config)
    req_fd, res_fd = config["req"], config["res"]
    _apply_limits(config)
    sys.dont_write_bytecode = True
    sys.path.append(config["site"])

    import numpy as np

    sys.path.insert(0, config["path"])
    _STUDENT_DIR[0] = os.path.realpath(config["path"])
    return _serve(req_fd, res_fd, np)


def _serve(req_fd, res_fd, np):
    """Say hello, then answer requests one at a time until the request pipe closes."""
    import importlib

    _send(res_fd, 0, STATUS_HELLO, [])
    module = None
    while True:
        try:
            frame = _read_frame(req_fd)
        except EOFError:
            return 0
        if frame is None:
            return 3
        header, blobs = frame
        request_id = header["id"]
        if header["op"] == "import":
            try:
                module = importlib.import_module(header["module"])
            except BaseException as exc:  # SystemExit and KeyboardInterrupt too
                _send_error(res_fd, request_id, _describe(exc))
                module = None
                continue
            _send(res_fd, request_id, STATUS_VALUES, [])
            continue
        if module is None:
            _send_error(res_fd, request_id, "module is not imported")
            continue
        caught = []
        asked, undo = [], []

        def ask(name, key, arrays, request_id=request_id, header=header):
            out, problem = _to_blobs(_stand_in_request([(name, key, arrays)], np),
                                     np, header.get("max_reply_bytes"))
            if problem is not None:
                return None
            _send(res_fd, request_id, STATUS_VALUES, out)
            return _read_answer(req_fd, request_id, np)

        try:
            function = getattr(module, header["function"])
            if not callable(function):
                raise TypeError(f"{header['function']} is not a function")
            args, kwargs = _decode_args(header, blobs, np)
            try:
                if header.get("stand_in"):
                    _install_stand_ins(header["stand_in"], blobs, np, asked, undo,
                                       ask if header["stand_in"].get("ask") else None)
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    result = function(*args, **kwargs)
            except _StandInMissing:
                result = None
            finally:
                for space, key, value in reversed(undo):
                    space[key] = value
                _show_warnings(caught)
            if asked:
                result = _stand_in_request(asked, np)
            out, problem = _to_blobs(result, np, header.get("max_reply_bytes"),
                                     header.get("cap_reason", ""))
        except BaseException as exc:
            if asked:  # the student's code turned the stand-in's question into another error
                out, problem = _to_blobs(_stand_in_request(asked, np), np,
                                         header.get("max_reply_bytes"))
                if problem is None:
                    _send(res_fd, request_id, STATUS_VALUES, out, len(caught))
                    continue
            _send_error(res_fd, request_id, _describe(exc), len(caught))
            continue
        if problem is not None:
            _send_error(res_fd, request_id, problem, len(caught))
        else:
            _send(res_fd, request_id, STATUS_VALUES, out, len(caught))


# ---- fork-server mode (the grader's side is autograder/sandbox/forkserver.py) --------------
#
# One bubblewrap sandbox (per submission, or per grading thread for a class) runs this file
# as the *zygote*: it imports NumPy once and never runs student code. For every module run it
# forks, on request, a fresh process tree:
#
#   zygote ── W  (pid 1 of a new pid namespace: the zygote unshares CLONE_NEWPID for its next
#             child alone and sets its own namespace back right after the fork). First, as
#             trusted code: new mount and IPC namespaces, a fresh private /tmp and its /proc;
#             it tells the zygote these are made and the grader it is ready (the kernel adds
#             its host pid, SO_PASSCRED), and waits until the grader has moved it into the
#             run's cgroup and sent the run's limits and uid (the grader asks for the next
#             run's tree while the current one works, so a tree is ready before its run is
#             known). Then, as the module's worker: own session, rlimits, private uid, no new
#             privileges, seccomp, and the ordinary request loop (_serve).
#
# One process per run: a fork and an exit of the zygote's NumPy-sized image is what a run
# costs most, and an init of its own (a second fork, which did nothing but reap) doubled it.
# The zygote reaps W as W ends (SIGCHLD wakes its loop) and writes W's wait status to the
# grader's status pipe; killing W (SIGKILL from the zygote, which has CAP_KILL for it) ends
# every process of that module run at once, as killing bubblewrap's pid 1 does for a sandbox
# of its own, and W's orphans are W's own (they are re-parented to the namespace's init).
# Nothing survives from one module run to the next: new pid, IPC (SysV, POSIX queues) and
# mount namespaces, a new /tmp, a new uid.

_CLONE_NEWNS, _CLONE_NEWIPC, _CLONE_NEWPID = 0x00020000, 0x08000000, 0x20000000
_MS_NOSUID, _MS_NODEV, _MS_NOEXEC, _MS_REC, _MS_PRIVATE = 2, 4, 8, 1 << 14, 1 << 18
_PR_SET_CHILD_SUBREAPER = 36


def _checked(result, libc, what):
    if result != 0:
        import ctypes

        raise OSError(ctypes.get_errno(), f"{what} failed")


def _mount(libc, source, target, fstype, flags, data=None):
    _checked(libc.mount(source, target, fstype, flags, data), libc, f"mount {target!r}")


#: Standard modules the zygote imports before forking (see _zygote).
_ZYGOTE_PRELOAD = ("importlib", "typing", "math", "dataclasses", "functools", "itertools",
                   "collections", "enum", "numbers")


def _zygote(config):
    import array
    import ctypes
    import select
    import signal
    import socket
    import traceback  # noqa: F401 - a module run's failure report, imported once

    sys.dont_write_bytecode = True
    sys.path.append(config["site"])
    import numpy as np

    # What every module run's _serve imports, and the standard modules student code commonly
    # does (loaded here once, from the trusted interpreter, instead of in every module run).
    # Before the submission goes on the path: a student's typing.py must never run here.
    for name in _ZYGOTE_PRELOAD:
        __import__(name)
    libc = ctypes.CDLL(None, use_errno=True)
    libc.mount.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_ulong,
                           ctypes.c_char_p]
    _checked(libc.prctl(_PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0), libc, "PR_SET_CHILD_SUBREAPER")
    _libc()  # loaded once, for every module run's prctl and keyctl
    if config.get("landlock"):  # the rules every module run shares, built once
        config["landlock_fd"] = _landlock_ruleset(config["landlock"], per_run=False)
    # From here on the zygote and the inits it forks import nothing (every module they use is
    # loaded above); only the module workers import, from the submission first.
    sys.path.insert(0, config["path"])
    _STUDENT_DIR[0] = os.path.realpath(config["path"])
    config["pid_ns_fd"] = os.open("/proc/self/ns/pid", os.O_RDONLY | os.O_CLOEXEC)
    ctl = socket.socket(fileno=config["ctl"])
    #: run id -> [its worker's pid, the zygote's end of its status pipe (None once written)]
    inits = {}
    # A worker that ends by itself (an exit, a crash, a limit) is reaped as it ends and its
    # wait status goes to the grader: SIGCHLD wakes the loop through this pipe.
    wake_r, wake_w = os.pipe2(os.O_NONBLOCK | os.O_CLOEXEC)
    signal.signal(signal.SIGCHLD, _no_op)
    signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
    waiting = select.poll()
    waiting.register(ctl.fileno(), select.POLLIN)
    waiting.register(wake_r, select.POLLIN)
    ctl.send(json.dumps({"hello": os.getpid()}).encode())
    while True:
        ready = {fd for fd, _ in waiting.poll()}
        if wake_r in ready:
            try:
                os.read(wake_r, 4096)
            except BlockingIOError:
                pass
            _report_exits(inits)
        if ctl.fileno() not in ready:
            continue
        msg, ancdata, _, _ = ctl.recvmsg(1 << 16, socket.CMSG_SPACE(8 * 4))
        if not msg:
            return 0
        fds = array.array("i")
        for level, kind, data in ancdata:
            if level == socket.SOL_SOCKET and kind == socket.SCM_RIGHTS:
                fds.frombytes(data[:len(data) - len(data) % fds.itemsize])
        request = json.loads(msg)
        if request["op"] == "fork" and len(fds) == 5:
            error = _fork_module(ctl, request, list(fds), libc, np, config, inits)
            if error:
                ctl.send(json.dumps({"id": request["id"], "error": error}).encode())
        elif request["op"] == "kill":
            for fd in fds:
                os.close(fd)
            entry = inits.pop(request["id"], None)
            if entry is not None:
                pid, status_w = entry
                if status_w is not None:  # not reaped yet
                    os.close(status_w)
                    try:
                        os.kill(pid, 9)  # CAP_KILL: the worker runs under the run's uid
                    except ProcessLookupError:
                        pass
                    os.waitpid(pid, 0)  # returns once every process of its namespace is gone
            ctl.send(json.dumps({"id": request["id"], "killed": True}).encode())
        else:
            for fd in fds:
                os.close(fd)
            ctl.send(json.dumps({"id": request.get("id"), "error": "bad request"}).encode())


def _no_op(signum, frame):
    """SIGCHLD's handler in the zygote: the signal only wakes its loop (set_wakeup_fd)."""


def _report_exits(inits):
    """Reap every module worker that has ended and write its wait status to the grader."""
    for entry in inits.values():
        pid, status_w = entry
        if status_w is None:
            continue
        try:
            done, status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:  # reaped already: nothing to tell
            done, status = pid, None
        if done:
            try:
                if status is not None:
                    os.write(status_w, struct.pack("<i", status))
            except OSError:  # the grader has closed its end: the run is over
                pass
            os.close(status_w)
            entry[1] = None


def _fork_module(ctl, request, fds, libc, np, config, inits):
    """Fork W, the module's worker, as pid 1 of a new pid namespace; it makes its own mount
    and IPC namespaces and tells the zygote it did. The error text, or None.

    ``unshare(CLONE_NEWPID)`` moves no process: it makes the zygote's *next* child pid 1 of a
    new namespace, and ``setns`` to the zygote's own namespace right after the fork makes its
    later children its own again (without it, every later fork would land in this run's
    namespace, so the zygote exits where it fails). The zygote keeps its end of the status
    pipe: W's wait status is written when W ends (:func:`_report_exits`)."""
    req_r, res_w, out_w, status_w, go_r = fds
    r, w = os.pipe()
    try:
        _checked(libc.unshare(_CLONE_NEWPID), libc, "unshare")
        pid = os.fork()
    except BaseException as exc:  # noqa: BLE001 - reported by the zygote
        for fd in (r, w, *fds):
            os.close(fd)
        return f"could not fork a module process: {type(exc).__name__}: {exc}"
    if pid == 0:
        os.close(r)
        _module_init(ctl, request, fds, libc, np, config, w)
    if libc.setns(config["pid_ns_fd"], _CLONE_NEWPID) != 0:
        os._exit(71)
    os.close(w)
    for fd in (req_r, res_w, out_w, go_r):
        os.close(fd)
    text = os.read(r, 4096).decode("utf-8", "replace")  # W's namespaces are made
    os.close(r)
    if text != "ok":
        os.close(status_w)
        try:
            os.kill(pid, 9)
        except ProcessLookupError:
            pass
        os.waitpid(pid, 0)
        return f"could not fork a module process: {text[1:] or 'no answer'}"
    inits[request["id"]] = [pid, status_w]
    return None


def _module_init(ctl, request, fds, libc, np, config, made_w):
    """W before the run's limits: pid 1 of the module's pid namespace, still trusted code
    (its namespaces, then the wait for its run). Never returns: it becomes the module's
    worker (:func:`_module_process`)."""
    import signal

    req_r, res_w, out_w, status_w, go_r = fds
    try:
        signal.set_wakeup_fd(-1)  # the zygote's SIGCHLD wake-up is not this process's
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        try:
            _checked(libc.unshare(_CLONE_NEWNS | _CLONE_NEWIPC), libc, "unshare")
            _mount(libc, None, b"/", None, _MS_REC | _MS_PRIVATE)
            tmp = (f"size={config['tmp_bytes']},nr_inodes={config['tmp_inodes']},"
                   "mode=1777").encode()
            _mount(libc, b"tmpfs", b"/tmp", b"tmpfs", _MS_NOSUID | _MS_NODEV, tmp)
            _mount(libc, b"proc", b"/proc", b"proc", _MS_NOSUID | _MS_NODEV | _MS_NOEXEC)
            os.close(config["pid_ns_fd"])
        except BaseException as exc:  # noqa: BLE001 - reported by the zygote
            os.write(made_w, f"!{type(exc).__name__}: {exc}".encode())
            os._exit(1)
        os.write(made_w, b"ok")
        os.close(made_w)
        ctl.send(json.dumps({"id": request["id"], "ready": True}).encode())
        ctl.close()
        # The grader has put this process in the run's cgroup and sends the run's limits and
        # uid (this tree may have been forked before its run was known), then closes the pipe.
        go = b""
        while len(go) <= 1 << 16:
            chunk = os.read(go_r, 1 << 16)
            if not chunk:
                break
            go += chunk
        os.close(go_r)
        if not go:  # the run was given up
            os._exit(1)
        request = {**request, **json.loads(go)}
    except BaseException:  # noqa: BLE001 - no ready message: the grader reports it
        os._exit(1)
    _module_process(request, req_r, res_w, out_w, status_w, np, config)


def _module_process(request, req_r, res_w, out_w, status_w, np, config):
    """W as the module's worker: its session, limits, uid and filters, then the requests.
    Never returns.

    Being its namespace's init, W ignores the signals sent from inside the namespace whose
    action it left at the default: a self-sent ``SIGTERM`` or ``SIGKILL`` is lost (the code
    goes on), ``abort`` ends in ``SIGSEGV`` instead of ``SIGABRT``, where a worker of its own
    sandbox would die of them; a fault, the kernel's SIGKILL and the grader's kill end it as
    before. ``SIGXCPU`` is one of them, so the CPU limit is the hard one, a SIGKILL at the
    same second (the grader names it: ``forkserver.ForkedWorker.exit_text``)."""
    code = 70
    try:
        os.setsid()
        os.dup2(out_w, 1)
        os.dup2(out_w, 2)
        keep = {0, 1, 2, req_r, res_w, config.get("landlock_fd")}
        for name in os.listdir("/proc/self/fd"):
            if int(name) not in keep:
                try:
                    os.close(int(name))
                except OSError:
                    pass
        limits = request["limits"]
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        resource.setrlimit(resource.RLIMIT_CPU, (limits["cpu_s"], limits["cpu_s"]))
        resource.setrlimit(resource.RLIMIT_AS, (limits["memory_bytes"],) * 2)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limits["file_bytes"],) * 2)
        if config.get("keyctl") is not None:  # a fresh, empty session keyring of its own
            import ctypes

            libc = _libc()
            if libc.syscall(config["keyctl"], 1, None, 0, 0, 0) < 0:  # JOIN_SESSION_KEYRING
                raise OSError(ctypes.get_errno(), "keyctl(KEYCTL_JOIN_SESSION_KEYRING) failed")
        if len(os.listdir("/proc/self/task")) != 1:
            raise RuntimeError("the module process must be single-threaded (seccomp)")
        _apply_limits({**request["config"], "seccomp": config.get("seccomp"),
                       "landlock": config.get("landlock"),
                       "landlock_fd": config.get("landlock_fd")})
        code = _serve(req_r, res_w, np)
    except BaseException:  # noqa: BLE001 - the traceback goes to the output pipe
        import traceback

        traceback.print_exc()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:  # noqa: BLE001
        pass
    os._exit(code if isinstance(code, int) else 70)

if __name__ == "__main__":
    sys.exit(main(sys.argv))
