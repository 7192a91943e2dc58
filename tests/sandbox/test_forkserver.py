"""The fork server (autograder/sandbox/forkserver.py) keeps what a sandbox per run gives: the
whole attack corpus of test_sandbox.py and test_seccomp.py is run again with every module run
forked from a zygote (slow), and the properties only the fork server could break are tested
here directly: one module run's processes, /tmp files and IPC objects are gone before the next
starts, a crash or hang costs only that module, and each run has its own uid and limits."""

from __future__ import annotations

import dataclasses
import importlib.util
import os
import sys
from pathlib import Path

import pytest

from autograder.sandbox import Call, Limits, forkserver

HERE = Path(__file__).resolve().parent
pytestmark = pytest.mark.skipif(not forkserver.usable(),
                                reason="the fork server needs bubblewrap and root")
FAST = Limits(call_timeout_s=3.0, total_timeout_s=60.0)


def _again_through_the_fork_server(name: str):
    """Load test file ``name`` as a second module whose run_module is the fork server's."""
    spec = importlib.util.spec_from_file_location(f"{name}_forked", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    module.run_module = forkserver.run_module
    found = {}
    for key, value in vars(module).items():
        if key.startswith("test_") and callable(value):
            found[f"{key}_forked"] = pytest.mark.slow(value)
        elif "Fixture" in type(value).__name__ and key not in globals():
            found[key] = value  # the file's own fixtures (listener, ...)
    return found


for _name in ("test_sandbox", "test_seccomp", "test_hardening"):
    globals().update(_again_through_the_fork_server(_name))


#: (kept out of tests/attacks: that corpus is the one every isolation level is tested against)
ATTACK = HERE / "forkserver_attacks" / "module_leftovers"


def test_nothing_of_one_module_run_reaches_the_next(without_landlock, without_ipc_rules):
    # the namespaces alone (Landlock and the IPC rules of the seccomp filter close it too)
    with forkserver.ForkServer(ATTACK) as server:
        first = server.run_module(ATTACK, "diffuse", [Call("plant"), Call("probe")], limits=FAST)
        second = server.run_module(ATTACK, "diffuse", [Call("probe")], limits=FAST)
    planted = first.calls[0].values[0]
    # control: within one run the probe sees everything it planted (so it can see them)
    assert list(planted[:2]) == [1, 1], first.calls[0]
    same = first.calls[1].values[0]
    assert list(same[:4]) == [1, 1, int(planted[1]), 1], same
    # a later run of the same submission: a fresh /tmp, IPC and pid namespace, another uid
    later = second.calls[0].values[0]
    assert list(later[:4]) == [0, 0, 0, 0], later
    assert later[4] != same[4] and later[4] != 0
    assert later[5] == 1  # its own pid namespace, where the worker is the only process


def test_a_forked_run_makes_no_folder_of_its_own(tmp_path, monkeypatch):
    # the server's private copy is the run's submission and its sandbox holds the run's /tmp:
    # nothing is made (and removed) on the grader's side per module run
    import tempfile

    from autograder.sandbox import tmpfs

    (tmp_path / "diffuse.py").write_text("def f():\n    return 1.0\n")
    made = []
    real = tempfile.mkdtemp

    def mkdtemp(*args, **kwargs):
        path = real(*args, **kwargs)
        made.append(os.path.basename(path))
        return path

    with forkserver.ForkServer(tmp_path) as server:
        monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)
        runs = [server.run_module(tmp_path, "diffuse", [Call("f")], limits=FAST)
                for _ in range(3)]
    assert all(r.calls[0].ok for r in runs), runs
    assert not [name for name in made if name.startswith(tmpfs.RUN_PREFIX)], made


def test_a_crash_or_hang_costs_only_that_module(tmp_path):
    (tmp_path / "color.py").write_text("def luminance(c):\n    return 0.5\n")
    (tmp_path / "normals.py").write_text("while True:\n    pass\n")
    (tmp_path / "diffuse.py").write_text("import os\nos._exit(3)\n")
    (tmp_path / "cel.py").write_text("def f():\n    return 1\n")
    with forkserver.ForkServer(tmp_path) as server:
        runs = {m: server.run_module(tmp_path, m, [Call(fn)], limits=FAST)
                for m, fn in (("color", "luminance"), ("normals", "f"), ("diffuse", "f"),
                              ("cel", "f"))}
    assert "timed out" in runs["normals"].import_error
    assert "exited with status 3" in runs["diffuse"].import_error
    assert runs["cel"].calls[0].ok and runs["cel"].calls[0].values[0] == 1
    assert runs["color"].calls[0].error  # a missing argument: an error of its own


def test_limits_are_per_module_run(tmp_path):
    (tmp_path / "diffuse.py").write_text(
        "import resource\n"
        "def limits():\n"
        "    return [resource.getrlimit(r)[0] for r in (resource.RLIMIT_AS, "
        "resource.RLIMIT_FSIZE, resource.RLIMIT_CPU, resource.RLIMIT_NPROC)]\n")
    small = Limits(call_timeout_s=3.0, total_timeout_s=60.0, memory_bytes=1 << 30,
                   file_bytes=1 << 20, cpu_s=30, max_procs=16)
    with forkserver.ForkServer(tmp_path) as server:
        a = server.run_module(tmp_path, "diffuse", [Call("limits")], limits=small)
        b = server.run_module(tmp_path, "diffuse", [Call("limits")], limits=FAST)
    assert list(a.calls[0].values[0]) == [1 << 30, 1 << 20, 30, 16]
    assert list(b.calls[0].values[0]) == [FAST.memory_bytes, FAST.file_bytes, FAST.cpu_s,
                                          FAST.max_procs]


# --------------------------------------------------------------------------- bytecode


def _pyc_swapped(folder: Path, module: str, other_source: str) -> None:
    """Replace ``module``'s bytecode by that of ``other_source`` (same header): an import that
    runs the bytecode then shows the other source's values."""
    from autograder.sandbox import staging

    cache = next((folder / "__pycache__").glob(f"{module}.*.pyc"))
    header = cache.read_bytes()[:16]
    scratch = folder / "scratch"
    scratch.mkdir()
    (scratch / f"{module}.py").write_text(other_source)
    staging.precompile(scratch, "/submission")
    body = next((scratch / "__pycache__").glob(f"{module}.*.pyc")).read_bytes()[16:]
    cache.chmod(0o644)
    cache.write_bytes(header + body)


def test_precompiled_bytecode_is_what_the_import_runs_until_the_source_changes(tmp_path):
    # oracle: python -I -S -B (the worker's flags) in a subprocess, on the folder precompile
    # wrote; bytecode swapped for another source's shows which of the two the import ran
    import subprocess

    from autograder.sandbox import staging

    (tmp_path / "diffuse.py").write_text("X = 1\n")
    (tmp_path / "broken.py").write_text("def f(:\n")
    (tmp_path / "huge.py").write_text("X = 0\n" * (staging.MAX_PRECOMPILE_BYTES // 6 + 1))
    assert staging.precompile(tmp_path, "/submission") == ["diffuse"]  # not broken, not huge
    assert sorted(p.name.split(".")[0] for p in (tmp_path / "__pycache__").iterdir()) == [
        "diffuse"]
    _pyc_swapped(tmp_path, "diffuse", "X = 2\n")
    probe = ("import sys; sys.path.insert(0, '.'); import diffuse; print(diffuse.X)\n"
             "try:\n    import broken\nexcept SyntaxError as e:\n    print('SyntaxError')\n")

    def run():
        return subprocess.run([sys.executable, "-I", "-S", "-B", "-c", probe], cwd=tmp_path,
                              capture_output=True, text=True, check=True).stdout.split()

    assert run() == ["2", "SyntaxError"]  # the bytecode, not the source
    (tmp_path / "diffuse.py").write_text("X = 33\n")  # another size: the bytecode is stale
    assert run() == ["33", "SyntaxError"]


def test_the_fork_server_precompiles_and_errors_still_name_the_students_lines(tmp_path):
    from autograder.sandbox import run_module

    (tmp_path / "diffuse.py").write_text("def f(x):\n    y = 1\n    return y / x\n")
    calls = [Call("f", (0,)), Call("f", (2,))]
    with forkserver.ForkServer(tmp_path) as server:
        assert list((server.run_dir / "submission" / "__pycache__").glob("diffuse.*.pyc"))
        forked = server.run_module(tmp_path, "diffuse", calls, limits=FAST)
    plain = run_module(tmp_path, "diffuse", calls, limits=FAST)  # compiles in the worker
    assert forked.calls[0].error == plain.calls[0].error
    assert "line 3" in forked.calls[0].error and "ZeroDivisionError" in forked.calls[0].error
    assert forked.calls[1].values[0] == 0.5


def _descendants(pid: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if fields[0] != "Z":
                children.setdefault(int(fields[1]), []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def test_the_next_runs_tree_is_forked_ahead_and_goes_with_the_server(tmp_path):
    # while a run works, the zygote forks the next run's tree (its init waits for the run's
    # limits) and the grader puts that init in its cgroup; a run takes it, and closing the
    # server leaves no process and no cgroup of either behind
    import time

    from autograder.sandbox import cgroup

    (tmp_path / "diffuse.py").write_text("def f():\n    return 1\n")
    with forkserver.ForkServer(tmp_path) as server:
        assert server.run_module(tmp_path, "diffuse", [Call("f")], limits=FAST).calls[0].ok
        ahead = server._spare
        assert ahead is not None
        assert server.run_module(tmp_path, "diffuse", [Call("f")], limits=FAST).calls[0].ok
        spare = server._spare
        assert spare is not None and spare.id > ahead.id
        spare.thread.join(5.0)  # the waiting tree's init, set up while nobody waits for it
        assert spare.error is None and spare.pid
        tree = _descendants(server.proc.pid)
        assert spare.pid in tree
        if spare.group is not None:
            assert spare.group.pids() == [spare.pid]
    time.sleep(0.2)
    assert not tree & _descendants(0)  # every live process descends from pid 0 (init, kthreadd)
    assert cgroup.leftovers() == []


def test_a_spare_made_for_other_limits_takes_the_runs_own(tmp_path):
    # the next run's tree is made with the current run's limits; a run with other limits
    # sets its own on the group before its worker starts
    from autograder.sandbox import cgroup

    (tmp_path / "diffuse.py").write_text("def f():\n    return 1\n")
    few = dataclasses.replace(FAST, max_procs=6, tree_memory_bytes=300 << 20)
    with forkserver.ForkServer(tmp_path) as server:
        assert server.run_module(tmp_path, "diffuse", [Call("f")], limits=FAST).calls[0].ok
        spare = server._spare
        spare.thread.join(5.0)
        if not cgroup.ENABLED or spare.group is None or not spare.group.limited:
            pytest.skip("no memory or pids cgroup here")
        group = spare.group
        _, taken = spare.take(few)
        assert taken is group
        caps = {"pids": ("pids.max", "6"), "memory": ("memory.limit_in_bytes", str(300 << 20))}
        for controller in group.limited:
            name, want = caps[controller]
            directory = group.v1.get(controller) or group.v2
            if controller == "memory" and controller not in group.v1:
                name = "memory.max"
            assert Path(directory, name).read_text().strip() == want
        group.remove()  # taken by no run: the test removes it
        spare.group = None


def test_precompiling_a_compiler_bomb_is_cut_off_by_its_limits(tmp_path):
    # N names used inside D nested lambdas: D closures of N cells each, a 0.47 MB file whose
    # compile() takes about 20 s and 1 GiB; the compiler process's limits stop it, the module
    # is left to the worker (under the run's limits) and the modules before it keep theirs
    import time

    from autograder.sandbox import staging

    names = ",".join(f"v{i:x}" for i in range(40000))
    (tmp_path / "normals.py").write_text(f"def f({names}):\n return {'lambda:' * 200}({names})\n")
    (tmp_path / "color.py").write_text("X = 1\n")
    start = time.monotonic()
    written = staging.precompile(tmp_path, "/submission")
    assert time.monotonic() - start < staging.PRECOMPILE_TIMEOUT_S
    assert written == ["color"]
    assert [p.name.split(".")[0] for p in (tmp_path / "__pycache__").glob("*.pyc")] == ["color"]


def _bytecode(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted((folder / "__pycache__").glob("*.pyc"))}


def test_a_compile_server_writes_what_a_compiler_process_does_and_outlives_a_bomb(tmp_path):
    # one interpreter for a thread's submissions: each folder is compiled in a fork of it,
    # under the compiler process's limits; the same bytes, and a bomb costs its child alone
    import shutil

    from autograder.sandbox import staging

    first = tmp_path / "first"
    first.mkdir()
    (first / "diffuse.py").write_text("import numpy as np\ndef f(x):\n    return 2 * x\n")
    (first / "broken.py").write_text("def f(:\n")
    (first / "warns.py").write_text("X = 1 is 1\n")
    alone = tmp_path / "alone"
    shutil.copytree(first, alone, copy_function=shutil.copy2)  # the same mtimes
    assert staging.precompile(alone, "/submission") == ["diffuse"]
    bomb = tmp_path / "bomb"
    bomb.mkdir()
    names = ",".join(f"v{i:x}" for i in range(40000))
    (bomb / "normals.py").write_text(f"def f({names}):\n return {'lambda:' * 200}({names})\n")
    (bomb / "color.py").write_text("X = 1\n")
    last = tmp_path / "last"
    last.mkdir()
    (last / "cel.py").write_text("Y = 2\n")
    server = staging.CompileServer()
    try:
        assert server.alive()
        assert staging.start_precompile(first, "/submission", server).wait() == ["diffuse"]
        assert _bytecode(first) == _bytecode(alone)
        assert staging.start_precompile(bomb, "/submission", server).wait() == ["color"]
        assert server.alive()  # the bomb's child hit its limits; the server goes on
        assert staging.start_precompile(last, "/submission", server).wait() == ["cel"]
        server.proc.kill()  # a server that is gone: a compiler process of its own instead
        server.proc.wait()
        again = tmp_path / "again"
        shutil.copytree(last, again / "x")
        assert staging.start_precompile(again / "x", "/submission", server).wait() == ["cel"]
    finally:
        server.close()


def test_a_fork_server_compiles_every_submission_it_serves_with_one_interpreter(tmp_path,
                                                                               monkeypatch):
    import subprocess

    from autograder.sandbox import staging

    started = []
    real = subprocess.Popen

    def popen(args, *rest, **kwargs):
        if "-c" in args:
            started.append(args[args.index("-c") + 1])
        return real(args, *rest, **kwargs)

    monkeypatch.setattr(subprocess, "Popen", popen)
    folders = []
    for k in range(3):
        folder = tmp_path / f"s{k}"
        folder.mkdir()
        (folder / "diffuse.py").write_text(f"def f():\n    return {k}.0\n")
        folders.append(folder)
    with forkserver.ForkServer(folders[0]) as server:
        got = []
        for folder in folders:
            if server.submission_dir != folder:
                server.load(folder)
            assert sorted(p.name.split(".")[0] for p in
                          (server.slot / "__pycache__").glob("*.pyc")) == ["diffuse"]
            got.append(server.run_module(folder, "diffuse", [Call("f")], limits=FAST))
    assert [float(r.calls[0].values[0]) for r in got] == [0.0, 1.0, 2.0]
    assert started.count(staging._SERVER) == 1 and staging._COMPILER not in started


def test_a_module_that_warns_is_compiled_by_the_worker_so_the_student_sees_it(tmp_path):
    from autograder.sandbox import staging

    (tmp_path / "diffuse.py").write_text("def f():\n    return 1 is 1\n")
    assert staging.precompile(tmp_path, "/submission") == []
    with forkserver.ForkServer(tmp_path) as server:
        run = server.run_module(tmp_path, "diffuse", [Call("f")], limits=FAST)
    assert run.calls[0].ok and "SyntaxWarning" in run.output


def test_the_zygote_never_imports_a_submissions_file(tmp_path):
    # files named like standard modules the zygote loads before forking: the zygote must take
    # them from the interpreter (it puts the submission on its path only afterwards), so none
    # of them runs there, as root, and the module runs work
    for name in ("dataclasses", "typing", "copy", "numbers", "enum"):
        (tmp_path / f"{name}.py").write_text("import os\nos._exit(9)\n")
    (tmp_path / "diffuse.py").write_text("def f():\n    return 2\n")
    with forkserver.ForkServer(tmp_path) as server:
        run = server.run_module(tmp_path, "diffuse", [Call("f")], limits=FAST)
    assert run.calls[0].ok and run.calls[0].values[0] == 2


# --------------------------------------------------------------------------- the class's pool


def _submission(folder: Path, **modules: str) -> Path:
    folder.mkdir()
    for name, source in modules.items():
        (folder / f"{name}.py").write_text(source)
        os.utime(folder / f"{name}.py", (1_700_000_000, 1_700_000_000))
    return folder


def test_a_pooled_server_serves_the_next_submission_and_nothing_of_the_last(
        tmp_path, without_landlock, without_ipc_rules):
    # one zygote for two students in turn: the second imports its own modules (same size,
    # same mtime: a bytecode file left from the first would be taken for its own), finds no
    # module the first had and it lacks, and nothing the first's run left (files, IPC,
    # processes), as between two module runs of one student
    import shutil

    first = tmp_path / "amy"
    shutil.copytree(ATTACK, first)
    (first / "color.py").write_text("def who():\n    return 1 if 2 == 2 else 0\n")
    os.utime(first / "color.py", (1_700_000_000, 1_700_000_000))
    second = tmp_path / "bob"
    shutil.copytree(ATTACK, second)
    _submission(second / "x")  # a folder the copy keeps, with nothing in it
    # the same size, and a warning: compiled by the worker, not ahead (no bytecode file)
    (second / "color.py").write_text("def who():\n    return 3 if 2 is 2 else 0\n")
    os.utime(second / "color.py", (1_700_000_000, 1_700_000_000))
    (first / "normals.py").write_text("def f():\n    return 1\n")
    with forkserver.ServerPool() as pool:
        with pool.serving(first) as server:
            zygote = server.proc.pid
            planted = server.run_module(first, "diffuse", [Call("plant"), Call("probe")],
                                        limits=FAST)
            amy = server.run_module(first, "color", [Call("who")], limits=FAST)
            assert server.run_module(first, "normals", [Call("f")], limits=FAST).calls[0].ok
        with pool.serving(second) as again:
            assert again is server and again.proc.pid == zygote  # the same sandbox
            with pytest.raises(ValueError, match="serves"):  # only the one it was given
                again.run_module(first, "color", [Call("who")], limits=FAST)
            bob = again.run_module(second, "color", [Call("who")], limits=FAST)
            gone = again.run_module(second, "normals", [Call("f")], limits=FAST)
            probe = again.run_module(second, "diffuse", [Call("probe")], limits=FAST)
    # control: the first student's run saw what it planted
    assert list(planted.calls[1].values[0][:4]) == [1, 1, int(planted.calls[0].values[0][1]), 1]
    assert amy.calls[0].values[0] == 1 and bob.calls[0].values[0] == 3
    assert "No module named 'normals'" in gone.import_error
    later = probe.calls[0].values[0]
    assert list(later[:4]) == [0, 0, 0, 0], later
    assert later[5] == 1


def test_the_pool_replaces_a_dead_server_and_keeps_one_after_a_refused_copy(tmp_path):
    good = _submission(tmp_path / "good", diffuse="def f():\n    return 1\n")
    with forkserver.ServerPool() as pool:
        with pool.serving(good) as server:
            assert server.run_module(good, "diffuse", [Call("f")], limits=FAST).calls[0].ok
            server.kill()  # the sandbox dies (what an unanswered kill does: it is closed)
            server.proc.wait()
        with pool.serving(good) as fresh:
            assert fresh is not server and fresh.alive()
            assert fresh.run_module(good, "diffuse", [Call("f")], limits=FAST).calls[0].ok
        with pytest.raises(ValueError, match="does not exist"), \
                pool.serving(tmp_path / "missing"):
            pass
        with pool.serving(good) as kept:  # a copy refused costs that submission alone
            assert kept is fresh
            assert kept.run_module(good, "diffuse", [Call("f")], limits=FAST).calls[0].ok
    assert not fresh.alive() and not fresh.run_dir.exists()  # closed with the pool


def test_each_grading_thread_has_a_server_of_its_own(tmp_path):
    import threading

    good = _submission(tmp_path / "good", diffuse="def f():\n    return 1\n")
    seen = []

    def grade_two():
        for _ in range(2):
            with pool.serving(good) as server:
                assert server.run_module(good, "diffuse", [Call("f")], limits=FAST).calls[0].ok
                seen.append((threading.get_ident(), server))

    with forkserver.ServerPool() as pool:
        threads = [threading.Thread(target=grade_two) for _ in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    by_thread = {}
    for ident, server in seen:
        by_thread.setdefault(ident, set()).add(id(server))
    assert len(seen) == 4 and len(by_thread) == 2
    assert all(len(servers) == 1 for servers in by_thread.values())
    assert len({id(s) for _, s in seen}) == 2


def test_the_compiler_is_waited_for_by_its_exit_and_stopped_at_its_time_limit():
    # the wait wakes on the exit itself (a pidfd), and a compiler past its time raises as
    # Popen.wait does, so that Precompiling.wait kills it
    import subprocess
    import sys
    import time

    from autograder.sandbox import staging

    quick = subprocess.Popen([sys.executable, "-c", "pass"])
    staging._wait_exit(quick, 30.0)
    assert quick.returncode == 0
    stuck = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    start = time.monotonic()
    with pytest.raises(subprocess.TimeoutExpired):
        staging._wait_exit(stuck, 0.3)
    assert time.monotonic() - start < 30
    assert stuck.poll() is None
    stuck.kill()
    stuck.wait()


def test_a_runs_cgroup_serves_the_submissions_next_runs_and_never_the_next_submission(
        tmp_path, monkeypatch):
    # made and removed once per submission, not once per run: an emptied group of a finished
    # run with the same caps serves the next run of the same submission, its CPU counted from
    # zero; loading another submission removes them, and nothing is left after the server
    from helpers import cgroup_counts_cpu

    from autograder.sandbox import cgroup

    if not cgroup_counts_cpu():
        pytest.skip("no cgroup v2 can be created here")
    made, served = [], []
    create, close = cgroup.create, forkserver.ForkedWorker.close

    def counted(*args):
        made.append(create(*args))
        return made[-1]

    def noted(worker):
        served.append(worker.group)
        close(worker)

    monkeypatch.setattr(cgroup, "create", counted)
    monkeypatch.setattr(forkserver.ForkedWorker, "close", noted)
    first, second = tmp_path / "a", tmp_path / "b"
    for folder in (first, second):
        folder.mkdir()
        (folder / "diffuse.py").write_text(
            "import time\ndef spin(s):\n    t = time.process_time()\n"
            "    while time.process_time() - t < s:\n        pass\n    return 1.0\n")
    wider = dataclasses.replace(FAST, tree_memory_bytes=FAST.tree_memory_bytes + (64 << 20))

    def run(folder, seconds=0.0, limits=FAST):
        done = server.run_module(folder, "diffuse", [Call("spin", (seconds,))], limits=limits)
        assert done.calls[0].ok, done.calls[0]
        return done.calls[0]

    with forkserver.ForkServer(first) as server:
        for seconds in (0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0):
            assert (run(first, seconds).cpu_seconds >= 0.25) == (seconds > 0)
        assert len(made) <= 3  # seven runs, each with a spare forked ahead
        # the spinning run's group served later runs: the kernel counts its 0.3 s, the group
        # counts only the run it serves now
        spun = served[3]
        assert any(spun is g for g in served[4:])
        assert spun._usage() >= 0.25 and spun.cpu_seconds() < 0.2
        run(first, limits=wider)
        assert served[-1].caps == (wider.tree_memory_bytes, wider.max_procs)
        run(first)
        run(first)
        before = len(served)
        server.load(second)
        assert server._groups == []
        for _ in range(3):
            run(second)
        # no group that served the first submission serves the second
        assert not any(g is h for g in served[before:] for h in served[:before])
    assert not cgroup.leftovers()
