"""The HTML feedback report, opened in a real browser (headless Chromium).

The report is the student's view of their grade: it must load as a self-contained page (no
network, every image inline), show every section, and draw the render checks' three images
(reference, the student's render, the difference heatmap) as real pictures.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from autograder import EXAMPLES_DIR
from autograder.cli import main as cli_main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (Debian: chromium)"),
]

# Flags for a headless, offline, root-run Chromium: no sandbox (we run as root in CI), no
# background networking (the machine has no network), a fresh profile per run.
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def _chromium(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [CHROMIUM, *FLAGS, f"--user-data-dir={tmp_path / 'profile'}", *args],
        capture_output=True, text=True, timeout=120, check=False,
    )


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> Path:
    """One student with typical mistakes, graded for real."""
    root = tmp_path_factory.mktemp("browser")
    subs = root / "subs"
    subs.mkdir()
    shutil.copytree(EXAMPLES_DIR / "class" / "gamma_shortcuts", subs / "gamma_shortcuts")
    # our own sample student: the weaker fallback is acceptable where bubblewrap is missing
    args = ["grade", str(subs), "--out", str(root / "out"), "--jobs", "1", "--allow-weak-isolation"]
    assert cli_main(args) == 0
    path = root / "out" / "students" / "gamma_shortcuts" / "report.html"
    assert path.exists()
    return path


def test_report_dom_shows_every_section_and_inline_images(report, tmp_path):
    proc = _chromium(tmp_path, "--dump-dom", report.as_uri())
    assert proc.returncode == 0, proc.stderr[-2000:]
    dom = proc.stdout
    for section in ("7.1 color", "7.2 normals", "7.3 diffuse", "7.4 specular", "7.5 cel",
                    "7.6 pipeline"):
        assert section in dom, f"section {section!r} missing from the rendered page"
    assert dom.count('src="data:image/png;base64,') >= 9  # three images per render check
    assert "http://" not in dom and "https://" not in dom  # self-contained: nothing to fetch


def test_report_screenshot_draws_the_render_comparison(report, tmp_path):
    shot = tmp_path / "report.png"
    proc = _chromium(tmp_path, "--window-size=1200,3000", f"--screenshot={shot}", report.as_uri())
    assert proc.returncode == 0 and shot.exists(), proc.stderr[-2000:]
    image = np.asarray(Image.open(shot).convert("RGB"))
    assert image.shape == (3000, 1200, 3)
    # a page of text on white is mostly white and grey; the render comparisons add colour:
    # the sample scenes' albedos are saturated, so strongly coloured pixels must be present.
    rgb = image.astype(int)
    saturated = (rgb.max(axis=2) - rgb.min(axis=2)) > 60
    assert saturated.mean() > 0.01, "no coloured renders visible in the screenshot"
    # and the page is not blank
    assert (rgb.sum(axis=2) < 200).mean() > 0.001, "no dark text or images visible"
