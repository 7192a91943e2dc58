"""Files written the same way everywhere: atomic writes, deterministic zips, PNG bytes."""

from __future__ import annotations

import io
import os
import stat
import tempfile
import zipfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np

#: A fixed timestamp and permissions, so that a zip of the same files is the same bytes.
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
ZIP_FILE_MODE = 0o644
ZIP_EXEC_MODE = 0o755


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


#: permissions of written files: what a plain ``open()`` would give (mkstemp makes them 0600)
FILE_MODE = 0o666 & ~_umask()


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and ``os.replace``,
    so a reader (or a run killed mid-write) sees the old file or the new one, never a part."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def remove_stale_temporaries(folder: Path) -> int:
    """Delete the temporary files that :func:`write_bytes_atomic` leaves when a process is
    killed between writing and renaming (``.NAME.XXXX.tmp``) anywhere under ``folder``;
    return how many. Call it only where no other writer is at work."""
    removed = 0
    for path in Path(folder).rglob(".*.tmp"):
        if path.is_file() and not path.is_symlink():
            path.unlink(missing_ok=True)
            removed += 1
    return removed


def write_text_atomic(path: Path, text: str) -> None:
    """:func:`write_bytes_atomic` of ``text`` in UTF-8."""
    write_bytes_atomic(path, text.encode("utf-8"))


def deterministic_zip(files: Iterable[tuple[str, bytes]], top: str | None = None, *,
                      executables: Iterable[str] = ()) -> bytes:
    """A zip of ``files`` (under ``top/`` when given): entries sorted by name, a fixed time,
    fixed compression and mode 0644 (0755 for the names in ``executables``)."""
    executables = set(executables)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as archive:
        for name, data in sorted(files):
            mode = ZIP_EXEC_MODE if name in executables else ZIP_FILE_MODE
            info = zipfile.ZipInfo(f"{top}/{name}" if top else name, date_time=ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # unix, so that the permission bits below are honoured
            info.external_attr = (stat.S_IFREG | mode) << 16
            archive.writestr(info, data, compresslevel=9)
    return buf.getvalue()


def png_bytes(image, *, compress_level: int = 9) -> bytes:
    """PNG of an srgb8 ``(H, W, 3)`` uint8 image, with no metadata (the same pixels give the
    same bytes). ``compress_level`` is zlib's 0-9: 9 for files kept (renders), Pillow's
    default 6 for the many per-student images of a grading run."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8), "RGB").save(
        buffer, format="PNG", optimize=False, compress_level=compress_level)
    return buffer.getvalue()
