"""Saved maps: round trip, the contract of docs/design.md section 5, and every bad input."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from models import InputError, MapFileError, UnknownVariantError, known_variants, load_map
from models.deploy import META_FILE, WEIGHTS_FILE, deploy, load_member, save_map
from models.training import TrainConfig


@pytest.mark.parametrize("variant", known_variants())
def test_save_load_gives_identical_outputs(variant, quick_members, synthetic_splits, tmp_path):
    member = quick_members[variant]
    folder = save_map(member, tmp_path / variant)
    loaded = load_map(folder, dtype=np.float64)
    x, xdot = (arr[:16] for arr in synthetic_splits.test)
    a = loaded.latent_from_stick(np.random.default_rng(0).uniform(-1, 1, (16, 2)))
    np.testing.assert_array_equal(loaded(x, a), deploy(member)(x, a))
    np.testing.assert_array_equal(loaded.encode(x, xdot), deploy(member).encode(x, xdot))
    assert (loaded.variant, loaded.state_dim, loaded.action_dim) == (variant, 7, 2)
    meta = json.loads((folder / META_FILE).read_text())
    for key in ("variant", "package_version", "normalisation", "stick_calibration"):
        assert key in meta
    assert meta["data"]["fingerprint"] == synthetic_splits.fingerprint
    assert meta["training"]["seed"] == 0 and meta["training"]["epochs"] == 2
    assert meta["scores"]["validation_mse"] == pytest.approx(member.validation_mse)
    # float32 (the live default) agrees closely with float64
    np.testing.assert_allclose(load_map(folder)(x, a), loaded(x, a), rtol=1e-4,
                               atol=1e-5 * np.abs(loaded(x, a)).max())


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("variant", known_variants())
def test_one_tuple_takes_the_compiled_kernel_and_agrees_with_the_batch_path(variant, dtype, quick_members,
                                                                           synthetic_splits):
    m = deploy(quick_members[variant], dtype)
    assert m._single is not None  # every variant has its compiled single-tuple form (models.kernels)
    x = synthetic_splits.test[0][:32]
    a = m.latent_from_stick(np.random.default_rng(1).uniform(-1, 1, (32, 2)))
    batch = m(x, a)  # NumPy
    one = np.concatenate([m(x[i:i + 1], a[i:i + 1]) for i in range(len(x))])
    assert one.dtype == batch.dtype == np.dtype(dtype) and one.shape == batch.shape == (32, 7)
    tol = 2e-5 if dtype == np.float32 else 1e-12
    np.testing.assert_allclose(one, batch, rtol=tol, atol=tol * np.abs(batch).max())
    with pytest.raises(InputError, match="NaN"):
        m(np.full((1, 7), np.nan), a[:1])


@pytest.fixture()
def saved(quick_members, tmp_path):
    return save_map(quick_members["noah"], tmp_path / "noah")


def test_wrong_dimension_is_named(saved):
    m = load_map(saved)
    with pytest.raises(InputError, match=r"x must have shape \(batch, 7\).*got \(1, 6\)"):
        m(np.zeros((1, 6)), np.zeros((1, 2)))
    with pytest.raises(InputError, match=r"a must have shape \(batch, 2\)"):
        m(np.zeros((1, 7)), np.zeros(2))
    with pytest.raises(InputError, match="same batch size"):
        m(np.zeros((2, 7)), np.zeros((3, 2)))


def test_nan_and_inf_are_refused(saved):
    m = load_map(saved)
    with pytest.raises(InputError, match="NaN or infinite"):
        m(np.full((1, 7), np.nan), np.zeros((1, 2)))
    with pytest.raises(InputError, match="NaN or infinite"):
        m(np.zeros((1, 7)), np.array([[np.inf, 0.0]]))


def test_missing_folder_and_files(saved, tmp_path):
    with pytest.raises(MapFileError, match="no map folder"):
        load_map(tmp_path / "nowhere")
    (saved / WEIGHTS_FILE).unlink()
    with pytest.raises(MapFileError, match=f"{WEIGHTS_FILE} is missing"):
        load_map(saved)


def test_corrupt_weights(saved):
    (saved / WEIGHTS_FILE).write_bytes(b"not a safetensors file at all")
    with pytest.raises(MapFileError, match="corrupt"):
        load_map(saved)


def test_corrupt_or_incomplete_metadata(saved):
    meta = json.loads((saved / META_FILE).read_text())
    (saved / META_FILE).write_text("{ half a json")
    with pytest.raises(MapFileError, match="not valid JSON"):
        load_map(saved)
    (saved / META_FILE).write_text(json.dumps({k: v for k, v in meta.items() if k != "normalisation"}))
    with pytest.raises(MapFileError, match="normalisation"):
        load_map(saved)
    (saved / META_FILE).write_text(json.dumps({**meta, "variant": "vae"}))
    with pytest.raises(UnknownVariantError, match="known variants"):
        load_map(saved)


def test_weights_of_another_shape(saved, quick_members, tmp_path):
    other = save_map(quick_members["ae"], tmp_path / "ae")
    shutil.copy(other / WEIGHTS_FILE, saved / WEIGHTS_FILE)
    with pytest.raises(MapFileError, match="does not match a noah map"):
        load_map(saved)
    meta = json.loads((saved / META_FILE).read_text())
    with_sizes = {**meta, "variant": "ae", "state_dim": 8}
    (saved / META_FILE).write_text(json.dumps(with_sizes))  # NOAH's sizes on an AE map
    with pytest.raises(MapFileError, match=r"sizes: unknown sizes \['feature_layers', 'features'"):
        load_map(saved)
    (saved / META_FILE).write_text(json.dumps({k: v for k, v in with_sizes.items() if k != "sizes"}))
    with pytest.raises(MapFileError, match="expected"):
        load_map(saved)


def test_stick_calibration_maps_full_deflection_to_typical_latent(saved, synthetic_splits):
    m = load_map(saved, dtype=np.float64)
    a = np.abs(m.encode(*synthetic_splits.train))
    share_inside = (a <= m.stick_scale).mean(0)
    np.testing.assert_allclose(share_inside, 0.95, atol=0.01)


def test_a_saved_member_loads_back_only_for_its_own_data_settings_and_seed(quick_members, synthetic_splits,
                                                                            tmp_path):
    member = quick_members["ae_loss"]
    folder = save_map(member, tmp_path / "m")
    back = load_member(folder, "ae_loss", synthetic_splits, 0, member.config)
    assert back is not None and back.validation_mse == pytest.approx(member.validation_mse)
    for name, value in member.params.items():
        np.testing.assert_array_equal(back.params[name], value)
    assert load_member(folder, "ae_loss", synthetic_splits, 1, member.config) is None  # other seed
    assert load_member(folder, "ae", synthetic_splits, 0, member.config) is None  # other variant
    assert load_member(folder, "ae_loss", synthetic_splits, 0, TrainConfig(epochs=3)) is None
    (folder / WEIGHTS_FILE).write_bytes(b"not safetensors")
    assert load_member(folder, "ae_loss", synthetic_splits, 0, member.config) is None  # unreadable
    assert load_member(tmp_path / "absent", "ae_loss", synthetic_splits, 0, member.config) is None
