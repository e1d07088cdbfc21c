"""study_protocol stays pure: it imports only pydantic, PyYAML, the Unicode confusables table
(confusable_homoglyphs, data and lookups only) and the standard library."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import study_protocol

PACKAGE = Path(study_protocol.__file__).parent
ALLOWED = {"pydantic", "pydantic_core", "yaml", "confusable_homoglyphs", "study_protocol"}
# standard-library modules that would mean network, processes, storage or threads
FORBIDDEN_STDLIB = {"socket", "http", "urllib", "subprocess", "sqlite3", "asyncio", "threading", "shutil"}


def imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_only_pydantic_yaml_and_the_standard_library():
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) >= 8
    for path in files:
        for name in imported_modules(path):
            ok = name in ALLOWED or (name in sys.stdlib_module_names and name not in FORBIDDEN_STDLIB)
            assert ok, f"{path.name} imports {name}"


def test_modules_stay_small():
    for path in PACKAGE.rglob("*.py"):
        assert len(path.read_text(encoding="utf-8").splitlines()) <= 400, path.name


def test_public_api_is_exported():
    for name in study_protocol.__all__:
        assert hasattr(study_protocol, name), name
