"""The package's import graph: layers that only look down, no circle, plant and controller apart."""

import ast
from pathlib import Path

import bldcsim

ROOT = Path(bldcsim.__file__).parent

# From the bottom up; a module may import its own layer and the ones below only.
LAYERS = (
    ("bldcsim.signals", "bldcsim.emf_shapes", "bldcsim.profiles", "bldcsim.params",
     "bldcsim.jit_cache", "bldcsim.numba_internals", "bldcsim.inlining", "bldcsim.files",
     "bldcsim.progress", "bldcsim.motors", "bldcsim.state_layout", "bldcsim.loads",
     "bldcsim.fault_kinds", "bldcsim.registry"),
    ("bldcsim.config", "bldcsim.scenarios"),
    ("bldcsim.model", "bldcsim.control", "bldcsim.c"),
    ("bldcsim.engine", "bldcsim.paused_loop", "bldcsim.build"),
    ("bldcsim.results",),
    ("bldcsim.analysis",),
    ("bldcsim.simulation",),
    ("bldcsim.run_folder", "bldcsim.tuning", "bldcsim.env", "bldcsim.characteristic",
     "bldcsim.fmu"),
    ("bldcsim.cli", "bldcsim"),
)


def _modules() -> dict[str, Path]:
    found = {}
    for path in ROOT.rglob("*.py"):
        parts = ("bldcsim",) + path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    """The bldcsim modules ``path`` imports (``from package import module`` as the module)."""
    imported = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            imported |= {a.name for a in node.names if a.name.startswith("bldcsim")}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}: relative import"
            if node.module.startswith("bldcsim"):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    imported.add(full if full in modules else node.module)
    return imported


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(path, modules) - {name} for name, path in modules.items()}


def _layer(module: str) -> int:
    best, depth = None, -1
    for index, names in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > depth:
                best, depth = index, len(name)
    assert best is not None, f"{module} is in no layer"
    return best


def test_every_import_looks_down_the_layers():
    upward = [(a, b) for a, targets in _graph().items() for b in targets
              if _layer(b) > _layer(a)]
    assert upward == []


def test_the_controller_and_the_plant_do_not_import_each_other():
    graph = _graph()
    crossing = [(a, b) for a, targets in graph.items() for b in targets
                if (a.startswith("bldcsim.control") and b.startswith("bldcsim.model"))
                or (a.startswith("bldcsim.model") and b.startswith("bldcsim.control"))]
    assert crossing == []


def test_the_import_graph_has_no_circle():
    graph = _graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(module: str, path: list[str]) -> list[str]:
        state[module] = 1
        for target in sorted(graph.get(module, ())):
            if state.get(target) == 1:
                return path + [module, target]
            if target not in state:
                circle = visit(target, path + [module])
                if circle:
                    return circle
        state[module] = 2
        return []

    circles = [c for m in sorted(graph) if m not in state for c in [visit(m, [])] if c]
    assert circles == []


def test_the_checks_can_see_an_upward_import():
    # The layer test reads real imports: the engine's own import of the controller is seen.
    assert "bldcsim.control.drive" in _graph()["bldcsim.engine"]
    assert _layer("bldcsim.control.drive") < _layer("bldcsim.engine")
    assert _layer("bldcsim.tuning.sweep") > _layer("bldcsim.simulation")


def test_every_module_imports():
    # An import of a name a module no longer has shows only when that module is imported.
    import importlib

    for module in sorted(_modules()):
        importlib.import_module(module)
