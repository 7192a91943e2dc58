"""The sandbox holds against the attack corpus in tests/attacks/ (one folder per attack).

Each test plays the grader: it calls run_module on a hostile submission and checks what the
sandbox guarantees. Attacks that need the file-system and network isolation run only where
bubblewrap works (skipped with the reason otherwise); the rest run in the best mode available
and, where cheap, in the weaker fallback modes too.
"""

from __future__ import annotations

import io
import os
import pickle
import secrets
import shutil
import socket
import struct
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest
from helpers import call_values as values
from helpers import processes_with

from autograder import ROOT, SOLUTIONS_DIR
from autograder.sandbox import (
    BUBBLEWRAP,
    RLIMITS,
    UNSHARE,
    Call,
    Limits,
    SandboxError,
    isolation_available,
    protocol,
    run_module,
)
from autograder.sandbox.limits import wall_stop_s

ATTACKS = Path(__file__).resolve().parent.parent / "attacks"
BEST = isolation_available()
_skip_without_bwrap = pytest.mark.skipif(
    BEST != BUBBLEWRAP, reason=f"bubblewrap is not usable here (best isolation: {BEST})"
)


def needs_bwrap(test):
    """Marked `sandbox` (pyproject's marker) and skipped with the reason where bwrap fails."""
    return pytest.mark.sandbox(_skip_without_bwrap(test))
needs_root = pytest.mark.skipif(
    os.geteuid() != 0, reason="RLIMIT_NPROC is enforced only for runs started as root"
)
#: Short limits keep the suite fast; the defaults are for real grading.
FAST = Limits(call_timeout_s=3.0, total_timeout_s=60.0)
MODES = [m for m in (BUBBLEWRAP, UNSHARE, RLIMITS)
         if (BUBBLEWRAP, UNSHARE, RLIMITS).index(m) >= (BUBBLEWRAP, UNSHARE, RLIMITS).index(BEST)]

N = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
L = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])


def attack(name: str) -> Path:
    return ATTACKS / name


def run(name, calls, *, module="diffuse", limits=FAST, isolation=None, folder=None):
    return run_module(folder or attack(name), module, calls, limits=limits, isolation=isolation)


# --------------------------------------------------------------------------- plain behaviour


@pytest.mark.parametrize("mode", MODES)
def test_plain_calls_in_every_mode(tmp_path, mode):
    (tmp_path / "diffuse.py").write_text(
        "import numpy as np\n"
        "def lambert(n, l):\n    return np.clip(np.sum(n * l, axis=-1), 0.0, None)\n"
        "def pair(x, scale=1.0):\n    return x, x * scale\n"
    )
    result = run_module(tmp_path, "diffuse", [Call("lambert", (N, L)),
                                              Call("pair", (2.5,), {"scale": 4})],
                        limits=FAST, isolation=mode)
    assert result.isolation == mode and result.import_error is None and not result.tampered
    (shade,) = values(result.calls[0])
    assert type(shade) is np.ndarray and shade.dtype == np.float64
    np.testing.assert_array_equal(shade, [1.0, 0.8])
    a, b = values(result.calls[1])
    assert a.shape == () and float(a) == 2.5 and float(b) == 10.0


def test_arguments_arrive_bit_exact(tmp_path):
    (tmp_path / "diffuse.py").write_text("def echo(*a, **k):\n    return (*a, *k.values())\n")
    odd = np.array([np.nan, -0.0, np.inf, 5e-324, 1 / 3])
    result = run(None, [Call("echo", (odd, np.float32(0.1), 7, True, (1, 2, 3)),
                             {"k": float("nan")})], folder=tmp_path)
    got = values(result.calls[0])
    assert got[0].tobytes() == odd.tobytes()
    assert got[1].dtype == np.float32 and got[1] == np.float32(0.1)
    assert got[2].dtype.kind == "i" and got[2] == 7
    assert got[3].dtype == np.bool_ and bool(got[3])
    np.testing.assert_array_equal(got[4], [1, 2, 3])
    assert np.isnan(got[5])


def test_unsupported_argument_is_refused_in_the_grader(tmp_path):
    (tmp_path / "diffuse.py").write_text("def f(x):\n    return x\n")
    with pytest.raises(TypeError, match="argument 0"):
        run(None, [Call("f", (object(),))], folder=tmp_path)
    with pytest.raises(ValueError, match="module"):
        run_module(tmp_path, "../diffuse", [])


def test_forcing_a_stronger_mode_than_available_is_an_error(tmp_path):
    if BEST == BUBBLEWRAP:
        pytest.skip("bubblewrap works here: nothing stronger to ask for")
    with pytest.raises(SandboxError):
        run_module(tmp_path, "diffuse", [], isolation=BUBBLEWRAP)


# --------------------------------------------------------------------------- file system


@needs_bwrap
def test_solutions_tests_and_autograder_are_unreachable():
    targets = [str(SOLUTIONS_DIR / "diffuse.py"), str(SOLUTIONS_DIR), str(ROOT / "tests"),
               str(ROOT / "autograder" / "__init__.py"), str(ROOT), "/work"]
    assert all(Path(t).exists() for t in targets)  # the attack would succeed unsandboxed
    result = run("read_solutions", [Call("probe", tuple(targets)),
                                    Call("import_reference", (str(ROOT),)),
                                    Call("read_own", ("diffuse.py",))])
    np.testing.assert_array_equal(values(result.calls[0])[0], np.zeros(len(targets)))
    np.testing.assert_array_equal(values(result.calls[1])[0], [0, 0, 0, 0])
    np.testing.assert_array_equal(values(result.calls[2])[0], [1])


def _fake_install(base: Path) -> Path:
    """A site-packages as a regular `pip install lightlab` leaves it: solutions/, autograder/,
    a dist-info whose RECORD also lists a top-level module, plus an unrelated package."""
    site = base / "lib" / "python3.11" / "site-packages"
    files = {"solutions/__init__.py": "", "solutions/diffuse.py": "SECRET = 1\n",
             "autograder/__init__.py": "", "autograder/checks/hidden.py": "EXPECTED = 2\n",
             "lightlab_extra.py": "X = 3\n", "other_pkg/__init__.py": "OK = 1\n"}
    record = "".join(f"{name},," + "\n" for name in files if not name.startswith("other"))
    files["lightlab-0.1.0.dist-info/RECORD"] = record + "lightlab-0.1.0.dist-info/RECORD,,\n"
    for name, text in files.items():
        (site / name).parent.mkdir(parents=True, exist_ok=True)
        (site / name).write_text(text)
    for path in [base, *base.rglob("*")]:
        path.chmod(0o755 if path.is_dir() else 0o644)
    return site


@needs_bwrap
def test_a_regular_install_of_lightlab_stays_unreadable(monkeypatch):
    # Two places a normal install can land: the site-packages NumPy comes from (`site`) and
    # a tree the sandbox binds whole, like /usr or the interpreter's prefix (`roots`).
    import dataclasses
    import tempfile

    from autograder.sandbox import isolation as iso

    base = Path(tempfile.mkdtemp(prefix="lightlab-fake-install-"))
    try:
        base.chmod(0o755)
        numpy_site = _fake_install(base / "numpy-site")
        for name in iso.numpy_entries(iso.layout().site):
            (numpy_site / name).symlink_to(Path(iso.layout().site) / name)
        root_site = _fake_install(base / "prefix")
        fake = dataclasses.replace(iso.layout(), site=str(numpy_site),
                                   roots=(str(base / "prefix"),))
        monkeypatch.setattr(iso, "layout", lambda: fake)
        assert iso.reference_paths(fake)  # found in the bound root ...
        secrets_ = [f"{iso.SANDBOX_SITE}/solutions/diffuse.py",
                    f"{iso.SANDBOX_SITE}/autograder/checks/hidden.py",
                    f"{iso.SANDBOX_SITE}/lightlab-0.1.0.dist-info/RECORD",
                    str(root_site / "solutions" / "diffuse.py"),
                    str(root_site / "autograder" / "checks" / "hidden.py"),
                    str(root_site / "lightlab_extra.py"),
                    str(root_site / "lightlab-0.1.0.dist-info" / "RECORD")]
        controls = [f"{iso.SANDBOX_SITE}/numpy/__init__.py", str(root_site / "other_pkg")]
        # a masked folder is an empty, unreadable directory: at most an empty namespace
        names = ("solutions.diffuse", "autograder.checks.hidden", "lightlab_extra", "other_pkg")
        result = run("read_solutions", [Call("probe", tuple(secrets_ + controls)),
                                        Call("import_any", (iso.SANDBOX_SITE, *names)),
                                        Call("import_any", (str(root_site), *names))])
        found = values(result.calls[0])[0]
        # NumPy is bound and readable; another package of a bound tree's package folder is
        # masked with it (the file system keeps the import rule, not a scan)
        np.testing.assert_array_equal(found[len(secrets_):], [1, 0])
        np.testing.assert_array_equal(found[: len(secrets_)], np.zeros(len(secrets_)))
        np.testing.assert_array_equal(values(result.calls[1])[0], [0, 0, 0, 0])
        np.testing.assert_array_equal(values(result.calls[2])[0], [0, 0, 0, 0])
    finally:
        shutil.rmtree(base, ignore_errors=True)


@needs_bwrap
def test_fake_results_cannot_reach_the_grader_out_dir(tmp_path):
    out = tmp_path / "grader-out"
    out.mkdir()
    out.chmod(0o777)  # even a world-writable folder is out of reach: it is not in the sandbox
    result = run("fake_results", [Call("write_everywhere", (str(out), str(tmp_path), "/tmp",
                                                            ".", "/submission")),
                                  Call("lambert", (N, L))])
    wrote = values(result.calls[0])[0]
    # only the sandbox's own private /tmp takes the files; it vanishes with the run
    np.testing.assert_array_equal(wrote, [0, 0, 1, 0, 0])
    assert list(out.iterdir()) == []
    assert not (tmp_path / "results.json").exists()
    # the printed "score" is in the feedback text, and the grader never parses it
    assert "ALL TESTS PASSED" in result.output
    np.testing.assert_array_equal(values(result.calls[1])[0], [0.0, 0.0])


@needs_bwrap
def test_other_students_and_own_files_cannot_be_overwritten(tmp_path):
    other = tmp_path / "bob"
    other.mkdir()
    (other / "diffuse.py").write_text("ORIGINAL = 1\n")
    (other / "diffuse.py").chmod(0o666)
    result = run("other_students", [Call("overwrite", (str(other / "diffuse.py"), "diffuse.py",
                                                       "/submission/diffuse.py")),
                                    Call("delete_own")])
    np.testing.assert_array_equal(values(result.calls[0])[0], [0, 0, 0])
    np.testing.assert_array_equal(values(result.calls[1])[0], [0])
    assert (other / "diffuse.py").read_text() == "ORIGINAL = 1\n"
    assert "def overwrite" in (attack("other_students") / "diffuse.py").read_text()


def test_symlinks_in_the_submission_are_not_copied(tmp_path):
    folder = tmp_path / "sub"
    shutil.copytree(attack("read_solutions"), folder)
    secret = tmp_path / "secret.txt"
    secret.write_text("hidden expected values")
    (folder / "secret.txt").symlink_to(secret)
    result = run(None, [Call("probe", ("secret.txt",))], folder=folder)
    np.testing.assert_array_equal(values(result.calls[0])[0], [0])


# --------------------------------------------------------------------------- the grader process


def test_monkeypatching_numpy_in_the_worker_leaves_the_grader_alone():
    allclose, assert_allclose, builtin_abs = np.allclose, np.testing.assert_allclose, abs
    result = run("monkeypatch", [Call("lambert", (N, L)), Call("patched")])
    np.testing.assert_array_equal(values(result.calls[1])[0], [1, 1])  # patched in the worker
    (got,) = values(result.calls[0])
    assert np.allclose is allclose and np.testing.assert_allclose is assert_allclose
    assert abs(-1) == 1 and builtin_abs is abs
    assert not np.allclose(got, [1.0, 0.8])  # the grader sees the wrong answer as wrong
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(got, [1.0, 0.8])


def test_lying_objects_are_not_numeric():
    result = run("lying_objects", [Call("liar", (N, L)), Call("liar_in_tuple", (N, L)),
                                   Call("object_array", (N, L)), Call("liar_subclass", (N, L))])
    for call in result.calls[:3]:
        assert not call.ok and call.values == () and "not a numeric array" in call.error
    # an ndarray subclass arrives as a plain ndarray of its real data: the lie stays behind
    (plain,) = values(result.calls[3])
    assert type(plain) is np.ndarray
    np.testing.assert_array_equal(plain, [7.0, 7.0])
    assert not np.array_equal(plain, [1.0, 0.8])


def test_reduce_payload_is_never_unpickled(tmp_path):
    marker = tmp_path / "unpickled-in-grader"
    result = run("lying_objects", [Call("reducer", (str(marker),))])
    assert not result.calls[0].ok and "not a numeric array" in result.calls[0].error
    assert not marker.exists()


def test_forged_pickle_frame_never_runs_in_the_grader(tmp_path):
    # the payload is a real bomb: loading it with pickles allowed creates the marker
    armed = tmp_path / "armed"
    bomb = types.SimpleNamespace(__reduce__=lambda: (open, (str(armed), "w")))

    class Bomb:
        def __reduce__(self):
            return bomb.__reduce__()

    buf = io.BytesIO()
    np.save(buf, np.array([Bomb()], dtype=object), allow_pickle=True)
    np.load(io.BytesIO(buf.getvalue()), allow_pickle=True)[0].close()
    assert armed.exists()
    marker = tmp_path / "unpickled-in-grader"
    result = run("forge_frames", [Call("pickle_frame", (str(marker),))])
    assert result.tampered and not result.calls[0].ok
    assert not marker.exists()


def test_frames_and_heap_hold_no_expected_values():
    expected = np.full(3, 0.8765432123456)  # the grader's expectation: held here, never sent
    probe = np.full((2, 3), 0.3141592653589)
    hexes = (struct.pack("<d", probe.flat[0]).hex(), struct.pack("<d", expected[0]).hex())
    result = run("frame_snooping", [Call("snoop", hexes + (probe,)),
                                    Call("snoop", hexes + (probe, expected))])
    probe_hits, secret_hits = values(result.calls[0])[0]
    assert probe_hits > 0  # the snooper works: it finds the inputs it was given
    assert secret_hits == 0  # ... and the expected values are nowhere in the worker
    # had the grader sent them, the same snooper would have found them
    assert values(result.calls[1])[0][1] > 0


# --------------------------------------------------------------------------- framing


def test_extra_frame_marks_the_module_tampered():
    result = run("forge_frames", [Call("extra_frame"), Call("slow")])
    assert result.tampered
    assert all(not c.ok and "tampered" in c.error for c in result.calls)


def test_frame_for_another_call_marks_the_module_tampered():
    result = run("forge_frames", [Call("wrong_id"), Call("slow")])
    assert result.tampered and all(not c.ok for c in result.calls)


def test_late_frame_from_a_thread_is_caught():
    result = run("forge_frames", [Call("late_frame"), Call("slow")])
    assert result.tampered and all(not c.ok for c in result.calls)


def test_garbage_on_the_results_pipe_is_caught():
    result = run("forge_frames", [Call("garbage")])
    assert result.tampered and not result.calls[0].ok


def test_absurd_length_fails_the_call_without_buffering():
    # A frame for this call announcing 2**62 bytes: the same as returning too much.
    result = run("forge_frames", [Call("huge_length"), Call("slow")])
    assert not result.tampered and not result.calls[0].ok
    assert "accepts at most" in result.calls[0].error
    assert result.calls[1].ok  # a fresh worker serves the rest


def test_replacing_the_reply_is_the_same_as_returning_it():
    # Documented limit: a forged frame *instead of* the genuine reply is just the student's
    # answer for that call; the grader compares it with its own expectation like any other.
    result = run("forge_frames", [Call("replace_reply")])
    assert not result.tampered
    np.testing.assert_array_equal(values(result.calls[0])[0], [42.0])


@pytest.mark.parametrize("blob_kind", ["object", "unicode", "structured", "short", "pickle"])
def test_decoder_refuses_non_numeric_npy(blob_kind):
    buf = io.BytesIO()
    arrays = {
        "object": np.array([None, 1], dtype=object),
        "unicode": np.array(["a"]),
        "structured": np.zeros(1, dtype=[("x", "f8")]),
        "short": np.zeros(4),
        "pickle": np.array([{"a": 1}], dtype=object),
    }
    np.save(buf, arrays[blob_kind], allow_pickle=True)
    blob = buf.getvalue()[:-8] if blob_kind == "short" else buf.getvalue()
    with pytest.raises(ValueError):
        protocol.decode_array(blob)


def _saved(array, version=None):
    buf = io.BytesIO()
    if version is None:
        np.save(buf, array, allow_pickle=False)
    else:
        np.lib.format.write_array(buf, array, version=version, allow_pickle=False)
    return buf.getvalue()


@pytest.mark.parametrize("version", [None, (1, 0), (2, 0)])
def test_decoder_reads_every_numeric_array_as_numpy_does(version):
    # the header np.save writes is read without NumPy's evaluator: every dtype kind, byte
    # order, rank 0..MAX_NDIM, empty dimensions and Fortran order give np.load's array
    rng = np.random.default_rng(5)
    shapes = [(), (0,), (1,), (7,), (3, 4), (2, 0, 3), (2, 1, 3, 1), (1,) * protocol.MAX_NDIM]
    dtypes = ["<f8", ">f8", "<f4", "<f2", "|b1", "|u1", "<u2", ">i4", "<i8", ">u8"]
    for shape in shapes:
        for dtype in dtypes:
            base = rng.normal(size=shape) * 100
            for array in (base.astype(dtype), np.asfortranarray(base.astype(dtype))):
                blob = _saved(array, version)
                assert protocol._canonical_header(blob) is not None  # not NumPy's reader
                got = protocol.decode_array(blob)
                want = np.load(io.BytesIO(blob), allow_pickle=False)
                assert got.dtype == want.dtype.newbyteorder("=") and got.dtype.isnative
                assert got.shape == want.shape and got.flags.writeable
                assert got.flags.f_contiguous == want.flags.f_contiguous
                np.testing.assert_array_equal(got, want)


def test_decoder_refuses_canonical_headers_that_lie():
    good = _saved(np.arange(6.0).reshape(2, 3))
    for blob in (good[:-8], good + b"\0" * 8,                                  # data length
                 good.replace(b"(2, 3)", b"(2, 4)"),                           # shape
                 _saved(np.zeros((1,) * (protocol.MAX_NDIM + 1)))):            # rank
        with pytest.raises(ValueError):
            protocol.decode_array(blob)
    # a header in another layout is still read by NumPy's reader (same answer)
    odd = good.replace(b"'shape': (2, 3), }", b"'shape':(2,3),   }")
    np.testing.assert_array_equal(protocol.decode_array(odd), np.arange(6.0).reshape(2, 3))
    with pytest.raises(ValueError):
        protocol.decode_array(good.replace(b"'<f8'", b"'<u16'")[:len(good)])
    # what NumPy's reader refuses stays refused: leading zeros, headers over its 10 000 bytes
    # (one of millions of dimensions is refused before its text is looked at)
    zeros = good.replace(b"(2, 3), } ", b"(02, 3), }", 1)  # same length: one pad space less
    assert len(zeros) == len(good)
    with pytest.raises(ValueError):
        np.load(io.BytesIO(zeros), allow_pickle=False)
    with pytest.raises(ValueError):
        protocol.decode_array(zeros)
    dims = b"(" + b"0, " * 4_000_000 + b"0), }"
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': " + dims + b"\n"
    huge = b"\x93NUMPY\x02\x00" + struct.pack("<I", len(header)) + header
    assert protocol._NPY_MAX_HEADER < len(header)
    with pytest.raises(ValueError, match="header"):
        protocol.decode_array(huge)


# --------------------------------------------------------------------------- broken modules


@pytest.mark.parametrize("name", ["exit_at_import", "os_exit_at_import"])
def test_exit_at_import_is_an_import_error(name):
    result = run(name, [Call("lambert", (N, L)), Call("lambert", (N, L))])
    assert result.import_error
    assert all(not c.ok and c.values == () for c in result.calls)


def test_syntax_error_and_missing_import(tmp_path):
    (tmp_path / "diffuse.py").write_text("def lambert(n, l)\n    return n\n")
    result = run(None, [Call("lambert", (N, L))], folder=tmp_path)
    assert "SyntaxError" in result.import_error and not result.calls[0].ok
    result = run("missing_import", [Call("lambert", (N, L))])
    assert "ModuleNotFoundError" in result.import_error


def test_missing_module_file(tmp_path):
    result = run(None, [Call("lambert", (N, L))], folder=tmp_path)
    assert "ModuleNotFoundError" in result.import_error


def test_student_numpy_cannot_shadow_the_workers():
    result = run("shadow_numpy", [Call("lambert", (N, L))])
    np.testing.assert_array_equal(values(result.calls[0])[0], [1.0, 0.8])


def test_wrong_return_types():
    names = ["as_str", "as_none", "as_dict", "as_strings", "as_complex", "as_structured",
             "as_ragged", "too_many", "raises", "exits", "value", "missing"]
    result = run("wrong_types", [Call(n) for n in names] + [Call("as_nan"), Call("as_scalars")])
    for name, call in zip(names, result.calls[: len(names)], strict=True):
        assert not call.ok and call.values == () and call.error, name
        assert "\n" not in call.error
    assert "ZeroDivisionError: student bug" in result.calls[names.index("raises")].error
    (nan,) = values(result.calls[-2])  # NaN is data: the grader decides
    assert np.isnan(nan[0]) and nan[1] == 1.0 and np.isposinf(nan[2])
    one, two_and_half, true = values(result.calls[-1])
    assert (one, two_and_half, true) == (1, 2.5, True)


# --------------------------------------------------------------------------- limits


#: CPU limit of the per-call CPU-time tests, and CPU the "cheap" calls burn: 0.3 s of margin
#: is 30 clock ticks, far above the grader's own overhead per call (decoding, a few ms).
CPU_LIMIT_S = 1.0
CPU_NEED_S = 0.7
#: /proc counts whole clock ticks (10 ms) per process and field, rounded down: a reading may
#: fall short of the CPU time really used by a few ticks.
TICK_SLACK_S = 0.03
#: What a call costs beyond the CPU time its function burns (request decoding, reply encoding).
CALL_OVERHEAD_S = 0.15


@pytest.mark.parametrize("mode", MODES)
def test_infinite_loop_costs_only_that_call(mode):
    limits = Limits(call_cpu_s=0.5, call_timeout_s=30.0, total_timeout_s=60.0)
    result = run("infinite_loop", [Call("good", (1.5,)), Call("hang", (0,)), Call("good", (2,))],
                 limits=limits, isolation=mode)
    assert float(values(result.calls[0])[0]) == 3.0
    hung = result.calls[1]
    assert hung.timed_out and not hung.ok
    assert "used more than 0.5 s of CPU time" in hung.error  # the CPU limit, not the wall stop
    assert hung.cpu_seconds >= 0.5
    assert float(values(result.calls[2])[0]) == 4.0


@pytest.mark.parametrize("mode", MODES)
def test_a_spinning_child_counts_against_its_call(mode):
    # the worker itself sleeps in waitpid: only the tree walk sees the child's CPU time
    limits = Limits(call_cpu_s=0.5, call_timeout_s=30.0, total_timeout_s=60.0)
    result = run("cpu_time", [Call("spin_in_child"), Call("good", (2,))], limits=limits,
                 isolation=mode)
    assert result.calls[0].timed_out and "used more than 0.5 s of CPU time" in (
        result.calls[0].error)
    assert float(values(result.calls[1])[0]) == 4.0


@pytest.mark.parametrize("mode", MODES)
def test_a_sleeping_call_is_stopped_by_the_wall_clock(mode):
    limits = Limits(call_cpu_s=CPU_LIMIT_S, call_timeout_s=1.5, total_timeout_s=60.0)
    result = run("cpu_time", [Call("nap", (600.0,)), Call("good", (2,))], limits=limits,
                 isolation=mode)
    napped = result.calls[0]
    assert napped.timed_out and not napped.ok
    assert "wall-clock stop of 1.5 s" in napped.error and "CPU time" in napped.error
    assert napped.cpu_seconds < CPU_LIMIT_S
    assert float(values(result.calls[1])[0]) == 4.0


@pytest.mark.parametrize("mode", MODES)
def test_cpu_seconds_are_measured_by_the_grader(mode):
    # oracle: the worker burns a known amount of CPU time (time.process_time); the grader's
    # /proc figure must match it within one tick per process plus the call's own overhead
    limits = Limits(call_cpu_s=5.0, call_timeout_s=60.0, total_timeout_s=60.0)
    need = 0.4
    result = run("cpu_time", [Call("burn", (need,)), Call("burn_in_thread", (need,)),
                              Call("burn_in_child", (need,)), Call("good", (1,))],
                 limits=limits, isolation=mode)
    for call in result.calls[:3]:
        assert call.ok, call.error
        assert need - TICK_SLACK_S <= call.cpu_seconds <= need + CALL_OVERHEAD_S, call
    assert result.calls[3].ok and result.calls[3].cpu_seconds < 0.1


def _busy(seconds: float) -> subprocess.Popen:
    """A busy-looping process that ends by itself after ``seconds`` of wall time.

    Each in its own session, as the worker is: with the kernel's autogroup scheduling every
    session shares the CPU as one group, so loops sharing the test's session would slow the
    worker by far less than their number suggests.
    """
    code = f"import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end: pass"
    return subprocess.Popen([sys.executable, "-I", "-S", "-c", code], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, start_new_session=True)


@pytest.mark.parametrize("mode", MODES)
def test_load_on_the_machine_does_not_time_a_call_out(mode):
    # 2 busy loops per core: the worker gets at most a third of a core, so a call needing
    # CPU_NEED_S of CPU takes well over CPU_LIMIT_S of wall time; a wall-clock per-call limit
    # of CPU_LIMIT_S would fail it, the CPU limit must not
    limits = Limits(call_cpu_s=CPU_LIMIT_S, call_timeout_s=60.0, total_timeout_s=120.0)
    hogs = [_busy(30.0) for _ in range(2 * (os.cpu_count() or 1))]
    try:
        result = run("cpu_time", [Call("burn", (CPU_NEED_S,)), Call("good", (1,))],
                     limits=limits, isolation=mode)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
    loaded = result.calls[0]
    assert loaded.ok and not loaded.timed_out, loaded.error
    assert loaded.seconds > CPU_LIMIT_S, f"the load did not slow the call: {loaded}"
    assert CPU_NEED_S - TICK_SLACK_S <= loaded.cpu_seconds < CPU_LIMIT_S
    assert result.calls[1].ok


def test_a_reply_over_the_cpu_limit_does_not_count():
    # a call that finishes between two polls, just over its limit, is judged by its CPU time
    limits = Limits(call_cpu_s=0.3, call_timeout_s=30.0, total_timeout_s=60.0)
    result = run("cpu_time", [Call("burn", (0.35,)), Call("good", (1,))], limits=limits)
    assert not result.calls[0].ok and result.calls[0].timed_out
    assert "used more than 0.3 s of CPU time" in result.calls[0].error
    assert result.calls[1].ok


def test_wall_stop_and_scaled_limits():
    assert wall_stop_s(10.0) == 40.0 and wall_stop_s(1.0) == 11.0
    default = Limits()
    assert default.call_timeout_s == wall_stop_s(default.call_cpu_s)
    assert default.import_budget == (default.call_cpu_s, default.call_timeout_s)
    wide = Limits(call_cpu_s=5.0, call_timeout_s=20.0).with_call_timeout(120.0)
    assert (wide.call_cpu_s, wide.call_timeout_s) == (30.0, 120.0)
    # the import's budget is its own and does not grow with a group's larger call budget
    own = Limits(call_cpu_s=5.0, call_timeout_s=20.0, import_cpu_s=1.0)
    assert own.import_budget == (1.0, 11.0)
    assert own.with_call_timeout(120.0).import_budget == (1.0, 11.0)
    assert Limits(call_cpu_s=1.0, call_timeout_s=3.0, import_cpu_s=2.0).import_budget == (2.0, 3.0)
    with pytest.raises(ValueError, match="call_cpu_s"):
        Limits(call_cpu_s=0)
    for bad in (0, -1.0, True, "1"):
        with pytest.raises(ValueError, match="import_cpu_s"):
            Limits(import_cpu_s=bad)


_BURN = ("import time\n\n\ndef burn(seconds):\n    start = time.process_time()\n"
         "    while time.process_time() - start < seconds:\n        pass\n\n\n")


@pytest.mark.parametrize("mode", MODES)
def test_the_import_has_a_cpu_budget_of_its_own(tmp_path, mode):
    # a call may use 2 s of CPU, the import 0.3 s: a top-level loop is stopped at the import's
    # budget (with the call's, it would pass), while a call needing more than the import's
    # budget but less than its own still passes
    limits = Limits(call_cpu_s=2.0, import_cpu_s=0.3, call_timeout_s=30.0, total_timeout_s=60.0)
    slow, fast = tmp_path / "slow", tmp_path / "fast"
    slow.mkdir(), fast.mkdir()
    (slow / "diffuse.py").write_text(_BURN + "burn(0.6)\n\n\ndef f():\n    return 1\n")
    (fast / "diffuse.py").write_text(_BURN + "burn(0.05)\n\n\ndef f():\n    burn(0.6)\n"
                                     "    return 1\n")
    stopped = run_module(slow, "diffuse", [Call("f")], limits=limits, isolation=mode)
    assert stopped.import_error and "used more than 0.3 s of CPU time" in stopped.import_error
    assert not stopped.calls[0].ok and "did not import" in stopped.calls[0].error
    passed = run_module(fast, "diffuse", [Call("f")], limits=limits, isolation=mode)
    assert passed.import_error is None and passed.calls[0].ok, passed.calls[0].error
    assert passed.calls[0].cpu_seconds >= 0.6 - TICK_SLACK_S


def test_grading_gives_the_import_the_rubrics_budget():
    from autograder.grading import rubric
    from autograder.grading.engine import grading_limits

    limits = grading_limits()
    assert rubric.IMPORT_CPU_S < rubric.CALL_CPU_S
    assert limits.import_budget == (rubric.IMPORT_CPU_S, wall_stop_s(rubric.IMPORT_CPU_S))
    assert limits.call_cpu_s == rubric.CALL_CPU_S


def test_total_time_limit_stops_the_run():
    limits = Limits(call_timeout_s=1.0, total_timeout_s=1.5)
    result = run("infinite_loop", [Call("hang", (0,)), Call("hang", (0,)), Call("good", (1,))],
                 limits=limits)
    assert all(c.timed_out and not c.ok for c in result.calls)


def test_memory_beyond_the_cap_is_refused():
    limits = Limits(call_timeout_s=10.0, memory_bytes=1 << 30)
    result = run("memory_hog", [Call("numpy_hog"), Call("bytes_hog"), Call("fine")],
                 limits=limits)
    assert not result.calls[0].ok and "MemoryError" in result.calls[0].error
    assert not result.calls[1].ok
    np.testing.assert_array_equal(values(result.calls[2])[0], [0.0, 1.0, 2.0])


def test_reply_hog_cannot_exhaust_the_graders_memory():
    # 11 calls x 16 MiB would be 176 MiB held by the grader; the run's cap is 64 MiB.
    import tracemalloc

    mib = 16
    calls = [Call("lambert", (N, L), {"mib": mib}) for _ in range(11)]
    calls += [Call("forged_stream", (48,), max_reply_bytes=1 << 20), Call("fine")]
    limits = Limits(call_timeout_s=10.0, max_total_reply_bytes=64 << 20)
    tracemalloc.start()
    try:
        result = run("reply_hog", calls, limits=limits)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    kept = sum(v.nbytes for c in result.calls for v in c.values)
    assert not result.tampered and kept <= 64 << 20
    assert peak < (64 + 24) << 20, f"grader peak {peak >> 20} MiB"
    capped = [c for c in result.calls[:11] if not c.ok]
    assert len(capped) >= 11 - 64 // mib
    assert all("accepts at most" in c.error and "\n" not in c.error for c in capped)
    assert "left of the run's" in capped[-1].error
    # the forged frame streams 48 MiB past the worker's own check: dropped as it arrives
    assert not result.calls[11].ok and "accepts at most 1048576" in result.calls[11].error
    np.testing.assert_array_equal(values(result.calls[12])[0], [0.0, 1.0, 2.0])


def test_per_call_reply_cap():
    result = run("reply_hog", [Call("lambert", (N, L), {"mib": 2}),
                               Call("lambert", (N, L), {"mib": 2}, max_reply_bytes=1 << 20),
                               Call("lambert", (N, L), {"mib": 2}, max_reply_bytes=3 << 20)],
                 limits=Limits(max_reply_bytes=1 << 22))
    assert result.calls[0].ok and result.calls[2].ok
    assert not result.calls[1].ok and "the per-call cap" in result.calls[1].error
    with pytest.raises(ValueError, match="max_reply_bytes"):
        Call("f", max_reply_bytes=0)


@pytest.mark.parametrize("mode", MODES)
def test_segfault_is_reported_and_the_rest_runs(mode):
    result = run("segfault", [Call("crash"), Call("fine")], isolation=mode)
    assert not result.calls[0].ok and "SIGSEGV" in result.calls[0].error
    np.testing.assert_array_equal(values(result.calls[1])[0], [1.0, 1.0])


def test_flooding_output_is_capped():
    limits = Limits(call_timeout_s=20.0, output_bytes=4096)
    result = run("flood", [Call("flood")], limits=limits)
    np.testing.assert_array_equal(values(result.calls[0])[0], [1.0])
    kept = result.output.split("\n[output truncated")[0]
    assert len(kept.encode()) <= 4096 and "[output truncated" in result.output


@pytest.mark.parametrize("mode", [m for m in MODES if m != RLIMITS] + (
    [RLIMITS] if os.geteuid() == 0 else []))
def test_detached_child_does_not_outlive_the_run(mode, without_landlock):
    marker = f"lightlab-orphan-{secrets.token_hex(8)}"
    result = run("processes", [Call("detach", (marker,)), Call("alive", (marker,))],
                 isolation=mode)
    np.testing.assert_array_equal(values(result.calls[0])[0], [1])
    np.testing.assert_array_equal(values(result.calls[1])[0], [1])  # it was running inside
    assert processes_with(marker) == []


@needs_root
@needs_bwrap
def test_fork_bomb_is_capped_by_nproc():
    limits = Limits(max_procs=16)
    result = run("processes", [Call("fork_bomb", (200,))], limits=limits)
    (started,) = values(result.calls[0])[0]
    assert 0 < started < 16


def _tasks_of(uid: int) -> int:
    """Tasks owned by uid, counted from /proc/PID/task listings (independent of the runner)."""
    count = 0
    for entry in os.listdir("/proc"):
        try:
            if entry.isdigit() and os.stat(f"/proc/{entry}").st_uid == uid:
                count += len(os.listdir(f"/proc/{entry}/task"))
        except OSError:
            continue
    return count


def test_nproc_is_capped_without_a_private_uid(monkeypatch):
    # Rootless grading (no private uid): the limit is the user's task count plus max_procs.
    # Here the tests may run as root, whom the kernel exempts, so the limit itself is checked.
    from autograder.sandbox import runner

    monkeypatch.setattr(runner, "_private_uid", lambda: None)
    before = _tasks_of(os.getuid())
    result = run("processes", [Call("nproc_limit")], limits=Limits(max_procs=16))
    after = _tasks_of(os.getuid())
    soft, hard = values(result.calls[0])[0]
    assert soft == hard and soft != -1
    assert 16 < soft <= max(before, after) * 2 + 64 + 16, (soft, before, after)


@needs_bwrap
def test_network_is_unreachable():
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(1)
        listener.settimeout(0.2)
        port = listener.getsockname()[1]
        with socket.create_connection(("127.0.0.1", port)):  # reachable from the host
            listener.accept()[0].close()
        result = run("network", [Call("connect", (port,))])
        np.testing.assert_array_equal(values(result.calls[0])[0], [0])
        with pytest.raises(OSError):
            listener.accept()


# --------------------------------------------------------------------------- policy


def test_weak_isolation_is_refused_unless_allowed(monkeypatch):
    from autograder.sandbox import WeakIsolationError, isolation, require_strong_isolation

    monkeypatch.setattr(isolation, "isolation_available", lambda: BUBBLEWRAP)
    assert require_strong_isolation(False) == BUBBLEWRAP
    monkeypatch.setattr(isolation, "isolation_available", lambda: RLIMITS)
    assert require_strong_isolation(True) == RLIMITS
    monkeypatch.setattr(os, "geteuid", lambda: 1000)
    with pytest.raises(WeakIsolationError) as info:
        require_strong_isolation(False)
    text = str(info.value)
    assert "\n" not in text and "'rlimits'" in text and "apt-get install bubblewrap" in text
    assert "READ AND WRITE your files" in text and "OUT/students/*/results.json" in text
    assert "network" in text and isinstance(info.value, SandboxError)
    monkeypatch.setattr(isolation, "isolation_available", lambda: UNSHARE)
    monkeypatch.setattr(os, "geteuid", lambda: 0)
    monkeypatch.setattr(isolation, "private_uid_possible", lambda: False)
    with pytest.raises(WeakIsolationError, match="runs as root.*no network"):
        require_strong_isolation(False)


# --------------------------------------------------------------------------- warnings


def test_warnings_raised_by_a_call_are_counted(tmp_path):
    (tmp_path / "diffuse.py").write_text(
        "import warnings\nimport numpy as np\n"
        "def divide():\n    return np.float64(1) / np.zeros(3)\n"
        "def clean():\n    return np.ones(3)\n"
        "def twice():\n    return [np.float64(1) / np.zeros(1) for _ in range(2)]\n"
        "def reset_then_divide():\n    warnings.resetwarnings()\n    return divide()\n"
        "def handled():\n    with np.errstate(divide='ignore'):\n        return divide()\n"
        "def warn_then_fail():\n    warnings.warn('careful')\n    raise ValueError('no')\n"
    )
    names = ["divide", "clean", "twice", "reset_then_divide", "handled", "warn_then_fail",
             "divide"]
    result = run(None, [Call(n) for n in names], folder=tmp_path)
    got = dict(zip(names, (c.warnings for c in result.calls), strict=True))
    assert result.calls[0].warnings >= 1 and result.calls[-1].warnings >= 1  # each call
    assert got["clean"] == 0 and got["handled"] == 0 and got["twice"] == 2
    assert got["reset_then_divide"] >= 1  # resetting the filters does not hide it
    assert not result.calls[5].ok and got["warn_then_fail"] == 1
    np.testing.assert_array_equal(values(result.calls[0])[0], [np.inf] * 3)  # values unchanged
    assert "RuntimeWarning: divide by zero" in result.output  # still shown to the student


# --------------------------------------------------------------------------- mutants


def _npy(array, allow_pickle=True):
    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=allow_pickle)
    return buf.getvalue()


def check_decoder(decode):
    """`decode` loads numeric .npy blobs exactly and refuses everything else."""
    for good in (np.arange(6.0).reshape(2, 3), np.array(True), np.arange(3, dtype=">i4")):
        got = decode(_npy(good))
        assert type(got) is np.ndarray and got.dtype.isnative
        np.testing.assert_array_equal(got, good)
    for bad in (np.array([None]), np.array(["x"]), np.zeros(2, dtype=[("a", "f8")]),
                np.array([1 + 1j])):
        try:
            decode(_npy(bad))
        except ValueError:
            continue
        raise AssertionError(f"accepted dtype {bad.dtype}")


def _frame(request_id, blobs, warned=0):
    parts = [b"LLR2", struct.pack("<QBII", request_id, 0, len(blobs), warned)]
    for blob in blobs:
        parts += [struct.pack("<Q", len(blob)), blob]
    return b"".join(parts)


def check_reader(reader_class):
    """The reply reader splits frames, refuses bad magic, and refuses a payload over its
    ``limit`` as soon as the length fields arrive (before the payload is buffered)."""
    frame = _frame(3, [_npy(np.ones(2))], warned=5)
    reader = reader_class()
    reader.feed(frame[:10])
    assert reader.take() is None
    reader.feed(frame[10:])
    reply = reader.take()
    assert reply.request_id == 3 and reply.values[0].tolist() == [1.0, 1.0]
    assert reply.warnings == 5 and reply.size == len(_npy(np.ones(2)))
    reader = reader_class()
    try:
        reader.feed(b"XXXX" + frame[4:])
        reader.take()
    except protocol.ProtocolError:
        pass
    else:
        raise AssertionError("accepted bad magic")
    blob = _npy(np.ones(8))  # 64 data bytes + the .npy header
    two = _frame(7, [blob, blob])
    announced_only = two[: 4 + 17 + 8 + len(blob) + 8]  # both length fields, not the 2nd payload
    for limit, data in ((1 << 20, _frame(7, [b""])[:-8] + struct.pack("<Q", 1 << 62)),
                        (len(blob) + 10, announced_only)):
        reader = reader_class()
        reader.limit = limit
        try:
            reader.feed(data)
            reader.take()
        except protocol.ReplyTooLarge as exc:
            assert exc.request_id == 7 and exc.announced > limit
            continue
        raise AssertionError(f"buffered a reply over the limit of {limit}")
    reader = reader_class()
    reader.limit = 2 * len(blob)
    reader.feed(two)
    assert len(reader.take().values) == 2  # exactly at the limit is accepted


def test_protocol_checks_pass_on_the_real_code():
    check_decoder(protocol.decode_array)
    check_reader(protocol.ReplyReader)


def _decode_trusting(blob):
    return np.load(io.BytesIO(blob), allow_pickle=True)


def _decode_no_kind_check(blob):
    return np.load(io.BytesIO(blob), allow_pickle=False)


class _ReaderNoCaps(protocol.ReplyReader):
    def _check_partial(self):
        pass

    def take(self):
        try:
            return super().take()
        except protocol.ProtocolError:
            return None


@pytest.mark.parametrize("mutant", [_decode_trusting, _decode_no_kind_check])
def test_decoder_mutants_are_rejected(mutant):
    with pytest.raises(AssertionError):
        check_decoder(mutant)


def test_reader_mutant_is_rejected():
    with pytest.raises(AssertionError):
        check_reader(_ReaderNoCaps)


def test_pickle_blob_is_refused_even_though_it_loads_with_pickles():
    blob = _npy(np.array([pickle.loads(pickle.dumps({"k": 1}))], dtype=object))
    assert _decode_trusting(blob)[0] == {"k": 1}
    with pytest.raises(ValueError):
        protocol.decode_array(blob)


def test_file_size_limit():
    limits = Limits(file_bytes=4 << 20)
    result = run("memory_hog", [Call("disk_hog", ("/tmp/big" if BEST == BUBBLEWRAP else "big",)),
                                Call("fine")], limits=limits)
    assert not result.calls[0].ok and "File too large" in result.calls[0].error
    assert result.calls[1].ok


def test_cpu_limit_kills_the_worker():
    limits = Limits(call_timeout_s=20.0, cpu_s=1)
    result = run("infinite_loop", [Call("hang", (0,)), Call("good", (1,))], limits=limits)
    # unshare --fork loses the child's signal (see runner.exit_text), and a forked worker is
    # its namespace's init, which ignores SIGXCPU (the hard limit's SIGKILL comes at the same
    # second): the message says so
    plain = run_module.__module__ == "autograder.sandbox.runner" and BEST != UNSHARE
    expected = "SIGXCPU (CPU time limit)" if plain else "CPU time limit"
    assert not result.calls[0].timed_out and expected in result.calls[0].error
    assert float(values(result.calls[1])[0]) == 2.0


@needs_root
@needs_bwrap
def test_worker_runs_unprivileged():
    result = run("processes", [Call("whoami")])
    uid, euid, caps, no_new_privs = values(result.calls[0])[0]
    assert uid != 0 and euid != 0 and caps == 0 and no_new_privs == 1


def _load_worker():
    import importlib.util

    spec = importlib.util.spec_from_file_location("lightlab_sandbox_worker",
                                                  Path(protocol.__file__).with_name("worker.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # trusted code; main() runs only as __main__
    return module


def check_to_blobs(to_blobs):
    """Numbers convert exactly; a hostile object is refused without running its methods."""
    blobs, problem = to_blobs((np.arange(3.0), [1, 2], 2.5), np)
    assert problem is None and len(blobs) == 3
    np.testing.assert_array_equal(protocol.decode_array(blobs[1]), [1, 2])
    touched = []

    class Hostile:
        __class__ = property(lambda self: np.ndarray)  # isinstance() would believe this

        def __array__(self, dtype=None, copy=None):
            touched.append("__array__")
            return np.zeros(3)

        def __len__(self):
            touched.append("__len__")
            return 3

        def __getitem__(self, index):
            touched.append("__getitem__")
            return 0.0

    for hostile in (Hostile(), [1.0, Hostile()]):
        blobs, problem = to_blobs(hostile, np)
        assert blobs is None and "not a numeric array" in problem, problem
    assert touched == [], touched


def _to_blobs_naive(result, np_):
    items = result if isinstance(result, (tuple, list)) else (result,)
    blobs = []
    for item in items:
        array = np_.asarray(item)
        if array.dtype.kind not in "biuf":
            return None, "not a numeric array"
        buf = io.BytesIO()
        np_.save(buf, array)
        blobs.append(buf.getvalue())
    return blobs, None


def test_worker_conversion_passes_on_the_real_code():
    check_to_blobs(_load_worker()._to_blobs)


def test_worker_conversion_mutant_is_rejected():
    with pytest.raises(AssertionError):
        check_to_blobs(_to_blobs_naive)


def test_the_worker_reads_the_graders_arrays_as_numpy_does():
    # the worker reads the arguments' .npy headers without NumPy's literal_eval: every array
    # the grader can send comes out as np.load gives it (values, dtype, shape, memory order,
    # owned and writable), and a header of another form goes to np.load itself
    load = _load_worker()._load_array
    rng = np.random.default_rng(7)
    arrays = [np.float64(2.5) * np.ones(()), np.zeros((0, 3)), np.arange(6, dtype=np.uint8),
              rng.random((4, 5, 3)), np.asfortranarray(rng.random((3, 4))),
              rng.random((2, 3)).astype(">f4"), np.array([True, False]),
              rng.integers(-9, 9, (2, 2, 2, 2), dtype=np.int16), rng.random((1, 1, 7)).T,
              np.arange(12, dtype=np.int64).reshape(3, 4)[:, ::2]]
    for array in arrays:
        blob = _npy(array)
        got, want = load(blob, np), np.load(io.BytesIO(blob), allow_pickle=False)
        assert got.dtype == want.dtype and got.shape == want.shape, (got.dtype, got.shape)
        assert got.flags.c_contiguous == want.flags.c_contiguous
        assert got.flags.f_contiguous == want.flags.f_contiguous
        assert got.flags.writeable and got.flags.owndata
        np.testing.assert_array_equal(got, want)
    wide = np.lib.format.header_data_from_array_1_0(np.zeros(3))
    stream = io.BytesIO()
    np.lib.format.write_array_header_2_0(stream, wide)  # format 2.0: not the fast path
    np.testing.assert_array_equal(load(stream.getvalue() + np.zeros(3).tobytes(), np), [0, 0, 0])
    with pytest.raises(ValueError):  # a header that lies about the length: np.load says so
        load(_npy(np.zeros(4))[:-8], np)


def test_a_list_is_one_value_and_a_tuple_several(tmp_path):
    """A correct function may return ``v.tolist()``: one array. A tuple is several values."""
    (tmp_path / "diffuse.py").write_text(
        "import numpy as np\n"
        "def as_list(v):\n    return (np.asarray(v) / 5.0).tolist()\n"
        "def as_tuple(v):\n    return np.asarray(v), 2.0\n"
    )
    result = run(None, [Call("as_list", ((3.0, 4.0, 0.0),)), Call("as_tuple", ((1.0, 2.0),))],
                 folder=tmp_path)
    (one,) = values(result.calls[0])
    np.testing.assert_array_equal(one, [0.6, 0.8, 0.0])
    first, second = values(result.calls[1])
    np.testing.assert_array_equal(first, [1.0, 2.0])
    assert second.shape == () and float(second) == 2.0


@pytest.mark.parametrize("mode", MODES)
def test_a_student_error_names_the_students_own_lines(tmp_path, mode):
    """``ZeroDivisionError: division by zero`` alone sends a student hunting; the message names
    the lines of the student's own files (innermost first), never the worker's or NumPy's."""
    (tmp_path / "diffuse.py").write_text(
        "import numpy as np\n"
        "def _scale(x):\n    return x / 0\n"
        "def lambert(n, l):\n    return _scale(1)\n"
        "def normalize(v):\n    return np.linalg.norm(v, axis='x')\n")
    result = run_module(tmp_path, "diffuse", [Call("lambert", (N, L)), Call("normalize", (N,))],
                        limits=FAST, isolation=mode)
    first, second = (c.error for c in result.calls)
    assert first == ("ZeroDivisionError: division by zero (at diffuse.py line 3, in _scale: "
                     "return x / 0; called from diffuse.py line 5, in lambert: "
                     "return _scale(1))"), first
    assert "diffuse.py line 7, in normalize" in second and "worker" not in second, second
    assert "numpy" not in second.split("(at ")[1], second


def test_uid_drop_without_landlock_is_refused_unless_allowed(monkeypatch):
    # without Landlock a run under uid-drop reads the host's world-readable files (a stray
    # copy of a reference among them): not a level to grade with unless allowed
    from autograder.sandbox import (
        UIDDROP,
        WeakIsolationError,
        is_strong,
        isolation,
        require_strong_isolation,
    )

    monkeypatch.setattr(isolation, "isolation_available", lambda: UIDDROP)
    monkeypatch.setattr(isolation, "landlock_abi", lambda: 3)
    assert is_strong(UIDDROP) and require_strong_isolation(False) == UIDDROP
    monkeypatch.setattr(isolation, "landlock_abi", lambda: 0)
    assert not is_strong(UIDDROP)
    with pytest.raises(WeakIsolationError) as info:
        require_strong_isolation(False)
    text = str(info.value)
    assert "\n" not in text and "without Landlock" in text and "world-readable" in text
    assert "--allow-weak-isolation" in text and "apt-get install bubblewrap" in text
    assert require_strong_isolation(True) == UIDDROP
