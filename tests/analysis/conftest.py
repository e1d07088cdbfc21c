"""Synthetic study folders (analysis.synthetic) shared by the analysis tests."""

from __future__ import annotations

import pytest

from analysis.synthetic import SyntheticStudy, write_synthetic_study


@pytest.fixture(scope="session")
def effect_folder(tmp_path_factory):
    """15 participants; mode switching 20 TLX points worse and 2 Likert points lower; maps alike."""
    return write_synthetic_study(tmp_path_factory.mktemp("effect"), SyntheticStudy(
        tlx_shift={"ms": 20.0}, likert_shift={"ms": -2.0}, samples_per_trial=30, seed=1))


@pytest.fixture(scope="session")
def null_folder(tmp_path_factory):
    """15 participants and no effect of anything."""
    return write_synthetic_study(tmp_path_factory.mktemp("null"),
                                 SyntheticStudy(samples_per_trial=0, seed=2))
