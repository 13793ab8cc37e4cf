"""FactorVAE's networks (Kim and Mnih 2018, appendix): the convolutional VAE and the
total-correlation discriminator.

Encoder for 64x64 RGB: four 4x4 stride-2 convolutions (32, 32, 64, 64 channels), a
256-unit layer, then the mean and log-variance of ``latent`` Gaussians. The decoder mirrors
it with transposed convolutions and returns logits: the likelihood is Bernoulli on pixel
intensities in [0, 1] (the original's choice for its colour data; a Gaussian of fixed
variance is the other option, ``likelihood="gaussian"``). The discriminator is an MLP
(``disc_layers`` hidden layers of ``disc_units``, LeakyReLU 0.2; the original has 6 of 1000)
with two logits: "drawn from q(z)" versus "drawn from the product of its marginals".

This module imports torch at the top: import it only where torch is wanted.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import torch
from torch import nn

LIKELIHOODS = ("bernoulli", "gaussian")


@dataclass(frozen=True)
class ModelConfig:
    latent: int = 10
    channels: tuple[int, int, int, int] = (32, 32, 64, 64)
    hidden: int = 256
    image_size: int = 64
    likelihood: str = "bernoulli"
    disc_layers: int = 6
    disc_units: int = 1000

    def __post_init__(self):
        object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))
        if self.likelihood not in LIKELIHOODS:
            raise ValueError(f"likelihood must be one of {LIKELIHOODS}, got {self.likelihood!r}")
        if self.image_size % 16:
            raise ValueError(f"image_size must be a multiple of 16 (four stride-2 layers), "
                             f"got {self.image_size}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "ModelConfig":
        known = {f.name for f in fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in known})


class Encoder(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        c, layers, prev = cfg.channels, [], 3
        for ch in c:
            layers += [nn.Conv2d(prev, ch, 4, 2, 1), nn.ReLU(inplace=True)]
            prev = ch
        self.conv = nn.Sequential(*layers)
        side = cfg.image_size // 16
        self.fc = nn.Sequential(nn.Flatten(), nn.Linear(prev * side * side, cfg.hidden),
                                nn.ReLU(inplace=True), nn.Linear(cfg.hidden, 2 * cfg.latent))

    def forward(self, x):
        mu, logvar = self.fc(self.conv(x)).chunk(2, dim=1)
        return mu, logvar


class Decoder(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        c = cfg.channels
        self.side = cfg.image_size // 16
        self.top = c[-1]
        self.fc = nn.Sequential(nn.Linear(cfg.latent, cfg.hidden), nn.ReLU(inplace=True),
                                nn.Linear(cfg.hidden, c[-1] * self.side * self.side),
                                nn.ReLU(inplace=True))
        layers = []
        outs = list(reversed(c[:-1])) + [3]
        prev = c[-1]
        for i, ch in enumerate(outs):
            layers.append(nn.ConvTranspose2d(prev, ch, 4, 2, 1))
            if i < len(outs) - 1:
                layers.append(nn.ReLU(inplace=True))
            prev = ch
        self.deconv = nn.Sequential(*layers)

    def forward(self, z):
        h = self.fc(z).view(-1, self.top, self.side, self.side)
        return self.deconv(h)              # logits (Bernoulli) or means before sigmoid


class VAE(nn.Module):
    """encode -> (mu, logvar); decode(z) -> logits; forward samples z by reparameterisation."""

    def __init__(self, cfg: ModelConfig = ModelConfig()):
        super().__init__()
        self.cfg = cfg
        self.encoder = Encoder(cfg)
        self.decoder = Decoder(cfg)

    def encode(self, x):
        return self.encoder(x)

    def decode(self, z):
        return self.decoder(z)

    def image(self, z):
        """Decoded images in [0, 1] (B, 3, H, W): the likelihood's mean."""
        return torch.sigmoid(self.decoder(z))

    def forward(self, x):
        mu, logvar = self.encoder(x)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        return self.decoder(z), mu, logvar, z


class Discriminator(nn.Module):
    """D(z) -> two logits; softmax column 0 is the probability that z came from q(z)."""

    def __init__(self, cfg: ModelConfig = ModelConfig()):
        super().__init__()
        layers, prev = [], cfg.latent
        for _ in range(cfg.disc_layers):
            layers += [nn.Linear(prev, cfg.disc_units), nn.LeakyReLU(0.2, inplace=True)]
            prev = cfg.disc_units
        layers.append(nn.Linear(prev, 2))
        self.net = nn.Sequential(*layers)

    def forward(self, z):
        return self.net(z)
