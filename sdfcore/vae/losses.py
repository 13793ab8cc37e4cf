"""FactorVAE's objective, its permutation variants and the two baselines, as one definition.

    L_VAE = E[-log p(x|z)] + beta * KL(q(z|x) || N(0, I)) + gamma * TC(z)

TC(z) = KL(q(z) || prod_j q(z_j)) is estimated with the density-ratio trick: a discriminator
D is trained to tell samples of q(z) (class 0) from samples of prod_j q(z_j) (class 1), and
TC ~ E_q[log D(z) / (1 - D(z))] = E_q[logit_0 - logit_1]. Samples of the product of marginals
come from permuting a second batch's codes across the batch (Kim and Mnih, Algorithm 1):

- ``all``: every dimension permuted independently (the original);
- ``one``: one dimension, drawn per batch, permuted; the rest stay in their rows (paper 2's
  change, on the hypothesis that D then tells Z from Z' more accurately). What D learns to
  detect is then the dependence of that one dimension on the others.

The baselines are the same objective with gamma = 0: VAE (beta 1) and beta-VAE (beta 4).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

PERMUTATIONS = ("all", "one")


@dataclass(frozen=True)
class Variant:
    name: str
    beta: float
    gamma: float
    permute: str | None          # None: no discriminator

    @property
    def adversarial(self) -> bool:
        return self.permute is not None and self.gamma > 0


VARIANTS = {
    "all": Variant("all", 1.0, 35.0, "all"),
    "one": Variant("one", 1.0, 35.0, "one"),
    "beta": Variant("beta", 4.0, 0.0, None),
    "vae": Variant("vae", 1.0, 0.0, None),
}


def variant(name: str, beta: float | None = None, gamma: float | None = None) -> Variant:
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}; known: {', '.join(VARIANTS)}")
    v = VARIANTS[name]
    if gamma is not None and v.permute is None and gamma != 0:
        raise ValueError(f"variant {name!r} has no discriminator: --gamma applies to 'all' and "
                         "'one' only")
    return Variant(v.name, v.beta if beta is None else float(beta),
                   v.gamma if gamma is None else float(gamma), v.permute)


def permute_dims(z: torch.Tensor, mode: str, generator: torch.Generator | None = None
                 ) -> tuple[torch.Tensor, list[int]]:
    """(z', the dimensions permuted): samples of the product of z's marginals (see above)."""
    b, d = z.shape
    if mode == "all":
        dims = list(range(d))
    elif mode == "one":
        dims = [int(torch.randint(d, (1,), generator=generator))]
    else:
        raise ValueError(f"permutation must be one of {PERMUTATIONS}, got {mode!r}")
    out = z.clone()
    for j in dims:
        out[:, j] = z[torch.randperm(b, generator=generator), j]
    return out, dims


def reconstruction(logits: torch.Tensor, x: torch.Tensor, likelihood: str) -> torch.Tensor:
    """-log p(x|z) per image, summed over pixels, averaged over the batch (nats).
    Gaussian: unit variance, constants dropped (0.5 * squared error of the sigmoid mean)."""
    if likelihood == "bernoulli":
        nll = F.binary_cross_entropy_with_logits(logits, x, reduction="sum")
    else:
        nll = 0.5 * F.mse_loss(torch.sigmoid(logits), x, reduction="sum")
    return nll / x.shape[0]


def kl_divergence(mu: torch.Tensor, logvar: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, exp(logvar)) || N(0, I)), summed over dimensions, averaged over the batch."""
    return 0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar).sum(dim=1).mean()


def tc_estimate(d_logits: torch.Tensor) -> torch.Tensor:
    """The density-ratio estimate of TC from D's logits on samples of q(z)."""
    return (d_logits[:, 0] - d_logits[:, 1]).mean()


def discriminator_loss(d_real: torch.Tensor, d_perm: torch.Tensor
                       ) -> tuple[torch.Tensor, torch.Tensor]:
    """(cross-entropy loss, accuracy): q(z) samples are class 0, permuted ones class 1."""
    zeros = torch.zeros(len(d_real), dtype=torch.long)
    ones = torch.ones(len(d_perm), dtype=torch.long)
    loss = 0.5 * (F.cross_entropy(d_real, zeros) + F.cross_entropy(d_perm, ones))
    with torch.no_grad():
        acc = 0.5 * ((d_real.argmax(1) == 0).float().mean()
                     + (d_perm.argmax(1) == 1).float().mean())
    return loss, acc
