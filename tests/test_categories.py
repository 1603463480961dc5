"""Each category lives in one module per layer: no other module compares a category's name.

A module that needs to know what a category does asks its layer's registry
(`scenes.registry`, `perception.table.categories`, `grasping.categories`); only those
modules, and the tuple of names in `scenes.instance`, spell a category out.
"""

import ast
from pathlib import Path

import pytest

from scenes.instance import CATEGORIES

ROOT = Path(__file__).resolve().parent.parent
CATEGORY_MODULES = ("scenes/categories/", "perception/table/categories/",
                    "grasping/categories/")
NAMES_DEFINED_IN = "scenes/instance.py"


def _names(node) -> list[str]:
    """The category names a node spells: a string, or a tuple, list or set of nothing but
    them."""
    if isinstance(node, ast.Constant) and node.value in CATEGORIES:
        return [node.value]
    if isinstance(node, ast.Tuple | ast.List | ast.Set) and node.elts and all(
            isinstance(e, ast.Constant) and e.value in CATEGORIES for e in node.elts):
        return [e.value for e in node.elts]
    return []


def spelled_categories(source: str) -> list[tuple[int, str]]:
    """(line, name) of every comparison with a category's name, and every collection of
    category names or mapping keyed by them, in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            for side in (node.left, *node.comparators):
                found += [(node.lineno, n) for n in _names(side)]
        elif isinstance(node, ast.Tuple | ast.List | ast.Set):
            found += [(node.lineno, n) for n in _names(node)]
        elif isinstance(node, ast.Dict) and node.keys and all(
                isinstance(k, ast.Constant) and k.value in CATEGORIES for k in node.keys):
            found += [(node.lineno, k.value) for k in node.keys]
    return sorted(set(found))


def project_sources():
    for package in ("scenes", "sim", "perception", "grasping", "benchmarks"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if not rel.startswith(CATEGORY_MODULES) and rel != NAMES_DEFINED_IN:
                yield rel, path.read_text()


def test_no_module_outside_the_category_modules_compares_a_category_name():
    found = [(rel, line, name) for rel, text in project_sources()
             for line, name in spelled_categories(text)]
    assert found == []


@pytest.mark.parametrize("source", [
    'if category == "mug":\n    pass\n',
    'x = c in ("camera", "laptop")\n',
    'TABLE = {"can": 1}\n',
    'names = ["bowl"]\n',
])
def test_the_check_finds_a_category_spelled_out(source):
    assert spelled_categories(source) != []


def test_the_word_camera_as_a_key_of_a_frame_is_no_category_comparison():
    source = 'camera = scene["camera"]\nx = {"camera": 1, "objects": []}\n'
    assert spelled_categories(source) == []
