"""Check your code against the public checks of the chapter, on your own machine.

Run it in this folder (it needs only Python and NumPy):

    python selfcheck.py                      every section
    python selfcheck.py --section diffuse    only diffuse.py (may be repeated)

It imports your modules (``color.py`` ... ``pipeline.py``) from the folder it lives in, calls
each function you write on the inputs of the public checks and on inputs of its own, and
compares what they return with the expected values stored next to it
(``selfcheck_cases.json`` and ``selfcheck_data.npz``), with the grader's tolerances. Each case
is reported as passed, stub (your function still raises NotImplementedError), wrong (with what
was expected and what came back) or error (the module cannot be imported). Functions are
checked after the functions they rely on, and the report leads with what to fix first, in the
grader's words and order: "brighten is wrong because srgb_to_linear is (see 7.1.3): ..."
(a wrong function whose helpers are wrong is sent to the first of those helpers).

Exit status: 0 when every case passed, 1 otherwise (a stub, a wrong value or a module that
cannot be imported), 2 for a wrong command line or missing data files.

The grader runs more cases, and renders whole scenes with your code; what cannot be checked
here is listed at the end, with the reason.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import traceback
import warnings
from pathlib import Path

try:
    import numpy as np
except ImportError:  # the system's Python, not the one the course's venv installed NumPy into
    sys.exit("selfcheck.py needs NumPy, which this Python does not have: run it with the "
             "Python of your course venv (.venv/bin/python selfcheck.py), or install NumPy "
             "(pip install -r requirements.txt)")

HERE = Path(__file__).resolve().parent
CASES_FILE = HERE / "selfcheck_cases.json"
DATA_FILE = HERE / "selfcheck_data.npz"
KNOWN_FORMAT = 1
SECTIONS = ("color", "normals", "diffuse", "specular", "cel", "pipeline")
#: the numeric dtype kinds a returned value may have (bool, int, uint, float)
NUMERIC = "biuf"
#: how many array entries a message shows in full
SHOW_VALUES = 6


class Wrong(Exception):
    """A case that did not pass; the message says what was expected and what came back."""


class Stub(Exception):
    """The function still raises NotImplementedError."""


# --------------------------------------------------------------------------- messages


def _number(v) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    number = float(v)
    return "0" if number == 0 else f"{number:.6g}"


def _nested(a: np.ndarray) -> str:
    if a.ndim == 0:
        return _number(a.item())
    return "[" + ", ".join(_nested(item) for item in a) + "]"


def show(x) -> str:
    """A short rendering of a value: small arrays in full, larger ones by shape."""
    a = np.asarray(x)
    if a.ndim == 0 or a.size <= SHOW_VALUES:
        return _nested(a)
    return f"array of shape {a.shape}"


# --------------------------------------------------------------------------- comparing


def compare(got, expected, case) -> None:
    """Raise Wrong unless ``got`` has the shape, dtype kind and values of ``expected`` (float
    values within the case's tolerances: the float32 ones where the input was float32 or the
    result came back in single precision)."""
    what = case["label"]
    kind = case["kind"]
    got = np.asarray(got)
    if got.shape != expected.shape:
        raise Wrong(f"{what}: expected shape {expected.shape}, got shape {got.shape}")
    if got.dtype.kind not in kind:
        names = {"f": "floating point", "iu": "integer", "ui": "integer", "u": "unsigned "
                 "integer", "b": "boolean"}
        raise Wrong(f"{what}: expected {names.get(kind, kind)} values, got dtype {got.dtype}")
    if kind == "f":
        if case["dtype64"] and got.dtype != np.float64:
            raise Wrong(f"{what}: expected float64 for float64 input, got {got.dtype}")
        single = not case["dtype64"] or got.dtype.itemsize < 8
        rtol = case["rtol32"] if single else case["rtol64"]
        atol = case["atol32"] if single else case["atol64"]
        g = got.astype(np.float64)
        e = expected.astype(np.float64)
        lost = ~np.isfinite(g) & np.isfinite(e)
        if lost.any():
            where = tuple(int(i) for i in np.argwhere(lost)[0])
            raise Wrong(f"{what}: NaN or inf at index {where} (expected {show(e[where])}); "
                        f"{int(lost.sum())} non-finite values in all")
        with np.errstate(invalid="ignore"):
            differ = ~np.isclose(g, e, rtol=rtol, atol=atol, equal_nan=True)
    else:
        differ = got != expected
    if np.any(differ):
        if expected.ndim == 0 or expected.size <= SHOW_VALUES:
            raise Wrong(f"{what}: expected {show(expected)}, got {show(got)}")
        where = tuple(int(i) for i in np.argwhere(differ)[0])
        raise Wrong(f"{what}: {int(np.sum(differ))} of {differ.size} values differ; first at "
                    f"index {where}: expected {show(expected[where])}, got {show(got[where])}")


def returned_values(result, label: str) -> list:
    """What the grader reads from a return value: the items of a tuple or list, else the value
    itself, each as an array."""
    items = list(result) if type(result) in (tuple, list) else [result]
    out = []
    for number, item in enumerate(items):
        try:
            array = np.asarray(item)
        except Exception as exc:  # noqa: BLE001 - any odd value is the student's to fix
            raise Wrong(f"{label}: value {number} ({type(item).__name__}) is not array-like: "
                        f"{exc}") from None
        if array.dtype.kind not in NUMERIC or array.dtype.fields is not None:
            raise Wrong(f"{label}: value {number} ({type(item).__name__}, dtype "
                        f"{array.dtype}) is not a numeric array")
        out.append(array)
    return out


def argument(spec, data):
    if "array" in spec:
        return data[spec["array"]].copy()  # a fresh copy: your function may not change it
    if "float" in spec:
        return float.fromhex(spec["float"])
    return spec["value"]


def run_case(module, case, data) -> list:
    """Call the case's function of ``module``; raise Stub or Wrong, or return what it returned
    when it passes. A Wrong raised after the call returned numbers carries them (``values``):
    the diagnosis compares them with the catalogued mistakes' outputs."""
    function = getattr(module, case["function"], None)
    if not callable(function):
        raise Wrong(f"{case['label']}: {module.__name__}.py has no function "
                    f"{case['function']!r}")
    args = [argument(a, data) for a in case["args"]]
    kwargs = {k: argument(a, data) for k, a in case["kwargs"].items()}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = function(*args, **kwargs)
        except NotImplementedError as exc:
            raise Stub(str(exc).strip().splitlines()[0] if str(exc).strip() else "") from None
        except Exception as exc:  # noqa: BLE001 - reported as a wrong case, in one line
            frame = traceback.extract_tb(exc.__traceback__)[-1]
            raise Wrong(f"{case['label']}: raised {type(exc).__name__}: {exc} "
                        f"({Path(frame.filename).name}, line {frame.lineno})") from None
    values = returned_values(result, case['label'])
    index = case["index"]
    try:
        if len(values) <= index:
            raise Wrong(f"{case['label']}: expected at least {index + 1} returned value(s), "
                        f"got {len(values)}")
        compare(values[index], data[case["expected"]], case)
    except Wrong as exc:
        exc.values = values
        raise
    if case["no_warning"] and caught:
        raise Wrong(f"{case['label']}: the values are right but the call raised "
                    f"{len(caught)} warning(s) ({caught[0].category.__name__}: "
                    f"{caught[0].message}); degenerate input must give no warning")
    return values


# ---- naming the mistake: the grader's rules (autograder/grading/diagnose.py and
# autograder/judging/relations.py), applied to the outputs of its catalogued wrong versions
# stored for these very inputs; a copy kept identical (tests/authoring/test_selfcheck_data.py
# runs both on the same values)


def _numeric(x):
    try:
        a = np.asarray(x)
    except Exception:  # noqa: BLE001 - a value that is no array is not numeric
        return None
    return a if a.dtype.kind in NUMERIC else None


def is_constant(x, tol=(0.0, 0.0)) -> bool:
    """Every element of ``x`` the same (to ``tol``), or every vector along the last axis."""
    a = _numeric(x)
    if a is None:
        return False
    if a.size <= 1:
        return True
    f = a.astype(np.float64)
    if np.all(np.isnan(f)):
        return True
    rows = f.reshape(-1, f.shape[-1]) if f.ndim >= 2 else f.reshape(-1, 1)
    with np.errstate(invalid="ignore", over="ignore"):
        return bool(np.all(np.isclose(rows, rows[:1], rtol=tol[0], atol=tol[1])))


def is_input(value, *inputs) -> bool:
    """Is ``value`` one of ``inputs`` unchanged, or broadcast to ``value``'s shape?"""
    v = _numeric(value)
    if v is None:
        return False
    for group in inputs:
        for x in group:
            a = None if isinstance(x, (str, bool)) or x is None else _numeric(x)
            if a is None:
                continue
            try:
                b = np.broadcast_to(a, v.shape)
            except ValueError:
                continue
            if np.array_equal(b.astype(np.float64), v.astype(np.float64), equal_nan=True):
                return True
    return False


def agree(a, b, tol, fraction) -> bool:
    """The grader's "these values are the same" (to ``tol``, on ``fraction`` of them)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    if a.size == 0:
        return True
    if a.dtype.kind not in NUMERIC or b.dtype.kind not in NUMERIC:
        return False
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        with np.errstate(invalid="ignore", over="ignore"):
            same = np.isclose(a.astype(np.float64), b.astype(np.float64), rtol=tol[0],
                              atol=tol[1], equal_nan=True)
    else:
        same = a.astype(np.int64) == b.astype(np.int64)
    return float(np.mean(same)) >= fraction


def name_mistakes(spec, data, returned, inputs):
    """function -> the catalogued misconception (its record: id, title, explanation, hint) that
    the student's results show, under the grader's rules: the wrong version reproduces the
    student's results on every case of every check where the function differs from the
    expected values, and some case shows it (the student's output varies there, the wrong
    version's varies and differs from the expected one, and fewer than ``several`` other
    wrong versions give the same); an answer that hands an input back is never named.

    ``returned``: case id -> the values the call returned (None where it raised);
    ``inputs``: case id -> the call's arguments."""
    rules = spec.get("naming")
    catalogue = spec.get("misconceptions", {})
    if not rules:
        return {}
    fraction, several = rules["fraction"], rules["several"]
    checks = {}  # (check, function) -> call id -> its cases
    for case in spec["cases"]:
        if case["function"] in catalogue and case["id"] in returned:
            checks.setdefault((case["check"], case["function"]), {}).setdefault(
                case.get("call", case["id"]), []).append(case)
    per_function = {}  # function -> [(matching flags, flags shown)] per check where it differs
    for (_check, function), calls in checks.items():
        flags = [m["flag"] for m in catalogue[function]]
        rows, broken, back = [], False, True
        for cases in calls.values():
            cases = sorted(cases, key=lambda c: c["index"])
            got = returned[cases[0]["id"]]
            if got is None:
                broken = True
                break
            back = back and all(is_input(v, inputs[cases[0]["id"]]) for v in got)
            student = tuple(got[c["index"]] for c in cases if c["index"] < len(got))
            ref = tuple(data[c["expected"]] for c in cases)
            wrong = {}
            for flag in flags:
                keys = [c.get("wrong", {}).get(flag) for c in cases]
                wrong[flag] = None if None in keys else tuple(data[k] for k in keys)
            for c in cases:
                tol = (max(c["rtol32"], rules["tol"]), max(c["atol32"], rules["tol"]))
                rows.append((student, ref, wrong, tol))
        if broken:
            continue

        def same(xs, ys, tol):
            n = min(len(xs), len(ys))
            return n > 0 and all(agree(xs[i], ys[i], tol, fraction) for i in range(n))

        if all(same(st, ref, tol) for st, ref, _, tol in rows):
            continue  # right in this check: never diagnosed
        if back:
            per_function.setdefault(function, []).append((set(), set()))
            continue
        outs = {f: None if any(w[f] is None for _, _, w, _ in rows) else
                [w[f] for _, _, w, _ in rows] for f in flags}
        matching = {f for f in flags if outs[f] is not None
                    and all(same(st, o, tol)
                            for (st, _, _, tol), o in zip(rows, outs[f], strict=True))
                    and any(not same(o, ref, tol)
                            for (_, ref, _, tol), o in zip(rows, outs[f], strict=True))}

        def varies(values, tol):
            return any(not is_constant(v, tol) for v in values)

        shown = set()
        for f in matching:
            for k, (st, ref, _, tol) in enumerate(rows):
                out = outs[f][k]
                if not (varies(st, tol) and varies(out, tol)) or same(out, ref, tol):
                    continue
                alike = sum(1 for g in flags if g != f and outs[g] is not None
                            and same(out, outs[g][k], tol))
                if alike < several:
                    shown.add(f)
                    break
        per_function.setdefault(function, []).append((matching, shown))
    named = {}
    for function, found in per_function.items():
        consistent = set.intersection(*(m for m, _ in found))
        shown = set().union(*(s for _, s in found))
        if len(consistent) == 1 and consistent <= shown:
            flag = next(iter(consistent))
            named[function] = next(m for m in catalogue[function] if m["flag"] == flag)
    return named


# --------------------------------------------------------------------------- the report


def load():
    if not CASES_FILE.is_file() or not DATA_FILE.is_file():
        raise SystemExit(f"selfcheck: {CASES_FILE.name} and {DATA_FILE.name} must be next to "
                         f"selfcheck.py (they come with the exercise folder)")
    spec = json.loads(CASES_FILE.read_text(encoding="utf-8"))
    if spec.get("format") != KNOWN_FORMAT:
        raise SystemExit(f"selfcheck: {CASES_FILE.name} has format {spec.get('format')!r}; "
                         f"this selfcheck.py reads format {KNOWN_FORMAT}")
    with np.load(DATA_FILE, allow_pickle=False) as npz:
        data = {name: npz[name] for name in npz.files}
    return spec, data


# ---- the grader's rule for imports (a copy of autograder/checks/imports.py, kept identical)


def foreign_imports(source, allowed, local=(), tree=None):
    """Top-level packages that ``source`` imports (``import x``, ``from x import y``,
    ``__import__("x")``, ``importlib.import_module("x")``) and that are neither the standard
    library nor in ``allowed`` nor one of ``local``, in order of appearance; [] for source that
    does not parse (the import itself reports that). ``tree``: ``ast.parse(source)``, where
    the caller has it already."""
    import ast

    if tree is None:
        try:
            tree = ast.parse(source)
        except (SyntaxError, ValueError, RecursionError, MemoryError):  # nested past the limits
            return []
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [alias.name.split(".")[0] for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module.split(".")[0])
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            called = func.id if isinstance(func, ast.Name) else \
                func.attr if isinstance(func, ast.Attribute) else ""
            if called in ("__import__", "import_module"):
                names.append(node.args[0].value.split(".")[0])
    known = set(sys.stdlib_module_names) | set(allowed) | set(local)
    out = []
    for name in names:
        if name and name not in known and name not in out:
            out.append(name)
    return out


def import_message(module, names, allowed):
    """The one-line message: ``color.py imports colour, which the grader does not provide:
    only the standard library and numpy are available``."""
    return (f"{module}.py imports {', '.join(names)}, which the grader does not provide: only "
            f"the standard library and {', '.join(allowed)} are available")


def import_section(name, allowed=("numpy",)):
    """The student's module, or (None, one-line reason)."""
    if not (HERE / f"{name}.py").is_file():
        return None, f"{name}.py not found in {HERE}"
    try:
        source = (HERE / f"{name}.py").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        source = ""
    foreign = foreign_imports(source, allowed, SECTIONS)
    if foreign:
        return None, import_message(name, foreign, allowed)
    try:
        return importlib.import_module(name), None
    except Exception as exc:  # noqa: BLE001 - the student's import error, in one line
        if isinstance(exc, SyntaxError):  # its message already names the file and line
            where = ""
        else:
            tb = traceback.extract_tb(exc.__traceback__)
            where = next((f" ({Path(f.filename).name}, line {f.lineno})" for f in reversed(tb)
                          if Path(f.filename).parent == HERE
                          and Path(f.filename).name != Path(__file__).name), "")
        return None, f"{name}.py could not be imported: {type(exc).__name__}: {exc}{where}"


def student_calls(sections, graded):
    """``function -> the graded functions it uses``, directly or through the student's own
    helpers, read from the student's modules (their own call graph, as the grader reads it:
    a ``shade`` built on ``phong`` relies on ``reflect`` whatever the reference does); a
    module that does not parse adds nothing."""
    import ast

    calls = {}  # name -> names it calls (every module's top-level functions)
    for section in sections:
        try:
            tree = ast.parse((HERE / f"{section}.py").read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, SyntaxError, ValueError):
            continue
        for node in tree.body:
            if isinstance(node, ast.FunctionDef):
                # every name it uses: a function handed on (``{"phong": phong}``) counts
                calls.setdefault(node.name, set()).update(
                    n.id if isinstance(n, ast.Name) else n.attr
                    for n in ast.walk(node) if isinstance(n, (ast.Name, ast.Attribute)))
    out = {}
    for name in calls:
        seen, todo = set(), [name]
        while todo:
            for callee in calls.get(todo.pop(), ()):
                if callee not in seen and callee != name:
                    seen.add(callee)
                    todo.append(callee)
        out[name] = sorted(f for f in seen if f in graded)
    return out


def evaluate(sections=SECTIONS, spec=None, data=None):
    """Run the cases of ``sections`` on the modules next to this file; return the report as
    plain data, the one ``main`` prints and the notebooks' self-checks show:

    ``cases``: per case ``{"section", "function", "label", "status", "text"}``, status one of
    passed / wrong / stub / error, ``text`` what follows the status word; ``text`` is None for
    a stub case after the first of its function (one line per stub function is enough);
    ``module_errors``: section -> one-line reason its module cannot be used;
    ``verdict``: function -> its worst status; ``causes``: function -> the grader's cause
    sentence ("brighten is wrong because srgb_to_linear is (see 7.1.3): ..."); ``cause_of``:
    function -> the function that sentence names; ``misconceptions``: function -> the id of
    the catalogued mistake its results show (named as the grader names it); ``roots``: the
    functions to fix first, in the grader's order; ``totals``: cases per status; ``spec``."""
    if spec is None or data is None:
        spec, data = load()
    sys.dont_write_bytecode = True  # leave no __pycache__ in your folder
    if str(HERE) not in sys.path:
        sys.path.insert(0, str(HERE))
    totals = {"passed": 0, "wrong": 0, "stub": 0, "error": 0}
    depends = spec.get("depends", {})
    verdict = {}  # function -> its worst status: error > stub > wrong > passed
    worst = {"passed": 0, "wrong": 1, "stub": 2, "error": 3}

    def note(function, status):
        if worst[status] > worst[verdict.get(function, "passed")] or function not in verdict:
            verdict[function] = status

    results, module_errors = [], {}
    first_wrong = {}  # function -> its first wrong line
    returned, inputs = {}, {}  # case id -> what the call returned (None: it raised), its args

    def out(case, status, text):
        results.append({"section": case["section"], "function": case["function"],
                        "label": case["label"], "status": status, "text": text})

    for section in sections:
        # the functions a function relies on are checked (and reported) before it
        cases = sorted((c for c in spec["cases"] if c["section"] == section),
                       key=lambda c: len(depends.get(c["function"], ())))
        if not cases:
            continue
        module, problem = import_section(section, tuple(spec.get("allowed_imports", ["numpy"])))
        if module is None:
            module_errors[section] = problem
            totals["error"] += len(cases)
            for case in cases:
                note(case["function"], "error")
                out(case, "error", problem)
            continue
        stubs_seen = set()
        for case in cases:
            inputs[case["id"]] = [argument(a, data) for a in case["args"]] + [
                argument(a, data) for a in case["kwargs"].values()]
            returned[case["id"]] = None
            try:
                returned[case["id"]] = run_case(module, case, data)
            except Stub as exc:
                totals["stub"] += 1
                note(case["function"], "stub")
                text = None
                if case["function"] not in stubs_seen:
                    stubs_seen.add(case["function"])
                    hint = f": {exc}" if str(exc) else ""
                    text = f"{case['function']} is still a stub{hint}"
                out(case, "stub", text)
                continue
            except Wrong as exc:
                returned[case["id"]] = getattr(exc, "values", None)
                totals["wrong"] += 1
                note(case["function"], "wrong")
                first_wrong.setdefault(case["function"], str(exc))
                out(case, "wrong", str(exc))
                continue
            totals["passed"] += 1
            note(case["function"], "passed")
            out(case, "passed", case["label"])
    order = {name: k for k, name in enumerate(spec.get("order", []))}
    numbers = spec.get("numbers", {})
    # what a function relies on: what the student's own code calls, else the reference's
    mine = student_calls(SECTIONS, set(order) | set(depends))
    depends = {f: mine.get(f, depends.get(f, ())) for f in set(depends) | set(mine)}

    def ordered(names):
        return sorted(names, key=lambda n: (order.get(n, len(order)), n))

    # the catalogued mistake each wrong function's results show, named as the grader names it
    named = {f: m for f, m in name_mistakes(spec, data, returned, inputs).items()
             if verdict.get(f) == "wrong"}

    def sentence(text):
        return text if text.endswith((".", "!", "?")) else text + "."

    causes, cause_of, roots_all = {}, {}, []
    for function in ordered(verdict):
        if verdict[function] != "wrong":
            continue
        broken = [d for d in depends.get(function, ()) if verdict.get(d, "passed") != "passed"]
        # the root causes: the broken functions whose own helpers are fine
        roots = [d for d in broken if all(verdict.get(x, "passed") == "passed"
                                          for x in depends.get(d, ()))] or broken
        if not roots:
            roots_all.append(function)
            if function in named:  # its own mistake, in the grader's words
                causes[function] = sentence(f"{function} is wrong: "
                                            f"{named[function]['explanation']}")
            continue
        root = ordered(roots)[0]
        roots_all.append(root)
        cause_of[function] = root
        see = f" (see {numbers[root]})" if root in numbers else ""
        what = named[root]["explanation"] if root in named else first_wrong.get(root, "")
        # the grader's sentence, word for word
        causes[function] = sentence(f"{function} is wrong because {root} is{see}"
                                    + (f": {what}" if what else ""))
    return {"cases": results, "module_errors": module_errors, "verdict": verdict,
            "causes": causes, "cause_of": cause_of,
            "misconceptions": {f: m["id"] for f, m in named.items()},
            "roots": list(dict.fromkeys(ordered(roots_all))), "totals": totals, "spec": spec}


#: how each status word is printed (padded to one width)
WORDS = {"passed": "passed", "wrong": "wrong ", "stub": "stub  ", "error": "error "}


def case_lines(report, section):
    """The report's lines of one section's cases, as ``main`` prints them."""
    if section in report["module_errors"]:
        return [f"  error  {report['module_errors'][section]}"]
    return [f"  {WORDS[r['status']]} {r['text']}" for r in report["cases"]
            if r["section"] == section and r["text"] is not None]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        prog="python selfcheck.py",
        description="Run the public checks of the chapter on your modules in this folder.")
    parser.add_argument("--section", action="append", choices=SECTIONS, metavar="NAME",
                        help=f"only this section ({', '.join(SECTIONS)}); may be repeated")
    args = parser.parse_args(argv)
    try:
        spec, data = load()
    except SystemExit as exc:
        print(exc, file=sys.stderr)
        return 2
    sections = [s for s in SECTIONS if args.section is None or s in args.section]
    report = evaluate(sections, spec, data)
    totals = report["totals"]
    lines = []
    for section in sections:
        if any(c["section"] == section for c in spec["cases"]):
            lines.append(f"\n{section}.py")
            lines += case_lines(report, section)
    module_of = {c["function"]: c["section"] for c in spec["cases"]}
    if report["roots"]:  # the report leads with what to fix first, as the grader's does
        print("fix first, in this order: " + ", ".join(
            f"{f} ({module_of[f]}.py)" if f in module_of else f for f in report["roots"]))
        print("\n".join(f"  {c}" for c in report["causes"].values()))
    text = "\n".join(lines)
    print(text if report["roots"] else text.lstrip("\n"))
    left_out = [s for s in spec.get("skipped", []) if s["section"] in sections]
    print(f"\n{totals['passed']} passed, {totals['wrong']} wrong, {totals['stub']} stub, "
          f"{totals['error']} error (cases)")
    if left_out:
        print("not run here (the grader runs them):")
        for s in left_out:
            print(f"  {s['section']}: {s['title']} ({s['reason']})")
    print("The grader runs more cases than these, and renders whole scenes with your code.")
    print("To hand in: python handin.py (writes handin.zip with your modules, nothing else)")
    # 0 only when every case passed (the course's self-check commands all follow this rule)
    done = totals["passed"] and not (totals["wrong"] or totals["stub"] or totals["error"])
    return 0 if done else 1


if __name__ == "__main__":
    sys.exit(main())
