"""The package's house plan: folders are layers, and a module imports only from its own layer or below.

Every import counts, those inside functions too: a lazy import is still a dependency, and the import
circles this test keeps out were made of lazy imports.
"""

from __future__ import annotations

import ast
from pathlib import Path

import safediff_core

PACKAGE_DIR = Path(safediff_core.__file__).parent

LAYERS: tuple[tuple[str, ...], ...] = (
    ("safediff_core", "errors", "paths", "utils"),
    ("sim",),
    ("task",),
    ("models",),
    ("policies",),
    ("data",),
    ("training",),
    ("evaluation",),
    ("shipping",),
    ("studies",),
    ("perf", "viz", "exercises"),
    ("book",),
    ("cli", "__main__"),
)
"""Bottom first: the plumbing and the project's folders, the simulator, what is run and scored (the method
records among it), networks, planners, data, training, the evaluation engine, shipped models, the studies
(the paper's tables and the probes), performance, figures and the course's graded exercises, the course
site built from the notebooks, the command line."""


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(source: str, name: str, is_package: bool = False) -> set[str]:
    """The safediff_core modules that module ``name`` (whose code is ``source``) imports; ``from X
    import name`` counts as ``X.name`` when that is a module."""
    package = name if is_package else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("safediff_core")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("safediff_core"):
                continue
            for alias in node.names:
                candidate = f"{target}.{alias.name}"
                file = PACKAGE_DIR.parent / Path(*candidate.split("."))
                is_module = file.with_suffix(".py").exists() or (file / "__init__.py").exists()
                found.add(candidate if is_module else target)
    found.discard(name)
    return found


def graph() -> dict[str, set[str]]:
    return {
        module_name(p): imports_of(p.read_text(), module_name(p), p.name == "__init__.py")
        for p in sorted(PACKAGE_DIR.rglob("*.py"))
    }


def layer_of(module: str) -> int:
    top = module.split(".")[1] if "." in module else module
    for level, names in enumerate(LAYERS):
        if top in names:
            return level
    raise AssertionError(f"{module} lies in no layer of LAYERS: add its folder there")


def test_every_module_lies_in_a_layer():
    for module in graph():
        layer_of(module)


def test_no_import_runs_up_the_floors():
    upward = [
        f"{module} ({LAYERS[layer_of(module)][0]}) imports {dep} ({LAYERS[layer_of(dep)][0]})"
        for module, deps in graph().items()
        for dep in deps
        if layer_of(dep) > layer_of(module)
    ]
    assert not upward, "\n".join(upward)


def test_no_import_circle():
    edges = graph()
    done: set[str] = set()

    def visit(module: str, path: list[str]) -> None:
        if module in path:
            raise AssertionError("import circle: " + " -> ".join([*path[path.index(module) :], module]))
        if module in done:
            return
        for dep in sorted(edges.get(module, ())):
            visit(dep, [*path, module])
        done.add(module)

    for module in edges:
        visit(module, [])


def test_the_checker_sees_lazy_and_relative_imports():
    """A function-level import (the kind that made the old circle) and a relative one both count."""
    source = "def f():\n    from safediff_core.training import train_planner\n    from ..models import checkpoint\n"
    found = imports_of(source, "safediff_core.data.generate")
    assert found == {"safediff_core.training", "safediff_core.models.checkpoint"}
    assert layer_of("safediff_core.training") > layer_of("safediff_core.data.generate")


DATA_BELOW_THE_SIMULATOR = ("safediff_core.data.schema", "safediff_core.data.storage", "safediff_core.data.index")
"""The modules that read a dataset: the record, the shard schema, the shards and the episode index."""


def reachable(module: str, edges: dict[str, set[str]]) -> set[str]:
    seen, todo = set(), [module]
    while todo:
        for dep in edges.get(todo.pop(), ()):
            if dep not in seen:
                seen.add(dep)
                todo.append(dep)
    return seen


def test_the_data_layer_imports_no_simulator_and_no_planner():
    """Reading recorded data needs neither: a robot's imported recordings are read without PyBullet."""
    edges = graph()
    for module in DATA_BELOW_THE_SIMULATOR:
        below = reachable(module, edges)
        offending = sorted(m for m in below if m.split(".")[1] in ("sim", "policies"))
        assert not offending, f"{module} imports {offending}"
