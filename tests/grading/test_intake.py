"""Intake turns folders and zips into clean flat folders and refuses hostile archives."""

from __future__ import annotations

import os
import stat
import types
import zipfile
from pathlib import Path, PurePosixPath

import pytest

from autograder.grading import intake
from autograder.grading.intake import IntakeError, discover, prepare_submission

GOOD = {"diffuse.py": b"def lambert(n, l):\n    return 0\n", "color.py": b"X = 1\n"}


def make_zip(path: Path, entries, *, symlinks=()) -> Path:
    """entries: {name: bytes}; symlinks: {name: target} stored with S_IFLNK attributes."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in dict(entries).items():
            archive.writestr(name, data)
        for name, target in dict(symlinks).items():
            info = zipfile.ZipInfo(name)
            info.create_system = 3
            info.external_attr = (stat.S_IFLNK | 0o777) << 16
            archive.writestr(info, target)
    return path


def test_folder_keeps_only_module_files(tmp_path):
    sub = tmp_path / "alice"
    sub.mkdir()
    for name, data in GOOD.items():
        (sub / name).write_bytes(data)
    (sub / "notes.txt").write_text("ignored")
    (sub / "results.json").write_text('{"score": 100}')
    out = prepare_submission(sub, tmp_path / "work")
    assert out == tmp_path / "work" / "alice"
    assert sorted(p.name for p in out.iterdir()) == ["color.py", "diffuse.py"]
    assert (out / "diffuse.py").read_bytes() == GOOD["diffuse.py"]


def test_zip_top_level_and_nested_one_level(tmp_path):
    flat = prepare_submission(make_zip(tmp_path / "bob.zip", GOOD), tmp_path / "w1")
    assert sorted(p.name for p in flat.iterdir()) == ["color.py", "diffuse.py"]
    nested = make_zip(tmp_path / "carol.zip", {f"carol-hw/{k}": v for k, v in GOOD.items()}
                      | {"__MACOSX/carol-hw/._diffuse.py": b"junk"})
    out = prepare_submission(nested, tmp_path / "w2")
    assert out.name == "carol" and (out / "color.py").read_bytes() == GOOD["color.py"]


def test_zip_two_candidate_folders_is_ambiguous(tmp_path):
    archive = make_zip(tmp_path / "dan.zip", {"a/diffuse.py": b"A=1", "b/diffuse.py": b"B=1"})
    with pytest.raises(IntakeError, match="several folders"):
        prepare_submission(archive, tmp_path / "w")


@pytest.mark.parametrize("name", ["../diffuse.py", "a/../../diffuse.py", "/etc/diffuse.py",
                                  "C:/diffuse.py", "a\\..\\diffuse.py"])
def test_zip_path_traversal_is_refused(tmp_path, name):
    archive = make_zip(tmp_path / "eve.zip", {name: b"X=1", "color.py": b"Y=1"})
    with pytest.raises(IntakeError, match="eve.zip"):
        prepare_submission(archive, tmp_path / "w")
    assert not (tmp_path / "w").exists() and not (tmp_path / "diffuse.py").exists()


@pytest.mark.parametrize("target", ["/etc/passwd", "../../../etc/passwd", "../outside.py"])
def test_zip_symlink_pointing_outside_is_refused(tmp_path, target):
    archive = make_zip(tmp_path / "mallory.zip", {"color.py": b"Y=1"},
                       symlinks={"diffuse.py": target})
    with pytest.raises(IntakeError, match="symlink"):
        prepare_submission(archive, tmp_path / "w")


def test_zip_symlink_inside_is_followed_inside_the_archive(tmp_path):
    archive = make_zip(tmp_path / "oscar.zip", {"src/diffuse.py": b"Z=3", "color.py": b"Y=1"},
                       symlinks={"diffuse.py": "src/diffuse.py"})
    out = prepare_submission(archive, tmp_path / "w")
    assert (out / "diffuse.py").read_bytes() == b"Z=3" and not (out / "diffuse.py").is_symlink()


def test_zip_bomb_is_refused_before_expanding(tmp_path):
    big = tmp_path / "bomb.zip"
    with zipfile.ZipFile(big, "w", zipfile.ZIP_DEFLATED) as archive:
        chunk = b"\0" * (1 << 20)
        with archive.open("diffuse.py", "w", force_zip64=True) as member:
            for _ in range((intake.MAX_ARCHIVE_BYTES >> 20) + 8):
                member.write(chunk)
    assert big.stat().st_size < intake.MAX_ARCHIVE_BYTES // 100  # it is a real bomb
    with pytest.raises(IntakeError, match="expands"):
        prepare_submission(big, tmp_path / "w")


def test_zip_oversize_module_is_refused(tmp_path):
    archive = make_zip(tmp_path / "big.zip", {"diffuse.py": b"#" * (intake.MAX_FILE_BYTES + 1)})
    with pytest.raises(IntakeError, match="bytes"):
        prepare_submission(archive, tmp_path / "w")


def test_zip_too_many_entries(tmp_path):
    entries = {f"f{i}.txt": b"" for i in range(intake.MAX_ARCHIVE_ENTRIES + 1)}
    with pytest.raises(IntakeError, match="entries"):
        prepare_submission(make_zip(tmp_path / "many.zip", entries), tmp_path / "w")


def test_not_a_zip_and_no_modules(tmp_path):
    fake = tmp_path / "frank.zip"
    fake.write_bytes(b"not a zip")
    with pytest.raises(IntakeError, match="not a readable zip"):
        prepare_submission(fake, tmp_path / "w")
    with pytest.raises(IntakeError, match="no module file"):
        prepare_submission(make_zip(tmp_path / "gina.zip", {"readme.md": b"hi"}), tmp_path / "w")


def test_folder_symlink_pointing_outside_is_refused(tmp_path):
    secret = tmp_path / "secret.py"
    secret.write_text("ANSWER = 42\n")
    sub = tmp_path / "henry"
    sub.mkdir()
    (sub / "color.py").write_text("X = 1\n")
    (sub / "diffuse.py").symlink_to(secret)
    with pytest.raises(IntakeError, match="symlink pointing outside"):
        prepare_submission(sub, tmp_path / "w")
    (sub / "diffuse.py").unlink()
    (sub / "deep").mkdir()
    (sub / "deep" / "link").symlink_to("/etc")
    with pytest.raises(IntakeError, match="symlink pointing outside"):
        prepare_submission(sub, tmp_path / "w")


def test_folder_symlink_inside_becomes_a_regular_file(tmp_path):
    sub = tmp_path / "ivy"
    (sub / "src").mkdir(parents=True)
    (sub / "src" / "impl.py").write_text("Z = 1\n")
    (sub / "diffuse.py").symlink_to("src/impl.py")
    out = prepare_submission(sub, tmp_path / "w")
    assert (out / "diffuse.py").read_text() == "Z = 1\n" and not (out / "diffuse.py").is_symlink()


@pytest.mark.parametrize("bad", [".hidden", "a b", "x;rm", "é", "a" * 65, "$HOME", "-2+3", "-x"])
def test_unsafe_student_ids(tmp_path, bad):
    with pytest.raises(IntakeError, match="student id"):
        intake.student_id(tmp_path / bad)


def _class_folder(tmp_path):
    """A submissions folder with three good entries and four that must be rejected."""
    root = tmp_path / "subs"
    root.mkdir()
    (root / "zed").mkdir()
    (root / "amy").mkdir()
    make_zip(root / "bob.zip", GOOD)
    make_zip(root / "cat.zip", GOOD)
    (root / "cat").mkdir()                      # two submissions for cat: both rejected
    (root / "evil").symlink_to(tmp_path)        # points outside the folder
    (root / "inside").symlink_to(root / "zed")  # points inside: a normal submission
    (root / "bad name").mkdir()
    (root / "README.txt").write_text("ignored")
    (root / ".DS_Store").write_text("ignored")
    return root


def check_discover(discover, tmp_path):
    """Good entries come back sorted; bad ones as (name, one-line reason), never an error."""
    root = _class_folder(tmp_path)
    accepted, rejected = discover(root)
    assert [sid for sid, _ in accepted] == ["amy", "bob", "inside", "zed"], accepted
    assert all(path.parent == root for _, path in accepted)
    names = [name for name, _ in rejected]
    assert names == ["bad name", "cat", "cat.zip", "evil"], rejected
    reasons = dict(rejected)
    assert "student id" in reasons["bad name"]
    assert "two submissions" in reasons["cat"] and "two submissions" in reasons["cat.zip"]
    assert "outside" in reasons["evil"]
    for name, reason in rejected:
        assert reason and "\n" not in reason and not reason.startswith(repr(name)), reason


def test_discover_accepts_the_good_and_rejects_the_bad(tmp_path):
    check_discover(discover, tmp_path)


def test_discover_refuses_a_missing_folder(tmp_path):
    with pytest.raises(IntakeError, match="does not exist"):
        discover(tmp_path / "missing")


def _naive_discover(*, follow_links=False, first_wins=False, check_ids=True):
    """A simpler discover with one property left out (for the mutant test)."""
    def run(root):
        found, rejected = {}, []
        for entry in sorted(Path(root).iterdir()):
            if entry.name.startswith("."):
                continue
            if (not follow_links and entry.is_symlink()
                    and Path(root).resolve() not in entry.resolve().parents):
                rejected.append((entry.name, "symlink pointing outside"))
                continue
            if not (entry.is_dir() or entry.suffix == ".zip"):
                continue
            sid = entry.stem if entry.suffix == ".zip" else entry.name
            if check_ids and not intake.STUDENT_ID.match(sid):
                rejected.append((entry.name, "student id must be safe"))
                continue
            found.setdefault(sid, []).append(entry)
        accepted = []
        for sid, entries in sorted(found.items()):
            if len(entries) == 1 or first_wins:
                accepted.append((sid, entries[0]))
            else:
                rejected += [(e.name, "two submissions") for e in entries]
        return accepted, sorted(rejected)
    return run


DISCOVER_MUTANTS = {
    "symlinks outside followed": _naive_discover(follow_links=True),
    "first of two submissions wins": _naive_discover(first_wins=True),
    "ids not validated": _naive_discover(check_ids=False),
}


def test_the_naive_discover_without_mutations_passes(tmp_path):
    check_discover(_naive_discover(), tmp_path)  # so the mutants differ by one property only


@pytest.mark.parametrize("name", sorted(DISCOVER_MUTANTS))
def test_discover_mutants_are_rejected(tmp_path, name):
    with pytest.raises(AssertionError):
        check_discover(DISCOVER_MUTANTS[name], tmp_path)


# --------------------------------------------------------------------------- mutants


def check_member_path(member_path):
    """Traversal and absolute names are refused; ordinary names pass through."""
    info = zipfile.ZipInfo("a/./b/diffuse.py")
    assert member_path(info, "x") == PurePosixPath("a/b/diffuse.py")
    for name in ("../x.py", "a/../../x.py", "/abs.py", "C:/x.py", "a\\b.py"):
        try:
            member_path(zipfile.ZipInfo(name), "x")
        except IntakeError:
            continue
        raise AssertionError(f"accepted {name!r}")


def check_resolve_link(resolve):
    assert resolve(PurePosixPath("diffuse.py"), "src/d.py") == PurePosixPath("src/d.py")
    assert resolve(PurePosixPath("a/diffuse.py"), "../d.py") == PurePosixPath("d.py")
    for target in ("../d.py", "/etc/passwd", "a/../../d.py"):
        if resolve(PurePosixPath("diffuse.py"), target) is not None:
            raise AssertionError(f"followed {target!r} outside the archive")


def check_student_id(student_id):
    assert student_id(Path("s-01.zip")) == "s-01"
    for bad in ("..", ".x", "x;y", "a b", "s.zip.zip\n"):
        try:
            student_id(Path(bad))
        except IntakeError:
            continue
        raise AssertionError(f"accepted {bad!r}")


def test_checks_pass_on_the_real_code():
    check_member_path(intake._member_path)
    check_resolve_link(intake._resolve_link)
    check_student_id(intake.student_id)


def _member_path_only_absolute(info, where):
    if info.filename.startswith("/"):
        raise IntakeError("absolute")
    return PurePosixPath(*[p for p in PurePosixPath(info.filename).parts if p != "."])


def _resolve_naive(member, target):
    if target.startswith("/"):
        return None
    return PurePosixPath(os.path.normpath(str(member.parent / target)))


def _student_id_any(path):
    return path.stem if path.suffix == ".zip" else path.name


MUTANTS = {
    "member path: only absolute refused": ("member_path", _member_path_only_absolute),
    "resolve link: naive join": ("resolve_link", _resolve_naive),
    "student id: no validation": ("student_id", _student_id_any),
}


@pytest.mark.parametrize("name", sorted(MUTANTS))
def test_mutants_are_rejected(name):
    which, mutant = MUTANTS[name]
    impl = types.SimpleNamespace(member_path=intake._member_path,
                                 resolve_link=intake._resolve_link,
                                 student_id=intake.student_id)
    setattr(impl, which, mutant)
    with pytest.raises(AssertionError):
        check_member_path(impl.member_path)
        check_resolve_link(impl.resolve_link)
        check_student_id(impl.student_id)
