"""The docs point at what exists: links, anchors, backticked repository paths, and the README's
figures, each equal to the figure of the results file it links to."""

from __future__ import annotations

import re
import subprocess
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r"\]\(([^)\s]+)(?:\s+\"([^\"]*)\")?\)")
FENCE = re.compile(r"^```.*?^```", re.MULTILINE | re.DOTALL)
BACKTICKED = re.compile(r"`([^`\s]+)`")
TOP_LEVEL = ("scenes", "sim", "perception", "grasping", "tests", "benchmarks", "docs", ".ci")


def tracked_docs() -> list[str]:
    """Every Markdown file of the repository (git's list: what a clone holds)."""
    out = subprocess.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    return sorted(set(out) | {"README.md"})


def github_anchor(heading: str) -> str:
    """The id GitHub gives a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


@cache
def anchors(path: Path) -> set[str]:
    """The anchors of a Markdown file's headings (read once per file)."""
    text = FENCE.sub("", path.read_text())
    return {github_anchor(m.group(1)) for m in re.finditer(r"^#+ (.+)$", text, re.MULTILINE)}


def broken_links(source: Path, text: str) -> list[str]:
    broken = []
    for target, _ in LINK.findall(FENCE.sub("", text)):
        if re.match(r"[a-z]+://", target):
            continue
        file_part, _, anchor = target.partition("#")
        linked = (source.parent / file_part).resolve() if file_part else source
        if not linked.exists():
            broken.append(f"{target}: no such file")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            broken.append(f"{target}: no heading with that anchor")
    return broken


def broken_paths(text: str) -> list[str]:
    """Backticked repository paths (`perception/pose/model.py`, `docs/design.md`) that name
    no file or folder of the checkout; a trailing ``:NAME`` or ``::test`` is not part of
    the path."""
    broken = []
    for token in BACKTICKED.findall(text):
        path = re.split(r"::|:(?=[A-Za-z_])", token)[0].rstrip("/.,;")
        if "/" not in path or path.startswith(("http", "/", "~")) or "*" in path \
                or any(c in path for c in "{<") or path.upper() != path and \
                re.search(r"/[A-Z]+\.", path) or not path.startswith(TOP_LEVEL):
            continue
        if not (ROOT / path).exists():
            broken.append(path)
    return broken


def test_github_anchor_drops_punctuation_as_github_does():
    assert github_anchor("Detector: seeing without the renderer's masks") == \
        "detector-seeing-without-the-renderers-masks"


@pytest.mark.parametrize("doc", tracked_docs())
def test_relative_links_and_anchors_resolve(doc):
    source = ROOT / doc
    broken = broken_links(source, source.read_text())
    assert not broken, f"{doc}: " + "; ".join(broken)


@pytest.mark.parametrize("doc", tracked_docs())
def test_backticked_repository_paths_exist(doc):
    broken = broken_paths((ROOT / doc).read_text())
    assert not broken, f"{doc} names paths that do not exist: {', '.join(broken)}"


def test_the_path_check_finds_a_path_that_does_not_exist():
    assert broken_paths("see `perception/pose/model.py` and `perception/no_such.py`") == \
        ["perception/no_such.py"]
    assert broken_paths("`grasping/planner.py:PlannerConfig` `tests/test_docs.py::x`") == []


def test_no_file_of_the_project_names_a_path_outside_it():
    out = subprocess.run(["git", "grep", "-nE", r"\.\./shared|/work/|DESIGN\.md|GRASP-NOTES"],
                         cwd=ROOT, capture_output=True, text=True, check=False).stdout
    lines = [line for line in out.splitlines() if not line.startswith("tests/test_docs.py:")]
    assert lines == []


def readme_figures(text: str) -> list[tuple[str, str, str]]:
    """(figure, results file, key) of each README link of the form [12.3](FILE "KEY")."""
    return [(m.group(1), m.group(2), m.group(3)) for m in
            re.finditer(r"\[([-0-9.,]+)\]\((benchmarks/results/[^)\s]+\.md) \"([^\"]+)\"\)",
                        text)]


def mismatched_figures(text: str) -> list[str]:
    from benchmarks.record import figures_of

    wrong = []
    for figure, results, key in readme_figures(text):
        path = ROOT / results
        held = figures_of(path).get(key) if path.exists() else None
        if held != figure:
            wrong.append(f"{figure} ({results} {key!r} holds {held})")
    return wrong


def test_the_readmes_figures_are_those_of_the_results_files_they_link_to():
    text = (ROOT / "README.md").read_text()
    assert readme_figures(text), "the README's results table links no figure"
    wrong = mismatched_figures(text)
    assert not wrong, "README figures differ from their results files: " + "; ".join(wrong)


def test_a_changed_figure_is_caught(tmp_path):
    text = (ROOT / "README.md").read_text()
    figure, results, key = readme_figures(text)[0]
    changed = text.replace(f"[{figure}]({results} \"{key}\")",
                           f"[{figure}9]({results} \"{key}\")", 1)
    assert mismatched_figures(changed)


PYTHON_BLOCK = re.compile(r"^```python\n(.*?)^```", re.MULTILINE | re.DOTALL)


@pytest.mark.parametrize("doc", ["README.md", "perception/README.md", "grasping/README.md"])
def test_every_import_of_the_guides_examples_works(doc):
    import ast

    for block in PYTHON_BLOCK.findall((ROOT / doc).read_text()):
        for node in ast.parse(block).body:
            if isinstance(node, ast.Import | ast.ImportFrom):
                exec(compile(ast.Module([node], []), doc, "exec"), {})
