"""Staging: the private, read-only copy of a submission that a worker imports from."""

from __future__ import annotations

import importlib.util
import marshal
import os
import stat
import struct
import sys
from pathlib import Path

#: Caps on the private copy of a submission (intake already keeps only six small modules).
MAX_COPY_BYTES = 32 << 20
MAX_COPY_FILES = 1000
MAX_COPY_DEPTH = 4
#: Largest module :func:`precompile` compiles in the grader (intake's cap on a file).
MAX_PRECOMPILE_BYTES = 1 << 20


def _copy_tree(src: Path, dst: Path, budget: list[int], depth: int = 0) -> None:
    """Copy regular files and directories only (no symlinks, devices, fifos; no __pycache__)."""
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


def copy_submission(src: Path, dst: Path) -> str | None:
    if not src.is_dir() or src.is_symlink():
        return f"submission folder {src} does not exist or is not a folder"
    try:
        _copy_tree(src, dst, [MAX_COPY_BYTES, MAX_COPY_FILES])
    except (OSError, ValueError) as exc:
        return f"submission could not be copied: {exc}"
    return None



def precompile(folder: Path, sandbox_path: str) -> list[str]:
    """Write the bytecode of the top-level modules of a private copy (its ``__pycache__``),
    so that every module run forked for the submission loads it instead of compiling the
    source again (the worker never writes bytecode itself: ``python -B``).

    Compiling reads the source and never runs it; the grader parses every module anyway for
    the import scan. The files are the timestamp-checked ``.pyc`` of PEP 552 for this
    interpreter, read-only like the sources: the import system uses one only while the
    source's size and mtime match it and the interpreter is this one, and compiles the source
    otherwise. A module that does not compile (a syntax error, a null byte...) or is larger
    than :data:`MAX_PRECOMPILE_BYTES` gets no file: the worker's import compiles it (and
    reports what is wrong) as it always did. ``sandbox_path`` is where the folder
    appears inside the sandbox (the code's file names). Returns the modules written.
    """
    if sys.implementation.cache_tag is None:  # pragma: no cover - no bytecode cache here
        return []
    written = []
    cache = folder / "__pycache__"
    for path in sorted(folder.glob("*.py")):
        try:
            info = path.stat()
            if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_PRECOMPILE_BYTES:
                continue  # a huge module is compiled by the worker, under its own limits
            code = compile(path.read_bytes(), f"{sandbox_path}/{path.name}", "exec",
                           dont_inherit=True, optimize=0)
            data = importlib.util.MAGIC_NUMBER + struct.pack(
                "<III", 0, int(info.st_mtime) & 0xFFFFFFFF, info.st_size & 0xFFFFFFFF
            ) + marshal.dumps(code)
            if not cache.is_dir():
                cache.mkdir(mode=0o755)
            # the name the worker's import looks for (no -O, no PYTHONPYCACHEPREFIX: -I)
            target = cache / f"{path.stem}.{sys.implementation.cache_tag}.pyc"
            target.write_bytes(data)
            target.chmod(0o444)
        except (SyntaxError, ValueError, OverflowError, RecursionError, MemoryError, OSError):
            continue
        written.append(path.stem)
    return written
