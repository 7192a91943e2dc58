"""Turn what students hand in (a folder or a .zip) into clean flat folders of the six modules.

Only files named like the exercise modules (``color.py`` ... ``pipeline.py``) are kept, found at
the top level or nested one folder deep (a zipped folder). Everything is refused with a one-line
:class:`IntakeError` rather than repaired: paths escaping the archive ('..', absolute, drive
letters), symlinks pointing outside, encrypted entries, archives with too many entries or that
would expand past the size limit (zip bombs), and student ids outside a safe character set.
Nothing from a submission is executed here; :mod:`autograder.sandbox` runs it later.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
import zipfile
from pathlib import Path, PurePosixPath

from autograder import MODULES

#: Largest module file accepted: a full solution is ~10 KiB, so 1 MiB is generous.
MAX_FILE_BYTES = 1 << 20
#: Largest total expansion of an archive (what ``infolist`` declares and what is read).
MAX_ARCHIVE_BYTES = 64 << 20
#: Most entries in an archive (a notebook folder with images stays far below).
MAX_ARCHIVE_ENTRIES = 2000
#: Student ids: letters, digits, dot, dash, underscore; 1-64 characters; no leading dot or dash.
# The first character is a letter, digit or underscore: never '.', and never '-' (an id such as
# "-2+3" would read as an option on a command line and as a formula in a spreadsheet).
STUDENT_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,63}\Z")
MODULE_FILES = tuple(f"{name}.py" for name in MODULES)
#: Folders that archivers add and that never hold a submission.
IGNORED_DIRS = ("__MACOSX",)


class IntakeError(ValueError):
    """A submission that cannot be accepted; the message is one line naming it."""


def _id_problem(name: str) -> str | None:
    """Why ``name`` is not an acceptable student id (None when it is)."""
    if STUDENT_ID.match(name):
        return None
    return (f"student id must be 1-64 of A-Z a-z 0-9 . _ - (not starting with '.' or '-'), "
            f"got {name!r}")


def _id_of(path: Path) -> str:
    return path.stem if path.suffix.lower() == ".zip" else path.name


def student_id(path: Path) -> str:
    """The id for a submission folder or zip: its name without ``.zip``, validated."""
    path = Path(path)
    name = _id_of(path)
    problem = _id_problem(name)
    if problem is not None:
        raise IntakeError(f"{path.name!r}: {problem}")
    return name


#: One entry of a submissions folder that is not graded: (entry name, one-line reason).
Rejected = tuple[str, str]


def discover(submissions_dir: Path) -> tuple[list[tuple[str, Path]], list[Rejected]]:
    """Every submission in ``submissions_dir`` (folders and .zip files), sorted by student id.

    Returns
    -------
    accepted : list of (student_id, path)
        Sorted by student id.
    rejected : list of (entry name, reason)
        Sorted by entry name; the reason is one line and does not repeat the name. An entry is
        rejected for a symlink pointing outside the folder or an unsafe name; when two entries
        give one id (``amy/`` and ``amy.zip``) both are rejected, since neither can be chosen
        safely.

    Hidden entries (starting with '.') and plain files other than .zip are ignored (a
    submissions folder often holds a README or a roster). Raises IntakeError only when
    ``submissions_dir`` itself is not a folder.
    """
    root = Path(submissions_dir)
    if not root.is_dir():
        raise IntakeError(f"submissions folder {root} does not exist or is not a folder")
    real_root = root.resolve()
    found: dict[str, list[Path]] = {}
    rejected: list[Rejected] = []
    for entry in sorted(root.iterdir()):
        if entry.name.startswith("."):
            continue
        if entry.is_symlink() and not _inside(entry.resolve(), real_root):
            rejected.append((entry.name, f"symlink pointing outside {root}"))
            continue
        is_zip = entry.is_file() and entry.suffix.lower() == ".zip"
        if not (entry.is_dir() or is_zip):
            continue
        problem = _id_problem(_id_of(entry))
        if problem is not None:
            rejected.append((entry.name, problem))
            continue
        found.setdefault(_id_of(entry), []).append(entry)
    accepted = []
    for sid, entries in sorted(found.items()):
        if len(entries) == 1:
            accepted.append((sid, entries[0]))
            continue
        names = ", ".join(e.name for e in entries)
        rejected += [(e.name, f"two submissions for student {sid!r} ({names})")
                     for e in entries]
    return accepted, sorted(rejected)


def prepare_submission(path: Path, workdir: Path, *, name: str | None = None) -> Path:
    """Copy the module files of one submission into ``workdir / <student id>``; return it.

    Parameters
    ----------
    path : Path
        A submission folder or ``.zip``; modules at the top level or one folder deep.
    workdir : Path
        Where the clean folder is created (it must not exist yet inside ``workdir``).
    name : str, optional
        The folder name to use instead of the student id (``lightlab check`` takes in a
        student's own working folder, whose name is not an id).

    Returns
    -------
    Path
        A flat folder holding only regular ``<module>.py`` files (at least one).

    Raises
    ------
    IntakeError
        Path traversal, symlinks pointing outside, oversize files or archives, too many
        entries, encrypted or unreadable archives, no module file, or an unsafe id.
    """
    path = Path(path)
    files = _module_files(path, named=name is not None)
    dest = Path(workdir) / (name if name is not None else student_id(path))
    dest.mkdir(parents=True, exist_ok=False)
    for name, data in sorted(files.items()):
        (dest / name).write_bytes(data)
    return dest


def _module_files(path: Path, *, named: bool = False) -> dict[str, bytes]:
    """The module files a submission hands in (name -> bytes); IntakeError when refused.
    ``named``: the caller names the copy itself, so the path's name need not be an id."""
    if not named:
        student_id(path)
    if path.is_symlink():
        raise IntakeError(f"{path.name!r}: a submission may not be a symlink")
    if path.is_dir():
        files = _from_folder(path)
    elif path.is_file() and path.suffix.lower() == ".zip":
        files = _from_zip(path)
    else:
        raise IntakeError(f"{path.name!r}: expected a folder or a .zip file")
    if not files:
        expected = ", ".join(MODULE_FILES)
        raise IntakeError(f"{path.name!r}: no module file found (expected {expected})")
    return files


def fingerprint(path: Path) -> str:
    """SHA-256 of what :func:`prepare_submission` would take in (or of its refusal).

    Stored in each results.json, so that a rerun of ``lightlab grade`` regrades a student whose
    modules changed since, and skips one whose modules did not; files that are not graded
    (notebooks, images) do not count.
    """

    digest = hashlib.sha256()
    try:
        files = _module_files(Path(path))
    except IntakeError as exc:
        digest.update(b"refused\0" + str(exc).encode())
    else:
        for name, data in sorted(files.items()):
            digest.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()


def _inside(target: Path, root: Path) -> bool:
    return target == root or root in target.parents


def _pick(candidates: dict[str, dict[str, object]], where: str) -> dict[str, object]:
    """Choose the one location (top level or a single folder) that holds module files."""
    holding = {loc: mods for loc, mods in candidates.items() if mods}
    if not holding:
        return {}
    if "" in holding:
        return holding[""]
    if len(holding) > 1:
        places = ", ".join(sorted(holding))
        raise IntakeError(f"{where}: module files in several folders ({places})")
    return next(iter(holding.values()))


def _from_folder(folder: Path) -> dict[str, bytes]:
    real_root = folder.resolve()
    for current, dirs, names in os.walk(folder):
        for name in dirs + names:
            entry = Path(current) / name
            if entry.is_symlink() and not _inside(entry.resolve(), real_root):
                raise IntakeError(
                    f"{folder.name!r}: {entry.relative_to(folder)} is a symlink pointing outside"
                )
    candidates: dict[str, dict[str, object]] = {"": {}}
    for entry in sorted(folder.iterdir()):
        if entry.is_dir() and not entry.is_symlink() and not entry.name.startswith("."):
            if entry.name not in IGNORED_DIRS:
                candidates[entry.name] = {}
    for loc in candidates:
        base = folder / loc if loc else folder
        for name in MODULE_FILES:
            if (base / name).exists():
                candidates[loc][name] = base / name
    chosen = _pick(candidates, repr(folder.name))
    files = {}
    for name, source in chosen.items():
        fd = os.open(source, os.O_RDONLY | os.O_NONBLOCK)  # symlinks inside were checked above
        try:
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):
                raise IntakeError(f"{folder.name!r}: {name} is not a regular file")
            if info.st_size > MAX_FILE_BYTES:
                raise IntakeError(
                    f"{folder.name!r}: {name} is {info.st_size} bytes (limit {MAX_FILE_BYTES})"
                )
            with os.fdopen(os.dup(fd), "rb") as reader:
                data = reader.read(MAX_FILE_BYTES + 1)
        finally:
            os.close(fd)
        if len(data) > MAX_FILE_BYTES:
            raise IntakeError(f"{folder.name!r}: {name} is over {MAX_FILE_BYTES} bytes")
        files[name] = data
    return files


def _member_path(info: zipfile.ZipInfo, where: str) -> PurePosixPath:
    raw = info.filename
    if "\\" in raw or raw.startswith("/") or re.match(r"[A-Za-z]:", raw) or "\0" in raw:
        raise IntakeError(f"{where}: entry {raw!r} has an absolute or non-portable path")
    parts = PurePosixPath(raw).parts
    if any(part == ".." for part in parts):
        raise IntakeError(f"{where}: entry {raw!r} escapes the archive ('..')")
    return PurePosixPath(*[p for p in parts if p != "."]) if parts else PurePosixPath(".")


def _is_symlink(info: zipfile.ZipInfo) -> bool:
    return info.create_system == 3 and stat.S_ISLNK(info.external_attr >> 16)


def _from_zip(archive: Path) -> dict[str, bytes]:
    where = repr(archive.name)
    try:
        handle = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError) as exc:
        raise IntakeError(f"{where}: not a readable zip archive ({exc})") from None
    with handle:
        infos = handle.infolist()
        if len(infos) > MAX_ARCHIVE_ENTRIES:
            raise IntakeError(f"{where}: {len(infos)} entries (limit {MAX_ARCHIVE_ENTRIES})")
        declared = sum(info.file_size for info in infos)
        if declared > MAX_ARCHIVE_BYTES:
            raise IntakeError(f"{where}: expands to {declared} bytes (limit {MAX_ARCHIVE_BYTES})")
        members: dict[PurePosixPath, zipfile.ZipInfo] = {}
        links: dict[PurePosixPath, PurePosixPath] = {}
        for info in infos:
            member = _member_path(info, where)
            if info.flag_bits & 0x1:
                raise IntakeError(f"{where}: entry {info.filename!r} is encrypted")
            if _is_symlink(info):
                target = handle.read(info)[:4096].decode("utf-8", "replace")
                resolved = _resolve_link(member, target)
                if resolved is None:
                    raise IntakeError(
                        f"{where}: entry {info.filename!r} is a symlink pointing outside "
                        f"({target!r})"
                    )
                links[member] = resolved
                continue
            if not info.is_dir():
                members[member] = info
        candidates: dict[str, dict[str, object]] = {"": {}}
        for member in list(members) + list(links):
            if len(member.parts) > 2 or member.parts[0] in IGNORED_DIRS:
                continue
            loc = member.parts[0] if len(member.parts) == 2 else ""
            if member.name in MODULE_FILES:
                candidates.setdefault(loc, {})[member.name] = member
        chosen = _pick(candidates, where)
        files = {}
        budget = MAX_ARCHIVE_BYTES
        for name, member in chosen.items():
            if member in links:
                member = links[member]
                if member not in members:
                    raise IntakeError(f"{where}: {name} is a symlink to a missing entry")
            info = members[member]
            if info.file_size > MAX_FILE_BYTES:
                raise IntakeError(
                    f"{where}: {name} is {info.file_size} bytes (limit {MAX_FILE_BYTES})"
                )
            try:
                with handle.open(info) as reader:
                    data = reader.read(MAX_FILE_BYTES + 1)
            except (zipfile.BadZipFile, OSError, RuntimeError, NotImplementedError) as exc:
                raise IntakeError(f"{where}: cannot read {info.filename!r} ({exc})") from None
            if len(data) > MAX_FILE_BYTES:
                raise IntakeError(f"{where}: {name} expands past {MAX_FILE_BYTES} bytes")
            budget -= len(data)
            if budget < 0:
                raise IntakeError(f"{where}: expands past {MAX_ARCHIVE_BYTES} bytes")
            files[name] = data
        return files


def _resolve_link(member: PurePosixPath, target: str) -> PurePosixPath | None:
    """The archive path a symlink entry points to, or None when it leaves the archive."""
    if not target or target.startswith("/") or "\\" in target or "\0" in target:
        return None
    parts = list(member.parent.parts)
    for part in PurePosixPath(target).parts:
        if part == "..":
            if not parts:
                return None
            parts.pop()
        elif part != ".":
            parts.append(part)
    return PurePosixPath(*parts) if parts else None
