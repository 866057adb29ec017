"""The package's layout keeps the layers of docs/design.md §8: the import graph of ``dempoly``, read from the
sources with `ast` (module-level imports and the imports inside functions, relative names resolved).

The *core* is layers 1–4 of docs/design.md §8 and the plumbing they stand on: the leaves (`geometry`,
`pair_overlap`, `overlap`, `contact`, `integrators`, `stress`, `walls`, `tether`, `guards`), the state
(`state`), the engines (`engines/*`), the simulation (`scene`, `neighbors`, `simulation/*`) and the files and
errors they use (`formats/io`, `formats/statefile`, `outdir`, `progress`, `errors`, `_version`). The *drawing
wing* is every module that draws a figure or a film (`figures/*` and the old paths `plot`, `heap_plots`,
`film`); the *command-line wing* is `cli/*` (and the old path `cli_scenes`). The *data layers* are the heaps
(`heaps/*`), the file formats (`formats/*`: io, statefile, vtk, scene-file parsing) and the cost models
and checks (`run_cost`, `preflight`, `checks`): they compute, read and write data, and take any drawing as a
callable from the caller. The *jobs* (`jobs/*`, running a scene file, its checkpoints) draw through the
drawing wing and never import the command line, which calls them.

Checked: no circle among dempoly's modules through module-level imports (a circle there is an import that
fails or depends on the order of imports); the core imports neither wing, at any level (a function-level
import is still a dependency: the core must run without matplotlib and without argparse's converters); the
data layers import neither wing either, at any level; the jobs import no command line. A module's ``if
__name__ == "__main__":`` block runs only when the module is run as a script (``python -m
dempoly.heaps.studies``): it is not an import of the module, and it may only hand over to the command-line
wing.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dempoly"

CORE_MODULES = {
    "dempoly.geometry",
    "dempoly.pair_overlap",
    "dempoly.overlap",
    "dempoly.contact",
    "dempoly.integrators",
    "dempoly.stress",
    "dempoly.walls",
    "dempoly.tether",
    "dempoly.guards",
    "dempoly.state",
    "dempoly.scene",
    "dempoly.neighbours",
    "dempoly.formats.io",
    "dempoly.formats.statefile",
    "dempoly.outdir",
    "dempoly.progress",
    "dempoly.errors",
    "dempoly._version",
}
CORE_PACKAGES = ("dempoly.engines", "dempoly.simulation")
DRAWING = ("dempoly.figures", "dempoly.plot", "dempoly.heap_plots", "dempoly.film")
COMMAND_LINE = ("dempoly.cli", "dempoly.cli_scenes")
DATA = ("dempoly.heaps", "dempoly.formats", "dempoly.run_cost", "dempoly.preflight", "dempoly.checks")
JOBS = ("dempoly.jobs",)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def in_group(name: str, group: tuple[str, ...]) -> bool:
    return any(name == g or name.startswith(g + ".") for g in group)


def is_core(name: str) -> bool:
    return name in CORE_MODULES or in_group(name, CORE_PACKAGES)


def is_main_block(node: ast.AST) -> bool:
    """``if __name__ == "__main__":``, the part of a module that runs only when it is run as a script."""
    return isinstance(node, ast.If) and ast.unparse(node.test).replace("'", '"') == '__name__ == "__main__"'


def imports(name: str, path: Path, known: set[str], main_block: bool = False) -> list[tuple[str, int, bool]]:
    """The dempoly modules that module ``name`` imports: (module, line, at module level); with
    ``main_block``, those that its ``if __name__ == "__main__":`` block imports instead."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    if main_block:
        tree = ast.Module(body=[n for n in tree.body if is_main_block(n)], type_ignores=[])
    is_package = path.name == "__init__.py"
    found: list[tuple[str, int, bool]] = []

    def resolve(node: ast.ImportFrom) -> str:
        if not node.level:
            return node.module or ""
        base = name.split(".")
        # a package's own name is its first level; a module's is its parent's
        base = base if is_package else base[:-1]
        base = base[: len(base) - (node.level - 1)]
        return ".".join(base + ([node.module] if node.module else []))

    def visit(node: ast.AST, top: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = top and not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for alias in child.names:
                    target = alias.name
                    while target and target not in known:
                        target = target.rpartition(".")[0]
                    if target:
                        found.append((target, child.lineno, top))
            elif isinstance(child, ast.ImportFrom):
                base = resolve(child)
                for alias in child.names:
                    target = f"{base}.{alias.name}"
                    if target not in known:  # a name from the module, not a submodule
                        target = base
                    while target and target not in known:
                        target = target.rpartition(".")[0]
                    if target:
                        found.append((target, child.lineno, top))
            # `if TYPE_CHECKING:` imports never run; a script's main block does not run on import
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                continue
            if not main_block and is_main_block(child):
                continue
            visit(child, inner)

    visit(tree, True)
    return [f for f in found if f[0] != name]


def graph(module_level_only: bool) -> dict[str, set[str]]:
    found = modules()
    known = set(found)
    return {
        name: {t for t, _, top in imports(name, path, known) if top or not module_level_only}
        for name, path in found.items()
    }


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            connect(v)
    return components


def test_the_walker_resolves_relative_and_function_level_imports(tmp_path):
    pkg = tmp_path / "dempoly"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .a import x\n")
    (pkg / "a.py").write_text("def f():\n    from dempoly.sub import b\n")
    (pkg / "sub" / "__init__.py").write_text("from . import b\n")
    (pkg / "sub" / "b.py").write_text("from ..a import f\nimport dempoly.sub\n")
    known = {"dempoly", "dempoly.a", "dempoly.sub", "dempoly.sub.b"}
    assert imports("dempoly", pkg / "__init__.py", known) == [("dempoly.a", 1, True)]
    assert imports("dempoly.a", pkg / "a.py", known) == [("dempoly.sub.b", 2, False)]
    assert imports("dempoly.sub", pkg / "sub" / "__init__.py", known) == [("dempoly.sub.b", 1, True)]
    assert imports("dempoly.sub.b", pkg / "sub" / "b.py", known) == [
        ("dempoly.a", 1, True),
        ("dempoly.sub", 2, True),
    ]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_layer_sets_name_existing_modules():
    names = set(modules())
    assert CORE_MODULES <= names, CORE_MODULES - names
    for group in CORE_PACKAGES + DRAWING + COMMAND_LINE + DATA + JOBS:
        assert any(in_group(n, (group,)) for n in names), group


def test_no_import_circle_at_module_level():
    found = cycles(graph(module_level_only=True))
    assert not found, f"import circles among dempoly's modules: {found}"


def reaching(inside, targets: tuple[str, ...]) -> list[str]:
    """Each import, at any level, of a module in ``targets`` by a module for which ``inside(name)``."""
    known = set(modules())
    return [
        f"{name} line {line} imports {target}"
        for name, path in modules().items()
        if inside(name)
        for target, line, _ in imports(name, path, known)
        if in_group(target, targets)
    ]


def test_the_core_imports_no_figure_and_no_command_line():
    hits = reaching(is_core, DRAWING + COMMAND_LINE)
    assert not hits, "the core (docs/design.md §8, layers 1-4) reaches into a wing:\n" + "\n".join(hits)


def test_each_name_list_is_written_once():
    """The integrator, engine, heap-kind and relaxer names are one tuple each, imported wherever they are
    offered (scene files, heaps, the command line): a literal list of them appears once in dempoly."""
    import ast
    from pathlib import Path

    import dempoly

    lists = {
        "integrators": {"gear6", "gear6-3/20", "verlet"},
        "engines": {"reference", "numpy", "compiled"},
        "heap kinds": {"h1", "h2", "h3"},
        "relaxers": {"dynamic", "fire"},
    }
    found = {name: [] for name in lists}
    for path in Path(dempoly.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Tuple | ast.List | ast.Set) and node.elts:
                if all(isinstance(e, ast.Constant) and isinstance(e.value, str) for e in node.elts):
                    values = {e.value for e in node.elts}
                    for name, names in lists.items():
                        if values == names and len(node.elts) == len(names):
                            found[name].append(f"{path.name}:{node.lineno}")
    for name, places in found.items():
        assert len(places) == 1, f"the {name} are listed in {len(places)} places: {places}"


def test_the_data_layers_import_no_figure_and_no_command_line():
    """The heaps compute and write data; the figures of a heap folder, the paper's page and the studies
    are drawn by a drawer the caller hands them (`dempoly.figures.heap_plots.draw_heap_figures`, …)."""
    hits = reaching(lambda name: in_group(name, DATA), DRAWING + COMMAND_LINE)
    assert not hits, "a data layer (docs/design.md §8) reaches into a wing:\n" + "\n".join(hits)


def test_a_script_block_only_hands_over_to_the_command_line():
    """``python -m dempoly.heaps.studies`` runs the module's main block: it may import the command that
    draws (`dempoly.cli.studies`), as no import of the module does."""
    known = set(modules())
    main_blocks = {
        name: imports(name, path, known, main_block=True)
        for name, path in modules().items()
        if any(is_main_block(n) for n in ast.parse(path.read_text(encoding="utf-8")).body)
    }
    assert "dempoly.heaps.studies" in main_blocks
    assert [t for t, _, _ in main_blocks["dempoly.heaps.studies"]] == ["dempoly.cli.studies"]
    for name, found in main_blocks.items():
        if is_core(name) or in_group(name, DATA):
            assert all(in_group(t, COMMAND_LINE) for t, _, _ in found), (name, found)


def test_the_walker_skips_a_script_block(tmp_path):
    path = tmp_path / "m.py"
    path.write_text('import dempoly.a\nif __name__ == "__main__":\n    from dempoly.b import main\n')
    known = {"dempoly", "dempoly.a", "dempoly.b"}
    assert imports("dempoly.m", path, known) == [("dempoly.a", 1, True)]
    assert imports("dempoly.m", path, known, main_block=True) == [("dempoly.b", 3, True)]


def test_the_jobs_import_no_command_line():
    hits = reaching(lambda name: in_group(name, JOBS), COMMAND_LINE)
    assert not hits, "a job (docs/design.md §8) reaches into the command line:\n" + "\n".join(hits)


def test_the_old_paths_are_the_new_homes():
    """The modules moved (into `dempoly.formats` and `dempoly.jobs`; the broad phase and the numpy engine
    to names that say what they hold) keep their old import paths as thin
    re-exports: every name, also those outside ``__all__``, is the very object of the new home."""
    import importlib

    moved = {
        "dempoly.io": ["dempoly.formats.io"],
        "dempoly.vtk": ["dempoly.formats.vtk"],
        "dempoly.run_checkpoint": ["dempoly.jobs.run_checkpoint"],
        "dempoly.simulation.statefile": ["dempoly.formats.statefile"],
        "dempoly.scenefile": ["dempoly.formats.scenefile", "dempoly.jobs.scene_run"],
        "dempoly.neighbors": ["dempoly.neighbours"],
        "dempoly.engines.vectorized": ["dempoly.engines.numpy_engine"],
    }
    for old, homes in moved.items():
        shim = importlib.import_module(old)
        for home in map(importlib.import_module, homes):
            names = [
                n
                for n in vars(home)
                if not n.startswith("__")
                and getattr(home, n).__class__.__name__ != "module"
                and getattr(getattr(home, n), "__module__", home.__name__) == home.__name__
            ]
            assert names, home
            for name in names:
                assert getattr(shim, name) is getattr(home, name), (old, name)
    # the old checks path of the cost models
    from dempoly import checks, run_cost
    from dempoly.heaps import cost

    assert checks.heap_cost is cost.heap_cost and checks.run_cost is run_cost.run_cost
