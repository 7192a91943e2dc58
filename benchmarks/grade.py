"""Grading speed, before and after the fork server, in one run: the one-time preparation, a
profile of one submission's grading, one submission's hidden suite, what Landlock costs (the
suite with it on and off, interleaved), the sandbox's overhead, a whole class end to end with
the default --jobs, and the class on a Dask LocalCluster with 1 and 2 workers.

    .venv/bin/python benchmarks/grade.py [--class-size 200] [--jobs N] [--repeat 3]
                                         [--dask-workers 1,2] [--dask-class-size N]
                                         [--no-baseline]

"baseline" is the tree before the fork server, in this same process: every module run starts a
sandbox of its own (bubblewrap, an interpreter, the NumPy import: ``forkserver.usable`` turned
off), every image of every student is PNG-encoded (the encoder's cache turned off), a module's
import has a whole call's CPU budget (``rubric.IMPORT_CPU_S`` set to ``CALL_CPU_S``) and every
returned ``.npy`` header is read by NumPy's own reader. (Not undone: CIEDE2000 only on the
pixels whose codes differ.) "forked" is the default path: one sandbox per submission whose
zygote forks each module run (:mod:`autograder.sandbox.forkserver`) from the submission's
modules compiled once, and PNGs encoded once per distinct image. Both grade with the same
checks, prepared once.

The class is the sample class (examples/class: 6 distinct submissions, including ``crashy``,
whose cel.py spins at import until the import's CPU budget, ``rubric.IMPORT_CPU_S``) copied
round-robin to --class-size folders, so it measures throughput on those 6 programs, not on 200
different ones. The load average is printed before each class, since the machine may be
shared: compare ratios within one run. Timings are measurements for this machine, printed,
never asserted.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def _load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.1f} (1 min), {five:.1f} (5 min) on {os.cpu_count()} CPUs"


@contextlib.contextmanager
def _baseline(on: bool):
    """The tree before the fork server: a sandbox per module run, every PNG encoded, the
    import on a call's budget, NumPy's .npy header reader."""
    from autograder.grading import report, rubric
    from autograder.sandbox import forkserver, protocol

    if not on:
        yield
        return
    saved = (forkserver.usable, report._PNG_CACHE_SIZE, rubric.IMPORT_CPU_S,
             protocol._canonical_header)
    forkserver.usable = lambda: False
    report._PNG_CACHE_SIZE = 0
    report._PNG_CACHE.clear()
    rubric.IMPORT_CPU_S = rubric.CALL_CPU_S
    protocol._canonical_header = lambda blob: None
    try:
        yield
    finally:
        (forkserver.usable, report._PNG_CACHE_SIZE, rubric.IMPORT_CPU_S,
         protocol._canonical_header) = saved


class _Timed:
    """run_module wrapper adding up each run's wall clock and its calls' own seconds."""

    def __init__(self, inner):
        self.inner, self.runs, self.wall, self.calls, self.cpu = inner, 0, 0.0, 0.0, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        result = self.inner(*args, **kwargs)
        self.wall += time.perf_counter() - t0
        self.runs += 1
        self.calls += sum(c.seconds for c in result.calls)
        self.cpu += sum(c.cpu_seconds for c in result.calls)
        return result


@contextlib.contextmanager
def _timing(module, names, totals):
    saved = {n: getattr(module, n) for n in names}

    def wrap(name, fn):
        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                totals[name] = totals.get(name, 0.0) + time.perf_counter() - t0
        return timed

    for n, fn in saved.items():
        setattr(module, n, wrap(n, fn))
    try:
        yield
    finally:
        for n, fn in saved.items():
            setattr(module, n, fn)


def profile(folder: Path, checks, out: Path, *, baseline: bool) -> dict:
    """Where one submission's grading goes (wall seconds)."""
    from autograder.grading import compare, grade, report
    from autograder.grading.engine import run_checks
    from autograder.sandbox import forkserver
    from autograder.sandbox import run_module as plain

    totals: dict[str, float] = {}
    with _baseline(baseline), _timing(compare, ("compare_images", "heatmap"), totals), \
            _timing(report, ("image_png",), totals), _timing(grade, ("write_report",), totals):
        t0 = time.perf_counter()
        if baseline:
            timed = _Timed(plain)
            start = 0.0
            run = run_checks(folder, checks, run_module=timed)
        else:
            with forkserver.ForkServer(folder) as server:
                start = time.perf_counter() - t0
                timed = _Timed(server.run_module)
                run = run_checks(folder, checks, run_module=timed)
        suite = time.perf_counter() - t0
        grade.write_student(out, "warm-up", run)  # the class's earlier students fill the cache
        totals.pop("image_png", None), totals.pop("write_report", None)
        t1 = time.perf_counter()
        grade.write_student(out, folder.name, run)
        write = time.perf_counter() - t1
    return {"suite": suite, "runs": timed.runs, "server": start,
            "sandbox": timed.wall - timed.calls, "calls": timed.calls, "cpu": timed.cpu,
            "grader": suite - timed.wall - start,
            "compare": totals.get("compare_images", 0.0) + totals.get("heatmap", 0.0),
            "write": write, "png": totals.get("image_png", 0.0),
            "report": totals.get("write_report", 0.0)}


def _suite(folder, checks, repeat, baseline):
    from autograder.grading.engine import run_checks

    times = []
    with _baseline(baseline):
        for _ in range(repeat):
            t0 = time.perf_counter()
            run = run_checks(folder, checks)
            times.append(time.perf_counter() - t0)
    return statistics.median(times), max(times), sum(r.score for r in run.results)


def _class(subs, out, checks, jobs, *, baseline=False, dask=None):
    from autograder.grading import diagnose
    from autograder.grading.grade import grade_class

    shutil.rmtree(out, ignore_errors=True)
    # a class run starts with the diagnosis's outputs not yet computed, as a fresh
    # `lightlab grade` does (this process has graded other runs before)
    diagnose.OUTPUTS.clear()
    with _baseline(baseline):
        t0 = time.perf_counter()
        run = grade_class(subs, out, jobs=jobs, progress=True, checks=checks, dask=dask,
                          warn=lambda msg: None)
        return time.perf_counter() - t0, run


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class-size", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=None, help="default: grade's own default")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--dask-workers", default="1,2",
                    help="LocalCluster sizes to time (comma-separated; empty: none)")
    ap.add_argument("--dask-class-size", type=int, default=None,
                    help="class size on the cluster (default --class-size)")
    ap.add_argument("--no-baseline", action="store_true")
    args = ap.parse_args(argv)

    from autograder import EXAMPLES_DIR
    from autograder.authoring.stubs import flat_solution
    from autograder.checks import all_checks, prepare
    from autograder.grading.grade import default_jobs
    from autograder.sandbox import Call, forkserver, isolation_available, run_module

    jobs = default_jobs() if args.jobs is None else args.jobs
    modes = [("forked", False)] + ([] if args.no_baseline else [("baseline", True)])
    print(f"isolation: {isolation_available()}; fork server usable: {forkserver.usable()}; "
          f"{_load()}")
    with tempfile.TemporaryDirectory(prefix="lightlab-bench-") as tmp:
        tmp = Path(tmp)
        sample = sorted(p for p in (EXAMPLES_DIR / "class").iterdir() if p.is_dir())

        def make_class(size, name):
            subs = tmp / name
            subs.mkdir()
            for i in range(size):
                src = sample[i % len(sample)]
                shutil.copytree(src, subs / f"{src.name}-{i:04d}")
            return subs

        start = time.perf_counter()
        checks = all_checks()
        prepare(checks)
        prep = time.perf_counter() - start
        print(f"one-time preparation (inputs, reference values and renders of {len(checks)} "
              f"checks): {prep:.2f} s")

        # -- profile of one submission (colour-science imported first: once per process)
        import numpy as np

        from autograder.grading import compare

        compare.compare_images(np.zeros((2, 2, 3), np.uint8), np.ones((2, 2, 3), np.uint8))
        print("\nprofile of one submission (examples/class/perfect), wall seconds:")
        rows = {name: profile(EXAMPLES_DIR / "class" / "perfect", checks, tmp / f"p-{name}",
                              baseline=base) for name, base in reversed(modes)}
        labels = [("suite", "hidden suite (run_checks), total"),
                  ("server", "  fork server start (bubblewrap, interpreter, NumPy: once)"),
                  ("sandbox", "  sandbox per module run: start, import, exchange, kill"),
                  ("calls", "  student calls (send to reply)"),
                  ("grader", "  grader's own work (inputs out, evaluate, compare)"),
                  ("compare", "    of which ΔE00 comparisons and heatmaps"),
                  ("write", "writing images, report.html, results.json"),
                  ("png", "  of which PNG encoding"),
                  ("report", "  of which report.html")]
        names = list(rows)
        print("| part | " + " | ".join(names) + " |")
        print("|---|" + "---|" * len(names))
        for key, label in labels:
            print(f"| {label} | " + " | ".join(f"{rows[n][key]:.3f}" for n in names) + " |")
        print("| module runs (sandbox workers) | " + " | ".join(str(rows[n]["runs"])
                                                           for n in names) + " |")

        # -- one submission's hidden suite
        ref = tmp / "reference"
        ref.mkdir()
        for src in (ROOT / "solutions").glob("*.py"):
            if src.name != "__init__.py":
                (ref / src.name).write_text(flat_solution(src.read_text(), src.name))
        print()
        for label, folder in (("reference", ref), ("perfect (slowest correct sample)",
                                                   EXAMPLES_DIR / "class" / "perfect")):
            for name, base in reversed(modes):
                med, worst, total = _suite(folder, checks, args.repeat, base)
                print(f"one submission, full hidden suite, {label}, {name}: median {med:.2f} s, "
                      f"max {worst:.2f} s over {args.repeat} (score {total:g}; target <= 0.8 s)")

        # -- what Landlock costs: the same suite with it on and off, interleaved
        from autograder.sandbox import isolation

        real_abi = isolation.landlock_abi
        if real_abi() > 0:
            closed = {"on": [], "off": []}
            try:
                for _ in range(args.repeat):
                    for name in closed:
                        isolation.landlock_abi = real_abi if name == "on" else (lambda: 0)
                        closed[name].append(_suite(ref, checks, 1, False)[0])
            finally:
                isolation.landlock_abi = real_abi
            on, off = (statistics.median(closed[n]) for n in ("on", "off"))
            print(f"one submission, full hidden suite, reference, Landlock on / off "
                  f"(interleaved, {args.repeat} each): median {on:.2f} / {off:.2f} s "
                  f"({100 * (on / off - 1):+.0f} %)")
        else:
            print("Landlock: not in this kernel (its cost not measured)")

        # -- sandbox overhead
        overhead = {}
        for _ in range(10):
            for name, base in reversed(modes):
                with _baseline(base):
                    t0 = time.perf_counter()
                    forkserver.run_module(ref, "color", [Call("luminance", ((1.0, 1.0, 1.0),))]) \
                        if not base else run_module(ref, "color",
                                                    [Call("luminance", ((1.0, 1.0, 1.0),))])
                    overhead.setdefault(name, []).append(time.perf_counter() - t0)
        with forkserver.ForkServer(ref) as server:
            forked = []
            for _ in range(10):
                t0 = time.perf_counter()
                server.run_module(ref, "color", [Call("luminance", ((1.0, 1.0, 1.0),))])
                forked.append(time.perf_counter() - t0)
        print("\nsandbox overhead, one run_module with one trivial call, median of 10: "
              + ", ".join(f"{name} {1000 * statistics.median(v):.0f} ms"
                          + (" (fork server started for it)" if name == "forked" else "")
                          for name, v in overhead.items())
              + f", forked from a running server {1000 * statistics.median(forked):.0f} ms")

        # -- the class
        subs = make_class(args.class_size, "class")
        walls = {}
        for name, base in reversed(modes if args.class_size else []):
            print(f"\nclass of {args.class_size}, {name}, --jobs {jobs}; {_load()}")
            wall, run = _class(subs, tmp / f"out-{name}", checks, jobs, baseline=base)
            walls[name] = wall
            print(f"class of {args.class_size} ({', '.join(p.name for p in sample)} copied "
                  f"round-robin), {name}, --jobs {jobs}: {wall:.1f} s = {wall / 60:.2f} min "
                  f"({wall / max(args.class_size, 1):.3f} s per submission; with the "
                  f"preparation {wall + prep:.1f} s); {run.graded} graded")
        if len(walls) == 2:
            print(f"class: forked / baseline = {walls['forked'] / walls['baseline']:.2f} "
                  f"(target: 200 in <= 2 min)")

        # -- Dask
        sizes = [int(v) for v in args.dask_workers.split(",") if v.strip()]
        if sizes:
            try:
                from distributed import LocalCluster
            except ImportError:
                print("\nDask: not installed (pip install 'lightlab[dask]'); skipped")
                return 0
            dsize = args.dask_class_size or args.class_size
            dsubs = subs if dsize == args.class_size else make_class(dsize, "dask-class")
            dwalls = {}
            for n in sizes:
                with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster:
                    print(f"\nDask LocalCluster, {n} worker(s) x 1 thread; {_load()}")
                    wall, run = _class(dsubs, tmp / f"out-dask-{n}", checks, jobs,
                                       dask=cluster.scheduler_address)
                dwalls[n] = wall
                print(f"class of {dsize} on {n} Dask worker(s): {wall:.1f} s "
                      f"({wall / max(dsize, 1):.3f} s per submission, "
                      f"{n * wall / max(dsize, 1):.3f} worker-seconds per submission); "
                      f"{run.graded} graded")
            if 1 in dwalls and 2 in dwalls:
                print(f"Dask: 1 worker / 2 workers = {dwalls[1] / dwalls[2]:.2f}x")
            per = min(n * w / dsize for n, w in dwalls.items())
            print(f"10 000 submissions in 10 minutes at {per:.3f} worker-seconds each: "
                  f"{10000 * per / 600:.0f} one-thread workers (one CPU core each)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
