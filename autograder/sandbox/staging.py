"""Staging: the private, read-only copy of a submission that a worker imports from."""

from __future__ import annotations

import os
import stat
from pathlib import Path

#: Caps on the private copy of a submission (intake already keeps only six small modules).
MAX_COPY_BYTES = 32 << 20
MAX_COPY_FILES = 1000
MAX_COPY_DEPTH = 4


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

