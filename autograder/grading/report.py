"""Per-student HTML feedback reports, and the ``lightlab report OUT_DIR`` command.

A report is one self-contained HTML file (``OUT/students/<student>/report.html``): every image is
inlined as a ``data:image/png;base64`` URI, there are no scripts and no external resources. It is
built from the student's ``results.json`` and the PNGs next to it, so ``lightlab report`` rebuilds
every report of a graded folder without running anything. Everything that came from the
student (messages quoting their values, captured output) is HTML-escaped.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from autograder.errors import LightlabError
from autograder.fileio import write_text_atomic
from autograder.grading.results import RESULTS, STUDENTS, load_results
from autograder.grading.results import fmt_points as fmt

CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; color: #222; max-width: 70em; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; }
table { border-collapse: collapse; } td, th { padding: 0.25em 0.7em; text-align: left; }
.check { border-left: 4px solid #bbb; padding: 0.3em 0.8em; margin: 0.6em 0; }
.full { border-color: #2a8a3a; } .part { border-color: #d89a1c; } .zero { border-color: #c23b2b; }
.pts { font-weight: bold; font-variant-numeric: tabular-nums; }
.msg { white-space: pre-wrap; margin: 0.2em 0; }
.imgs { display: flex; gap: 1em; flex-wrap: wrap; }
.imgs figure { margin: 0; } .imgs img { image-rendering: pixelated; width: 256px; }
figcaption { font-size: 0.85em; color: #555; }
pre { background: #f4f4f4; padding: 0.6em; overflow-x: auto; max-height: 20em; }
.hidden { color: #777; font-size: 0.85em; }
"""

IMAGE_ORDER = (("reference", "reference"), ("student", "your render"),
               ("difference", "difference (ΔE00 heatmap)"))


def _esc(text) -> str:
    return html.escape(str(text), quote=True)


def _data_uri(path: Path) -> str | None:
    try:
        data = path.read_bytes()
    except OSError:
        return None
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        return None
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def render_html(results: dict, student_dir: Path) -> str:
    """The report of one student as an HTML string."""
    lab = results["extra_data"]["lightlab"]
    student = lab["student"]
    sections, section_max = lab["sections"], lab["section_max"]
    checks = {c["id"]: c for c in lab["checks"]}
    out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
           f"<title>lightlab feedback: {_esc(student)}</title><style>{CSS}</style></head><body>",
           f"<h1>lightlab feedback for {_esc(student)}</h1>",
           f"<p><span class='pts'>{fmt(results['score'])} / "
           f"{fmt(sum(section_max.values()))}</span> points.</p>"]
    if lab.get("error"):
        out.append(f"<p><strong>Your submission could not be graded:</strong> "
                   f"{_esc(lab['error'])}</p>")
    out.append("<table><tr><th>section</th><th>points</th></tr>")
    for s, mx in section_max.items():
        out.append(f"<tr><td>{_esc(s)}</td><td class='pts'>{fmt(sections[s])} / {fmt(mx)}"
                   f"</td></tr>")
    out.append("</table>")
    for module, msg in lab.get("module_errors", {}).items():
        out.append(f"<p><strong>{_esc(module)}.py</strong>: {_esc(msg)}</p>")
    current = None
    for test, cid in zip(results["tests"], [c["id"] for c in lab["checks"]], strict=True):
        sec = test["tags"][0] if test.get("tags") else ""
        if sec != current:
            current = sec
            out.append(f"<h2>{_esc(test['number'].rsplit('.', 1)[0])} {_esc(sec)}</h2>")
        score, mx = float(test["score"]), float(test["max_score"])
        cls = "full" if score >= mx else ("part" if score > 0 else "zero")
        public = "" if checks[cid]["public"] else " <span class='hidden'>(hidden check)</span>"
        out.append(f"<div class='check {cls}'><div><span class='pts'>{fmt(score)} / {fmt(mx)}"
                   f"</span> {_esc(test['name'])}{public}</div>"
                   f"<div class='msg'>{_esc(test['output'])}</div>")
        imgs = checks[cid].get("images") or {}
        if imgs:
            out.append("<div class='imgs'>")
            for kind, caption in IMAGE_ORDER:
                if kind in imgs:
                    uri = _data_uri(student_dir / imgs[kind])
                    if uri:
                        out.append(f"<figure><img alt='{_esc(caption)}' src='{uri}'>"
                                   f"<figcaption>{_esc(caption)}</figcaption></figure>")
            out.append("</div>")
        out.append("</div>")
    out.append("<h2>How your code was run</h2>")
    out.append(f"<p>Your modules ran in a separate process, isolation: "
               f"<code>{_esc(lab.get('isolation', '?'))}</code>. Only the numbers your functions "
               f"returned were used for grading.</p>")
    captured = lab.get("captured_output") or {}
    if captured:
        out.append("<h2>What your code printed</h2>")
        for module, text in captured.items():
            out.append(f"<p>{_esc(module)}.py</p><pre>{_esc(text)}</pre>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(student_dir: Path, results: dict) -> Path:
    path = Path(student_dir) / "report.html"
    write_text_atomic(path, render_html(results, Path(student_dir)))
    return path


# ---- the command -----------------------------------------------------------------------------


def main(*, out_dir: Path) -> int:

    out = Path(out_dir)
    if not out.is_dir():
        raise LightlabError(f"{out}: no such folder")
    n = bad = 0
    students = out / STUDENTS
    for sdir in sorted(p for p in students.iterdir() if p.is_dir()) if students.is_dir() else ():
        if not (sdir / RESULTS).exists():
            continue
        data = load_results(sdir / RESULTS)
        if data is None:
            bad += 1
            continue
        write_report(sdir, data)
        n += 1
    if n == 0 and bad == 0:
        raise LightlabError(f"{out}: no graded students found (no {STUDENTS}/*/{RESULTS})")
    print(f"rebuilt {n} report(s) in {out}" + (f"; {bad} unreadable results.json skipped"
                                                  if bad else ""))
    return 0
