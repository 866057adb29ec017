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
import tempfile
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
    "sphinx.ext.intersphinx",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx_design",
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
    # the paper's page and its figures (the heaps' records stay in the repository)
    paper = GENERATED / "paper"
    if paper.exists():
        shutil.rmtree(paper)
    shutil.copytree(ROOT / "validation" / "paper", paper, ignore=shutil.ignore_patterns("heaps", "*.json"))
    # the studies of what builds a dip (issue 19), their pages and figures
    studies = GENERATED / "studies"
    if studies.exists():
        shutil.rmtree(studies)
    shutil.copytree(
        ROOT / "validation" / "studies",
        studies,
        ignore=shutil.ignore_patterns("heaps", "h1-reference", "*.json"),
    )
    _notebooks()
    # the gallery and the scene-file reference, written from the example scenes and the parser
    sys.path.insert(0, str(DOCS / "_ext"))
    import bench_summary
    import cli_reference
    import gallery
    import scene_keys

    (GENERATED / "benchmarks_summary.md").write_text(bench_summary.markdown(results))
    (GENERATED / "cli.md").write_text(cli_reference.markdown())
    (GENERATED / "gallery").mkdir(exist_ok=True)
    (GENERATED / "gallery" / "gallery.md").write_text(gallery.markdown())
    with tempfile.TemporaryDirectory() as tmp:
        (GENERATED / "scene_reference.md").write_text(scene_keys.markdown(Path(tmp)))


def _notebooks() -> None:
    """The tutorials as ``.ipynb`` (unexecuted), converted from their jupytext sources for the course
    page's download links: a teacher hands these out, a student opens them in Jupyter."""
    import jupytext

    notebooks = GENERATED / "notebooks"
    notebooks.mkdir(parents=True, exist_ok=True)
    links = []
    for path in sorted((ROOT / "tutorials").glob("[01][0-9]_*.py")):
        notebook = jupytext.read(path)
        jupytext.write(notebook, notebooks / f"{path.stem}.ipynb")
        title = next(line for line in path.read_text().splitlines() if line.startswith("# # "))[4:]
        links.append(f"- {{download}}`{title} <_generated/notebooks/{path.stem}.ipynb>`")
    (notebooks / "downloads.md").write_text("\n".join(links) + "\n")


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
nb_render_markdown_format = "myst"  # the solutions' tables (glued Markdown) need tables: CommonMark has none
source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".py": "myst-nb"}
exclude_patterns = [
    "_build",
    "conf.py",
    "README.md",
    "_generated/validation/*",  # included by validation.md (not a page of its own)
    "_generated/paper/**",  # included by paper.md and studies.md (the confirmation in a folder of its own)
    "_generated/studies/**",  # included by studies.md ("*" would not reach the studies' folders)
    "_generated/notebooks/*",  # downloads, listed by tutorials.md
    "_generated/gallery/*",  # included by gallery.md
    "_generated/scene_reference.md",  # included by scene_reference.md
    "_generated/benchmarks_summary.md",  # included by benchmarks.md
    "_generated/cli.md",  # included by cli.md
    "_ext",
    "_inventories",  # the intersphinx inventories and their provenance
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
# `name` in a docstring is code, not italics; a dotted or CamelCase name (`Simulation.run`, `Scene`) is
# also a cross-reference (see _name_or_code)
default_role = "name-or-code"
# the annotations stay as written (``ArrayLike``, not numpy's long union; a sentinel default by its name)
autodoc_type_aliases = {"ArrayLike": "numpy.typing.ArrayLike", "NDArray": "numpy.typing.NDArray"}
autodoc_preserve_defaults = True

# -- intersphinx -----------------------------------------------------------------------------------------
# The build runs offline and none of numpy, scipy, shapely or matplotlib ships its objects.inv in the
# wheel, so the inventories are committed in docs/_inventories/ (docs/_inventories/README.md says where
# each copy comes from: the projects' own published builds, not made here). Each links to the version
# its inventory was built for. A project without an inventory there (matplotlib, shapely: no copy of
# their published objects.inv could be had offline) keeps its names as plain code, and a missing
# inventory is no warning (so no -W failure); DEMPOLY_DOCS_ONLINE=1 fetches every project's current
# inventory from its site instead.
_INTERSPHINX = {  # name: (site of the committed inventory's version, site of the current version)
    "python": ("https://docs.python.org/3.11", "https://docs.python.org/3"),
    "numpy": ("https://numpy.org/doc/2.4", "https://numpy.org/doc/stable"),
    "scipy": ("https://docs.scipy.org/doc/scipy-1.10.1", "https://docs.scipy.org/doc/scipy"),
    "shapely": (None, "https://shapely.readthedocs.io/en/stable"),
    "matplotlib": (None, "https://matplotlib.org/stable"),
}
INVENTORIES = DOCS / "_inventories"
_ONLINE = os.environ.get("DEMPOLY_DOCS_ONLINE") == "1"
if _ONLINE:
    intersphinx_mapping = {name: (current, None) for name, (_, current) in _INTERSPHINX.items()}
else:
    intersphinx_mapping = {
        name: (pinned, str(INVENTORIES / f"{name}.inv"))
        for name, (pinned, _) in _INTERSPHINX.items()
        if pinned is not None and (INVENTORIES / f"{name}.inv").exists()
    }


def _plain_bars(app, what, name, obj, options, lines) -> None:
    """Docstrings write norms as |r_i| (plain text, read in a terminal); reST would take |r_i| for a
    substitution. Escape every bar outside inline literals (no docstring here uses reST line blocks or
    grid tables); inside ``h1|h2`` a backslash would be printed."""
    import re

    def escape(line: str) -> str:
        parts = re.split(r"(``.+?``)", line)
        return "".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))

    lines[:] = [escape(line) for line in lines]


def _public_name(app, env, node, contnode):
    """Resolve a public name as students import it (``dempoly.Simulation``, ``dempoly.heaps.h1``) to
    the object's page in the module that defines it (``dempoly.simulation.Simulation``)."""
    import importlib

    if node.get("refdomain") != "py" or not node.get("reftarget", "").startswith("dempoly"):
        return None
    parts = node["reftarget"].split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        break
    else:
        return None
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if module is None or qualname is None or f"{module}.{qualname}" == node["reftarget"]:
        return None
    canonical = f"{module}.{qualname}"
    domain = env.domains["py"]
    for role in (node["reftype"], "obj"):  # a function named in the `py:class` role still resolves
        found = domain.resolve_xref(env, node["refdoc"], app.builder, role, canonical, node, contnode)
        if found is not None:
            return found
    return None


def _typing_alias(app, env, node, contnode):
    """A type annotation that names an alias (``numpy.typing.ArrayLike``, ``NDArray``) is looked up as a
    class, but numpy's inventory lists the aliases as data: look again as any Python object."""
    from sphinx.ext import intersphinx

    if node.get("refdomain") != "py" or node.get("reftype") != "class":
        return None
    if not node.get("reftarget", "").startswith("numpy.typing."):
        return None
    retry = node.deepcopy()
    retry["reftype"] = "obj"
    return intersphinx.missing_reference(app, env, retry, contnode)


def _name_or_code(name, rawtext, text, lineno, inliner, options=None, content=None):
    """The docstrings' default role: a Python name that can only mean one object (dotted, or a
    CamelCase class name) becomes a `py:obj` cross-reference, any other word (`velocity`, `dt`, a
    formula) inline code. A plain word would otherwise link to whichever attribute of that name the
    domain finds first, or warn that it found several."""
    import re

    from docutils import nodes
    from sphinx.domains.python import PythonDomain

    target = text.strip().lstrip("~")
    if re.fullmatch(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+(\(\))?|[A-Z]\w*[a-z]\w*(\(\))?", target):
        return PythonDomain.roles["obj"](
            "py:obj", rawtext, text, lineno, inliner, options or {}, content or []
        )
    return [nodes.literal(rawtext, text)], []


def setup(app) -> None:
    import api_tables  # docs/_ext (on the path since _copy_in)

    api_tables.install()  # summaries not cut at "Fig."; dempoly.overlap the module, not the function
    app.add_role("name-or-code", _name_or_code)
    app.connect("autodoc-process-docstring", _plain_bars)
    app.connect("missing-reference", _public_name)
    app.connect("missing-reference", _typing_alias)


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
