"""The layers run one way: ``aeroassist_env`` <- ``controllers`` <- ``training``, ``eval``.

An import-graph check over every file of the four packages: module-level, function-local and
``importlib.import_module("...")`` imports alike.  ``training`` and ``eval`` never import each
other (what both need, e.g. running an episode, lives in ``aeroassist_env``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = ("aeroassist_env", "controllers", "training", "eval")
ALLOWED = {
    "aeroassist_env": {"aeroassist_env"},
    "controllers": {"aeroassist_env", "controllers"},
    "training": {"aeroassist_env", "controllers", "training"},
    "eval": {"aeroassist_env", "controllers", "eval"},
}


def imported_packages(path: Path) -> set[tuple[str, int]]:
    """(top-level package of ours, line) for every import in ``path``."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None)) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names = [node.args[0].value]
        for name in names:
            top = name.split(".")[0]
            if top in OURS:
                found.add((top, node.lineno))
    return found


@pytest.mark.parametrize("package", OURS)
def test_imports_run_one_way(package):
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, package
    bad = [
        f"{path.relative_to(ROOT)}:{line} imports {top}"
        for path in files
        for top, line in sorted(imported_packages(path))
        if top not in ALLOWED[package]
    ]
    assert not bad, "upward or sideways imports:\n" + "\n".join(bad)


def test_the_check_sees_imports(tmp_path):
    """The checker itself: finds plain, from, local and importlib imports of our packages."""
    src = tmp_path / "m.py"
    src.write_text(
        "import eval.suite\nfrom training.config import X\n"
        "def f():\n    from controllers import base\n"
        "import importlib\nimportlib.import_module('aeroassist_env.env')\nimport numpy\n"
    )
    assert {top for top, _ in imported_packages(src)} == set(OURS)
