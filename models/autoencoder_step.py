"""The AE and AE (Loss) training step with a hand-written backward, in reused buffers.

Autograd records about a hundred small operations per step for these two tanh MLPs (what
that cost: docs/performance.md, "models/autoencoder_step.py"), so this module computes the
same loss and gradients as :func:`models.training.loss_terms` (the tests compare the two)
into buffers kept from step to step, with no graph.

Shapes carry the member axis M first. The decoder's rows are laid out copy by
copy: B rows of (x, a), then for AE (Loss) B rows of (x, -a) and B rows of
(x, g(x, 0)); the encoder's are B rows of (x, xdot), then B rows of (x, 0).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeGuard

import torch

from models.variants.ae import AutoencoderMap
from models.variants.base import Variant


class _TanhMLP:
    """Forward and backward of one ensemble MLP (tanh between layers) over a fixed number
    of rows: ``inputs`` (M, rows, in) is filled by the caller, ``forward()`` returns the
    output (M, rows, out); ``backward()`` takes d loss / d output in ``output_grad`` and
    writes (does not add) every weight's and bias's .grad."""

    def __init__(self, params: Mapping[str, torch.Tensor], prefix: str, n_layers: int, rows: int) -> None:
        leaves = [params[f"{prefix}{k}{i}"] for i in range(n_layers) for k in ("W", "b")]
        for p in leaves:
            if p.grad is None:
                p.grad = torch.zeros_like(p)
        self.weights = [params[f"{prefix}W{i}"].detach() for i in range(n_layers)]  # (M, out, in)
        self.biases = [params[f"{prefix}b{i}"].detach() for i in range(n_layers)]  # (M, 1, out)
        self.weight_grads = [params[f"{prefix}W{i}"].grad for i in range(n_layers)]
        self.bias_grads = [params[f"{prefix}b{i}"].grad for i in range(n_layers)]
        m = self.weights[0].shape[0]
        sizes = [self.weights[0].shape[2]] + [w.shape[1] for w in self.weights]
        self.activations = [torch.empty(m, rows, s) for s in sizes]  # [inputs, hidden..., output]
        self.grads = [torch.empty(m, rows, s) for s in sizes]  # d loss / d each activation

    @property
    def inputs(self) -> torch.Tensor:
        return self.activations[0]

    @property
    def output_grad(self) -> torch.Tensor:
        return self.grads[-1]

    @property
    def input_grad(self) -> torch.Tensor:
        return self.grads[0]

    def forward(self) -> torch.Tensor:
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            out = self.activations[i + 1]
            torch.baddbmm(b, self.activations[i], w.mT, out=out)
            if i < last:
                out.tanh_()
        return self.activations[-1]

    def backward(self, need_input_grad: bool) -> None:
        last = len(self.weights) - 1
        for i in range(last, -1, -1):
            g = self.grads[i + 1]
            if i < last:  # through tanh: g (1 - h^2), in place in one pass
                torch.ops.aten.tanh_backward.grad_input(g, self.activations[i + 1], grad_input=g)
            torch.bmm(g.mT, self.activations[i], out=self.weight_grads[i])
            torch.sum(g, 1, keepdim=True, out=self.bias_grads[i])
            if i > 0 or need_input_grad:
                torch.bmm(g, self.weights[i], out=self.grads[i])


class AutoencoderStep:
    """Loss and gradients of one batch for an ensemble of ``ae`` or ``ae_loss`` members.

    Equal to ``loss_terms(variant, params, x, xdot, odd_weight)`` and its backward:
    calling it with x (M, B, nx) and xdot (M, B, d) returns the loss per member (M,)
    and writes each parameter's .grad (views into a flat buffer stay views)."""

    def __init__(self, variant: Variant, params: Mapping[str, torch.Tensor], odd_weight: float) -> None:
        if not self.supports(variant):
            raise ValueError(f"the hand-written step covers AE and AE (Loss), not {variant.display_name}")
        self.variant, self.params, self.odd_weight = variant, params, float(odd_weight)
        self.copies = 3 if variant.odd_loss else 1
        self._by_rows: dict[int, tuple[_TanhMLP, _TanhMLP, torch.Tensor, torch.Tensor]] = {}

    @staticmethod
    def supports(variant: Variant) -> TypeGuard[AutoencoderMap]:
        return isinstance(variant, AutoencoderMap)

    def _buffers(self, b: int) -> tuple[_TanhMLP, _TanhMLP, torch.Tensor, torch.Tensor]:
        """Encoder, decoder, the decoder's targets (M, K B, d) and each row's weight
        (K B, 1), for batches of b tuples (an epoch has at most two batch sizes)."""
        if b not in self._by_rows:
            enc_rows = 2 * b if self.variant.odd_loss else b
            encoder = _TanhMLP(self.params, "enc.", self.variant.sizes.encoder_layers, enc_rows)
            decoder = _TanhMLP(self.params, "dec.", self.variant.sizes.layers, self.copies * b)
            encoder.inputs.zero_()  # the (x, 0) rows keep their zero velocity
            targets = torch.zeros_like(decoder.activations[-1])
            # d loss / d f = weight * (f - target): 0.5 ||.||^2 for the reconstruction,
            # odd_weight ||.||^2 for the mirrored and the zero copies, all over B
            weights = torch.full((self.copies * b, 1), 2.0 * self.odd_weight / b)
            weights[:b] = 1.0 / b
            self._by_rows[b] = (encoder, decoder, targets, weights)
        return self._by_rows[b]

    @torch.no_grad()
    def __call__(self, x: torch.Tensor, xdot: torch.Tensor) -> torch.Tensor:
        b, nx = x.shape[1], x.shape[2]
        encoder, decoder, targets, weights = self._buffers(b)
        encoder.inputs[:, :b, :nx] = x
        encoder.inputs[:, :b, nx:] = xdot
        if self.variant.odd_loss:
            encoder.inputs[:, b:, :nx] = x
        latents = encoder.forward()  # (M, rows, na): g(x, xdot), then g(x, 0)
        a = latents[:, :b]
        dec_in = decoder.inputs
        for k in range(self.copies):
            dec_in[:, k * b:(k + 1) * b, :nx] = x
        dec_in[:, :b, nx:] = a
        targets[:, :b] = xdot
        if self.variant.odd_loss:
            a0 = latents[:, b:]
            torch.neg(a, out=dec_in[:, b:2 * b, nx:])
            dec_in[:, 2 * b:, nx:] = a0
            torch.neg(xdot, out=targets[:, b:2 * b])  # the zero copy's target stays 0
        f = decoder.forward()
        residual = decoder.output_grad
        torch.sub(f, targets, out=residual)
        loss = 0.5 * (residual * residual * weights).sum((1, 2))
        residual.mul_(weights)  # now d loss / d f
        decoder.backward(need_input_grad=True)
        d_latent = encoder.output_grad
        d_dec_in = decoder.input_grad[..., nx:]
        if self.variant.odd_loss:
            torch.sub(d_dec_in[:, :b], d_dec_in[:, b:2 * b], out=d_latent[:, :b])  # a and -a
            torch.add(d_dec_in[:, 2 * b:], a0, alpha=2.0 * self.odd_weight / b, out=d_latent[:, b:])
            loss += self.odd_weight / b * (a0 * a0).sum((1, 2))
        else:
            d_latent.copy_(d_dec_in)
        encoder.backward(need_input_grad=False)
        return loss
