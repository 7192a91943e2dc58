"""Grading speed: one submission's hidden suite, the sandbox's overhead, and a class.

    .venv/bin/python benchmarks/grade.py [--class-size 200] [--jobs 2] [--repeat 3]

Prints:
* the one-time preparation (reference values and reference renders, done once per run),
* one submission's full hidden suite through the sandbox (median of --repeat; target <= 3 s),
* the sandbox's overhead: one run_module with a single trivial call (worker start, import,
  reply), median of 10,
* a class of --class-size submissions made of copies of the sample class (examples/class,
  including the student whose module hangs on import) graded with --jobs (target <= 5 min).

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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--class-size", type=int, default=200)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)

    from autograder import EXAMPLES_DIR
    from autograder.checks import all_checks, prepare, run_checks
    from autograder.grade import grade_class
    from autograder.sandbox import Call, isolation_available, run_module
    from autograder.stubs import flat_solution

    print(f"isolation: {isolation_available()}")
    checks = all_checks()
    t0 = time.perf_counter()
    prepare(checks)
    print(f"prepare (reference values + renders, once per run): {time.perf_counter() - t0:.2f} s")

    with tempfile.TemporaryDirectory(prefix="lightlab-bench-") as tmp:
        tmp = Path(tmp)
        ref = tmp / "reference"
        ref.mkdir()
        for src in (ROOT / "solutions").glob("*.py"):
            if src.name != "__init__.py":
                (ref / src.name).write_text(flat_solution(src.read_text(), src.name))

        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            run = run_checks(ref, checks)
            times.append(time.perf_counter() - t0)
        total = sum(r.score for r in run.results)
        print(f"one submission, full hidden suite ({len(checks)} checks, "
              f"{sum(len(c.calls) for c in checks)} first-round calls): median "
              f"{statistics.median(times):.2f} s over {args.repeat} (score {total:g}; "
              f"target <= 3 s)")

        overhead = []
        for _ in range(10):
            t0 = time.perf_counter()
            run_module(ref, "color", [Call("luminance", ((1.0, 1.0, 1.0),))])
            overhead.append(time.perf_counter() - t0)
        print(f"sandbox overhead (one run_module, one trivial call): median "
              f"{1000 * statistics.median(overhead):.0f} ms, max {1000 * max(overhead):.0f} ms")

        subs = tmp / "class"
        subs.mkdir()
        sample = sorted(p for p in (EXAMPLES_DIR / "class").iterdir() if p.is_dir())
        for i in range(args.class_size):
            src = sample[i % len(sample)]
            shutil.copytree(src, subs / f"{src.name}-{i:04d}")
        t0 = time.perf_counter()
        counts = grade_class(subs, tmp / "out", jobs=args.jobs, progress=True, checks=checks)
        wall = time.perf_counter() - t0
        print(f"class of {args.class_size} (copies of {len(sample)} sample students, "
              f"--jobs {args.jobs}): {wall:.1f} s = {wall / 60:.2f} min "
              f"({wall / max(args.class_size, 1):.2f} s per submission; target <= 5 min); "
              f"{counts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
