"""Every runnable example runs (with few epochs)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
pytestmark = pytest.mark.slow


def _load(rel: str):
    spec = importlib.util.spec_from_file_location(rel.replace("/", "_"), EXAMPLES / rel)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_train_then_audit_examples(robottasks9, tmp_path):
    trained = _load("01_models/01_train_and_deploy.py").main(str(robottasks9), epochs=2,
                                                             out=str(tmp_path / "map"))
    np.testing.assert_allclose(trained["reverse"], -trained["xdot"], atol=1e-6)  # NOAH is odd
    audited = _load("01_models/02_audit_map.py").main(trained["map"], str(robottasks9))
    assert audited["properties"]["oddness_error"] < 1e-9
    assert len(audited["linearity"]["cosine_mean"]) == 3


def test_analyse_an_export_example(tmp_path):
    result = _load("03_analysis/01_analyse_an_export.py").main(str(tmp_path))
    tests = {t["id"]: t for t in result["analysis"]["tests"]}
    assert tests["within.friedman.nasa_tlx"]["p_value"] < 0.05  # the synthetic effect is found
    assert (tmp_path / "report" / "report.html").is_file()
    assert (tmp_path / "export" / "codebook.csv").is_file()
