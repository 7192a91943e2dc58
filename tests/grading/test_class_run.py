"""``lightlab grade`` as an instructor meets it: what was not graded and why, the wrong
folder, a second class in the same --out, the default --jobs, and Ctrl-C."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from autograder import EXAMPLES_DIR, ROOT
from autograder.grading import grade

LIGHTLAB = [sys.executable, "-m", "autograder.cli"]
WEAK_OK = ("--allow-weak-isolation",)
GOOD = EXAMPLES_DIR / "class" / "perfect" / "color.py"


def lightlab(*args, **kw):
    return subprocess.run([*LIGHTLAB, *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, timeout=600, **kw)


def rows(out):
    with open(out / "grades.csv", newline="") as fh:
        return {r[0]: r for r in list(csv.reader(fh))[1:]}


def _student(subs, sid, *files):
    (subs / sid).mkdir(parents=True)
    for f in files:
        shutil.copy(f, subs / sid / f.name)


@pytest.mark.parametrize("layout, expected", [
    ("empty", "holds no submissions (expected one sub-folder or .zip per student); it is "
              "empty"),
    ("one student", "looks like one student's submission"),
    ("nbgrader root", "submitted"),
    ("loose files", "found 2 other file(s)"),
])
def test_the_wrong_folder_is_refused_in_one_line(tmp_path, layout, expected):
    subs = tmp_path / "subs"
    subs.mkdir()
    if layout == "one student":
        for name in ("color.py", "diffuse.py"):
            shutil.copy(EXAMPLES_DIR / "class" / "perfect" / name, subs)
    elif layout == "nbgrader root":
        (subs / "nbgrader_config.py").write_text("c = get_config()\n")
        (subs / "source").mkdir()
    elif layout == "loose files":
        (subs / "roster.csv").write_text("ann\n")
        (subs / "README.md").write_text("hi\n")
    p = lightlab("grade", subs, "--out", tmp_path / "out", *WEAK_OK)
    assert p.returncode == 2, p.stdout + p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], p.stderr
    assert not (tmp_path / "out").exists()  # nothing written


def test_entries_not_graded_are_reported_not_counted(tmp_path):
    """A corrupt zip, notebooks only and module files in two assignment folders: each is
    'not graded' with its reason (summary, rejected.txt, exit 1), never a row of zeros."""
    subs = tmp_path / "subs"
    _student(subs, "ann", GOOD)
    (subs / "bob.zip").write_bytes(b"PK\x03\x04 this is not a zip")
    (subs / "cy").mkdir()
    (subs / "cy" / "7.1_color.ipynb").write_text("{}")
    for folder in ("hw1", "hw2"):
        (subs / "dee" / folder).mkdir(parents=True)
        shutil.copy(GOOD, subs / "dee" / folder / "color.py")
    out = tmp_path / "out"
    p = lightlab("grade", subs, "--out", out, *WEAK_OK)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "1 graded" in p.stdout and "3 not graded" in p.stdout and "of 4 submissions" in (
        p.stdout), p.stdout
    assert set(rows(out)) == {"ann"}
    reasons = dict(line.split(": ", 1) for line in (out / "rejected.txt").read_text()
                   .splitlines())
    assert set(reasons) == {"bob", "cy", "dee"}
    assert "the .py modules are what is graded" in reasons["cy"]
    assert "several folders" in reasons["dee"] and "hw1" in reasons["dee"]
    for sid in ("bob", "cy", "dee"):  # the student is told too
        data = json.loads((out / "students" / sid / "results.json").read_text())
        assert data["score"] == 0 and "not graded" in data["output"]
    # a rerun resumes: the same report, nothing regraded
    again = lightlab("grade", subs, "--out", out, *WEAK_OK)
    assert again.returncode == 1 and "0 graded, 1 already graded" in again.stdout, again.stdout
    assert "3 not graded" in again.stdout


def test_a_second_class_in_the_same_out_leaves_the_first_named(tmp_path):
    first, second, out = tmp_path / "first", tmp_path / "second", tmp_path / "out"
    _student(first, "ann", GOOD)
    _student(first, "bob", GOOD)
    _student(second, "cy", GOOD)
    assert lightlab("grade", first, "--out", out, *WEAK_OK).returncode == 0
    p = lightlab("grade", second, "--out", out, *WEAK_OK)
    assert p.returncode == 0, p.stderr
    assert set(rows(out)) == {"cy"}
    warning = [line for line in p.stderr.splitlines() if "not in this class" in line]
    assert len(warning) == 1 and "ann, bob" in warning[0], p.stderr


def test_default_jobs_is_the_cpus_capped_by_memory():
    gib = 1 << 30
    assert grade.default_jobs(cpus=8, available_bytes=1000 * gib) == 8
    per_job = grade.JOB_MEMORY_BYTES
    assert grade.default_jobs(cpus=8, available_bytes=3 * per_job + 1) == 3
    assert grade.default_jobs(cpus=8, available_bytes=per_job // 2) == 1
    here = grade.default_jobs()
    assert 1 <= here <= len(os.sched_getaffinity(0))


def test_student_ids_say_how_to_rename(tmp_path):
    subs = tmp_path / "subs"
    _student(subs, "Alice Smith_12345", GOOD)
    _student(subs, "bob", GOOD)
    p = lightlab("grade", subs, "--out", tmp_path / "out", *WEAK_OK)
    line = next(x for x in (tmp_path / "out" / "rejected.txt").read_text().splitlines()
                if x.startswith("Alice"))
    assert "Alice_Smith_12345" in line, line  # the name it could have, deterministically
    assert "letters, digits" in line
    assert p.returncode == 1


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_promptly_and_keeps_what_is_complete(tmp_path, signum):
    subs = tmp_path / "subs"
    for i in range(40):
        shutil.copytree(EXAMPLES_DIR / "class" / "perfect", subs / f"s{i:02d}")
    out = tmp_path / "out"
    proc = subprocess.Popen([*LIGHTLAB, "grade", str(subs), "--out", str(out), "--jobs", "2",
                             *WEAK_OK], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and len(list(out.glob("students/*/results.json"))) < 2:
        time.sleep(0.2)
    assert proc.poll() is None, "the class finished before it could be interrupted"
    sent = time.monotonic()
    proc.send_signal(signum)
    stdout, stderr = proc.communicate(timeout=120)
    stopped = time.monotonic() - sent
    assert proc.returncode == 130, stderr
    # the whole class takes minutes; stopping is a matter of seconds (generous for a loaded CI)
    assert stopped < 15, stopped
    assert "Traceback" not in stderr, stderr
    said = [line for line in stderr.splitlines() if "interrupted" in line]
    assert len(said) == 1 and "again" in said[0], stderr
    complete = {p.parent.name for p in out.glob("students/*/results.json")}
    assert 2 <= len(complete) < 40
    assert set(rows(out)) == complete  # grades.csv agrees with the results on disk
    for sid in complete:
        data = json.loads((out / "students" / sid / "results.json").read_text())
        assert data["score"] == 100, (sid, data["score"])  # never a half-graded student
    leftovers = subprocess.run(["pgrep", "-f", str(subs)], capture_output=True, text=True)
    assert leftovers.stdout.strip() == "", leftovers.stdout


def test_assignment_picks_the_folder_when_a_submission_has_several(tmp_path):
    subs = tmp_path / "subs"
    for folder in ("hw1", "hw2"):
        (subs / "dee" / folder).mkdir(parents=True)
    shutil.copy(GOOD, subs / "dee" / "hw2" / "color.py")
    (subs / "dee" / "hw1" / "color.py").write_text("def scale_rgb(c, k):\n    return c\n")
    _student(subs, "ann", GOOD)  # a flat submission is graded as it is
    out = tmp_path / "out"
    p = lightlab("grade", subs, "--out", out, *WEAK_OK)
    assert p.returncode == 1 and "--assignment NAME" in (out / "rejected.txt").read_text()
    p = lightlab("grade", subs, "--out", out, "--assignment", "hw2", *WEAK_OK)
    assert p.returncode == 0, p.stdout + p.stderr
    graded = rows(out)
    assert graded["dee"][1] == graded["ann"][1] and float(graded["dee"][1]) > 0
    p = lightlab("grade", subs, "--out", tmp_path / "out3", "--assignment", "hw3", *WEAK_OK)
    reasons = (tmp_path / "out3" / "rejected.txt").read_text()
    assert p.returncode == 1 and "no folder 'hw3'" in reasons and "'hw1'" in reasons


def test_a_rerun_removes_what_a_killed_run_left_half_written(tmp_path):
    """``kill -9`` between writing a temporary file and renaming it leaves ``.NAME.XXXX.tmp``;
    the next run removes every such file and nothing else."""
    subs, out = tmp_path / "subs", tmp_path / "out"
    _student(subs, "ann", GOOD)
    assert lightlab("grade", subs, "--out", out, *WEAK_OK).returncode == 0
    stale = [out / ".grades.csv.k2j3.tmp", out / "students" / "ann" / ".report.html.x1.tmp"]
    for path in stale:
        path.write_text("half")
    keep = out / "students" / "ann" / "notes.tmp"  # not one of ours: left alone
    keep.write_text("mine")
    assert lightlab("grade", subs, "--out", out, *WEAK_OK).returncode == 0
    assert not any(p.exists() for p in stale) and keep.exists()
