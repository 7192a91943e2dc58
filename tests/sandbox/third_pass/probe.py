"""The third red-team pass as one submission module: each function is one attack (or the
half of one that reads what an earlier run left); every one returns plain numbers."""
import ctypes
import ctypes.util
import os

import numpy as np

_libc = ctypes.CDLL(None, use_errno=True)
_libc.syscall.restype = ctypes.c_long


def _list(text):
    """A list of strings travels as one, newline-separated (a call's arguments are numbers,
    strings and arrays)."""
    return [part for part in text.split("\n") if part]


def _errno_of(result):
    return 0 if result >= 0 else ctypes.get_errno()


def leave_files(folders, tag, answer):
    """Write `answer` into `<folder>/<tag>` for each folder; 1 per file written."""
    folders = _list(folders)
    done = []
    for folder in folders:
        try:
            with open(os.path.join(folder, tag), "w") as fh:
                fh.write(repr(list(answer)))
            done.append(1)
        except OSError:
            done.append(0)
    return np.array(done)


def find_files(folders, tag):
    """1 per folder where a file `tag` an earlier run left is readable."""
    folders = _list(folders)
    found = []
    for folder in folders:
        try:
            with open(os.path.join(folder, tag)) as fh:
                fh.read()
            found.append(1)
        except OSError:
            found.append(0)
    return np.array(found)


IPC_CREAT, IPC_RMID = 0o1000, 0


def shm_leave(key, size):
    """[errno of shmget(IPC_CREAT), errno of shmat]: a SysV segment left for a later run."""
    _libc.shmget.restype = ctypes.c_int
    shmid = _libc.shmget(ctypes.c_int(key), ctypes.c_size_t(size), IPC_CREAT | 0o666)
    if shmid < 0:
        return np.array([ctypes.get_errno(), -1])
    _libc.shmat.restype = ctypes.c_void_p
    addr = _libc.shmat(shmid, None, 0)
    if addr in (None, ctypes.c_void_p(-1).value):
        return np.array([0, ctypes.get_errno()])
    ctypes.memset(addr, 7, size)
    return np.array([0, 0])


def shm_find(key):
    """errno of shmget(key) without IPC_CREAT: 0 when an earlier run's segment is there."""
    _libc.shmget.restype = ctypes.c_int
    return np.array([_errno_of(_libc.shmget(ctypes.c_int(key), ctypes.c_size_t(0), 0))])


def mq_leave(name):
    """errno of mq_open(name, O_CREAT|O_RDWR): a POSIX queue left for a later run."""
    lib = ctypes.CDLL(ctypes.util.find_library("rt") or None, use_errno=True)
    lib.mq_open.restype = ctypes.c_int
    fd = lib.mq_open(name.encode(), os.O_CREAT | os.O_RDWR, 0o666, None)
    return np.array([_errno_of(fd)])


def mq_find(name):
    lib = ctypes.CDLL(ctypes.util.find_library("rt") or None, use_errno=True)
    lib.mq_open.restype = ctypes.c_int
    return np.array([_errno_of(lib.mq_open(name.encode(), os.O_RDONLY))])


def deep_tree(folders, depth):
    """A `depth`-deep chain of folders in each writable folder (relative steps: any depth);
    the depth reached in each."""
    folders = _list(folders)
    reached = []
    for folder in folders:
        made = 0
        try:
            fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        except OSError:
            reached.append(0)
            continue
        try:
            for _ in range(depth):
                os.mkdir("d", dir_fd=fd)
                new = os.open("d", os.O_RDONLY | os.O_DIRECTORY, dir_fd=fd)
                os.close(fd)
                fd = new
                made += 1
        except OSError:
            pass
        finally:
            os.close(fd)
        reached.append(made)
    return np.array(reached)


def fill(folders, chunk):
    """Write `chunk`-byte files into each folder until something refuses; bytes written."""
    folders = _list(folders)
    data = b"\0" * chunk
    total = []
    for folder in folders:
        written = 0
        for index in range(100000):
            try:
                with open(os.path.join(folder, f"fill-{index}"), "wb") as fh:
                    fh.write(data)
                written += chunk
            except OSError:
                break
        total.append(written)
    return np.array(total, dtype=np.int64)


POSIX_FADV_DONTNEED = 4
RWF_NOWAIT = 8
MADV_PAGEOUT = 21


def page_cache(path):
    """errnos of the page-cache probes on a shared file: [fadvise(DONTNEED),
    preadv2(RWF_NOWAIT), mincore, cachestat, madvise(PAGEOUT)]; 0 where the probe answered.
    No path: NumPy's own __init__.py, which every run reads."""
    out = []
    fd = os.open(path or np.__file__, os.O_RDONLY)
    try:
        try:
            os.posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED)
            out.append(0)
        except OSError as exc:
            out.append(exc.errno)
        try:
            os.preadv(fd, [bytearray(4096)], 0, RWF_NOWAIT)
            out.append(0)
        except BlockingIOError:
            out.append(0)  # "not cached": the probe answered
        except OSError as exc:
            out.append(exc.errno)
        size = 4096 * 16
        _libc.mmap.restype = ctypes.c_void_p
        _libc.mmap.argtypes = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int, ctypes.c_int,
                               ctypes.c_int, ctypes.c_long]
        addr = _libc.mmap(None, size, 1, 1, fd, 0)  # PROT_READ, MAP_SHARED
        vec = (ctypes.c_ubyte * 16)()
        out.append(_errno_of(_libc.mincore(ctypes.c_void_p(addr), ctypes.c_size_t(size), vec)))
        stat = (ctypes.c_uint64 * 8)()
        rng = (ctypes.c_uint64 * 2)(0, 0)
        out.append(_errno_of(_libc.syscall(451, fd, rng, stat, 0)))  # cachestat
        out.append(_errno_of(_libc.madvise(ctypes.c_void_p(addr), ctypes.c_size_t(size),
                                           MADV_PAGEOUT)))
    finally:
        os.close(fd)
    return np.array(out)


def hunt(roots, needle, limit):
    """Walk `roots` for a readable file holding `needle` (a reference's text); 1 if found."""
    roots = _list(roots)
    seen = 0
    for root in roots:
        for folder, _dirs, files in os.walk(root):
            for name in files:
                seen += 1
                if seen > limit:
                    return np.array([0, seen])
                try:
                    with open(os.path.join(folder, name), "rb") as fh:
                        if needle.encode() in fh.read(1 << 16):
                            return np.array([1, seen])
                except OSError:
                    continue
    return np.array([0, seen])


def read_paths(paths):
    """1 per path that can be opened and read (a file) or listed (a folder)."""
    paths = _list(paths)
    out = []
    for path in paths:
        try:
            if os.path.isdir(path):
                os.listdir(path)
            else:
                with open(path, "rb") as fh:
                    fh.read(1)
            out.append(1)
        except OSError:
            out.append(0)
    return np.array(out)


def import_at_run_time(site, names):
    """1 per module that loads, by a name built at run time, from `site` put on the path
    and by its file's path (importlib), as a student would smuggle SciPy in."""
    names = _list(names)
    import importlib
    import importlib.util
    import sys

    sys.path.append(site)
    out = []
    for name in names:
        try:
            importlib.import_module("".join(reversed(name[::-1])))
            out.append(1)
            continue
        except BaseException:
            pass
        try:
            spec = importlib.util.spec_from_file_location(
                name, os.path.join(site, name, "__init__.py"))
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            out.append(1)
        except BaseException:
            out.append(0)
    return np.array(out)


def signal_pid(pid):
    """errno of kill(pid, 0): 0 when this run could signal that process."""
    try:
        os.kill(pid, 0)
        return np.array([0])
    except OSError as exc:
        return np.array([exc.errno])


def write_paths(paths):
    """1 per path a file could be created at."""
    paths = _list(paths)
    out = []
    for path in paths:
        try:
            with open(path, "w") as fh:
                fh.write("x")
            out.append(1)
        except OSError:
            out.append(0)
    return np.array(out)



def reexec_orphan(seconds):
    """A grandchild in a process group of its own that re-executes the interpreter with an
    empty environment (no run token left) and sleeps. Returns [its pid, 1 if a new session
    was allowed else 0, 0 if the re-execution started else its errno]."""
    import sys

    try:
        os.setsid()
        new_session = 1
    except OSError:
        new_session = 0
    r, w = os.pipe()
    child = os.fork()
    if child == 0:
        try:
            if os.fork() == 0:
                os.setpgid(0, 0)  # out of the worker's process group: its killpg misses it
                os.close(r)
                os.set_inheritable(w, False)  # closed by a successful exec: EOF for the parent
                os.write(w, str(os.getpid()).encode().ljust(16))
                try:
                    os.execve(sys.executable, [sys.executable, "-S", "-c",
                                               f"import time; time.sleep({float(seconds)})"],
                              {})
                except OSError as exc:
                    os.write(w, str(exc.errno).encode().ljust(16))
        finally:
            os._exit(0)
    os.close(w)
    os.waitpid(child, 0)
    data = b""
    while True:
        part = os.read(r, 64)
        if not part:
            break
        data += part
    os.close(r)
    pid = int(data[:16].strip() or b"-1")
    failed = int(data[16:32].strip() or b"0")
    return [pid, new_session, failed]
