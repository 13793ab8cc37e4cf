"""The frozen held-out test strata: scene options, seeds, image effects.

Every stratum is a pure function of its name and size: scenes come from ``sdfcore.dataset``
with a fixed seed (none shared with training, whose data seed is 1000), images are rendered at
128x128 full frame, and effects (noise, JPEG, clutter, occlusion, photo: ``photo_scene``) use
their own fixed seeds.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

TEST_SIZE = 128
# primitives outside the 17 dataset shapes, bounded, with defaults that look like objects
UNSEEN_TYPES = (4, 16, 19, 38, 39, 41, 44, 45)


@dataclass(frozen=True)
class Stratum:
    name: str
    seed: int
    options: dict = field(default_factory=dict)
    min_count: int = 1
    effect: str = ""
    in_distribution: bool = True
    min_pixels: int = 20        # of the object in the 128x128 frame


STRATA = (
    Stratum("1 shape", 7001, {"max_shapes": 1}),
    Stratum("2-4 union", 7002, {"max_shapes": 4, "operations": (0,)}, min_count=2),
    Stratum("2-4 with ops", 7003, {"max_shapes": 4}, min_count=2),
    Stratum("noise", 7004, {}, effect="noise", in_distribution=False),
    Stratum("jpeg", 7005, {}, effect="jpeg", in_distribution=False),
    Stratum("clutter", 7006, {}, effect="clutter", in_distribution=False),
    Stratum("occlusion", 7007, {}, effect="occlusion", in_distribution=False),
    Stratum("unseen types", 7008, {"max_shapes": 2, "shapes": UNSEEN_TYPES}, in_distribution=False),
    Stratum("more than slots", 7009, {"max_shapes": 10, "randomize_count": False,
                                      "operations": (0,)}, in_distribution=False),
    Stratum("other camera", 7010, {"vary_camera": True}, in_distribution=False),
    # a photo taken to be modelled frames its object: >= 2% of the frame (18x18 pixels); the
    # renderer's full lighting (sky light, shadows, occlusion) is closer to a photo's than Lambert
    Stratum("photo-like", 7011, {"max_shapes": 3, "lighting": "full"}, effect="photo",
            in_distribution=False, min_pixels=328),
)
BY_NAME = {s.name: s for s in STRATA}


def apply_effect(img: np.ndarray, mask: np.ndarray, effect: str, rng) -> np.ndarray:
    """A uint8 HxWx3 image with the stratum's effect; the scene itself is unchanged."""
    if not effect:
        return img
    h, w = mask.shape
    if effect == "noise":
        return np.clip(img + rng.normal(0, 20.0, img.shape), 0, 255).astype(np.uint8)
    if effect == "jpeg":
        from PIL import Image
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, "JPEG", quality=15)
        return np.asarray(Image.open(io.BytesIO(buf.getvalue())).convert("RGB"))
    if effect == "clutter":
        import torch
        import torch.nn.functional as F
        # a muted room: smooth low-saturation colour field plus a few flat rectangles
        low = torch.tensor(0.45 + 0.25 * rng.random((1, 3, 5, 5)), dtype=torch.float32)
        bg = F.interpolate(low, size=(h, w), mode="bilinear", align_corners=False)[0]
        bg = bg.permute(1, 2, 0).numpy() * 255
        for _ in range(6):
            x0, y0 = rng.integers(0, w), rng.integers(0, h)
            tone = 0.3 + 0.4 * rng.random() + 0.1 * rng.random(3)
            bg[y0:y0 + rng.integers(8, h // 3), x0:x0 + rng.integers(8, w // 3)] = tone * 255
        bg = np.clip(bg + rng.normal(0, 4, bg.shape), 0, 255)
        return np.where(mask[..., None], img, bg.astype(np.uint8))
    if effect == "occlusion":
        ys, xs = np.nonzero(mask)
        out = img.copy()
        if len(xs):
            x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
            bw, bh = max(2, int((x1 - x0) * 0.55)), max(2, int((y1 - y0) * 0.55))
            cx = x0 if rng.random() < 0.5 else x1 - bw
            cy = y0 if rng.random() < 0.5 else y1 - bh
            out[cy:cy + bh, cx:cx + bw] = (110, 110, 110)
        return out
    if effect == "photo":
        from .photo_scene import photo_like
        return photo_like(img, mask, rng)
    raise ValueError(f"unknown image effect {effect!r}")


def build(stratum: Stratum, count: int, progress=None, cancel=None) -> dict:
    """Scenes, 128x128 images (with the effect), GT masks for one stratum."""
    from ..dataset import DatasetOptions
    from . import data
    opts = DatasetOptions(seed=stratum.seed, **stratum.options)
    scenes, images, masks = [], [], []
    start = 0
    while len(scenes) < count:
        batch = data.sample(opts, 2 * (count - len(scenes)) + 8, start)
        start += len(batch)
        batch = [s for s in batch if len(s.shapes) >= stratum.min_count]
        col, msk = data.render_scenes(batch, TEST_SIZE, cancel=cancel)
        for s, c, m in zip(batch, col, msk):
            if m.sum() >= stratum.min_pixels and len(scenes) < count:
                scenes.append(s)
                images.append(c)
                masks.append(m)
    rng = np.random.default_rng(stratum.seed + 1)
    images = [apply_effect(im, m, stratum.effect, rng) for im, m in zip(images, masks)]
    return {"scenes": scenes, "images": np.stack(images), "masks": np.stack(masks)}
