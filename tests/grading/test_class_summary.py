"""The class report's data and page without a grading run: results.json files written here by
hand, so the grouping, the order, the links and the not-graded list are checked against what
the test itself put in."""

from __future__ import annotations

import json
import re

from autograder.grading import grade, report, rubric
from autograder.grading.results import FORMAT, GRADES, RESULTS, STUDENTS

SECTIONS = list(rubric.SECTION_MAX)


def _student(out, sid, mistakes=(), error=None):
    tests = []
    for i, mid in enumerate(mistakes):
        t = {"name": f"check {sid} {i}", "score": 0, "max_score": 1, "number": "7.1.1",
             "output": "differs", "tags": [mid.split(".")[0]]}
        t["extra_data"] = {"misconception": {"id": mid, "title": f"title of {mid}",
                                             "explanation": "e", "hint": "h"}}
        tests.append(t)
    sections = dict.fromkeys(SECTIONS, 0)
    data = {"score": 0, "tests": tests, "extra_data": {"lightlab": {
        "format": FORMAT, "student": sid, "sections": sections,
        "section_max": dict(rubric.SECTION_MAX),
        "error": error, "checks": [], "module_errors": {}}}}
    folder = out / STUDENTS / sid
    folder.mkdir(parents=True)
    (folder / RESULTS).write_text(json.dumps(data))


def _grades(out, ids):
    rows = ["student," + ",".join(SECTIONS) + ",total"]
    rows += [f"{sid}," + ",".join("0" for _ in SECTIONS) + ",0" for sid in ids]
    (out / GRADES).write_text("\n".join(rows) + "\n")


def test_one_cause_in_several_functions_is_one_row_ordered_by_count_then_section(tmp_path):
    _student(tmp_path, "ann", ["color.srgb_to_linear.gamma22", "color.linear_to_srgb.gamma22",
                               "specular.phong.no_clamp"])
    _student(tmp_path, "bea", ["color.encode_srgb8.gamma22", "cel.cel_shade.no_clamp"])
    _student(tmp_path, "cy", ["normals.normalize.no_zero", "cel.cel_shade.no_clamp",
                              "normals.vertex_normals.flipped+normals.vertex_normals.unweighted"])
    _grades(tmp_path, ["ann", "bea", "cy"])
    ranked = report.class_summary(tmp_path)["misconceptions"]
    got = [(m["section"], m["flag"], sorted(m["students"])) for m in ranked]
    assert got == [("color", "gamma22", ["ann", "bea"]),     # 2 students, 7.1
                   ("cel", "no_clamp", ["bea", "cy"]),        # 2 students, 7.5
                   ("normals", "flipped+unweighted", ["cy"]),  # 1 student, 7.2 (a pair)
                   ("normals", "no_zero", ["cy"]),
                   ("specular", "no_clamp", ["ann"])]         # 1 student, 7.4
    assert sorted(ranked[0]["titles"]) == ["encode_srgb8", "linear_to_srgb", "srgb_to_linear"]


def test_students_link_to_their_reports(tmp_path):
    _student(tmp_path, "ann")
    _student(tmp_path, "o'neil")
    _grades(tmp_path, ["ann", "o'neil"])
    page = report.render_class_html(tmp_path)
    hrefs = re.findall(r"<a href='([^']*)'>", page)
    assert hrefs == ["students/ann/report.html", "students/o%27neil/report.html"]


def test_a_rejected_name_cannot_forge_a_graded_students_line(tmp_path):
    """A folder named ``ann: copied from bob`` is refused at intake; its rejected.txt line
    begins with ``ann: `` and used to be split there, so class.html listed the graded ann as
    "not graded: copied from bob"."""
    _student(tmp_path, "ann")
    _grades(tmp_path, ["ann"])
    forged = "ann: copied from bob"
    grade.write_rejected(tmp_path, [(forged, "a student id may hold only letters, ...")])
    assert (tmp_path / grade.REJECTED).read_text().startswith("ann: copied from bob: ")
    listed = report.class_summary(tmp_path)["not_graded"]
    assert listed == [(forged, "a student id may hold only letters, ...")]
    page = report.render_class_html(tmp_path)
    cells = re.findall(r"<tr><td>(.*?)</td><td>(.*?)</td></tr>",
                       page.split("id='not-graded'")[1])
    assert cells == [("ann: copied from bob", "a student id may hold only letters, ...")]
    grade.write_rejected(tmp_path, [])  # a later run with nothing refused removes both
    assert not (tmp_path / grade.REJECTED).exists()
    assert report.class_summary(tmp_path)["not_graded"] == []


def test_a_student_report_explains_a_named_mistake_once(tmp_path):
    explanation = "Your srgb_to_linear uses a pure power 2.2."
    test = {"name": "7.1.3 srgb_to_linear", "score": 0, "max_score": 2, "number": "7.1.3",
            "tags": ["color"], "output": f"4 of 7 values differ\n{explanation} Hint: the knee.",
            "extra_data": {"misconception": {"id": "color.srgb_to_linear.gamma22",
                                             "title": "x ** 2.2", "explanation": explanation,
                                             "hint": "the knee."}}}
    results = {"score": 0, "tests": [test], "extra_data": {"lightlab": {
        "student": "ann", "sections": dict.fromkeys(SECTIONS, 0),
        "section_max": dict(rubric.SECTION_MAX), "error": None, "module_errors": {},
        "isolation": "bubblewrap", "checks": [{"id": "c", "public": True, "images": {}}]}}}
    page = report.render_html(results, tmp_path)
    assert page.count(explanation) == 1 and "4 of 7 values differ" in page


def test_grades_csv_is_rebuilt_reading_only_the_results_that_changed(tmp_path, monkeypatch):
    # a class run rebuilds grades.csv after every submission: a results file unchanged since
    # the last rebuild is not read again, a rewritten one is (its new points are in the csv),
    # and one removed or made partial drops out
    from autograder.fileio import write_text_atomic
    from autograder.grading import results

    ids = [f"s{i}" for i in range(5)]
    for sid in ids:
        _student(tmp_path, sid)
    read = []
    real = results.load_results
    monkeypatch.setattr(results, "load_results", lambda p: read.append(p.parent.name) or real(p))
    results.write_grades_csv(tmp_path, ids)
    assert sorted(read) == ids
    read.clear()
    results.write_grades_csv(tmp_path, ids)
    assert read == []
    path = tmp_path / STUDENTS / "s2" / RESULTS
    data = json.loads(path.read_text())
    data["extra_data"]["lightlab"]["sections"][SECTIONS[0]] = 3.5
    write_text_atomic(path, json.dumps(data))
    (tmp_path / STUDENTS / "s4" / RESULTS).write_text("{")  # a partial write
    results.write_grades_csv(tmp_path, ids)
    assert sorted(read) == ["s2", "s4"]
    rows = (tmp_path / GRADES).read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["s0", "s1", "s2", "s3"]
    assert rows[3].split(",")[1:2] == ["3.5"] and rows[3].split(",")[-1] == "3.5"
