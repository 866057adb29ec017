"""The documentation's sources, checked without building it (the build, with -W, is CI's): every
tutorial links to the model, the API, the solutions and the other tutorials; every module of the public
API has a page; no generated Markdown table has a ragged row; the scene-file reference covers every key
the parser reads, each with a unit."""

import importlib
import pkgutil
import re
import sys
from pathlib import Path

import pytest

import dempoly

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
TUTORIALS = sorted((ROOT / "tutorials").glob("[01][0-9]_*.py"))
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT / "tutorials" / "solutions"))


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda p: p.stem)
def test_tutorial_links_to_the_model_the_api_the_solutions_and_the_others(path):
    text = path.read_text()
    assert "](../../model.md" in text, "no link to the model page"
    assert re.search(r"\{py:(class|func|mod|meth|data)\}`~?dempoly", text), "no link into the API"
    assert "](../../api.md)" in text, "no link to the API reference"
    assert "](../../solutions.md)" in text, "no link to the solutions"
    others = set(re.findall(r"\]\((\d\d_\w+)\.py\)", text)) - {path.stem}
    assert others, "no link to another tutorial"
    names = {p.stem for p in TUTORIALS}
    assert others <= names, f"links to tutorials that do not exist: {others - names}"


def public_modules() -> list[str]:
    """Every module of the package but the private ones (a name part starting with _)."""
    found = ["dempoly"]
    for info in pkgutil.walk_packages(dempoly.__path__, "dempoly."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            found.append(info.name)
    return found


def test_every_public_module_has_an_api_page():
    listed = set(re.findall(r"^   (dempoly[\w.]*)$", (DOCS / "api.md").read_text(), flags=re.M))
    missing = sorted(set(public_modules()) - listed)
    assert not missing, f"modules without an API page (add them to docs/api.md): {missing}"
    for name in listed:
        importlib.import_module(name)  # a listed module that is gone would break the build


def tables(text: str) -> list[list[str]]:
    """The Markdown tables in ``text``, each as its lines (outside fenced code)."""
    found, current, fenced = [], [], False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        if not fenced and line.lstrip().startswith("|"):
            current.append(line.strip())
            continue
        if current:
            found.append(current)
        current = []
    if current:
        found.append(current)
    return found


def cells(row: str) -> int:
    """The number of cells of a table row: bars not escaped by a backslash separate them."""
    return len(re.split(r"(?<!\\)\|", row.strip()[1:-1] if row.endswith("|") else row.strip()[1:]))


def assert_well_formed(text: str, where: str) -> int:
    """Every table (a block of bar lines whose second line is a separator) has as many cells in each
    row as in its header; returns how many tables there were."""
    count = 0
    for table in tables(text):
        if len(table) < 2 or not re.fullmatch(r"\|(:?-+:?\|)+", table[1].replace(" ", "")):
            continue  # a paragraph that starts with |x|, not a table
        width = cells(table[0])
        for row in table:
            assert row.endswith("|") and not row.endswith("\\|"), (where, row)
            assert cells(row) == width, f"{where}: a ragged row ({cells(row)} cells, header {width}): {row}"
        count += 1
    return count


def test_the_table_checker_finds_a_ragged_row():
    good = "| a | b |\n|---|---|\n| 1 | x \\| y |\n"
    assert assert_well_formed(good, "good") == 1
    with pytest.raises(AssertionError, match="ragged"):
        assert_well_formed("| a | b |\n|---|---|\n| 1 | 2 | 3 |\n", "bad")


COMMITTED = [
    *sorted((ROOT / "validation" / "paper").glob("*.md")),
    *sorted((ROOT / "benchmarks" / "results").glob("*.md")),
    *sorted(DOCS.glob("*.md")),
]


@pytest.mark.parametrize("path", COMMITTED, ids=lambda p: p.name)
def test_committed_markdown_tables_are_well_formed(path):
    assert_well_formed(path.read_text(), path.name)


def test_the_validation_report_writes_well_formed_tables(tmp_path):
    """Values that broke the old report: a bar in a cell, long floats, long containers, formulas."""
    from dempoly.testing.report import Report

    report = Report(tmp_path, "quick")
    with report.case("odd.values", setup="F = k*delta^beta, a_n*b_n", theory="|x| < eps*s") as case:
        case.record(
            measured={"max |t_sim/t_ode - 1|": 1 / 3, "series": list(range(100))},
            expected="h2, h3 < h1 | never",
            tolerance={"max |t_sim/t_ode - 1|": 0.005},
            passed=True,
            details={"why": "C*eps*kappa_A", "nested": {"a": [0.1] * 50}},
        )
    with report.case("odd.exact") as case:
        case.record(measured=0.30000000000000004, expected=0.3, tolerance=0.0, passed=False)
    text = (tmp_path / "report.md").read_text()
    assert assert_well_formed(text, "report.md") == 2  # the contents and the one prefix
    row = next(line for line in text.splitlines() if line.startswith("| `odd.values`"))
    assert ": 0.3333," in row  # 1/3 to the 0.005 tolerance: 4 digits, not 16
    assert "… and" in row and "…" not in row.replace("… and", "")  # elided by element, not cut
    assert "k\\*delta" in text and "eps\\*s" in text  # a formula's * is no emphasis
    exact = next(line for line in text.splitlines() if line.startswith("| `odd.exact`"))
    assert "| 0.3 |" in exact  # the table rounds (to 4 digits without a positive tolerance) ...
    assert "**Measured** 0.30000000000000004" in text  # ... the protocol keeps every digit
    assert "](#odd)" in text  # the contents link to the prefix's section


def test_the_solution_tables_are_well_formed():
    import show

    text = show.table({"a|b": 1 / 3, "rows": [(0.1, 2.0)] * 20, "flag": True, "nested": {"x": "1|2"}})
    assert assert_well_formed(text, "show.table") == 1


def test_the_scene_reference_lists_every_key_with_a_unit(tmp_path):
    import scene_keys

    found = scene_keys.keys(tmp_path)
    for table in ("", "scene", "contact", "run", "output"):
        assert table in found, table
    for entries in found.values():
        for key in entries:
            assert (key.table, key.name) in scene_keys.UNITS, f"no unit for {key.table}.{key.name}"
    text = scene_keys.markdown(tmp_path)
    assert_well_formed(text, "scene reference")
    # the keys the example scenes use are all in it
    import tomllib

    listed = set(re.findall(r"^\| `(\w+)` \|", text, flags=re.M))
    for example in sorted((ROOT / "examples").glob("*.toml")):
        data = tomllib.loads(example.read_text())
        for table, value in data.items():
            entries = value if isinstance(value, list) else [value] if isinstance(value, dict) else []
            for entry in entries:
                assert set(entry) <= listed, (example.name, table, set(entry) - listed)


def documented_objects() -> list[tuple[str, object]]:
    """Every public module and the classes, functions, methods and properties each defines: what the
    API pages' autosummary tables list."""
    import inspect

    found = []
    for name in public_modules():
        module = importlib.import_module(name)
        found.append((name, module))
        for attr, obj in vars(module).items():
            if attr.startswith("_") or getattr(obj, "__module__", None) != name:
                continue
            if inspect.isclass(obj) or inspect.isfunction(obj):
                found.append((f"{name}.{attr}", obj))
            if inspect.isclass(obj):
                for member, value in vars(obj).items():
                    documented = inspect.isfunction(value) or isinstance(value, property)
                    if documented and not member.startswith("_"):
                        found.append((f"{name}.{attr}.{member}", value))
    return found


def _needs_docs_tools(*modules: str) -> None:
    """Skip unless the documentation's tools (the ``docs`` extra) are installed: ``.ci/run`` installs
    them after the README's test command and runs this file again, with the built site."""
    for name in modules:
        pytest.importorskip(name, reason="needs the docs extra: pip install -e '.[docs]' (.ci/run runs it)")


def test_api_summaries_are_not_cut_at_an_abbreviation():
    """autosummary's one-line summary is the docstring's first sentence; without docs/_ext/api_tables.py
    the sentence splitter ends it at "Fig." ("... (Matuttis & Luding §2, Fig.")."""
    import inspect

    _needs_docs_tools("sphinx", "docutils")
    import api_tables
    from docutils.frontend import get_default_settings
    from docutils.parsers.rst import Parser
    from sphinx.ext import autosummary

    api_tables.install()
    settings = get_default_settings(Parser)
    cut = []
    for name, obj in documented_objects():
        doc = inspect.getdoc(obj) or ""
        summary = autosummary.extract_summary(doc.splitlines(), settings)
        first = " ".join(doc.split("\n\n")[0].split())
        if summary.endswith(api_tables.ABBREVIATIONS) and len(summary) < len(first):
            cut.append((name, summary))
    assert len(documented_objects()) > 300  # the walk found the package
    assert not cut, f"summaries cut at an abbreviation: {cut}"


def test_every_api_page_name_resolves_to_its_module():
    """``dempoly.overlap`` and ``dempoly.heaps.build`` are modules and functions; autosummary must
    document the modules (their members, their [source] anchors), as docs/_ext/api_tables.py makes it."""
    _needs_docs_tools("sphinx")
    import api_tables
    from sphinx.ext import autosummary

    api_tables.install()
    listed = re.findall(r"^   (dempoly[\w.]*)$", (DOCS / "api.md").read_text(), flags=re.M)
    assert "dempoly.overlap" in listed and "dempoly.heaps.build" in listed
    for name in listed:
        _, obj, _, _ = autosummary.import_by_name(name)
        assert getattr(obj, "__name__", None) == name and hasattr(obj, "__file__"), (name, obj)


def test_the_report_keeps_formulas_as_math():
    """A case writes a formula as $...$ (the report's page renders it with MathJax): the writer leaves it
    as it is, and escapes emphasis characters only outside it."""
    from dempoly.testing.report import inline

    text = inline(r"bound $C \varepsilon \kappa_A$, $|x|_*$ and a_b*c")
    assert r"$C \varepsilon \kappa_A$" in text and "$|x|_*$" in text
    assert "a\\_b\\*c" in text


def test_validation_texts_write_products_as_math():
    """No ASCII product (``eps*s``) left in the validation cases' texts: the report showed them as plain
    text with escaped stars; formulas are $...$ math."""
    import ast

    found = []
    for path in sorted((ROOT / "validation").glob("test_*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and isinstance(node.value, str):
                prose = re.sub(r"\$[^$]*\$", "", node.value)
                if re.search(r"[A-Za-z0-9)]\*[A-Za-z0-9(]", prose) and " " in prose:
                    found.append((path.name, node.lineno, node.value[:80]))
    assert not found, found


def is_file_name_alt(alt: str) -> bool:
    """An alt text that says nothing: empty, a hash (MyST-NB names an output image by its SHA-256), a
    path or a file name."""
    alt = alt.strip()
    return (
        not alt
        or re.search(r"[0-9a-f]{16,}", alt) is not None
        or re.search(r"\.(png|jpe?g|gif|svg|mp4|webm)$", alt, flags=re.I) is not None
        or re.fullmatch(r"[\w./-]+", alt) is not None
        and ("/" in alt or "_" in alt)
    )


def test_the_alt_text_checker():
    assert is_file_name_alt(
        "../../_images/3f2a9c0d1e4b5a6978c0d1e2f3a4b5c6d7e8f9a0b1c2d3e4f5a6b7c8d9e0f1a2b.png"
    )
    assert is_file_name_alt("3f2a9c0d1e4b5a6978c0d1e2f3a4b5c6")
    assert is_file_name_alt("fig2.png") and is_file_name_alt("") and is_file_name_alt("_images/x")
    assert not is_file_name_alt("the energy against time for three time steps")


def alt_texts(text: str) -> list[str]:
    """The alt texts of the Markdown images and of the image and figure directives in ``text``."""
    found = re.findall(r"!\[([^\]]*)\]\(", text)
    for block in re.findall(r"```\{(?:image|figure)\}[^\n]*\n((?::\w+:[^\n]*\n)*)", text):
        alts = re.findall(r"^:alt:(.*)$", block, flags=re.M)
        found += alts or [""]  # a directive without :alt: has none
    return found


SOURCES = [
    *sorted(DOCS.glob("*.md")),
    *sorted((ROOT / "validation" / "paper").glob("*.md")),
    *sorted((ROOT / "benchmarks" / "results").glob("*.md")),
    *TUTORIALS,
]


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: p.name)
def test_images_in_the_sources_have_alt_texts(path):
    bad = [alt for alt in alt_texts(path.read_text()) if is_file_name_alt(alt)]
    assert not bad, f"{path.name}: images whose alt text is a file name, a hash or empty: {bad}"


def test_generated_pages_give_their_images_alt_texts(tmp_path):
    import gallery

    from dempoly.testing.report import Report

    texts = {"gallery": gallery.markdown()}
    report = Report(tmp_path, "quick")
    with report.case("odd.figure", setup="a falling square, dt = t_c/20") as case:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        case.figure(plt.figure(), "energy_drift")
        case.record(measured=1.0, expected=1.0, tolerance=0.1, passed=True)
    texts["report"] = (tmp_path / "report.md").read_text()
    assert "energy drift, case odd.figure: a falling square" in texts["report"]
    for name, text in texts.items():
        assert alt_texts(text), name
        bad = [alt for alt in alt_texts(text) if is_file_name_alt(alt)]
        assert not bad, f"{name}: {bad}"


# a code cell that draws: its figure is the cell's output image, which needs an alt text in the cell's
# metadata (`# %% mystnb={"image": {"alt": "..."}}`); MyST-NB otherwise writes the image's hash name
DRAWS = re.compile(r"plt\.(subplots|subplot)\(|\bfigure\w*\(|\bdraw\(|\bplot_\w+\(")


@pytest.mark.parametrize("path", TUTORIALS, ids=lambda p: p.stem)
def test_every_tutorial_figure_has_an_alt_text(path):
    _needs_docs_tools("jupytext")
    import jupytext

    notebook = jupytext.read(path)
    missing = []
    for k, cell in enumerate(notebook.cells):
        if cell.cell_type != "code" or "remove-cell" in cell.metadata.get("tags", []):
            continue
        if DRAWS.search(cell.source):
            alt = cell.metadata.get("mystnb", {}).get("image", {}).get("alt", "")
            if is_file_name_alt(alt):
                missing.append((k, cell.source.strip().splitlines()[0][:60]))
    assert not missing, f"cells that draw without an alt text: {missing}"


BUILT = DOCS / "_build" / "html"


@pytest.mark.skipif(
    not BUILT.exists(), reason="the site is not built (python -m sphinx ... docs docs/_build/html)"
)
def test_the_built_site_has_no_file_name_alt_texts():
    bad = []
    for page in sorted(BUILT.rglob("*.html")):
        for tag in re.findall(r"<img\b[^>]*>", page.read_text(errors="replace")):
            if "_static/" in tag:
                continue  # the theme's logo and icons
            alt = re.search(r'\balt="([^"]*)"', tag)
            if alt is None or is_file_name_alt(alt.group(1)):
                bad.append((str(page.relative_to(BUILT)), tag[:160]))
    assert not bad, bad


@pytest.mark.skipif(not BUILT.exists(), reason="the site is not built (docs/_build/html)")
def test_the_built_sites_source_links_land_on_their_definitions():
    """Every [source] link of the API pages goes to an anchor of the highlighted module that starts the
    object's ``def`` or ``class``; every [docs] link back resolves (11 did not, issue 22)."""
    import html

    pages: dict[Path, str] = {}

    def text(path: Path) -> str:
        if path not in pages:
            pages[path] = path.read_text(errors="replace") if path.exists() else ""
        return pages[path]

    bad = []
    for page in sorted((BUILT / "_generated" / "api").glob("*.html")):
        for target, anchor in re.findall(r'href="([^"#]*_modules/[^"#]+\.html)#([^"]+)"', text(page)):
            source = text((page.parent / target).resolve())
            found = re.search(rf'id="{re.escape(anchor)}"[^>]*>', source)
            after = (
                html.unescape(re.sub(r"<[^>]+>", "", source[found.end() : found.end() + 4000]))
                if found
                else ""
            )
            name = anchor.split(".")[-1]
            if not re.search(rf"\b(def|class)\s+{re.escape(name)}\b", after[:1500]):
                bad.append((page.name, anchor))
    for module_page in sorted((BUILT / "_modules").rglob("*.html")):
        for target, anchor in re.findall(r'href="([^"#:]+\.html)#([^"]+)"', text(module_page)):
            if f'id="{anchor}"' not in text((module_page.parent / target).resolve()):
                bad.append((module_page.name, target, anchor))
    assert not bad, bad
