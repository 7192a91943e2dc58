"""``region`` for the rasterizer: the 7.6 checks' named conditions on their inputs.

A rasterizer that breaks ties towards the later triangle is wrong only "at equal depths"; a
clipper that tests vertices in NDC (``z / w >= -1``) instead of clip space is wrong only
"where w < 0"; a reversed depth test only "where triangles overlap". Correct rasterizers and
clippers in other styles (the sample class's, the tests' pixel-by-pixel loop) name nothing.
Mutants are graded through the real sandbox; the correct versions are run here, on the checks'
own inputs.
"""

from __future__ import annotations

import importlib.util
import shutil
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

from autograder import EXAMPLES_DIR
from autograder.checks import all_checks
from autograder.grading.engine import run_checks
from autograder.judging import relations

PERFECT = EXAMPLES_DIR / "class" / "perfect"


def _sibling(name: str):
    spec = importlib.util.spec_from_file_location(f"_regions_{name}",
                                                  Path(__file__).with_name(f"{name}.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_checks_tests = _sibling("test_checks")
_mutated, MUTANTS, VARIANTS = (_checks_tests._mutated, _checks_tests.MUTANTS,
                               _checks_tests.VARIANTS)

NDC_CLIP = '''
def clip_near(clip_vertices):
    # the inside test in NDC (z / w >= -1): the same as z + w >= 0 where w > 0, but a vertex
    # behind the camera (w < 0) passes it
    tris = np.asarray(clip_vertices, dtype=np.float64)
    pieces, sources, weights = [], [], []
    eye3 = np.eye(3)
    for f, tri in enumerate(tris):
        dist = tri[:, 2] + tri[:, 3]
        keep = tri[:, 2] / tri[:, 3] >= -1.0
        poly = []
        for k in range(3):
            j = (k + 1) % 3
            if keep[k]:
                poly.append((tri[k], eye3[k]))
            if keep[k] != keep[j]:
                i, o = (k, j) if keep[k] else (j, k)
                t = dist[i] / (dist[i] - dist[o])
                poly.append((tri[i] + t * (tri[o] - tri[i]), eye3[i] + t * (eye3[o] - eye3[i])))
        for a in range(1, len(poly) - 1):
            corner = [poly[0], poly[a], poly[a + 1]]
            pieces.append(np.array([c[0] for c in corner]))
            weights.append(np.array([c[1] for c in corner]))
            sources.append(f)
    if not pieces:
        return np.zeros((0, 3, 4)), np.zeros(0, dtype=np.int64), np.zeros((0, 3, 3))
    return np.array(pieces), np.array(sources, dtype=np.int64), np.array(weights)
'''

#: mutant -> (its code, check id -> the condition its relation must name)
REGION_MUTANTS = {
    "ties to the later triangle": (_mutated(
        "pipeline", "rasterize", "win = inside & (z < zbuf[ii, jj])",
        "win = inside & (z <= zbuf[ii, jj])"), {"pipeline.rasterize_depth": "at equal depths"}),
    "the near-plane test in NDC": (NDC_CLIP, {"pipeline.clip_near": "where w < 0"}),
    "reversed depth test": (MUTANTS["pipeline: reversed depth test"][1], {
        "pipeline.rasterize_depth": "where triangles overlap",
        "pipeline.rasterize_mesh": "where triangles overlap"}),
}


@pytest.fixture(scope="module")
def checks():
    return {c.id: c for c in all_checks() if c.section == "pipeline"}


@pytest.mark.parametrize("name", sorted(REGION_MUTANTS))
def test_a_rasterizer_mistake_is_named_by_the_condition_it_breaks(name, tmp_path, checks):
    code, expected = REGION_MUTANTS[name]
    folder = tmp_path / "s"
    shutil.copytree(PERFECT, folder)
    with open(folder / "pipeline.py", "a", encoding="utf-8") as f:
        f.write("\n\n" + code + "\n")
    run = run_checks(folder, [checks[i] for i in expected])
    for r in run.results:
        assert r.score < r.max_points, (name, r.id)
        assert (r.relation or {}).get("name") == "region", (name, r.id, r.relation)
        assert r.relation["where"] == expected[r.id], (name, r.id, r.relation)
        assert (r.cause or {}).get("where") == expected[r.id], (name, r.id, r.cause)


def _module(path_or_code: Path | str, base: Path = PERFECT):
    """A pipeline module (one of ours: the sample class's or the tests' variant), imported
    here to compute its outputs on the checks' inputs."""
    text = (base / "pipeline.py").read_text()
    if isinstance(path_or_code, Path):
        text = path_or_code.read_text()
    else:
        text += "\n\nimport numpy as np\n" + textwrap.dedent(path_or_code)
    module = types.ModuleType("_a_correct_pipeline")
    exec(compile(text, "<pipeline>", "exec"), module.__dict__)
    return module


#: correct rasterizers and clippers in other styles than the reference
CORRECT = {
    "perfect (vectorised per triangle, Sutherland-Hodgman clipping)":
        PERFECT / "pipeline.py",
    "every pixel of every triangle in a Python loop": VARIANTS["pipeline"],
    "gamma_shortcuts": EXAMPLES_DIR / "class" / "gamma_shortcuts" / "pipeline.py",
    "sign_slips": EXAMPLES_DIR / "class" / "sign_slips" / "pipeline.py",
}


@pytest.mark.parametrize("style", sorted(CORRECT))
def test_correct_rasterizers_and_clippers_name_no_region(style, checks):
    from types import SimpleNamespace

    module = _module(CORRECT[style])
    for cid in ("pipeline.rasterize_depth", "pipeline.rasterize_mesh", "pipeline.clip_near"):
        for case in checks[cid].plan().cases:
            out = getattr(module, case.call.function)(*case.call.args)
            result = SimpleNamespace(ok=True, values=tuple(np.asarray(v) for v in out))
            case.run(result)  # it is right
            if case.elements is not None:
                wrong = case.elements(result)
                assert wrong is not None and not wrong.any(), (style, case.label)
                assert relations.region_of([wrong], [case.conditions]) is None
            else:
                got = np.asarray(out[0])
                rel = relations.describe_all([relations.Comparison(
                    got, case.expected, {}, (0.0, 0.0), None, case.conditions)])
                assert rel.name is None, (style, case.label, rel)


def test_the_conditions_are_read_from_the_inputs(checks):
    """Independent numbers: the equal-depths case of rasterize_depth is tied wherever its two
    triangles overlap (every depth is 0), the others nowhere; the clip inputs' w < 0 rows are
    the triangles with a vertex behind the camera."""
    cases = {c.label: c for c in checks["pipeline.rasterize_depth"].plan().cases}
    tied = cases["equal depths: the lower face index wins"].conditions
    assert tied["at equal depths"].any()
    assert np.array_equal(tied["at equal depths"], tied["where triangles overlap"])
    front = cases["triangle 0 in front"].conditions
    assert front["where triangles overlap"].any() and not front["at equal depths"].any()
    for case in checks["pipeline.clip_near"].plan().cases:
        (tris,) = case.call.args
        assert np.array_equal(case.conditions["where w < 0"],
                              [any(v[3] < 0 for v in t) for t in tris])
