"""The installed viser is one that pyproject.toml's range allows: the range is what was tested
(the view's wire format, style messages and client hooks change between viser releases)."""

from __future__ import annotations

import tomllib

import viser
from packaging.requirements import Requirement  # a dependency of pytest

from tests.conftest import REPO


def test_the_installed_viser_is_in_the_tested_range():
    deps = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    (viser_req,) = [Requirement(d) for d in deps if Requirement(d).name == "viser"]
    assert viser_req.specifier, "viser has no tested version range in pyproject.toml"
    assert any(s.operator == "<" for s in viser_req.specifier), f"{viser_req}: no upper bound"
    assert viser_req.specifier.contains(viser.__version__), (
        f"viser {viser.__version__} is installed; pyproject.toml allows {viser_req.specifier}")
