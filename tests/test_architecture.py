"""The layout holds: every module is on docs/architecture.md, and no module imports a private
name of another (a name starting with ``_`` that is not a module of its own)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "mdb").rglob("*.py"))


def test_every_module_is_on_the_architecture_page() -> None:
    page = (ROOT / "docs" / "architecture.md").read_text()
    missing = [m for m in MODULES if f"`{m}`" not in page]
    assert not missing, f"docs/architecture.md does not list {missing}"


def _module_path(dotted: str) -> Path:
    return ROOT.joinpath(*dotted.split("."))


def _is_module(dotted: str) -> bool:
    p = _module_path(dotted)
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def _private_imports(path: Path) -> list[str]:
    """``from X import _y`` and ``X._y`` (X an imported mdb module) where ``_y`` is a name
    inside X, not a module of its own."""
    tree = ast.parse(path.read_text())
    found = []
    aliases: dict[str, str] = {}  # local name -> dotted mdb module
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mdb"):
            for a in node.names:
                dotted = f"{node.module}.{a.name}"
                if _is_module(dotted):
                    aliases[a.asname or a.name] = dotted
                elif a.name.startswith("_") and not a.name.startswith("__"):
                    found.append(f"from {node.module} import {a.name}")
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("mdb") and a.asname:
                    aliases[a.asname] = a.name
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and not _is_module(f"{aliases[node.value.id]}.{node.attr}")
        ):
            found.append(f"{node.value.id}.{node.attr}")
    return found


@pytest.mark.parametrize("module", MODULES)
def test_no_private_names_of_other_modules(module: str) -> None:
    assert _private_imports(ROOT / module) == []
