"""The package's layout keeps the layers of docs/design.md §8: the import graph of ``dempoly``, read from the
sources with `ast` (module-level imports and the imports inside functions, relative names resolved).

The *core* is layers 1–4 of docs/design.md §8 and the plumbing they stand on: the leaves (`geometry`,
`pair_overlap`, `overlap`, `contact`, `integrators`, `stress`, `walls`, `tether`, `guards`), the state
(`state`), the engines (`engines/*`), the simulation (`scene`, `neighbors`, `simulation/*`) and the files and
errors they use (`io`, `outdir`, `progress`, `errors`, `_version`). The *drawing wing* is every module that
draws a figure or a film (`figures/*` and the old paths `plot`, `heap_plots`, `film`); the *command-line
wing* is `cli/*` (and the old path `cli_scenes`).

Checked: no circle among dempoly's modules through module-level imports (a circle there is an import that
fails or depends on the order of imports); the core imports neither wing, at any level (a function-level
import is still a dependency: the core must run without matplotlib and without argparse's converters).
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
    "dempoly.neighbors",
    "dempoly.io",
    "dempoly.outdir",
    "dempoly.progress",
    "dempoly.errors",
    "dempoly._version",
}
CORE_PACKAGES = ("dempoly.engines", "dempoly.simulation")
DRAWING = ("dempoly.figures", "dempoly.plot", "dempoly.heap_plots", "dempoly.film")
COMMAND_LINE = ("dempoly.cli", "dempoly.cli_scenes")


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


def imports(name: str, path: Path, known: set[str]) -> list[tuple[str, int, bool]]:
    """The dempoly modules that module ``name`` imports: (module, line, at module level)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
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
            # `if TYPE_CHECKING:` imports never run
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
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
    for group in CORE_PACKAGES + DRAWING + COMMAND_LINE:
        assert any(in_group(n, (group,)) for n in names), group


def test_no_import_circle_at_module_level():
    found = cycles(graph(module_level_only=True))
    assert not found, f"import circles among dempoly's modules: {found}"


def test_the_core_imports_no_figure_and_no_command_line():
    known = set(modules())
    hits = [
        f"{name} line {line} imports {target}"
        for name, path in modules().items()
        if is_core(name)
        for target, line, _ in imports(name, path, known)
        if in_group(target, DRAWING + COMMAND_LINE)
    ]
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
