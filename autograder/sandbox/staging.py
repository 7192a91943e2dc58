"""Staging: the private, read-only copy of a submission that a worker imports from."""

from __future__ import annotations

import os
import select
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

#: Caps on the private copy of a submission (intake already keeps only six small modules).
MAX_COPY_BYTES = 32 << 20
MAX_COPY_FILES = 1000
MAX_COPY_DEPTH = 4
#: Largest module :func:`precompile` compiles in the grader (intake's cap on a file).
MAX_PRECOMPILE_BYTES = 1 << 20


def _copy_tree(src: Path, dst: Path, budget: list[int], depth: int = 0, *,
               made: bool = False) -> None:
    """Copy regular files and directories only (no symlinks, devices, fifos; no __pycache__).
    ``made``: ``dst`` exists (and is empty)."""
    if not made:
        dst.mkdir(mode=0o755)
    with os.scandir(src) as entries:
        for entry in sorted(entries, key=lambda e: e.name):
            if entry.is_symlink() or entry.name == "__pycache__":
                continue
            if entry.is_dir(follow_symlinks=False):
                if depth + 1 < MAX_COPY_DEPTH:
                    _copy_tree(Path(entry.path), dst / entry.name, budget, depth + 1)
                continue
            if not entry.is_file(follow_symlinks=False):
                continue
            budget[1] -= 1
            if budget[1] < 0:
                raise ValueError(f"more than {MAX_COPY_FILES} files")
            fd = os.open(entry.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
            try:
                info = os.fstat(fd)
                if not stat.S_ISREG(info.st_mode):
                    continue
                budget[0] -= info.st_size
                if budget[0] < 0:
                    raise ValueError(f"more than {MAX_COPY_BYTES} bytes")
                with os.fdopen(os.dup(fd), "rb") as reader:
                    data = reader.read(info.st_size + 1)
                if len(data) > info.st_size:
                    raise ValueError(f"{entry.name} grew while being copied")
            finally:
                os.close(fd)
            target = dst / entry.name
            target.write_bytes(data)
            target.chmod(0o444)


def copy_submission(src: Path, dst: Path, *, into: bool = False) -> str | None:
    """Copy the submission folder ``src`` to ``dst`` (made here; with ``into``, an empty
    folder that exists); the reason when it cannot be copied, else None."""
    if not src.is_dir() or src.is_symlink():
        return f"submission folder {src} does not exist or is not a folder"
    try:
        _copy_tree(src, dst, [MAX_COPY_BYTES, MAX_COPY_FILES], made=into)
    except (OSError, ValueError) as exc:
        return f"submission could not be copied: {exc}"
    return None


def empty_folder(folder: Path) -> None:
    """Remove everything inside ``folder`` (a private copy: the grader's own files, at most
    :data:`MAX_COPY_DEPTH` deep), keeping the folder itself (its inode: a sandbox binds it).
    Raises OSError when something cannot be removed."""
    with os.scandir(folder) as entries:
        for entry in list(entries):
            if entry.is_dir(follow_symlinks=False):
                shutil.rmtree(entry.path)
            else:
                os.unlink(entry.path)


#: Limits of the compiler process of :func:`precompile`: the source is hostile, and a file
#: far under intake's cap can make compile() take minutes and gigabytes (closures of many
#: cells nested many times); past these the process is killed and the worker's own import
#: compiles what is left, under the run's limits.
PRECOMPILE_CPU_S = 2
PRECOMPILE_MEMORY_BYTES = 1 << 30
PRECOMPILE_FILE_BYTES = 16 << 20
PRECOMPILE_TIMEOUT_S = 20.0

#: The compiler process (``python -I -S -B -c``: standard library only). Each module's
#: ``.pyc`` is written to a temporary name and renamed, so a process killed midway leaves only
#: whole files. Warnings are errors: a module that warns while compiling (a SyntaxWarning)
#: gets no file, so that the worker compiles it and the student sees the warning as before.
_COMPILER = """
import resource, sys
cpu, memory, file_bytes = (int(v) for v in sys.argv[4:7])
resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
resource.setrlimit(resource.RLIMIT_FSIZE, (file_bytes, file_bytes))
resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
import importlib.util, marshal, os, stat, struct, warnings
folder, sandbox_path, max_bytes = sys.argv[1], sys.argv[2], int(sys.argv[3])
warnings.simplefilter("error")
cache = os.path.join(folder, "__pycache__")
for name in sorted(os.listdir(folder)):
    path = os.path.join(folder, name)
    if not name.endswith(".py"):
        continue
    try:
        info = os.stat(path, follow_symlinks=False)
        if not stat.S_ISREG(info.st_mode) or info.st_size > max_bytes:
            continue
        with open(path, "rb") as fh:
            source = fh.read()
        code = compile(source, sandbox_path + "/" + name, "exec", dont_inherit=True,
                       optimize=0)
        data = importlib.util.MAGIC_NUMBER + struct.pack(
            "<III", 0, int(info.st_mtime) & 0xFFFFFFFF, info.st_size & 0xFFFFFFFF
        ) + marshal.dumps(code)
        if not os.path.isdir(cache):
            os.mkdir(cache, 0o755)
        target = os.path.join(cache, name[:-3] + "." + sys.implementation.cache_tag + ".pyc")
        with open(target + ".part", "wb") as fh:
            fh.write(data)
        os.chmod(target + ".part", 0o444)
        os.replace(target + ".part", target)
    except Exception:
        continue
"""


def precompile(folder: Path, sandbox_path: str) -> list[str]:
    """Write the bytecode of the top-level modules of a private copy (its ``__pycache__``),
    so that every module run forked for the submission loads it instead of compiling the
    source again (the worker never writes bytecode itself: ``python -B``).

    Compiling reads the source and never runs it, but the source is hostile, so it is done in
    a process of its own with CPU, memory and file-size limits (:data:`PRECOMPILE_CPU_S`
    ...), never in the grader. The files are the timestamp-checked ``.pyc`` of PEP 552 for
    this interpreter, read-only like the sources: the import system uses one only while the
    source's size and mtime match it and the interpreter is this one, and compiles the source
    otherwise. A module that does not compile (a syntax error, a null byte, a warning, the
    limits...) or is larger than :data:`MAX_PRECOMPILE_BYTES` gets no file: the worker's
    import compiles it (and reports what is wrong) as it always did. ``sandbox_path`` is where
    the folder appears inside the sandbox (the code's file names). Returns the modules
    written.
    """
    return start_precompile(folder, sandbox_path).wait()


class Precompiling:
    """The compiler process of :func:`precompile`, started; :meth:`wait` ends it (at
    :data:`PRECOMPILE_TIMEOUT_S` from its start at the latest) and returns the modules
    written. The fork server starts its sandbox meanwhile: nothing there reads the copy's
    bytecode before the first module run, which starts after :meth:`wait`."""

    def __init__(self, folder: Path, sandbox_path: str) -> None:
        self.folder = Path(folder)
        self.started = time.monotonic()
        self.proc: subprocess.Popen | None = None
        if sys.implementation.cache_tag is None:  # pragma: no cover - no bytecode cache here
            return
        try:
            self.proc = subprocess.Popen(
                # the limits are set by the process itself before it reads a source (no
                # preexec_fn: the grader is not forked, the interpreter is spawned)
                [sys.executable, "-I", "-S", "-B", "-c", _COMPILER, str(folder), sandbox_path,
                 str(MAX_PRECOMPILE_BYTES), str(PRECOMPILE_CPU_S), str(PRECOMPILE_MEMORY_BYTES),
                 str(PRECOMPILE_FILE_BYTES)], stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                env={"PATH": "/usr/bin:/bin", "LC_ALL": "C.UTF-8"})
        except OSError:
            self.proc = None

    def wait(self) -> list[str]:
        if self.proc is not None:
            left = PRECOMPILE_TIMEOUT_S - (time.monotonic() - self.started)
            try:
                _wait_exit(self.proc, max(left, 0.0))
            except subprocess.TimeoutExpired:
                self.proc.kill()  # what it wrote before it was stopped is whole and stays
                self.proc.wait()
            self.proc = None
        if sys.implementation.cache_tag is None:  # pragma: no cover
            return []
        return sorted(path.name.split(".")[0]
                      for path in (self.folder / "__pycache__").glob("*.pyc"))


def _wait_exit(proc: subprocess.Popen, timeout: float) -> None:
    """``proc.wait(timeout)``, woken by the exit itself (a pidfd) where the kernel has them:
    Popen's own wait polls with sleeps that double up to 50 ms, which a short compile
    would spend waiting; raises :class:`subprocess.TimeoutExpired` as ``wait`` does."""
    try:
        fd = os.pidfd_open(proc.pid)
    except (AttributeError, OSError):  # no pidfd here, or the process is already reaped
        proc.wait(timeout=timeout)
        return
    try:
        waiting = select.poll()  # not select(): a descriptor past 1023 is fine
        waiting.register(fd, select.POLLIN)
        if not waiting.poll(timeout * 1000):
            raise subprocess.TimeoutExpired(proc.args, timeout)
    finally:
        os.close(fd)
    proc.wait()


def start_precompile(folder: Path, sandbox_path: str) -> Precompiling:
    """:func:`precompile`, started in the background."""
    return Precompiling(folder, sandbox_path)

