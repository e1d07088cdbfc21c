"""``bench train``: the reference and the trainer measured side by side, in a short run."""

from __future__ import annotations

import pytest

pytestmark = pytest.mark.slow


def test_a_short_training_benchmark_reports_both_sides_and_their_ratio():
    from bench.train import run

    result = run(epochs=3, ensembles=(1, 2), study_epochs=2, study_variants=("scl",))
    ref = result["reference"]
    assert ref["epoch_s_median"] > 0 and ref["epoch_s_median_heap_retaining_freed_memory"] > 0
    assert isinstance(ref["heap_retained_freed_memory"], bool)
    assert result["data"]["tuples_train"] > 8000
    for key, members in (("ae_x1", 1), ("ae_x2", 2)):
        t = result["trainer"][key]
        assert t["members"] == members
        assert t["ratio_vs_reference"] == pytest.approx(t["sample_steps_per_s"] / ref["sample_steps_per_s"])
    study = result["study_map"]["scl"]
    assert study["epochs"] == 2 and study["seconds"] > 0 and study["validation_mse"] > 0
