"""The sandbox's overhead per isolation level: one run_module with a single trivial call
(worker start, seccomp filter, import, reply), median and minimum of --repeat runs.

    .venv/bin/python benchmarks/isolation_levels.py [--repeat 8]

Levels that do not work here are listed as such. uid-drop needs an interpreter that other
users can read: where the grader's own is not (a pyenv under /root), the system's python of
the same version runs the worker with the same NumPy, as tests/sandbox/test_uid_drop.py does.
Timings are measurements for this machine, printed, never asserted.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

from autograder.sandbox import Call, SandboxError, isolation, run_module
from autograder.sandbox.isolation import LEVELS


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=8)
    args = parser.parse_args()
    lay = isolation.layout()
    system = Path(f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor}")
    if not isolation.readable_by_others(os.path.dirname(lay.python)) and system.exists():
        fake = dataclasses.replace(lay, python=str(system), prefix="/usr")
        isolation.layout = lambda: fake
    folder = Path(tempfile.mkdtemp(prefix="lightlab-bench-"))
    folder.chmod(0o755)
    try:
        (folder / "diffuse.py").write_text(
            "import numpy as np\ndef f(x):\n    return np.asarray(x) * 2\n")
        print(f"interpreter {isolation.layout().python}; seccomp "
              f"{'on' if isolation.seccomp_filter() else 'off'}")
        for level in LEVELS:
            times = []
            try:
                for _ in range(args.repeat):
                    start = time.perf_counter()
                    result = run_module(folder, "diffuse", [Call("f", (1.0,))], isolation=level)
                    times.append(time.perf_counter() - start)
                    if not result.calls[0].ok:
                        raise SandboxError(result.calls[0].error)
            except SandboxError as exc:
                print(f"{level:16s} not usable here: {str(exc)[:100]}")
                continue
            print(f"{level:16s} median {statistics.median(times) * 1e3:5.0f} ms   "
                  f"min {min(times) * 1e3:5.0f} ms   ({args.repeat} runs)")
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
