"""The house rules of the source tree: module and function size, docstrings inside the repo.

Issue 17: one idea per module (no module over 400 lines), no function over 80 lines
unless listed below with its reason, and no docstring that points outside the
repository (``../shared``, an absolute ``/work`` path, or the project notes
``DESIGN.md`` and ``SETUP-NOTES`` kept beside it), since a reader of the repo
cannot follow it.
"""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dancebench", "synth_data")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 80

#: Functions allowed over MAX_FUNCTION_LINES: ``path:qualified name`` -> reason.
LONG_FUNCTIONS = {
    "dancebench/cli.py:_build_parser": "table-driven: one add_argument call a line, read "
                                        "straight through (issue 17 allows it)",
    "dancebench/capture/likelihood_kernel.py:_pose_costs": "a numba kernel, one loop nest "
                                                           "over particles, markers and "
                                                           "cameras read straight through",
}

#: Docstring text that points outside the repository.
OUTSIDE = re.compile(r"\.\./shared|(?<![\w.])/work/|SETUP-NOTES|\bDESIGN\.md")


def _modules():
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if "build" not in p.relative_to(ROOT).parts)


def _name(path):
    return path.relative_to(ROOT).as_posix()


def _functions(tree):
    """``(qualified name, node)`` of every function and method, nested ones included."""
    out = []

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    out.append((name, child))
                visit(child, f"{name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def _docstrings(tree):
    """``(owner, docstring)`` of the module and of every class and function."""
    owners = [("<module>", tree)] + [(n.name, n) for n in ast.walk(tree)
                                      if isinstance(n, ast.ClassDef | ast.FunctionDef
                                                    | ast.AsyncFunctionDef)]
    return [(name, doc) for name, node in owners
            if (doc := ast.get_docstring(node, clean=False))]


def test_the_tree_is_found():
    names = {_name(p) for p in _modules()}
    assert "dancebench/cli.py" in names and "synth_data/bvh.py" in names


@pytest.mark.parametrize("path", _modules(), ids=_name)
def test_no_module_over_the_limit(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_MODULE_LINES, f"{_name(path)} has {n} lines (> {MAX_MODULE_LINES}): " \
                                  "split it along its ideas"


def test_no_long_function_outside_the_list():
    long = {}
    for path in _modules():
        for name, node in _functions(ast.parse(path.read_text(encoding="utf-8"))):
            n = node.end_lineno - node.lineno + 1
            if n > MAX_FUNCTION_LINES:
                long[f"{_name(path)}:{name}"] = n
    unlisted = {k: v for k, v in long.items() if k not in LONG_FUNCTIONS}
    assert not unlisted, f"functions over {MAX_FUNCTION_LINES} lines: {unlisted}"
    stale = sorted(set(LONG_FUNCTIONS) - set(long))
    assert not stale, f"listed as long but no longer are (drop them from the list): {stale}"


def test_no_docstring_points_outside_the_repo():
    found = [f"{_name(path)}:{owner}: {m.group(0)!r}"
             for path in _modules()
             for owner, doc in _docstrings(ast.parse(path.read_text(encoding="utf-8")))
             for m in re.finditer(rf".{{0,30}}(?:{OUTSIDE.pattern}).{{0,30}}", doc)]
    assert not found, f"docstrings pointing outside the repository: {found}"


@pytest.mark.parametrize("text", ["see ../shared/x.md", "in /work/shared/notes",
                                  "SETUP-NOTES", "see DESIGN.md"])
def test_the_outside_pattern_catches_both_forms(text):
    assert OUTSIDE.search(text)


def test_the_outside_pattern_spares_repo_paths():
    assert not OUTSIDE.search("docs/design.md, docs/take-format.md and dancebench/work/x.py")
