"""The layers of ``app`` import only downwards: a change above never breaks one below."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

APP = Path(__file__).resolve().parents[2] / "app"

# each package and the app packages it must never import (those above it)
FORBIDDEN = {
    "db": ("app.storage", "app.services", "app.live", "app.api", "app.startup", "app.main"),
    "storage": ("app.services", "app.live", "app.api", "app.startup", "app.main"),
    "services": ("app.api", "app.startup", "app.main"),
    "api": ("app.startup", "app.main"),  # the routes take domain helpers from app.services
}


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in one file, absolute names only."""
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


@pytest.mark.parametrize("package", sorted(FORBIDDEN))
def test_a_lower_layer_imports_nothing_above_it(package):
    offending = [f"{path.relative_to(APP.parent)}:{line} imports {module}"
                 for path in sorted((APP / package).rglob("*.py"))
                 for line, module in imported_modules(path)
                 if module.startswith(FORBIDDEN[package])]
    assert not offending, "\n".join(offending)
