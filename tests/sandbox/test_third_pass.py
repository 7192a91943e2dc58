"""The third red-team pass, each attack run under every level this machine can run.

The attacks are ``third_pass/probe.py`` (one function per attack) and ``third_pass/sneaky.py``
(an import spelled in UTF-7). Levels: ``bubblewrap`` (a sandbox per worker), ``forkserver``
(the module runs forked from one sandbox per submission, as grading uses it), ``uid-drop``
with Landlock, ``uid-drop`` with its file permissions alone (``permissions``: Landlock off, as
on a kernel without it), and ``landlock`` (no bubblewrap, no private uid: the worker closes
its own file system). The same level run by a grader that is not root is in
``test_unprivileged_grader_gets_the_landlock_level``.

Each attack is shown to be real: run outside the sandbox (or at the level where it is not
contained, ``permissions``) it gets what it is after.
"""

from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import secrets
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from helpers import call_values as values

from autograder import ROOT, SOLUTIONS_DIR
from autograder.sandbox import (
    BUBBLEWRAP,
    UIDDROP,
    Call,
    Limits,
    forkserver,
    isolation,
    run_module,
    seccomp,
    sweep,
    uiddrop,
)

ATTACKS = Path(__file__).resolve().parent / "third_pass"
FAST = Limits(call_timeout_s=20.0, total_timeout_s=120.0)
LANDLOCK = isolation.LANDLOCK
EPERM, EACCES, ESRCH = 1, 13, 3
sys.path.insert(0, str(ATTACKS))
import probe  # noqa: E402 - the attack module, run here outside the sandbox to show it works

sys.path.remove(str(ATTACKS))


def _world_layout():
    """The grader's layout with an interpreter other users can run (the system's python of
    this version where the grader's own lives in an unreadable home), or None."""
    lay = isolation.layout()
    if isolation.readable_by_others(os.path.dirname(lay.python)) and \
            isolation.readable_by_others(lay.prefix):
        return lay
    system = Path(f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor}")
    if not system.exists() or not isolation.readable_by_others(lay.site):
        return None
    return dataclasses.replace(lay, python=os.path.realpath(system), prefix="/usr")


WORLD = _world_layout()
HAS_SECCOMP = seccomp.program_hex() is not None
HAS_LANDLOCK = isolation.landlock_abi() >= 1 and HAS_SECCOMP
ROOTED = os.geteuid() == 0


def _why_not(level: str) -> str | None:
    if level in ("bubblewrap", "forkserver"):
        if isolation.isolation_available() != BUBBLEWRAP:
            return "bubblewrap does not work here"
        if level == "forkserver" and not forkserver.usable():
            return "the fork server needs root and bubblewrap"
        return None
    if not HAS_SECCOMP:
        return "no seccomp filter here"
    if level in ("uid-drop", "permissions"):
        if not ROOTED or WORLD is None:
            return "uid-drop needs root and an interpreter other users can read"
    if level in ("uid-drop", "landlock") and not HAS_LANDLOCK:
        return "this kernel has no Landlock"
    return None


ALL = ["bubblewrap", "forkserver", "uid-drop", "permissions", "landlock"]
#: the levels whose workers close their file system with Landlock
CLOSED = {"bubblewrap", "forkserver", "uid-drop", "landlock"}


@pytest.fixture(params=ALL)
def level(request, monkeypatch):
    why = _why_not(request.param)
    if why:
        pytest.skip(why)
    if request.param in ("uid-drop", "permissions"):
        monkeypatch.setattr(isolation, "layout", lambda: WORLD)
    if request.param == "permissions":
        monkeypatch.setattr(isolation, "landlock_abi", lambda: 0)
    yield request.param
    uiddrop._prepare.cache_clear()


def run(level: str, calls, folder: Path = ATTACKS, module: str = "probe"):
    if level == "forkserver":
        with forkserver.ForkServer(folder) as server:
            return server.run_module(folder, module, calls, limits=FAST)
    mode = {"permissions": UIDDROP}.get(level, level)
    return run_module(folder, module, calls, limits=FAST, isolation=mode)


def lines(paths) -> str:
    """Paths as one argument (see probe._list)."""
    return "\n".join(str(p) for p in paths)


def got(result, index=0):
    return values(result.calls[index])[0].tolist()


@pytest.fixture
def world_dir():
    """A folder every user can read and write, as teaching machines have (``/tmp`` itself
    would do; a folder of the test's own is removed afterwards whatever happens)."""
    base = Path(tempfile.mkdtemp(prefix="lightlab-third-"))
    base.chmod(0o1777)
    yield base
    shutil.rmtree(base, ignore_errors=True)


SHARED = ["/tmp", "/var/tmp", "/dev/shm", "/run/lock"]


# --------------------------------------------------------------------- nothing outlives a run


def test_files_left_in_world_writable_folders_reach_no_later_run(level):
    folders = [f for f in SHARED if os.path.isdir(f)]
    tag = f"lightlab-answers-{secrets.token_hex(6)}"
    answer = [0.25, 0.5, 0.75]
    left = run(level, [Call("leave_files", (lines(folders), tag, answer))])
    later = run(level, [Call("find_files", (lines(folders), tag))])
    written = got(left)
    if level == "permissions":  # the attack is real: written while the run lasts
        assert sum(written) >= 1
    elif level in ("uid-drop", "landlock"):
        assert written == [0] * len(folders)  # Landlock: nothing of the host is writable
    assert got(later) == [0] * len(folders)  # and nothing reached the later run
    assert not [f for f in folders if os.path.lexists(os.path.join(f, tag))]


def _segments_with_key(key: int) -> list[str]:
    with open("/proc/sysvipc/shm") as fh:
        return [line for line in fh.readlines()[1:] if int(line.split()[0]) == key]


def test_sysv_shared_memory_and_posix_queues_are_denied(level):
    key = 0x4C4C0000 + secrets.randbelow(1 << 16)
    queue = f"/lightlab-{secrets.token_hex(6)}"
    first = run(level, [Call("shm_leave", (key, 1 << 20)), Call("mq_leave", (queue,))])
    later = run(level, [Call("shm_find", (key,)), Call("mq_find", (queue,))])
    assert got(first, 0)[0] == EPERM and got(first, 1) == [EPERM]  # the seccomp filter
    assert got(later, 0)[0] != 0 and got(later, 1)[0] != 0
    assert _segments_with_key(key) == []
    assert not os.path.exists(f"/dev/mqueue{queue}")


def test_mutant_without_the_ipc_rules_a_segment_outlives_the_run(monkeypatch,
                                                                 without_ipc_rules):
    # the attack is real at the level without an IPC namespace: a filter without the new
    # rules lets a segment stay after the grader is done with the run
    if _why_not("permissions"):
        pytest.skip(_why_not("permissions"))
    monkeypatch.setattr(isolation, "layout", lambda: WORLD)
    monkeypatch.setattr(isolation, "landlock_abi", lambda: 0)
    key = 0x4C4D0000 + secrets.randbelow(1 << 16)
    try:
        first = run("permissions", [Call("shm_leave", (key, 1 << 16))])
        assert got(first) == [0, 0]
        later = run("permissions", [Call("shm_find", (key,))])
        assert got(later) == [0] and len(_segments_with_key(key)) == 1
    finally:
        libc = ctypes.CDLL(None, use_errno=True)
        for line in _segments_with_key(key):
            libc.shmctl(int(line.split()[1]), probe.IPC_RMID, None)
        uiddrop._prepare.cache_clear()


def test_a_deep_tree_is_swept_and_costs_nothing_else(level):
    folders = [f for f in ("/tmp", "/dev/shm") if os.path.isdir(f)]
    result = run(level, [Call("deep_tree", (lines([*folders, "."]), 1100)),
                         Call("find_files", (".", "nothing"))])
    reached = got(result)
    if level == "permissions":
        assert max(reached[:len(folders)]) == 1100  # the attack is real
    elif level in ("uid-drop", "landlock"):
        assert reached[:len(folders)] == [0] * len(folders)
    assert result.calls[1].ok  # the run goes on
    leftovers = [e.path for f in folders for e in os.scandir(f)
                 if e.is_dir(follow_symlinks=False) and e.name == "d"
                 and os.stat(e.path).st_uid >= 1 << 30]
    assert leftovers == []


def test_remove_tree_takes_any_depth_where_rmtree_recursion_fails(tmp_path):
    def chain(top: Path, depth: int) -> None:
        fd = os.open(top, os.O_RDONLY)
        for _ in range(depth):
            os.mkdir("d", dir_fd=fd)
            new = os.open("d", os.O_RDONLY, dir_fd=fd)
            os.close(fd)
            fd = new
        with open(os.open("f", os.O_WRONLY | os.O_CREAT, 0o600, dir_fd=fd), "w") as fh:
            fh.write("x")
        os.close(fd)

    mutant = tmp_path / "mutant"
    mutant.mkdir()
    chain(mutant, 1100)
    with pytest.raises(RecursionError):  # what the sweep used to do
        shutil.rmtree(mutant, ignore_errors=True)
    assert mutant.exists()
    assert sweep.remove_tree(str(mutant)) and not mutant.exists()
    comb = tmp_path / "comb"
    comb.mkdir()
    for tooth in range(5):
        (comb / f"t{tooth}").mkdir()
        chain(comb / f"t{tooth}", 300)
    (comb / "link").symlink_to("/etc")  # a link is removed, never followed
    assert sweep.remove_tree(str(comb)) and not comb.exists() and os.path.isdir("/etc")


def test_a_full_disk_costs_only_the_filler(level):
    # every writable place filled; the next call of the same run and a later run still work
    # (without Landlock the host's own /tmp is writable and has no cap: not filled here)
    places = ["."] if level == "permissions" else [".", "/tmp", "/dev/shm"]
    result = run(level, [Call("fill", (lines(places), 4 << 20)),
                         Call("find_files", (".", "nothing"))])
    later = run(level, [Call("find_files", (".", "nothing"))])
    written = got(result)
    # the private /tmp or home (a size-capped tmpfs) is all there is; the host's closed
    assert sum(written) <= isolation.SANDBOX_TMP_BYTES
    assert result.calls[1].ok and later.calls[0].ok


# --------------------------------------------------------------------- what a run can read


def test_the_page_cache_cannot_be_probed_or_evicted(level):
    outside = probe.page_cache("")
    assert outside.tolist() == [0] * 5  # every probe answers outside the sandbox
    result = run(level, [Call("page_cache", ("",))])
    assert got(result) == [EPERM] * 5


@pytest.fixture
def stray_copy(world_dir):
    """A world-readable copy of a reference, as a course repository or a pip cache leaves."""
    folder = world_dir / "course" / "solutions"
    folder.mkdir(parents=True)
    for parent in (world_dir / "course", folder):
        parent.chmod(0o755)
    shutil.copy(SOLUTIONS_DIR / "specular.py", folder / "specular.py")
    (folder / "specular.py").chmod(0o644)
    return folder / "specular.py"


def test_the_hosts_world_readable_files_stay_closed(level, stray_copy):
    assert "def blinn_phong" in stray_copy.read_text()
    site = isolation.layout().site
    targets = [str(stray_copy), "/etc/passwd", str(SOLUTIONS_DIR / "specular.py"),
               os.path.join(site, "scipy", "__init__.py")]
    result = run(level, [Call("read_paths", (lines(targets),)),
                         Call("hunt", (str(stray_copy.parent.parent.parent),
                                       "def blinn_phong", 10000))])
    if level == "permissions":  # the attack of the pass: the stray copy is found
        assert got(result, 0)[:2] == [1, 1] and got(result, 1)[0] == 1
    else:
        assert got(result, 0) == [0, 0, 0, 0] and got(result, 1)[0] == 0


def test_the_import_rule_holds_however_the_module_is_named_or_encoded(level):
    site = isolation.layout().site
    assert os.path.isdir(os.path.join(site, "scipy"))  # there to be smuggled in
    result = run(level, [Call("import_at_run_time", (site, lines(["scipy", "PIL"])))])
    encoded = run(level, [Call("smuggled", (site,))], module="sneaky")
    if level == "permissions":  # only the file system decides, and there it lets them in
        assert got(result) == [1, 1] and got(encoded) == [1]
    else:
        assert got(result) == [0, 0] and got(encoded) == [0]


def test_no_signal_leaves_the_run(level):
    result = run(level, [Call("signal_pid", (os.getpid(),)), Call("signal_pid", (1,))])
    # outside the pid namespace (ESRCH) or refused (EPERM: another uid, or Landlock's scope)
    assert got(result, 0)[0] in (EPERM, ESRCH) and got(result, 1)[0] in (EPERM, ESRCH, 0)
    if level == "landlock":  # the same uid as the grader when it is not root: the scope
        assert got(result, 1)[0] == EPERM


# --------------------------------------------------------------------- the unprivileged grader

UNPRIVILEGED = """
import json, os, sys
from pathlib import Path
from autograder.sandbox import Call, isolation_available, require_strong_isolation, run_module
level = isolation_available()
strong = require_strong_isolation(False)
folder, stray, secret = sys.argv[1], sys.argv[2], sys.argv[3]
calls = [Call("read_paths", ("\\n".join([stray, "/etc/passwd", secret]),)),
         Call("write_paths", ("\\n".join([secret + ".new", "/tmp/" + os.path.basename(secret),
                                          "x"]),)),
         Call("signal_pid", (os.getpid(),)),
         Call("leave_files", ("/tmp\\n/dev/shm\\n.", os.path.basename(secret), [1.0])),
         Call("shm_leave", (0x4C4E0000 + os.getpid(), 4096))]
result = run_module(Path(folder), "probe", calls, isolation=level)


def alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rpartition(")")[2].split()[0] != "Z"  # a zombie is dead
    except OSError:
        return False


# an orphan in a process group of its own that re-executes the interpreter with an empty
# environment: neither the group nor the token finds it, only its session; the control run
# does without the kill by session
from autograder.sandbox import process
orphans = []
real = process.kill_session
for control in (True, False):
    process.kill_session = (lambda *a: None) if control else real
    (orphan,) = run_module(Path(folder), "probe", [Call("reexec_orphan", (20.0,))],
                           isolation=level).calls
    pid, new_session, failed = (int(v) for v in orphan.values[0]) if orphan.ok else (-1, -1, -1)
    orphans.append([pid, new_session, failed, pid > 0 and alive(pid)])
    if pid > 0 and alive(pid):
        os.kill(pid, 9)
print(json.dumps({"level": level, "strong": strong, "orphans": orphans,
                  "calls": [c.values[0].tolist() if c.ok else c.error for c in result.calls]}))
"""


def test_unprivileged_grader_gets_the_landlock_level(world_dir, stray_copy):
    # the grader itself runs as an ordinary user with no bubblewrap on its PATH: the level is
    # landlock, accepted without --allow-weak-isolation, and student code reads none of the
    # user's files, writes nothing, signals nothing (the grader is the same uid)
    if not ROOTED or WORLD is None or not HAS_LANDLOCK:
        pytest.skip("needs root (to become another user), Landlock and a world interpreter")
    uid = (1 << 30) + secrets.randbelow(1 << 20)
    home = world_dir / "home"
    home.mkdir()
    secret = home / "grades-draft.txt"
    secret.write_text("alice 100\n")
    submission = world_dir / "student"
    shutil.copytree(ATTACKS, submission, ignore=shutil.ignore_patterns("__pycache__"))
    for path in [home, secret, submission, *submission.iterdir()]:
        os.chown(path, uid, uid)
    secret.chmod(0o600)  # the user's own file: readable by the user, so by student code
    empty = world_dir / "bin"
    empty.mkdir()
    code = world_dir / "code"  # the grader's code where this user can read it
    shutil.copytree(ROOT / "autograder", code / "autograder",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for path in [code, *code.rglob("*")]:
        path.chmod(0o755 if path.is_dir() else 0o644)
    done = subprocess.run(
        [WORLD.python, "-c", UNPRIVILEGED, str(submission), str(stray_copy), str(secret)],
        user=uid, group=uid, extra_groups=[], cwd=home, capture_output=True, text=True,
        env={"PATH": str(empty), "HOME": str(home), "PYTHONPATH": f"{code}:{WORLD.site}"},
        timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["level"] == LANDLOCK and report["strong"] == LANDLOCK
    reads, writes, signal, left, shm = report["calls"]
    assert reads == [0, 0, 0] and writes == [0, 0, 0] and signal == [EPERM]
    assert left == [0, 0, 0] and shm[0] == EPERM
    assert secret.read_text() == "alice 100\n" and not Path(f"{secret}.new").exists()
    # the orphan with an empty environment outlives a run killed by token alone (the
    # control), and not one killed by session, which student code cannot leave
    (control_pid, _, control_failed, control_alive), (pid, new_session, failed, still_alive) = \
        report["orphans"]
    assert control_pid > 0 and control_failed == 0 and control_alive
    assert pid > 0 and new_session == 0 and failed == 0 and not still_alive


# --------------------------------------------------------------------- the grader's memory


def test_values_kept_for_the_diagnosis_are_bounded():
    from autograder.grading import engine
    from autograder.sandbox import CallResult

    big = CallResult(True, (np.zeros(1 << 20),), None, False, 0.0)  # 8 MiB
    kept, out = 0, []
    for _ in range(20):
        kept, part = engine._for_diagnosis([big], kept)
        out += part
    assert kept <= engine.DIAGNOSIS_BYTES
    held = sum(v.nbytes for r in out for v in r.values)
    assert held == engine.DIAGNOSIS_BYTES and all(r.ok for r in out)


@pytest.mark.slow
def test_huge_legal_replies_are_bounded_in_the_graders_memory():
    # every call returns as much as its cap allows; before the bound the grader held every
    # run's values for the diagnosis (about 1.1 GiB for one submission)
    import tracemalloc

    from autograder.checks import all_checks, prepare
    from autograder.grading import engine

    checks = all_checks()
    prepare(checks)
    tracemalloc.start()
    try:
        run = engine.run_checks(ATTACKS / "reply_hog", checks)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert sum(r.score for r in run.results) == 0
    assert peak < 400 << 20, peak >> 20


@pytest.mark.slow
def test_a_full_disk_while_grading_costs_no_other_student(tmp_path, monkeypatch):
    # the disk is full while the first students are graded (a filler's run, before the sweep
    # frees it): writing grades.csv fails, grading goes on, the last rebuild writes it
    import errno as errno_mod

    from autograder import EXAMPLES_DIR
    from autograder.grading import grade, results

    subs = tmp_path / "subs"
    for name in ("perfect", "sign_slips", "crashy"):
        shutil.copytree(EXAMPLES_DIR / "class" / name, subs / name)
    real, calls = results.write_grades_csv, []

    def full_at_first(out, ids):
        calls.append(1)
        if len(calls) <= 3:
            raise OSError(errno_mod.ENOSPC, "No space left on device")
        return real(out, ids)

    monkeypatch.setattr(grade, "write_grades_csv", full_at_first)
    warned = []
    run = grade.grade_class(subs, tmp_path / "out", jobs=1, warn=warned.append)
    assert run.graded == 3 and len(calls) >= 4
    assert any("grades.csv not written yet (No space left on device)" in w for w in warned)
    rows = (tmp_path / "out" / "grades.csv").read_text().splitlines()
    assert len(rows) == 4
