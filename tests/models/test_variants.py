"""Every registered variant: sizes, structure (oddness, linearity), torch/NumPy agreement."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from models import UnknownVariantError, known_variants, make_variant
from models.deploy import deploy
from models.layers import NUMPY_OPS
from models.torch_ops import TORCH_OPS

PAPER_PARAMS = {"noah": 65_000, "noah_loss": 65_000, "scl": 70_000, "ae": 70_000, "ae_loss": 70_000}


def test_the_five_paper_variants_are_registered():
    assert set(PAPER_PARAMS) <= set(known_variants())


@pytest.mark.parametrize("variant", known_variants())
def test_decoder_parameter_count_within_10_percent_of_paper(variant):
    n = make_variant(variant, 7, 2, 7).decoder_param_count()
    assert abs(n - PAPER_PARAMS[variant]) <= 0.10 * PAPER_PARAMS[variant], n


def test_unknown_variant_lists_the_known_ids():
    with pytest.raises(UnknownVariantError) as err:
        make_variant("vae", 7, 2, 7)
    for v in PAPER_PARAMS:
        assert v in str(err.value)


@pytest.mark.parametrize("variant", known_variants())
def test_torch_and_numpy_forward_agree(variant, quick_members):
    member = quick_members[variant]
    v = member.variant
    rng = np.random.default_rng(0)
    x, xdot, a = rng.normal(size=(5, 7)), rng.normal(size=(5, 7)), rng.normal(size=(5, 3, 2))
    p_np = {k: val.astype(np.float64) for k, val in member.params.items()}
    p_t = {k: torch.from_numpy(val).double()[None] for k, val in member.params.items()}
    out_np = v.decode(p_np, x, a, NUMPY_OPS)
    out_t = v.decode(p_t, torch.from_numpy(x)[None], torch.from_numpy(a)[None], TORCH_OPS)[0].numpy()
    np.testing.assert_allclose(out_np, out_t, rtol=1e-9, atol=1e-12)
    enc_np = v.encode(p_np, x, xdot, NUMPY_OPS)
    enc_t = v.encode(p_t, torch.from_numpy(x)[None], torch.from_numpy(xdot)[None], TORCH_OPS)[0].numpy()
    np.testing.assert_allclose(enc_np, enc_t, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("variant", ["noah", "noah_loss", "scl"])
def test_odd_by_construction_to_float_precision(variant, quick_members, synthetic_splits):
    m = deploy(quick_members[variant])
    x = synthetic_splits.test[0][:50]
    a = m.latent_from_stick(np.random.default_rng(1).uniform(-1, 1, (50, 2)))
    f = m(x, a)
    assert np.abs(f).max() > 1e-6  # not trivially zero
    np.testing.assert_allclose(m(x, -a), -f, rtol=0, atol=1e-12 * np.abs(f).max())
    assert np.abs(m(x, np.zeros_like(a))).max() <= 1e-12 * np.abs(f).max()


def test_scl_is_linear_in_a(quick_members, synthetic_splits):
    m = deploy(quick_members["scl"])
    x = synthetic_splits.test[0][:20]
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    np.testing.assert_allclose(m(x, 2.0 * a - 0.5 * b), 2.0 * m(x, a) - 0.5 * m(x, b), atol=1e-10)


def test_deployed_scl_matrix_has_orthonormal_columns(quick_members, synthetic_splits):
    member = quick_members["scl"]
    m = deploy(member)
    x = synthetic_splits.test[0][:20]
    q = member.variant.deployed_matrix(m._p, x, NUMPY_OPS, m.velocity_scale)  # (20, 7, 2), raw x
    np.testing.assert_allclose(q.mT @ q, np.broadcast_to(np.eye(2), (20, 2, 2)), atol=1e-10)
    # and the deployed map is Q a: unit speed per unit latent along each axis
    e1 = np.tile([1.0, 0.0], (20, 1))
    np.testing.assert_allclose(np.linalg.norm(m(x, e1), axis=1), 1.0, atol=1e-10)


@pytest.mark.parametrize("variant", known_variants())
def test_deployed_map_reproduces_encoded_velocity(variant, quick_members, synthetic_splits):
    """m(x, m.encode(x, xdot)) is the reconstruction of the trained model, for SCL too
    (its deployed latent compensates the orthonormalisation)."""
    member = quick_members[variant]
    m = deploy(member)
    x, xdot = (arr[:30] for arr in synthetic_splits.test)
    v = member.variant
    p = {k: val.astype(np.float64) for k, val in member.params.items()}
    norm = synthetic_splits.normalisation
    xn, xdn = (x - norm.x_mean) / norm.x_std, xdot / m.velocity_scale
    trained = v.decode(p, xn, v.encode(p, xn, xdn, NUMPY_OPS)[:, None], NUMPY_OPS)[:, 0] * m.velocity_scale
    np.testing.assert_allclose(m(x, m.encode(x, xdot)), trained, rtol=1e-8, atol=1e-10)
