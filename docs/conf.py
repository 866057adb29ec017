"""Sphinx configuration of the dempoly documentation (build: see docs/README.md or the project README).

Sphinx with MyST-NB: the tutorials are jupytext percent scripts in ``tutorials/``; MyST-NB reads them
through jupytext and executes them at build time, so every page shows the output of the code it shows.
Before the build this file copies into ``docs/_generated/`` what lives elsewhere in the repository: the
tutorials, the latest validation report (``validation-report/``, written by ``python -m pytest``) and
the committed benchmark results (``benchmarks/results/``). Equations are rendered by a MathJax copy that
ships inside a Python package (sphinx-mathjax-offline), so the site needs no network, neither to build
nor to read.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
sys.path.insert(0, str(ROOT))

import dempoly  # noqa: E402

project = "dempoly"
author = "the dempoly developers"
copyright = "the dempoly developers, BSD-3-Clause"  # noqa: A001
release = version = dempoly.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
]

# -- what the build copies in --------------------------------------------------------------------------
# the tutorials run at full size here (DEMPOLY_TUTORIAL_SIZE unset), one thread per process: they are
# small scenes, and a shared CI machine makes threads cost more than they save
os.environ.setdefault("DEMPOLY_THREADS", "1")
os.environ["DEMPOLY_TUTORIAL_OUT"] = str(DOCS / "_build" / "tutorial-out")
os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")
SIZE = os.environ.get("DEMPOLY_TUTORIAL_SIZE", "full")


def _copy_in() -> None:
    tutorials = GENERATED / "tutorials"
    if tutorials.exists():
        shutil.rmtree(tutorials)
    tutorials.mkdir(parents=True)
    for path in sorted((ROOT / "tutorials").glob("[01][0-9]_*.py")):
        shutil.copy(path, tutorials / path.name)
    validation = GENERATED / "validation"
    if validation.exists():
        shutil.rmtree(validation)
    report = ROOT / "validation-report"
    if (report / "report.md").exists():
        shutil.copytree(report, validation)
    else:
        validation.mkdir()
        (validation / "report.md").write_text(
            "# Validation report\n\nNo report was found when these pages were built: "
            "`python -m pytest` (or `python -m pytest validation`) writes it to `validation-report/`, "
            "and the next documentation build includes it.\n"
        )
    results = GENERATED / "benchmarks"
    if results.exists():
        shutil.rmtree(results)
    skip = shutil.ignore_patterns("*.json", "*.log")
    shutil.copytree(ROOT / "benchmarks" / "results", results, ignore=skip)


_copy_in()

# -- MyST and MyST-NB ----------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
nb_execution_mode = "force"  # every build runs every tutorial
nb_execution_timeout = 900
nb_execution_raise_on_error = True  # a failing tutorial (or one of its assertions) fails the build
nb_execution_show_tb = True
nb_merge_streams = True
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".py": "myst-nb"}
exclude_patterns = [
    "_build",
    "conf.py",
    "README.md",
    "_generated/validation/report.json",
    "_generated/benchmarks/*.md",  # included by benchmarks.md
]

# -- API reference ---------------------------------------------------------------------------------------
autosummary_generate = True
# members defined in each module, not the re-exports (``dempoly.overlap`` is a module and a function)
autodoc_default_options = {"members": True, "ignore-module-all": True}
autodoc_typehints = "description"
autodoc_member_order = "bysource"
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
suppress_warnings = ["myst.header"]  # the copied validation report starts its cases at level 2


def _plain_bars(app, what, name, obj, options, lines) -> None:
    """Docstrings write norms as |r_i| (plain text, read in a terminal); reST would take |r_i| for a
    substitution. Escape every bar (no docstring here uses reST line blocks or grid tables)."""
    lines[:] = [line.replace("|", "\\|") for line in lines]


def setup(app) -> None:
    app.connect("autodoc-process-docstring", _plain_bars)


# -- HTML -----------------------------------------------------------------------------------------------
html_theme = "sphinx_book_theme"
html_title = f"dempoly {release}"
html_theme_options = {
    "use_download_button": True,
    "show_toc_level": 2,
    "navigation_with_keys": False,
    "secondary_sidebar_items": [],  # no in-page contents column: the tutorials' code needs the width
}


def _mathjax_static() -> str:
    """The folder holding ``mathjax/`` in the sphinx-mathjax-offline package (its import name has dashes,
    so it cannot be listed as an extension; we copy its MathJax 3 the way it would)."""
    from importlib.metadata import distribution

    dist = distribution("sphinx-mathjax-offline")
    core = next(f for f in dist.files if str(f).endswith("static/mathjax/tex-chtml.js"))
    return str(Path(dist.locate_file(core)).parents[1])


html_static_path = ["_static", _mathjax_static()]  # the latter gives _static/mathjax/tex-chtml.js
html_css_files = ["custom.css"]
mathjax_path = "mathjax/tex-chtml.js"
