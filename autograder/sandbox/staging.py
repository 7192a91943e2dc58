"""Staging: the private, read-only copy of a submission that a worker imports from."""

from __future__ import annotations

import json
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

#: What compiles one folder, in the compiler process and in a compile server's child
#: (standard library only). Each module's ``.pyc`` is written to a temporary name and renamed,
#: so a process killed midway leaves only whole files. Warnings are errors: a module that warns
#: while compiling (a SyntaxWarning) gets no file, so that the worker compiles it and the
#: student sees the warning as before.
_COMPILE = """
def compile_folder(folder, sandbox_path, max_bytes):
    import importlib.util, marshal, os, stat, struct, sys, warnings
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
            tag = sys.implementation.cache_tag
            target = os.path.join(cache, name[:-3] + "." + tag + ".pyc")
            with open(target + ".part", "wb") as fh:
                fh.write(data)
            os.chmod(target + ".part", 0o444)
            os.replace(target + ".part", target)
        except Exception:
            continue


def limit(cpu, memory, file_bytes):
    import resource
    resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    resource.setrlimit(resource.RLIMIT_FSIZE, (file_bytes, file_bytes))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
"""

#: The compiler process (``python -I -S -B -c``): the limits first, then one folder.
_COMPILER = _COMPILE + """
import sys
limit(*(int(v) for v in sys.argv[4:7]))
compile_folder(sys.argv[1], sys.argv[2], int(sys.argv[3]))
"""

#: A compile server (``python -I -S -B -c``): one JSON request a line on stdin, ``[folder,
#: sandbox path, max bytes, cpu, memory, file bytes, timeout]``; each folder is compiled in a
#: fork of it that sets the limits first, killed (through its pidfd) at the timeout; one line
#: back when it has ended. The server itself never compiles, so a source that crashes or hangs
#: the compiler costs that child alone.
_SERVER = _COMPILE + """
import json, os, select, signal, sys
for line in sys.stdin:
    folder, sandbox_path, max_bytes, cpu, memory, file_bytes, timeout = json.loads(line)
    pid = os.fork()
    if pid == 0:
        try:
            limit(cpu, memory, file_bytes)
            compile_folder(folder, sandbox_path, max_bytes)
        finally:
            os._exit(0)
    fd = os.pidfd_open(pid)
    waiting = select.poll()
    waiting.register(fd, select.POLLIN)
    if not waiting.poll(timeout * 1000):
        signal.pidfd_send_signal(fd, signal.SIGKILL)
    os.close(fd)
    os.waitpid(pid, 0)
    sys.stdout.write("done\\n")
    sys.stdout.flush()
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

    def __init__(self, folder: Path, sandbox_path: str, *,
                 server: CompileServer | None = None) -> None:
        self.folder = Path(folder)
        self.sandbox_path = sandbox_path
        self.started = time.monotonic()
        self.proc: subprocess.Popen | None = None
        #: the compile server whose child compiles the folder (it answers once it has ended)
        self.server = server
        if sys.implementation.cache_tag is None or server is not None:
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
        if self.server is not None:
            server, self.server = self.server, None
            # the server kills its child at PRECOMPILE_TIMEOUT_S: a server that has not
            # answered a little after is closed, and the folder compiled the old way
            left = PRECOMPILE_TIMEOUT_S + 5.0 - (time.monotonic() - self.started)
            if not server._answer(left):
                server.close()
                again = Precompiling(self.folder, self.sandbox_path)
                self.started, self.proc = again.started, again.proc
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


def start_precompile(folder: Path, sandbox_path: str,
                     server: CompileServer | None = None) -> Precompiling:
    """:func:`precompile`, started in the background (in a fork of ``server`` where it is
    running, else in a compiler process of its own)."""
    if server is not None and server.alive():
        return server.start(folder, sandbox_path)
    return Precompiling(folder, sandbox_path)


class CompileServer:
    """A compile server (:data:`_SERVER`) kept for the submissions of one grading thread, one
    after another: one interpreter start (about 16 ms of CPU, more than the compile of a
    submission) for all of them, each submission compiled in a fork of it with the same
    limits as a compiler process of its own. A fork server keeps one; :meth:`close` ends it.
    Where it cannot start or stops answering, :func:`start_precompile` starts a compiler
    process per submission as before."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None
        if sys.implementation.cache_tag is None or not hasattr(os, "pidfd_open"):
            return  # pragma: no cover - no bytecode cache, or no pidfd for the timeout
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-I", "-S", "-B", "-c", _SERVER], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                env={"PATH": "/usr/bin:/bin", "LC_ALL": "C.UTF-8"})
        except OSError:
            self.proc = None

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def start(self, folder: Path, sandbox_path: str) -> Precompiling:
        request = [str(folder), sandbox_path, MAX_PRECOMPILE_BYTES, PRECOMPILE_CPU_S,
                   PRECOMPILE_MEMORY_BYTES, PRECOMPILE_FILE_BYTES, PRECOMPILE_TIMEOUT_S]
        try:
            self.proc.stdin.write((json.dumps(request) + "\n").encode())
            self.proc.stdin.flush()
        except (OSError, ValueError):  # gone: a compiler process of its own
            self.close()
            return Precompiling(folder, sandbox_path)
        return Precompiling(folder, sandbox_path, server=self)

    def _answer(self, timeout: float) -> bool:
        """Whether the server said its child has ended within ``timeout`` seconds."""
        waiting = select.poll()
        waiting.register(self.proc.stdout.fileno(), select.POLLIN)
        if not waiting.poll(max(timeout, 0.0) * 1000):
            return False
        return self.proc.stdout.readline() == b"done\n"

    def close(self) -> None:
        if self.proc is not None:
            self.proc.kill()  # its child, if one is compiling, ends at its own limits
            self.proc.wait()
            for pipe in (self.proc.stdin, self.proc.stdout):
                try:
                    pipe.close()
                except OSError:
                    pass
            self.proc = None

