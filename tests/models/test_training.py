"""Training: Lipschitz bound, determinism, recovery of a known map, the odd regulariser."""

from __future__ import annotations

import numpy as np
import pytest

from models import known_variants
from models.deploy import deploy
from models.evaluation.properties import audit_map
from models.lipschitz import spectral_norms
from models.training import TrainConfig, train_ensemble

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("variant", known_variants())
def test_every_constrained_matrix_meets_the_bound(variant, synthetic_splits):
    bound = 0.8  # tight, so the projection must act
    member = train_ensemble(variant, [synthetic_splits], [0], TrainConfig(epochs=2, lipschitz_bound=bound),
                            progress=False)[0]
    norms = spectral_norms(member.variant.param_specs(), member.params)
    assert len(norms) >= 5
    assert max(norms.values()) <= bound * (1 + 1e-5), norms
    assert max(norms.values()) >= bound * 0.99  # the bound was active


def test_without_a_bound_matrices_grow_past_it(synthetic_splits):
    member = train_ensemble("ae", [synthetic_splits], [0], TrainConfig(epochs=2, lipschitz_bound=None),
                            progress=False)[0]
    assert max(spectral_norms(member.variant.param_specs(), member.params).values()) > 0.8


@pytest.mark.parametrize("variant", ["noah", "ae_loss"])  # autograd, and the hand-written step
def test_a_seed_is_deterministic_alone_and_in_an_ensemble(variant, synthetic_splits):
    cfg = TrainConfig(epochs=2)
    a = train_ensemble(variant, [synthetic_splits], [3], cfg, progress=False)[0]
    b = train_ensemble(variant, [synthetic_splits], [3], cfg, progress=False)[0]
    trio = train_ensemble(variant, [synthetic_splits] * 3, [1, 3, 5], cfg, progress=False)
    for name in a.params:
        np.testing.assert_array_equal(a.params[name], b.params[name])
        np.testing.assert_allclose(trio[1].params[name], a.params[name], rtol=1e-5, atol=1e-6)
    assert not np.allclose(trio[0].params["enc.W1"], trio[1].params["enc.W1"])


@pytest.mark.parametrize("variant", known_variants())
def test_training_recovers_a_known_state_conditioned_linear_map(variant, synthetic_splits):
    member = train_ensemble(variant, [synthetic_splits], [0], TrainConfig(epochs=60), progress=False)[0]
    xdot = synthetic_splits.test[1] / synthetic_splits.normalisation.xdot_scale
    variance = xdot.var(0).mean()
    assert member.test_mse <= 0.01 * variance, (member.test_mse, variance)


def test_odd_regulariser_lowers_oddness_error(synthetic_splits):
    cfg = TrainConfig(epochs=25)
    errors = {}
    for v in ("ae", "ae_loss", "noah_loss"):
        member = train_ensemble(v, [synthetic_splits], [0], cfg, progress=False)[0]
        errors[v] = audit_map(deploy(member), synthetic_splits.test[0])["oddness_error"]
    assert errors["ae_loss"] < errors["ae"], errors
    assert errors["noah_loss"] < errors["ae"], errors


def test_noah_loss_skips_the_mirrored_decode_without_changing_loss_or_gradients():
    """NOAH is odd by construction, so its regulariser uses -f(x, a) for f(x, -a): the
    loss and every gradient match the three-decode form."""
    import torch

    from models.registry import make_variant
    from models.torch_ops import init_params
    from models.training import loss_terms

    variant = make_variant("noah_loss", 7, 2, 7)
    params = {n: t.requires_grad_() for n, t in init_params(variant.param_specs(), [0, 1]).items()}
    g = torch.Generator().manual_seed(0)
    x, xdot = torch.randn(2, 64, 7, generator=g), torch.randn(2, 64, 7, generator=g)
    fast = loss_terms(variant, params, x, xdot, 1.0)
    fast_grads = torch.autograd.grad(fast.sum(), list(params.values()))
    variant.odd_by_construction = False  # this instance only: the general form
    full = loss_terms(variant, params, x, xdot, 1.0)
    full_grads = torch.autograd.grad(full.sum(), list(params.values()))
    torch.testing.assert_close(fast, full, rtol=1e-6, atol=1e-7)
    for a, b in zip(fast_grads, full_grads):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)


def test_flat_parameters_collect_every_gradient_and_one_adam_step_updates_them_all():
    """The trainer keeps parameters as views of one buffer (one fused Adam kernel):
    backward must fill each parameter's part of the buffer's grad, and Adam's update
    must reach every named parameter, as with per-parameter Adam."""
    import torch

    from models.registry import make_variant
    from models.torch_ops import init_params
    from models.training import _flat_leaves, loss_terms

    variant = make_variant("ae_loss", 7, 2, 7)
    init = init_params(variant.param_specs(), [0, 1])
    params, flat = _flat_leaves(init)
    reference = {n: t.clone().requires_grad_() for n, t in init.items()}
    g = torch.Generator().manual_seed(0)
    x, xdot = torch.randn(2, 32, 7, generator=g), torch.randn(2, 32, 7, generator=g)
    expected = torch.autograd.grad(loss_terms(variant, reference, x, xdot, 1.0).sum(), list(reference.values()))
    for _ in range(2):  # zeroed between steps: the second backward does not add to the first
        flat.grad.zero_()
        loss_terms(variant, params, x, xdot, 1.0).sum().backward()
    for (name, p), e in zip(params.items(), expected):
        torch.testing.assert_close(p.grad, e, msg=name)
    per_param = torch.optim.Adam(reference.values(), lr=1e-3)
    for p, e in zip(reference.values(), expected):
        p.grad = e
    per_param.step()
    torch.optim.Adam([flat], lr=1e-3, fused=True).step()
    for name, p in params.items():
        assert not torch.equal(p, init[name]), f"{name} was not updated"
        torch.testing.assert_close(p, reference[name], rtol=0, atol=1e-6, msg=name)


@pytest.mark.parametrize("variant_id", ["ae", "ae_loss"])
def test_the_hand_written_autoencoder_step_matches_autograd(variant_id):
    """The AE variants train with a hand-written backward (models.autoencoder_step): its
    loss and every gradient equal autograd's on loss_terms, for two members, an odd
    weight other than 1, and a short last batch after a full one (reused buffers)."""
    import torch

    from models.autoencoder_step import AutoencoderStep
    from models.registry import make_variant
    from models.torch_ops import init_params
    from models.training import _flat_leaves, loss_terms

    variant = make_variant(variant_id, 7, 2, 7)
    init = init_params(variant.param_specs(), [0, 1])
    params, _ = _flat_leaves(init)
    reference = {n: t.clone().requires_grad_() for n, t in init.items()}
    step = AutoencoderStep(variant, params, odd_weight=0.7)
    g = torch.Generator().manual_seed(0)
    for rows in (64, 23, 64):
        x, xdot = torch.randn(2, rows, 7, generator=g), torch.randn(2, rows, 7, generator=g)
        expected = loss_terms(variant, reference, x, xdot, 0.7)
        grads = torch.autograd.grad(expected.sum(), list(reference.values()))
        torch.testing.assert_close(step(x, xdot), expected.detach(), rtol=1e-6, atol=1e-6)
        for (name, p), e in zip(params.items(), grads):
            torch.testing.assert_close(p.grad, e, rtol=1e-5, atol=1e-6, msg=name)


def test_the_hand_written_step_refuses_other_variants():
    from models.autoencoder_step import AutoencoderStep
    from models.registry import make_variant
    from models.torch_ops import init_params

    variant = make_variant("noah", 7, 2, 7)
    with pytest.raises(ValueError, match="covers AE and AE \\(Loss\\), not NOAH"):
        AutoencoderStep(variant, init_params(variant.param_specs(), [0]), 1.0)
