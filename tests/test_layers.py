"""The layering of docs/design.md, read from the source: no import circles, arrows one way.

Every import counts, including those inside functions and under
``TYPE_CHECKING``: a lazy import hides a circle from Python, not from a reader.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("scenes", "sim", "perception", "grasping")
ALLOWED = {
    "scenes": {"scenes"},
    "sim": {"scenes", "sim"},
    "perception": {"scenes", "sim", "perception"},
    "grasping": {"scenes", "sim", "perception", "grasping"},
}
"""Which packages a package's modules may import (docs/design.md, "Layers")."""


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def project_modules() -> dict[str, Path]:
    return {module_name(p): p for package in PACKAGES for p in (ROOT / package).rglob("*.py")}


def imports_of(path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules ``path`` imports: ``from a.b import c`` is ``a.b.c`` where that is
    a module, else ``a.b``."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [f"{node.module}.{alias.name}" if f"{node.module}.{alias.name}" in modules
                     else node.module for alias in node.names]
        else:
            continue
        found |= {n for n in names if n in modules}
    return found


def import_graph() -> dict[str, set[str]]:
    modules = project_modules()
    return {name: imports_of(path, modules) - {name} for name, path in modules.items()}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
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
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_imports_itself_around_a_circle():
    assert circles(import_graph()) == []


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


@pytest.mark.parametrize("package", PACKAGES)
def test_imports_point_down_the_layers(package):
    upward = [(m, i) for m, targets in import_graph().items() if m.split(".")[0] == package
              for i in sorted(targets) if i.split(".")[0] not in ALLOWED[package]]
    assert upward == []


def test_each_layer_owns_its_commands():
    from grasping.cli import COMMANDS

    owner = {"render": "sim", "gen-data": "perception", "train": "perception",
             "train-detector": "perception", "train-category": "perception",
             "eval-pose": "perception", "estimate": "perception", "pick": "grasping",
             "view": "grasping"}
    assert {name: cls.__module__.split(".")[0] for name, cls in COMMANDS.items()} == owner
    assert all(".commands." in cls.__module__ for cls in COMMANDS.values())


def test_the_live_app_does_not_import_the_cli():
    assert "grasping.cli" not in import_graph()["grasping.live"]


PERCEPTION_ROOMS = {
    "perception.types": 0, "perception.frames": 1, "perception.devices": 1,
    "perception.shards": 1, "perception.metrics": 1, "perception.pose": 2,
    "perception.table": 3, "perception.detector": 3, "perception.estimation": 4,
    "perception.training": 5, "perception.commands": 6, "perception": 7,
}
"""perception's rooms (sub-packages and shared modules), lowest first: a room imports only
rooms below it, or modules of its own."""


def room_of(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 and ".".join(parts[:2]) in PERCEPTION_ROOMS \
        else "perception"


def test_perceptions_rooms_import_one_way():
    modules = [m for m in import_graph() if m.startswith("perception")]
    assert all(room_of(m) in PERCEPTION_ROOMS for m in modules)
    upward = [(m, i) for m in modules for i in sorted(import_graph()[m])
              if i.startswith("perception") and room_of(i) != room_of(m)
              and PERCEPTION_ROOMS[room_of(i)] >= PERCEPTION_ROOMS[room_of(m)]]
    assert upward == []


def test_a_room_that_imports_upward_is_found():
    """The check above can fail: an estimation module importing training is upward."""
    assert PERCEPTION_ROOMS[room_of("perception.training.data")] > \
        PERCEPTION_ROOMS[room_of("perception.estimation.masks")]
    assert room_of("perception.table.refine") == "perception.table"
    assert room_of("perception") == "perception"


GRASPING_MAY_IMPORT = ("perception.types", "perception.estimation.perceive",
                       "perception.estimation.registry", "perception.metrics.nocs",
                       "perception.commands")
"""What grasping imports of perception: the types, the one entry for a frame, the estimators
by name and the NOCS box geometry; never its mask, point or table helpers."""


def test_grasping_perceives_a_frame_through_one_perception_entry():
    reaching = sorted({i for m, targets in import_graph().items() if m.startswith("grasping")
                       for i in targets if i.startswith("perception")
                       and not i.startswith(GRASPING_MAY_IMPORT)})
    assert reaching == []
