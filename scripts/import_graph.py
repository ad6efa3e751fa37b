"""Print lincam's module import graph: modules, import cycles and function-local imports.

Run ``python scripts/import_graph.py`` from the project root (``--dot`` writes a Graphviz graph of the
sub-packages). The same analysis backs ``tests/test_architecture.py``, which keeps the layering honest.
"""

from __future__ import annotations

import argparse
import ast
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["LAYERS", "LOCAL_REASONS", "Graph", "build_graph", "cycles", "violations", "with_local_imports"]

PACKAGES = ("cameras", "renderer", "scenes", "lincam")


@dataclass
class Graph:
    """Project modules, their module-level imports (edges) and their function-local imports."""

    modules: dict[str, Path] = field(default_factory=dict)
    edges: dict[str, set[str]] = field(default_factory=dict)
    # (module, imported module, line, the source line's comment or "") for imports inside a function
    local: list[tuple[str, str, int, str]] = field(default_factory=list)
    # imports inside ``if TYPE_CHECKING:`` (never run, so not edges; the layer rules apply to them too)
    typing: dict[str, set[str]] = field(default_factory=dict)


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _targets(module: str, is_package: bool, node: ast.AST, modules: dict[str, Path]) -> list[str]:
    """The project modules that one import statement loads (a package's ``from . import x`` names x)."""
    names: list[str] = []
    if isinstance(node, ast.Import):
        names = [alias.name for alias in node.names]
    elif isinstance(node, ast.ImportFrom):
        target = _resolve(module, is_package, node)
        submodules = [f"{target}.{alias.name}" for alias in node.names if f"{target}.{alias.name}" in modules]
        # ``from . import a, b`` loads the package too, but only names its submodules: count those
        names = submodules if len(submodules) == len(node.names) else [target] + submodules
    out = []
    for name in names:
        while name and name not in modules:  # ``import a.b.c`` where only a.b is ours, or a class name
            name = name.rpartition(".")[0]
        if name and name != module:
            out.append(name)
    return out


def _scan(graph: Graph, module: str, is_package: bool, lines: list[str], node: ast.AST, in_function: bool) -> None:
    """Record the imports under ``node``: module-level ones as edges, those inside a function as local."""
    for child in ast.iter_child_nodes(node):
        dynamic = _dynamic_import(child)  # importlib.import_module("x") / __import__("x"): an import like any other
        stmt = ast.Import(names=[ast.alias(name=dynamic)], lineno=child.lineno) if dynamic else child
        if isinstance(stmt, (ast.Import, ast.ImportFrom)):
            if in_function:
                comment = lines[stmt.lineno - 1].partition("#")[2].strip()
                names = _targets(module, is_package, stmt, graph.modules)
                if isinstance(stmt, ast.Import):
                    shown = [alias.name for alias in stmt.names]
                else:
                    shown = [_resolve(module, is_package, stmt) or "."]
                for name in names or shown:
                    graph.local.append((module, name, stmt.lineno, comment))
            else:
                graph.edges[module].update(_targets(module, is_package, stmt, graph.modules))
        if _is_type_checking(child):  # imports for annotations only: no edge, but the layers still hold
            for node in child.body:
                for sub in ast.walk(node):
                    if isinstance(sub, (ast.Import, ast.ImportFrom)):
                        graph.typing.setdefault(module, set()).update(_targets(module, is_package, sub,
                                                                               graph.modules))
            # the else branch runs
            _scan(graph, module, is_package, lines, ast.Module(body=child.orelse, type_ignores=[]), in_function)
            continue
        _scan(graph, module, is_package, lines, child,
              in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))


def _dynamic_import(node: ast.AST) -> str | None:
    """The module named by ``importlib.import_module("x")`` or ``__import__("x")`` (a string literal), else None."""
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)):
        return None
    f = node.func
    if (isinstance(f, ast.Attribute) and f.attr == "import_module") or (isinstance(f, ast.Name) and
                                                                        f.id in ("import_module", "__import__")):
        return node.args[0].value
    return None


def _is_type_checking(node: ast.AST) -> bool:
    """``if TYPE_CHECKING:`` or ``if typing.TYPE_CHECKING:`` exactly (a test that merely mentions it runs)."""
    if not isinstance(node, ast.If):
        return False
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def build_graph(root: Path | str = ".") -> Graph:
    """Parse every module of lincam's packages under ``root`` and return its :class:`Graph`."""
    root = Path(root)
    graph = Graph()
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            graph.modules[_module_name(root, path)] = path
    for module, path in graph.modules.items():
        source = path.read_text()
        lines = source.splitlines()
        tree = ast.parse(source)
        is_package = path.name == "__init__.py"
        graph.edges[module] = set()

        _scan(graph, module, is_package, lines, tree, False)
    return graph


def cycles(graph: Graph) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    counter = [0]
    sys.setrecursionlimit(10000)

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.edges.get(v, ()):
            if w not in index:
                strong(w)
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
                out.append(sorted(component))

    for v in graph.modules:
        if v not in index:
            strong(v)
    return sorted(out)


def with_local_imports(graph: Graph) -> Graph:
    """The same graph with each function-local import of a project module added as an edge."""
    edges = {m: set(e) for m, e in graph.edges.items()}
    for module, target, _, _ in graph.local:
        if target in graph.modules and target != module:
            edges[module].add(target)
    return Graph(graph.modules, edges, graph.local, graph.typing)


#: The layers of :mod:`renderer`, bottom first: a module imports only its own layer and the ones below.
LAYERS = ("renderer.errors", "renderer.plugins", "renderer.pipeline", "renderer.products", "renderer.cli")
#: Reasons a function-local import may give in its comment (optional or heavy dependencies only).
LOCAL_REASONS = ("deferred:", "heavy:", "optional:")
#: Third-party packages the geometry core must never import.
NOT_IN_CAMERAS = ("mitsuba", "drjit", "renderer", "scenes")


def _layer(module: str) -> int | None:
    for i, prefix in enumerate(LAYERS):
        if module == prefix or module.startswith(prefix + "."):
            return i
    return None


def _product(module: str) -> str | None:
    parts = module.split(".")
    return ".".join(parts[:3]) if len(parts) >= 3 and parts[1] == "products" else None


def violations(graph: Graph) -> list[str]:
    """Every breach of lincam's import rules, one line each (empty when the house is in order).

    - no import cycles, counting function-local imports;
    - no function-local import of a project module, and each other function-local import says why
      (a comment with one of :data:`LOCAL_REASONS`);
    - :mod:`renderer`'s layers (:data:`LAYERS`) import only downwards (``if TYPE_CHECKING:`` imports
      included), one product never imports another, the plugins import no :mod:`scenes`, and no module of
      :mod:`renderer` imports the ``renderer`` package itself (only ``import renderer`` users do);
    - no module of :mod:`cameras`, :mod:`renderer` or :mod:`scenes` imports :mod:`lincam` (the users' namespace);
    - :mod:`cameras` imports no Mitsuba, Dr.Jit, :mod:`renderer` or :mod:`scenes`; :mod:`scenes` no :mod:`renderer`.
    """
    out = [f"import cycle: {' <-> '.join(c)}" for c in cycles(with_local_imports(graph))]
    for module, target, line, comment in graph.local:
        if module.split(".")[0] == "lincam":  # the users' namespace defers every import by design (lazy names)
            continue
        where = f"{module}:{line}"
        if target in graph.modules:
            out.append(f"{where}: function-local import of project module {target}")
        elif not any(reason in comment for reason in LOCAL_REASONS):
            out.append(f"{where}: function-local import of {target} without a comment saying why "
                       f"(one of {', '.join(LOCAL_REASONS)})")
    for module in graph.modules:
        targets = graph.edges.get(module, set()) | graph.typing.get(module, set())
        targets |= {t for m, t, _, _ in graph.local if m == module and t in graph.modules}
        for target in sorted(targets):
            if module.startswith("renderer.") and target == "renderer":
                out.append(f"{module} imports the renderer package itself: import the module it needs, relatively")
            if _is_ancestor_import(module, target):
                continue
            lm, lt = _layer(module), _layer(target)
            if lm is not None and lt is not None and lt > lm:
                out.append(f"{module} imports {target}: a layer above it")
            pm, pt = _product(module), _product(target)
            if pm and pt and pm != pt:
                out.append(f"{module} imports {target}: one product never imports another")
            if target.split(".")[0] == "lincam" and module.split(".")[0] != "lincam":
                out.append(f"{module} imports {target}: lincam is the users' namespace, above every package")
            if module.split(".")[0] == "scenes" and target.split(".")[0] == "renderer":
                out.append(f"{module} imports {target}: scenes are below the renderer")
            if _layer(module) is not None and _layer(module) <= 1 and target.split(".")[0] == "scenes":
                out.append(f"{module} imports {target}: the plugins know no scenes")
    for module, path in graph.modules.items():
        if module.split(".")[0] != "cameras":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else []
            out += [f"{module}:{node.lineno} imports {n}: cameras/ is pure NumPy" for n in names
                    if n.split(".")[0] in NOT_IN_CAMERAS]
    return out


def _is_ancestor_import(module: str, target: str) -> bool:
    """``from . import x`` in a package's own ``__init__`` is not an upward import."""
    return module.startswith(target + ".")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", default=".", help="project root (default: the working directory)")
    parser.add_argument("--dot", metavar="FILE", help="write the sub-package graph as Graphviz dot")
    parser.add_argument("--local", action="store_true", help="list every function-local import")
    args = parser.parse_args(argv)
    graph = build_graph(args.root)
    found = cycles(graph)
    project_local = [entry for entry in graph.local if entry[1] in graph.modules]
    print(f"modules: {len(graph.modules)}")
    print(f"module-level import edges between project modules: {sum(len(e) for e in graph.edges.values())}")
    print(f"import cycles: {len(found)}")
    for component in found:
        print("  " + " <-> ".join(component))
    hidden = cycles(with_local_imports(graph))
    print(f"import cycles counting function-local imports: {len(hidden)}")
    for component in hidden:
        print("  " + " <-> ".join(component))
    print(f"function-local imports: {len(graph.local)} ({len(project_local)} of project modules)")
    if args.local:
        for module, target, line, comment in graph.local:
            print(f"  {module}:{line} -> {target}" + (f"   # {comment}" if comment else ""))
    broken = violations(graph)
    print(f"rule violations: {len(broken)}")
    for line in broken:
        print("  " + line)
    if args.dot:
        packages = {m: ".".join(m.split(".")[:2]) for m in graph.modules}
        pairs = {(packages[a], packages[b]) for a, targets in graph.edges.items() for b in targets
                 if packages[a] != packages[b] and not _is_ancestor_import(a, b)}
        lines = ["digraph lincam {", "  rankdir=TB; node [shape=box, fontname=Helvetica];"]
        lines += [f'  "{a}" -> "{b}";' for a, b in sorted(pairs)]
        Path(args.dot).write_text("\n".join(lines + ["}"]) + "\n")
    return 1 if broken else 0


if __name__ == "__main__":
    raise SystemExit(main())
