"""The CNN: a framed image (64x64 by default, + its window descriptor) to K shape slots.

Five stride-2 conv blocks (BatchNorm, ReLU) to a 2x2 map, an MLP with the descriptor
concatenated, and one linear head producing every slot's fields at once; ``split`` names them.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from .encoding import N_DIMS, OPS


@dataclass
class ModelConfig:
    types: tuple[int, ...]                 # primitive indices the type logits stand for
    slots: int = 8
    width: int = 16
    hidden: int = 512
    input_size: int = 64
    extra_convs: int = 0                   # the last N stages get a second (stride 1) conv
    pos_target: str = "origin"             # "origin" | "centroid" (encoding.shape_target)
    fields: dict = field(default_factory=dict)

    def layout(self) -> dict[str, tuple[int, int]]:
        sizes = [("exist", 1), ("type", len(self.types)), ("op", len(OPS)), ("order", 1),
                 ("pos", 3), ("rot", 6), ("dims", N_DIMS), ("rgb", 3), ("blend", 1)]
        out, start = {}, 0
        for name, n in sizes:
            out[name] = (start, start + n)
            start += n
        return out

    @property
    def per_slot(self) -> int:
        return max(e for _, e in self.layout().values())


def _block(cin, cout, k=3, extra=False):
    layers = [nn.Conv2d(cin, cout, k, 2, k // 2, bias=False), nn.BatchNorm2d(cout),
              nn.ReLU(inplace=True)]
    if extra:
        layers += [nn.Conv2d(cout, cout, 3, 1, 1, bias=False), nn.BatchNorm2d(cout),
                   nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


class SlotCNN(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        self.cfg = cfg
        w = cfg.width
        chans = [3, w, 2 * w, 3 * w, 4 * w, 6 * w]
        self.features = nn.Sequential(*[_block(chans[i], chans[i + 1], 5 if i == 0 else 3,
                                               extra=i >= 5 - cfg.extra_convs)
                                        for i in range(5)])
        spatial = cfg.input_size // 32
        self.mlp = nn.Sequential(nn.Flatten(), nn.Linear(chans[-1] * spatial * spatial, cfg.hidden),
                                 nn.ReLU(inplace=True))
        self.head = nn.Sequential(nn.Dropout(0.1), nn.Linear(cfg.hidden + 3, cfg.hidden),
                                  nn.ReLU(inplace=True),
                                  nn.Linear(cfg.hidden, cfg.slots * cfg.per_slot))

    def forward(self, image: torch.Tensor, desc: torch.Tensor) -> torch.Tensor:
        """image (B, 3, S, S) in 0..1 (resized to the input size if S differs), desc (B, 3)
        -> (B, K, per_slot) raw outputs."""
        if image.shape[-1] != self.cfg.input_size:
            image = torch.nn.functional.interpolate(image, size=(self.cfg.input_size,) * 2,
                                                    mode="area")
        x = self.features(image * 2 - 1)
        h = torch.cat([self.mlp(x), desc], 1)
        return self.head(h).reshape(image.shape[0], self.cfg.slots, self.cfg.per_slot)

    def split(self, out: torch.Tensor) -> dict[str, torch.Tensor]:
        """Raw outputs as named fields, squashed to their ranges where they have one."""
        f = {name: out[..., a:b] for name, (a, b) in self.cfg.layout().items()}
        f["exist"] = f["exist"][..., 0]
        f["order"] = torch.sigmoid(f["order"][..., 0])
        f["dims"] = torch.sigmoid(f["dims"])
        f["rgb"] = torch.sigmoid(f["rgb"])
        f["blend"] = torch.sigmoid(f["blend"][..., 0] - 3.0)   # starts near 0: most data is hard CSG
        f["pos"] = f["pos"] * 2.0
        return f
