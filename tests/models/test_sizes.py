"""Network sizes: NOAH's default is the paper's one-layer state network, the two-layer one
is a size option, map files record the sizes, and maps from before load with theirs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli.main import main
from models import MapFileError, load_map, make_variant
from models.deploy import META_FILE, load_member, save_map
from models.registry import recorded_sizes, sizes_type
from models.sizes import SizesError
from models.training import TrainConfig, train_ensemble
from models.variants.noah import NoahSizes

MAPS = Path(__file__).resolve().parents[2] / "maps"


def test_noah_defaults_to_the_papers_one_layer_state_network():
    noah = make_variant("noah", 7, 2, 7)
    assert noah.sizes == NoahSizes(features=48, feature_layers=1, subnet_hidden=32)
    assert noah.decoder_param_count() == 64_672  # the paper's "approximately 65,000"
    assert "dec.phiW1" not in noah.param_specs()
    two = make_variant("noah", 7, 2, 7, NoahSizes(feature_layers=2))
    assert two.decoder_param_count() == 67_024 and "dec.phiW1" in two.param_specs()


def test_bad_sizes_are_named():
    with pytest.raises(SizesError, match="NoahSizes.feature_layers must be a positive integer, got 0"):
        NoahSizes(feature_layers=0)
    with pytest.raises(SizesError, match=r"--sizes for scl: unknown sizes \['feature_layers'\]"):
        sizes_type("scl").from_json({"feature_layers": 2}, where="--sizes for scl")
    with pytest.raises(SizesError, match="takes NoahSizes, got SclSizes"):
        make_variant("noah", 7, 2, 7, sizes_type("scl")())


def test_bundled_study_maps_trained_with_two_layers_still_load_and_run():
    meta = json.loads((MAPS / "noah" / META_FILE).read_text())
    assert "sizes" not in meta and recorded_sizes("noah", None).feature_layers == 2
    m = load_map(MAPS / "noah")
    assert m.sizes.feature_layers == 2
    rng = np.random.default_rng(0)
    x = np.asarray(meta["normalisation"]["x_mean"]) + rng.normal(size=(4, 7)) * 0.1
    a = m.latent_from_stick(rng.uniform(-1, 1, (4, 2)))
    batch = m(x, a)
    for i in range(4):  # the compiled one-tuple kernel (two feature layers) agrees with the batch path
        np.testing.assert_allclose(m(x[i:i + 1], a[i:i + 1])[0], batch[i], rtol=2e-4, atol=1e-6)
    assert np.abs(batch).max() > 0


def test_sizes_round_trip_through_the_map_file_and_the_cache(synthetic_splits, tmp_path):
    sizes = NoahSizes(feature_layers=2, features=16)
    member = train_ensemble("noah", [synthetic_splits], [0], TrainConfig(epochs=1), progress=False,
                            sizes=sizes)[0]
    folder = save_map(member, tmp_path / "m")
    meta = json.loads((folder / META_FILE).read_text())
    assert meta["sizes"] == sizes.to_json() and meta["decoder_parameters"] == member.variant.decoder_param_count()
    m = load_map(folder)
    assert m.sizes == sizes
    x = synthetic_splits.test[0][:3]
    np.testing.assert_allclose(m(x[:1], np.ones((1, 2), np.float32))[0],
                               m(x, np.ones((3, 2), np.float32))[0], rtol=2e-4, atol=1e-6)
    assert load_member(folder, "noah", synthetic_splits, 0, member.config, sizes) is not None
    assert load_member(folder, "noah", synthetic_splits, 0, member.config) is None  # default sizes differ
    (folder / META_FILE).write_text(json.dumps({**meta, "sizes": {**meta["sizes"], "features": 48}}))
    with pytest.raises(MapFileError, match="dimensions and sizes"):
        load_map(folder)
    (folder / META_FILE).write_text(json.dumps({**meta, "sizes": {"depth": 3}}))
    with pytest.raises(MapFileError, match=r"unknown sizes \['depth'\]"):
        load_map(folder)


def test_the_sizes_option_of_train(synthetic_splits, tmp_path, capsys):
    data = tmp_path / "d.npy"
    np.save(data, np.stack(synthetic_splits.demos.trajectories[:4]))
    out = tmp_path / "noah2"
    assert main(["train", "--data", str(data), "--variant", "noah", "--epochs", "1",
                 "--sizes", "noah.feature_layers=2", "--out", str(out)]) == 0
    assert load_map(out).sizes.feature_layers == 2
    assert main(["train", "--data", str(data), "--variant", "noah", "--epochs", "1",
                 "--sizes", "layers=2", "--out", str(tmp_path / "x")]) == 2
    assert "--sizes for noah: unknown sizes ['layers']" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["train", "--data", str(data), "--variant", "noah", "--sizes", "feature_layers", "--out", "x"])
    assert "expected [VARIANT.]FIELD=INTEGER" in capsys.readouterr().err
