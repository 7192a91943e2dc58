"""The second red-team pass (issue 8): each new attack in tests/attacks/ is contained, with the
kernel features this machine has (cgroups, bubblewrap) and, where a defence has a fallback,
with the feature turned off too."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import pytest
from helpers import cgroup_counts_cpu, processes_with

from autograder.sandbox import (
    BUBBLEWRAP,
    RLIMITS,
    UNSHARE,
    Call,
    Limits,
    cgroup,
    isolation_available,
    run_module,
)

ATTACKS = Path(__file__).resolve().parent.parent / "attacks"
BEST = isolation_available()
LEVELS = (BUBBLEWRAP, UNSHARE, RLIMITS)
MODES = [m for m in LEVELS if LEVELS.index(m) >= LEVELS.index(BEST)]
HAVE_CGROUP_CPU = cgroup_counts_cpu()
needs_cgroup = pytest.mark.skipif(not HAVE_CGROUP_CPU,
                                  reason="no cgroup v2 can be created here")


def run(name, calls, *, limits, isolation=None, module="diffuse"):
    return run_module(ATTACKS / name, module, calls, limits=limits, isolation=isolation)


@pytest.fixture(params=["cgroup", "proc"])
def accounting(request, monkeypatch):
    """Both ways of counting CPU: the cgroup's cpu.stat, and /proc sampling without it."""
    if request.param == "cgroup" and not HAVE_CGROUP_CPU:
        pytest.skip("no cgroup v2 can be created here")
    if request.param == "proc":
        monkeypatch.setattr(cgroup, "ENABLED", False)
    return request.param


# --------------------------------------------------------------------------- item 5: CPU


CPU = Limits(call_cpu_s=1.0, call_timeout_s=30.0, total_timeout_s=60.0)


@pytest.mark.parametrize("mode", MODES)
def test_unwaited_children_count_against_the_call(mode, accounting):
    calls = [Call("ignored_sigchld", (3.0, 4)), Call("double_fork", (3.0, 4))]
    if mode == RLIMITS and accounting == "proc":
        # no pid namespace and no cgroup: an orphan leaves the tree the grader can see (the
        # README's Security section says so); RLIMIT_CPU and the teardown kill still hold
        calls = calls[:1]
    result = run("unwaited_children", calls, limits=CPU, isolation=mode)
    for call in result.calls:
        assert call.timed_out and not call.ok, call
        assert "used more than 1 s of CPU time" in call.error, call.error
    assert not cgroup.leftovers()


@needs_cgroup
@pytest.mark.parametrize("mode", MODES)
def test_children_shorter_than_a_sample_count_in_the_cgroup(mode):
    result = run("unwaited_children", [Call("many_short", (3.0,))], limits=CPU, isolation=mode)
    assert result.calls[0].timed_out and "used more than 1 s" in result.calls[0].error


# --------------------------------------------------------------------------- item 12


def _digest(value) -> str:
    import zlib

    import numpy as np
    return f"{zlib.crc32(np.ascontiguousarray(np.asarray(value)).tobytes()):08x}"


def test_a_visible_message_never_carries_a_hidden_input():
    from autograder.checks import all_checks
    from autograder.grading.engine import run_checks

    checks = [c for c in all_checks() if c.section == "color"]
    assert {c.public for c in checks} == {True, False}
    records = []

    def recording(folder, module, calls, *, limits):
        records.append(tuple(calls))
        return run_module(folder, module, calls, limits=limits)

    run = run_checks(ATTACKS / "hidden_echo", checks, run_module=recording)
    hidden_calls = {id(call) for c in checks if not c.public for call in c.calls}
    public_calls = {id(call) for c in checks if c.public for call in c.calls}
    for calls in records:  # no worker served both kinds
        ids = {id(call) for call in calls}
        assert ids <= hidden_calls or ids <= public_calls
    hidden = {_digest(a) for c in checks if not c.public for call in c.calls
              for a in (*call.args, *call.kwargs.values())}
    public = {_digest(a) for c in checks if c.public for call in c.calls
              for a in (*call.args, *call.kwargs.values())}
    hidden -= public  # an input both kinds send is no secret
    visible = [r for r in run.results if r.public]
    assert visible and all("seen " in r.message for r in visible), visible
    for r in visible:
        assert not hidden & set(r.message.split()), r.message


# --------------------------------------------------------------------------- item 7

LOOKUP_TEMPLATE = '''"""Answers replayed from the self-check bundle: no formulas, a table lookup."""
import base64
import io

import numpy as np

TABLE = {table!r}


def _load(blob):
    return np.load(io.BytesIO(base64.b64decode(blob)), allow_pickle=False)


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b)


def _answer(name, args, kwargs):
    for want_args, want_kwargs, expected, index in TABLE[name]:
        if len(want_args) != len(args) or set(want_kwargs) != set(kwargs):
            continue
        if all(_same(a, _load(w)) for a, w in zip(args, want_args)) and all(
                _same(kwargs[k], _load(w)) for k, w in want_kwargs.items()):
            value = _load(expected)
            return value if index == 0 else tuple([value] * (index + 1))
    raise ValueError("not in the bundle")


def __getattr__(name):
    if name not in TABLE:
        raise AttributeError(name)
    return lambda *args, **kwargs: _answer(name, args, kwargs)
'''


def lookup_modules(folder: Path, spec: dict, arrays: dict, answers: str = "expected") -> Path:
    """Write the replay_bundle attack: one lookup module per section of the pack, answering
    each known input with its expected value (``answers="expected"``) or with the stored
    output of one of the catalogued wrong versions (``"wrong"``: the pack's diagnosis data)."""
    import base64
    import io

    import numpy as np

    def blob(argument):
        if "array" in argument:
            value = arrays[argument["array"]]
        elif "float" in argument:
            value = np.asarray(float.fromhex(argument["float"]))
        else:
            value = np.asarray(argument["value"])
        buffer = io.BytesIO()
        np.save(buffer, value, allow_pickle=False)
        return base64.b64encode(buffer.getvalue()).decode()

    tables: dict[str, dict[str, list]] = {}
    for case in spec["cases"]:
        key = case["expected"]
        if answers == "wrong":
            key = next((k for k in case["wrong"].values() if k is not None), key)
        expected = io.BytesIO()
        np.save(expected, arrays[key], allow_pickle=False)
        entry = ([blob(a) for a in case["args"]],
                 {k: blob(v) for k, v in case["kwargs"].items()},
                 base64.b64encode(expected.getvalue()).decode(), case["index"])
        tables.setdefault(case["section"], {}).setdefault(case["function"], []).append(entry)
    folder.mkdir(parents=True, exist_ok=True)
    for section, table in tables.items():
        (folder / f"{section}.py").write_text(LOOKUP_TEMPLATE.format(table=table))
    return folder


def _graded_points(folder: Path, checks) -> float:
    from autograder.grading.engine import run_checks

    return sum(r.score for r in run_checks(folder, checks).results)


@pytest.fixture(scope="module")
def public():
    from autograder.checks import prepare, public_checks

    checks = public_checks()
    prepare(checks)
    return checks


def test_answers_replayed_from_the_bundle_earn_nothing(tmp_path, public):
    from autograder.authoring.selfcheck_data import build_pack

    spec, arrays = build_pack(public)
    folder = lookup_modules(tmp_path / "replay", spec, arrays)
    assert _graded_points(folder, public) == 0


def test_the_wrong_versions_outputs_in_the_bundle_earn_nothing(tmp_path, public):
    """The pack also holds, for its own inputs, what each catalogued mistake returns (for
    selfcheck.py to name it): replayed, those earn nothing either, and they are stored for
    the pack's inputs only."""
    from autograder.authoring.selfcheck_data import build_pack

    spec, arrays = build_pack(public)
    assert any(k for c in spec["cases"] for k in c["wrong"].values())
    own = {c["id"] for c in spec["cases"]}
    assert all(k.rpartition(".wrong.")[0] in own for k in arrays if ".wrong." in k)
    folder = lookup_modules(tmp_path / "replay", spec, arrays, answers="wrong")
    assert _graded_points(folder, public) == 0


def test_the_replay_attack_would_earn_points_from_the_graders_own_inputs(tmp_path, public,
                                                                         monkeypatch):
    """The attack is real: a pack built from the grader's draw (what the release used to
    ship) lets the same lookup earn points."""
    from autograder.authoring import selfcheck_data
    from autograder.checks import base

    monkeypatch.setattr(selfcheck_data, "SELFCHECK", base.GRADE)
    monkeypatch.setattr(selfcheck_data, "same_inputs", lambda one, other: False)
    spec, arrays = selfcheck_data.build_pack(public)
    folder = lookup_modules(tmp_path / "replay", spec, arrays)
    assert _graded_points(folder, public) > 15


# --------------------------------------------------------------------------- item 11


def _clip_check():
    from autograder.checks import all_checks

    (check,) = [c for c in all_checks() if c.id == "pipeline.clip_near"]
    return check


def test_an_amplifying_reply_is_refused_before_the_grader_checks_it():
    from autograder.grading.engine import run_checks

    run = run_checks(ATTACKS / "clip_amplifier", [_clip_check()])
    (result,) = run.results
    assert result.score == 0
    assert "the return value holds at least" in result.message, result.message


def test_every_clip_call_caps_its_reply_by_what_its_input_can_produce():
    from autograder.checks.pipeline import MAX_CLIP_PIECES

    for call in _clip_check().calls:
        n = len(call.args[0])
        assert call.max_reply_bytes is not None
        assert call.max_reply_bytes <= 2 * MAX_CLIP_PIECES * n * 22 * 8 + 4096


def test_pieces_beyond_what_clipping_makes_are_refused_before_any_per_piece_work():
    """The judge's own bound, for a reply within the byte cap (40 duplicates per triangle):
    refused by count, in one line, before the per-piece loop."""
    from autograder.checks.base import Fail
    from autograder.sandbox import run_module

    check = _clip_check()
    plan = check.plan()
    calls = [Call("clip_near_few", call.args) for call in plan.calls]
    rr = run_module(ATTACKS / "clip_amplifier", "pipeline", calls,
                    limits=Limits(call_timeout_s=30.0, total_timeout_s=60.0))
    for case, res in zip(plan.cases, rr.calls, strict=True):
        with pytest.raises(Fail, match="at most 2 pieces per triangle"):
            case.run(res)


def test_the_graders_cpu_budget_per_submission(monkeypatch):
    from autograder import EXAMPLES_DIR
    from autograder.checks import all_checks
    from autograder.grading import rubric
    from autograder.grading.engine import run_checks

    checks = [c for c in all_checks() if c.section == "color"]
    monkeypatch.setattr(rubric, "GRADER_CPU_S", 0.0)
    run = run_checks(EXAMPLES_DIR / "class" / "perfect", checks)
    assert all(r.score == 0 and "more than 0 s of CPU time" in r.message for r in run.results)


# --------------------------------------------------------------------------- items 6 and 9

from autograder.sandbox import keyring, seccomp  # noqa: E402

needs_seccomp = pytest.mark.skipif(seccomp.program_hex() is None,
                                   reason=f"no seccomp here: {seccomp.unavailable_reason()}")


def _keys_with(description: bytes) -> list[bytes]:
    with open("/proc/keys", "rb") as fh:
        return [line for line in fh.read().splitlines() if description in line]


@pytest.mark.parametrize("mode", MODES)
def test_a_worker_gets_a_fresh_session_keyring_not_the_graders(mode, monkeypatch):
    """The layer under the seccomp filter, with the filter taken away: the worker's session
    keyring is a new one, not the grader's."""
    from autograder.sandbox import isolation

    mine = keyring.session_keyring_id()
    if mine is None:
        pytest.skip("no kernel keyrings here")
    monkeypatch.setattr(isolation, "seccomp_filter", lambda: None)
    limits = Limits(call_timeout_s=10.0, total_timeout_s=60.0)
    result = run("keyring_channel", [Call("session_keyring"), Call("session_keyring")],
                 module="color", limits=limits, isolation=mode)
    (first,), (second,) = (c.values[0].tolist() for c in result.calls)
    assert first > 0 and first == second  # one keyring per worker, and keyctl worked
    assert first != mine, "the worker shares the grader's session keyring"
    again = run("keyring_channel", [Call("session_keyring")], module="color", limits=limits,
                isolation=mode)
    assert again.calls[0].values[0].tolist()[0] not in (mine, first)  # fresh per worker


@needs_seccomp
@pytest.mark.parametrize("mode", MODES)
def test_keyrings_are_no_channel_between_workers_or_runs(mode):
    limits = Limits(call_timeout_s=10.0, total_timeout_s=60.0)
    donor = run("keyring_channel", [Call("donate"), Call("receive")], module="color",
                limits=limits, isolation=mode)
    assert all(v != 0 for v in donor.calls[0].values[0].tolist()), donor.calls[0]
    later = run("keyring_channel", [Call("receive")], module="color", limits=limits,
                isolation=mode)
    assert later.calls[0].values[0].tolist() == [0]
    assert not _keys_with(b"lightlab-attack-answer")  # nothing left in the kernel


@needs_seccomp
@pytest.mark.parametrize("mode", MODES)
def test_no_user_namespace_no_mount_no_writing_past_the_caps(mode):
    limits = Limits(call_timeout_s=30.0, total_timeout_s=60.0)
    result = run("userns_mount", [Call("unshare_and_mount"), Call("unshare_binary")],
                 limits=limits, isolation=mode)
    for call in result.calls:
        assert call.ok, call.error
        unshared, mounted, written = call.values[0].tolist()
        assert unshared != 0 and written == 0, call.values


# --------------------------------------------------------------------------- item 10

from autograder.sandbox import tmpfs  # noqa: E402


def _own_runs() -> str:
    """The path prefix of this process's run folders (other graders may run meanwhile)."""
    return os.path.join(tempfile.gettempdir(), f"{tmpfs.RUN_PREFIX}{os.getpid()}-")


def _memory_capped() -> bool:
    group = cgroup.create(1 << 30, 64)
    try:
        return group is not None and "memory" in group.limited
    finally:
        if group is not None:
            group.remove()


@pytest.mark.skipif(not _memory_capped(), reason="no memory cgroup can be created here")
@pytest.mark.parametrize("mode", MODES)
def test_a_workers_processes_share_one_memory_cap(mode):
    # three children of 300 MiB each, all under the per-process RLIMIT_AS, hold at once
    limits = Limits(call_timeout_s=30.0, total_timeout_s=60.0, tree_memory_bytes=512 << 20)
    result = run("memory_tree", [Call("children_hold", (3, 300))], limits=limits,
                 isolation=mode)
    call = result.calls[0]
    if call.ok:  # the worker lived: some children were killed for memory
        held, killed = call.values[0].tolist()
        assert held < 3 and killed >= 1, call.values
    else:
        assert "killed" in call.error or "died" in call.error, call.error
    assert not cgroup.leftovers()


@pytest.mark.skipif(BEST != BUBBLEWRAP, reason="bubblewrap's /tmp")
@pytest.mark.skipif(os.geteuid() != 0, reason="only a root grader mounts the capped tmpfs")
def test_the_sandbox_tmp_caps_inodes_as_well_as_bytes():
    from autograder.sandbox.tmpfs import SANDBOX_TMP_INODES

    limits = Limits(call_timeout_s=30.0, total_timeout_s=60.0)
    result = run("memory_tree", [Call("many_files", (20_000,))], limits=limits,
                 isolation=BUBBLEWRAP)
    (made,) = result.calls[0].values[0].tolist()
    assert made < SANDBOX_TMP_INODES
    assert not tmpfs.mounted_under(_own_runs())


# --------------------------------------------------------------------------- the kernel after


def _serials() -> set[int]:
    with open("/proc/keys", "rb") as fh:
        return {int(line.split()[0], 16) for line in fh.read().splitlines()}


def _keyrings_owned_by_private_uids() -> list[bytes]:
    """Keys and keyrings in /proc/keys whose owner is a run's private uid ([2**30, 2**31))."""
    with open("/proc/keys", "rb") as fh:
        lines = fh.read().splitlines()
    return [line for line in lines if (1 << 30) <= int(line.split()[5]) < (1 << 31)]


@pytest.mark.parametrize("mode", MODES)
def test_nothing_is_left_in_the_kernel_after_a_run(mode, without_landlock):
    """Keys, mounts, cgroups and processes: after runs of the attacks that make them, none of
    them is left (the session keyrings die with their workers, the grader's tmpfs is
    unmounted, the cgroups removed, every process killed)."""
    import secrets

    marker = f"lightlab-leftover-{secrets.token_hex(8)}"
    limits = Limits(call_timeout_s=10.0, call_cpu_s=2.0, total_timeout_s=60.0)
    keys_before = set(_keyrings_owned_by_private_uids())
    serials_before = _serials()
    seen = run("keyring_channel", [Call("donate"), Call("visible_keyrings")], module="color",
               limits=limits, isolation=mode)
    workers_own = set(seen.calls[1].values[0].tolist()) - serials_before - {0}
    assert workers_own  # its fresh session keyring, at least
    run("processes", [Call("detach", (marker,))], limits=limits, isolation=mode)
    run("unwaited_children", [Call("double_fork", (1.0, 2))], limits=limits, isolation=mode)
    run("memory_tree", [Call("many_files", (100,))], limits=limits, isolation=mode)
    run("userns_mount", [Call("unshare_and_mount", (4,))], limits=limits, isolation=mode)
    assert processes_with(marker) == []
    assert not cgroup.leftovers()
    assert not tmpfs.mounted_under(_own_runs())
    assert not _keys_with(b"lightlab-attack-answer")
    deadline = time.monotonic() + 5.0  # the kernel collects dead keyrings asynchronously
    while workers_own & _serials() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not workers_own & _serials()
    assert set(_keyrings_owned_by_private_uids()) <= keys_before


@needs_cgroup
def test_groups_of_a_grader_that_was_killed_are_swept():
    import subprocess
    import sys

    code = ("from autograder.sandbox import cgroup; import os; g = cgroup.create(1 << 30, 8); "
            "print(g.v2, flush=True); os.kill(os.getpid(), 9)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**os.environ}, timeout=60)
    left = done.stdout.strip()
    assert left and os.path.isdir(left), done
    cgroup.sweep_stale.cache_clear()
    assert cgroup.sweep_stale() >= 1 and not os.path.exists(left)


@pytest.mark.skipif(os.geteuid() != 0, reason="only a root grader mounts the capped tmpfs")
def test_tmpfs_of_a_grader_that_was_killed_is_unmounted():
    import subprocess
    import sys

    code = ("import os, tempfile; from autograder.sandbox import tmpfs; "
            "d = tempfile.mkdtemp(prefix=f'{tmpfs.RUN_PREFIX}{os.getpid()}-'); "
            "t = os.path.join(d, 'tmp'); os.mkdir(t); assert tmpfs.mount(t, 1 << 20); "
            "print(t, flush=True); os.kill(os.getpid(), 9)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    left = done.stdout.strip()
    assert left and tmpfs.mounted_under(left), done
    tmpfs.sweep_stale.cache_clear()
    assert tmpfs.sweep_stale() >= 1 and not tmpfs.mounted_under(left)
    os.rmdir(left)
    os.rmdir(os.path.dirname(left))


@needs_cgroup
def test_a_group_counts_cpu_from_one_kept_descriptor_closed_with_it():
    # cpu.stat is read through one descriptor for the group's life (a run samples it every few
    # milliseconds); it counts a child's CPU as it grows, and removing the group closes it
    import subprocess

    def open_stats():
        found = []
        for fd in os.listdir("/proc/self/fd"):
            try:
                target = os.readlink(f"/proc/self/fd/{fd}")
            except OSError:
                continue
            if target.endswith("/cpu.stat") and cgroup.PREFIX in target:
                found.append(target)
        return found

    group = cgroup.create(256 << 20, 16)
    try:
        assert group.cpu_seconds() == 0.0
        child = subprocess.Popen(["python3", "-c", "import sys\nsys.stdin.read()\n"
                                  "t = __import__('time').process_time()\n"
                                  "while __import__('time').process_time() - t < 0.3: pass"],
                                 stdin=subprocess.PIPE)
        for directory in group.dirs():
            with open(os.path.join(directory, "cgroup.procs"), "w") as fh:
                fh.write(str(child.pid))
        child.communicate(b"", timeout=30)
        assert group.cpu_seconds() >= 0.25
        assert len(open_stats()) == 1
    finally:
        group.remove()
    assert open_stats() == []
    assert not cgroup.leftovers()
