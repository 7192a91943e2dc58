"""Turn what students hand in (a folder or a .zip) into clean flat folders of the six modules.

Only files named like the exercise modules (``color.py`` ... ``pipeline.py``) are kept, found at
the top level or nested one folder deep (a zipped folder). Everything is refused with a one-line
:class:`IntakeError` rather than repaired: paths escaping the archive ('..', absolute, drive
letters), symlinks pointing outside, encrypted entries, archives with too many entries or that
would expand past the size limit (zip bombs), and student ids outside a safe character set.
Nothing from a submission is executed here; :mod:`autograder.sandbox` runs it later.
"""

from __future__ import annotations

import errno
import hashlib
import os
import re
import stat
import unicodedata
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


def shown(text: str) -> str:
    """``text`` safe to print or write on one line: every character that is not printable
    (newlines, terminal escapes, bidi controls, undecodable bytes) is written as a Python
    escape, so a name can neither forge a line nor move the cursor."""
    out = []
    for char in str(text):
        if char.isprintable():
            out.append(char)
        else:
            out.append(repr(char)[1:-1] if ord(char) < 0xD800 or ord(char) > 0xDFFF
                       else f"\\x{ord(char) - 0xDC00:02x}")  # surrogateescape'd byte
    return "".join(out)


class IntakeError(ValueError):
    """A submission that cannot be accepted; the message is one line naming it (escaped)."""

    def __init__(self, message: str) -> None:
        super().__init__(shown(" ".join(str(message).split())))


def suggested_id(name: str) -> str:
    """A valid id close to ``name``, the same every time: accents dropped (NFKD), every run of
    other characters one ``_``, leading dots and dashes removed, at most 64 characters.
    ``"Alice Smith_12345"`` -> ``"Alice_Smith_12345"``; empty when nothing is left."""
    ascii_name = unicodedata.normalize("NFKD", name).encode("ascii", "ignore").decode()
    cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", ascii_name).lstrip(".-")
    return cleaned[:64]


def _id_problem(name: str) -> str | None:
    """Why ``name`` is not an acceptable student id (None when it is): the rule, and the name
    to rename it to."""
    if STUDENT_ID.match(name):
        return None
    rule = ("a student id is 1-64 letters, digits, '.', '_' or '-', not starting with '.' or "
            f"'-'; got {name!r}")
    better = suggested_id(name)
    if better and STUDENT_ID.match(better):
        return f"{rule}: rename it, e.g. to {better!r}"
    return rule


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


def _classify(root: Path, entry: os.DirEntry) -> str | None:
    """What kind of submission ``entry`` is ("dir", "zip"), None to ignore it; IntakeError
    (one line) to reject it."""
    if entry.is_symlink():
        target = os.path.realpath(entry.path)  # never raises, loops included
        if not _inside(Path(target), Path(os.path.realpath(root))):
            raise IntakeError(f"symlink pointing outside {root}")
        if not os.path.exists(target):
            raise IntakeError("a broken symlink or a symlink loop")
    is_dir = entry.is_dir()  # follows a link that stays inside
    is_zip = not is_dir and entry.is_file() and entry.name.lower().endswith(".zip")
    if is_dir and entry.name.lower().endswith(".zip"):
        raise IntakeError("a folder named like a zip archive: ambiguous, not graded")
    return "dir" if is_dir else "zip" if is_zip else None


def discover(submissions_dir: Path) -> tuple[list[tuple[str, Path]], list[Rejected]]:
    """Every submission in ``submissions_dir`` (folders and .zip files), sorted by student id.

    Returns
    -------
    accepted : list of (student_id, path)
        Sorted by student id.
    rejected : list of (entry name, reason)
        Sorted by entry name (the raw name: print it through :func:`shown`); the reason is one
        line and does not repeat the name. An entry is rejected for a symlink pointing outside
        the folder or nowhere (a loop), an unsafe name, a folder named ``*.zip``, or anything
        that fails while looking at it; when two entries give one id (``amy/`` and
        ``amy.zip``) both are rejected, since neither can be chosen safely.

    Hidden entries (starting with '.') and plain files other than .zip are ignored (a
    submissions folder often holds a README or a roster). Raises IntakeError only when
    ``submissions_dir`` itself is not a readable folder.
    """
    root = Path(submissions_dir)
    if not root.is_dir():
        raise IntakeError(f"submissions folder {root} does not exist or is not a folder")
    try:
        with os.scandir(root) as listing:
            entries = sorted(listing, key=lambda e: e.name)
    except OSError as exc:
        raise IntakeError(f"submissions folder {root} cannot be read ({exc})") from None
    found: dict[str, list[Path]] = {}
    rejected: list[Rejected] = []
    for entry in entries:
        if entry.name.startswith("."):
            continue
        try:
            kind = _classify(root, entry)
        except IntakeError as exc:
            rejected.append((entry.name, str(exc)))
            continue
        except Exception as exc:  # noqa: BLE001 - one odd entry never stops the class
            rejected.append((entry.name, shown(f"cannot be read ({type(exc).__name__}: "
                                               f"{exc})")))
            continue
        if kind is None:
            continue
        path = Path(entry.path)
        problem = _id_problem(_id_of(path))
        if problem is not None:
            rejected.append((entry.name, shown(problem)))
            continue
        found.setdefault(_id_of(path), []).append(path)
    accepted = []
    for sid, paths in sorted(found.items()):
        if len(paths) == 1:
            accepted.append((sid, paths[0]))
            continue
        names = ", ".join(e.name for e in paths)
        rejected += [(e.name, f"two submissions for student {sid!r} ({names})")
                     for e in paths]
    return accepted, sorted(rejected)


def prepare_submission(path: Path, workdir: Path, *, name: str | None = None,
                       assignment: str | None = None) -> Path:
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
    assignment : str, optional
        The folder inside the submission that holds the modules, where it has several
        (``grade --assignment NAME``); by default the top level or the only folder with any.

    Returns
    -------
    Path
        A flat folder holding only regular ``<module>.py`` files (at least one).

    Raises
    ------
    IntakeError
        Path traversal, symlinks pointing outside (or in a loop), oversize files or archives,
        too many entries, encrypted, corrupt or unreadable archives or files, no module file,
        or an unsafe id: anything that fails while reading the submission, in one line.
    """
    path = Path(path)
    files = _module_files(path, named=name is not None, assignment=assignment)
    dest = Path(workdir) / (name if name is not None else student_id(path))
    dest.mkdir(parents=True, exist_ok=False)
    for name, data in sorted(files.items()):
        (dest / name).write_bytes(data)
    return dest


def _module_files(path: Path, *, named: bool = False,
                  assignment: str | None = None) -> dict[str, bytes]:
    """The module files a submission hands in (name -> bytes); IntakeError when refused.
    ``named``: the caller names the copy itself, so the path's name need not be an id.

    Every failure while reading (a corrupt deflate or LZMA stream, a bad CRC, an undecodable
    name, a symlink loop, a device) becomes an IntakeError naming the submission: it costs
    that submission and nothing else."""
    if not named:
        student_id(path)
    where = repr(path.name)
    try:
        files = _read_submission(path, where, assignment)
    except IntakeError:
        raise
    except Exception as exc:  # noqa: BLE001 - a hostile file must never stop the class
        raise IntakeError(f"{where}: could not be read ({type(exc).__name__}: {exc})") from None
    if not files:
        expected = ", ".join(MODULE_FILES)
        notebooks = " (it holds notebooks only: the .py modules are what is graded)" if (
            _has_notebooks(path)) else ""
        raise IntakeError(f"{where}: no module file found (expected {expected}){notebooks}")
    return files


def _has_notebooks(path: Path) -> bool:
    """Whether a submission without modules holds ``.ipynb`` files (top level or one folder
    deep), so the refusal can say what is graded. Never raises."""
    try:
        if path.is_dir():
            return any(p.suffix == ".ipynb" for p in path.iterdir()) or any(
                q.suffix == ".ipynb" for p in path.iterdir()
                if p.is_dir() and not p.is_symlink() for q in p.iterdir())
        with zipfile.ZipFile(path) as archive:
            return any(n.endswith(".ipynb") for n in archive.namelist()[:MAX_ARCHIVE_ENTRIES])
    except Exception:  # noqa: BLE001 - only a nicer message is at stake
        return False


def _read_submission(path: Path, where: str, assignment: str | None) -> dict[str, bytes]:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise IntakeError(f"{where}: a submission may not be a symlink") from None
        raise IntakeError(f"{where}: cannot be opened ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            return _from_folder(fd, where, assignment)
        if stat.S_ISREG(info.st_mode) and path.suffix.lower() == ".zip":
            if info.st_size > MAX_ARCHIVE_BYTES:
                raise IntakeError(f"{where}: the archive is {info.st_size} bytes (limit "
                                  f"{MAX_ARCHIVE_BYTES})")
            with os.fdopen(os.dup(fd), "rb") as handle:
                return _from_zip(handle, where, assignment)
        raise IntakeError(f"{where}: expected a folder or a .zip file")
    finally:
        os.close(fd)


def fingerprint(path: Path, assignment: str | None = None) -> str:
    """SHA-256 of what :func:`prepare_submission` would take in (or of its refusal).

    Stored in each results.json, so that a rerun of ``lightlab grade`` regrades a student whose
    modules changed since, and skips one whose modules did not; files that are not graded
    (notebooks, images) do not count. Never raises for the submission's sake.
    """

    digest = hashlib.sha256()
    try:
        files = _module_files(Path(path), assignment=assignment)
    except IntakeError as exc:
        digest.update(b"refused\0" + str(exc).encode("utf-8", "backslashreplace"))
    else:
        for name, data in sorted(files.items()):
            digest.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
    return digest.hexdigest()


def _inside(target: Path, root: Path) -> bool:
    return target == root or root in target.parents


def _pick(candidates: dict[str, dict[str, object]], where: str,
          assignment: str | None = None) -> dict[str, object]:
    """Choose the one location (top level or a single folder) that holds module files; with
    ``assignment``, the folder of that name (or the top level when there is no such folder)."""
    holding = {loc: mods for loc, mods in candidates.items() if mods}
    if not holding:
        return {}
    places = ", ".join(repr(p) if p else "the top level" for p in sorted(holding))
    if assignment is not None:
        if assignment in holding:
            return holding[assignment]
        if "" in holding:
            return holding[""]
        raise IntakeError(f"{where}: no folder {assignment!r} with module files (they are in "
                          f"{places})")
    if "" in holding:
        return holding[""]
    if len(holding) > 1:
        raise IntakeError(f"{where}: module files in several folders ({places}); choose one "
                          f"with --assignment NAME")
    return next(iter(holding.values()))


# ---- folders: every open is O_NOFOLLOW relative to a directory descriptor ------------------

#: Most directory entries looked at in one submission folder (symlinks are checked in all).
MAX_FOLDER_ENTRIES = 10_000
#: Most symlinks followed (inside the folder) to reach one module file: more is a loop.
MAX_LINK_HOPS = 8
_OPEN_FLAGS = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC


def _lexical(base: tuple[str, ...], target: str) -> tuple[str, ...] | None:
    """The folder-relative path a symlink at ``base/<link>`` names, or None outside."""
    if not target or target.startswith("/") or "\0" in target:
        return None
    parts = list(base)
    for part in target.split("/"):
        if part == "..":
            if not parts:
                return None
            parts.pop()
        elif part not in ("", "."):
            parts.append(part)
    return tuple(parts)


def _check_links(root_fd: int, where: str) -> None:
    """Refuse a folder holding a symlink that points outside it (anywhere in the tree)."""
    todo: list[tuple[str, ...]] = [()]
    seen = 0
    while todo:
        rel = todo.pop()
        try:
            fd = _open_dir(root_fd, rel) if rel else os.dup(root_fd)
        except OSError:
            continue  # unreadable or swapped meanwhile: nothing is read from it
        try:
            with os.scandir(fd) as listing:
                names = [(e.name, e.is_symlink(), e.is_dir(follow_symlinks=False))
                         for e in listing]
        except OSError:
            names = []
        finally:
            os.close(fd)
        for name, is_link, is_dir in names:
            seen += 1
            if seen > MAX_FOLDER_ENTRIES:
                raise IntakeError(f"{where}: more than {MAX_FOLDER_ENTRIES} entries")
            if is_link:
                parent = _open_dir(root_fd, rel) if rel else os.dup(root_fd)
                try:
                    target = os.readlink(name, dir_fd=parent)
                finally:
                    os.close(parent)
                if _lexical(rel, target) is None:
                    shown_path = "/".join((*rel, name))
                    raise IntakeError(f"{where}: {shown_path} is a symlink pointing outside")
            elif is_dir:
                todo.append((*rel, name))


def _open_dir(root_fd: int, rel: tuple[str, ...]) -> int:
    """A descriptor of the folder ``rel`` below ``root_fd``, never through a symlink."""
    fd = os.dup(root_fd)
    for part in rel:
        try:
            nxt = os.open(part, _OPEN_FLAGS | os.O_DIRECTORY, dir_fd=fd)
        finally:
            os.close(fd)
        fd = nxt
    return fd


def _open_inside(root_fd: int, rel: tuple[str, ...], where: str) -> int | None:
    """Open the file at ``rel`` below ``root_fd``; symlinks are resolved here, by the grader,
    and only inside the folder (each component opened with ``O_NOFOLLOW`` relative to its
    parent's descriptor), so a link swapped in meanwhile can only name a file inside.
    Returns None when there is no such file."""
    shown_path = "/".join(rel)
    for _ in range(MAX_LINK_HOPS + 1):
        fd = os.dup(root_fd)
        try:
            for index, part in enumerate(rel):
                last = index == len(rel) - 1
                try:
                    if last:  # never open a device or a fifo, not even to fstat it
                        mode = os.stat(part, dir_fd=fd, follow_symlinks=False).st_mode
                        if not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
                            raise IntakeError(f"{where}: {shown_path} is not a regular file")
                    nxt = os.open(part, _OPEN_FLAGS | (0 if last else os.O_DIRECTORY),
                                  dir_fd=fd)
                except OSError as exc:
                    if exc.errno not in (errno.ELOOP, errno.ENOTDIR):
                        if exc.errno == errno.ENOENT:
                            return None
                        raise
                    try:
                        target = os.readlink(part, dir_fd=fd)
                    except OSError:
                        if exc.errno == errno.ENOTDIR:
                            return None
                        raise exc from None
                    resolved = _lexical(rel[:index], target)
                    if resolved is None:
                        raise IntakeError(f"{where}: {shown_path} is a symlink pointing "
                                          "outside") from None
                    rel = (*resolved, *rel[index + 1:])
                    break
                os.close(fd)
                fd = nxt
                if last:
                    result, fd = fd, -1
                    return result
            else:
                return None
        finally:
            if fd >= 0:
                os.close(fd)
    raise IntakeError(f"{where}: {shown_path}: too many levels of symlinks (a loop)")


def _from_folder(root_fd: int, where: str, assignment: str | None) -> dict[str, bytes]:
    _check_links(root_fd, where)
    with os.scandir(root_fd) as listing:
        subdirs = sorted(e.name for e in listing
                         if e.is_dir(follow_symlinks=False) and not e.name.startswith(".")
                         and e.name not in IGNORED_DIRS)
    candidates: dict[str, dict[str, object]] = {"": {}}
    opened: list[int] = []
    try:
        for loc in ["", *subdirs]:
            for name in MODULE_FILES:
                fd = _open_inside(root_fd, (loc, name) if loc else (name,), where)
                if fd is not None:
                    opened.append(fd)
                    candidates.setdefault(loc, {})[name] = fd
        chosen = _pick(candidates, where, assignment)
        return {name: _read_fd(fd, name, where) for name, fd in chosen.items()}
    finally:
        for fd in opened:
            os.close(fd)


def _read_fd(fd: int, name: str, where: str) -> bytes:
    """The bytes of an opened module file, checked to be a regular file of a sane size."""
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        raise IntakeError(f"{where}: {name} is not a regular file")
    if info.st_size > MAX_FILE_BYTES:
        raise IntakeError(f"{where}: {name} is {info.st_size} bytes (limit {MAX_FILE_BYTES})")
    data = os.pread(fd, MAX_FILE_BYTES + 1, 0)
    while len(data) <= MAX_FILE_BYTES:
        more = os.pread(fd, MAX_FILE_BYTES + 1 - len(data), len(data))
        if not more:
            break
        data += more
    if len(data) > MAX_FILE_BYTES:
        raise IntakeError(f"{where}: {name} is over {MAX_FILE_BYTES} bytes")
    return data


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


def _from_zip(archive, where: str, assignment: str | None) -> dict[str, bytes]:
    try:
        handle = zipfile.ZipFile(archive)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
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
                with handle.open(info) as reader:
                    target = reader.read(4096).decode("utf-8", "replace")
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
        chosen = _pick(candidates, where, assignment)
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
