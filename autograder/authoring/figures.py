"""Draw the chapter's figures (sections 7.1 to 7.5) with the reference solutions.

The plotting code is the students' own ``chapters/plots.py``: it takes the section's functions
as arguments, the notebooks pass the student's functions and this module passes the reference
ones, so the course staff's pictures and a student's are drawn by the same code. ``plots.py`` is
loaded by path (it is not part of the package, it ships to students beside the notebooks).

The output is deterministic for a given matplotlib: the Agg backend, matplotlib's default style
(whatever the local ``matplotlibrc`` says), a fixed resolution and no "Software" stamp in the
PNG metadata.

Command line: ``lightlab figures --out DIR [--only NAME ...]``.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType, SimpleNamespace

from autograder import CHAPTERS_DIR
from autograder.errors import LightlabError

#: Resolution of the written PNGs (dots per inch; the figures' sizes are set in inches).
DPI = 100

#: name -> (the reference modules it needs, a function (plots, ref) -> Figure). The name is also
#: the PNG's file stem; the section number leads so that a listing reads in the chapter's order.
FIGURES = {
    "7.1_swatches": (
        ("color",),
        lambda plots, ref: plots.swatches(ref.color.scale_rgb, ref.color.brighten),
    ),
    "7.2_quad_normals": (
        ("normals",),
        lambda plots, ref: plots.quad_normals(ref.normals.triangle_normal),
    ),
    "7.3_lambert_lights": (
        ("diffuse",),
        lambda plots, ref: plots.lambert_lights(ref.diffuse.lambert,
                                                ref.diffuse.point_light_vector),
    ),
    "7.4_cosine_power": (
        ("specular",),
        lambda plots, ref: plots.cosine_power(ref.specular.phong, ref.specular.highlight_angle),
    ),
    "7.4_highlight_size": (
        ("specular", "color"),
        lambda plots, ref: plots.highlight_size(ref.specular.shade, ref.color.encode_srgb8),
    ),
    "7.5_tone_bands": (
        ("cel",),
        lambda plots, ref: plots.tone_bands(ref.cel.tone_index),
    ),
    "7.5_cel_sphere": (
        ("cel", "diffuse", "color"),
        lambda plots, ref: plots.cel_sphere(ref.cel.cel_shade, ref.cel.tone_index,
                                            ref.cel.outline_mask, ref.diffuse.lambert,
                                            ref.color.encode_srgb8),
    ),
}


def plots_path() -> Path:

    return CHAPTERS_DIR / "plots.py"


def load_plots(path: Path | None = None) -> ModuleType:
    """``chapters/plots.py`` as a module (loaded by path, under a private module name)."""
    path = Path(path) if path is not None else plots_path()
    if not path.is_file():
        raise FileNotFoundError(f"plots.py not found at {path}")
    spec = importlib.util.spec_from_file_location("_lightlab_chapter_plots", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def reference(modules) -> SimpleNamespace:
    """The reference modules ``solutions.<name>`` as attributes of a namespace."""
    return SimpleNamespace(
        **{name: importlib.import_module(f"solutions.{name}") for name in modules}
    )


def _use_agg() -> None:
    import matplotlib

    if "matplotlib.pyplot" in sys.modules:
        sys.modules["matplotlib.pyplot"].switch_backend("agg")
    else:
        matplotlib.use("agg")


def write_figures(out_dir, names=None) -> list[Path]:
    """Write the PNG of every figure (or of ``names``) into ``out_dir``; return the paths.

    Parameters
    ----------
    out_dir : path-like
        Created when missing. Files are named ``<figure>.png`` (see :data:`FIGURES`).
    names : iterable of str, optional
        A subset of :data:`FIGURES`; all of them by default.

    Raises
    ------
    KeyError
        For an unknown figure name (the message lists the valid ones).
    """
    names = list(FIGURES) if names is None else list(names)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise KeyError(f"unknown figure {unknown[0]!r}; expected one of: {', '.join(FIGURES)}")
    _use_agg()
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    plots = load_plots()
    written = []
    for name in names:
        modules, draw = FIGURES[name]
        with plt.style.context("default"):
            fig = draw(plots, reference(modules))
            path = out_dir / f"{name}.png"
            fig.savefig(path, dpi=DPI, metadata={"Software": None})
            plt.close(fig)
        written.append(path)
    return written


# --------------------------------------------------------------------------- command line


def main(*, out: Path, only: list[str] | None = None) -> int:

    out = Path(out)
    unknown = [n for n in only or () if n not in FIGURES]
    if unknown:
        raise LightlabError(f"--only: no figure {unknown[0]!r}; the figures are "
                            f"{', '.join(FIGURES)}")
    if out.exists() and not out.is_dir():
        raise LightlabError(f"--out: expected a folder, got the file {out}")
    try:
        paths = write_figures(out, only)
    except FileNotFoundError as exc:
        raise LightlabError(str(exc)) from None
    except ModuleNotFoundError as exc:
        raise LightlabError(f"a reference module is missing: {exc.name}") from None
    print(f"wrote {len(paths)} figures to {out}:")
    for path in paths:
        print(f"  {path}")
    return 0
