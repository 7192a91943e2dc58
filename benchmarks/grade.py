"""Grading speed: the one-time preparation, one submission's hidden suite, the sandbox's
overhead, and a whole class end to end.

    .venv/bin/python benchmarks/grade.py [--class-size 200] [--jobs 2] [--repeat 3]

Prints, in this order:
* the one-time preparation (inputs, reference values and reference renders of every check,
  done once per grading run, before any submission),
* a class of --class-size submissions graded with --jobs, and the end-to-end figure that
  includes the preparation (what ``lightlab grade`` costs from start to grades.csv; target
  <= 5 min). The class is the sample class (examples/class: 6 distinct submissions, including
  the student whose module hangs on import) copied round-robin to --class-size folders, so it
  measures throughput on those 6 programs, not on 200 different ones,
* one submission's full hidden suite through the sandbox (median of --repeat), for the
  reference and for the slowest correct sample student (examples/class/perfect: loops over
  triangles, a Python rasterizer with bounding boxes); target <= 3 s,
* the sandbox's overhead: one run_module with a single trivial call (worker start, import,
  reply), median of 10.

Timings are measurements for this machine, printed, never asserted.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def _suite(folder, checks, repeat):
    from autograder.checks import run_checks

    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run = run_checks(folder, checks)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), max(times), sum(r.score for r in run.results)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class-size", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from autograder import EXAMPLES_DIR
    from autograder.authoring.stubs import flat_solution
    from autograder.checks import all_checks, prepare
    from autograder.grading.grade import grade_class
    from autograder.sandbox import Call, isolation_available, run_module

    print(f"isolation: {isolation_available()}")
    with tempfile.TemporaryDirectory(prefix="lightlab-bench-") as tmp:
        tmp = Path(tmp)
        sample = sorted(p for p in (EXAMPLES_DIR / "class").iterdir() if p.is_dir())
        subs = tmp / "class"
        subs.mkdir()
        for i in range(args.class_size):
            src = sample[i % len(sample)]
            shutil.copytree(src, subs / f"{src.name}-{i:04d}")

        start = time.perf_counter()
        checks = all_checks()
        prepare(checks)
        prep = time.perf_counter() - start
        print(f"one-time preparation (inputs, reference values and renders of {len(checks)} "
              f"checks): {prep:.2f} s")
        t0 = time.perf_counter()
        run = grade_class(subs, tmp / "out", jobs=args.jobs, progress=True, checks=checks)
        counts = {"graded": run.graded, "not graded": len(run.not_graded)}
        wall = time.perf_counter() - t0
        end_to_end = time.perf_counter() - start
        print(f"class of {args.class_size} = {len(sample)} distinct sample submissions "
              f"({', '.join(p.name for p in sample)}) copied round-robin, --jobs {args.jobs}: "
              f"grading {wall:.1f} s ({wall / max(args.class_size, 1):.2f} s per submission); "
              f"end to end with the preparation {end_to_end:.1f} s = {end_to_end / 60:.2f} min "
              f"(target <= 5 min); {counts}")

        ref = tmp / "reference"
        ref.mkdir()
        for src in (ROOT / "solutions").glob("*.py"):
            if src.name != "__init__.py":
                (ref / src.name).write_text(flat_solution(src.read_text(), src.name))
        n_calls = sum(len(c.calls) for c in checks)
        for name, folder in (("reference", ref), ("perfect (slowest correct sample)",
                                                  EXAMPLES_DIR / "class" / "perfect")):
            med, worst, total = _suite(folder, checks, args.repeat)
            print(f"one submission, full hidden suite, {name} ({len(checks)} checks, {n_calls} "
                  f"first-round calls): median {med:.2f} s, max {worst:.2f} s over "
                  f"{args.repeat} (score {total:g}; target <= 3 s)")

        overhead = []
        for _ in range(10):
            t0 = time.perf_counter()
            run_module(ref, "color", [Call("luminance", ((1.0, 1.0, 1.0),))])
            overhead.append(time.perf_counter() - t0)
        print(f"sandbox overhead (one run_module, one trivial call): median "
              f"{1000 * statistics.median(overhead):.0f} ms, max {1000 * max(overhead):.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
