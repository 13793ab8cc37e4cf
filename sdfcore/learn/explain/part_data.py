"""What the per-part proposal network sees of one colour region, at training and at use alike.

A region of the decomposition is one shape seen through a partial mask: occluded by the shapes
in front, cut by a subtraction, clipped by an intersection. The network reads a square crop
around the region (its extent: lit pixels and the unlit ones nearest to it), resampled to
CROP x CROP, in three channels: the region, its brightness (for the original look the cosine
between normal and light: the 3D cue), and the rest of the object (what may hide the region).

Training samples come from the generator's own scenes rendered and decomposed by the same code
the pipeline runs on a user's image (``decompose_image``), each region labelled with the type of
the shape that owns most of its pixels (the renderer's id mask), so the training inputs are the
use-time inputs, DARK pixels and blend bands included. Data is free (the atlas renderer makes
hundreds of images a second), so the trainer streams fresh scenes instead of re-reading a cache.
"""
from __future__ import annotations

import numpy as np

from .decompose import DARK, Decomposition

CROP = 32                  # side of the network's input
MARGIN = 0.15              # of the extent's side, added around it
MIN_SIDE = 8.0             # pixels: tiny regions are seen at least this large
MIN_OWNER_SHARE = 0.6      # a region labelled by a shape owning less than this is left out
MIN_REGION_PIXELS = 12
CHANNELS = 3


def region_window(extent: np.ndarray) -> tuple[float, float, float]:
    """(x0, y0, side) in image pixels of the square crop around a region's extent."""
    ys, xs = np.nonzero(extent)
    x0, x1 = xs.min(), xs.max() + 1
    y0, y1 = ys.min(), ys.max() + 1
    side = max(float(x1 - x0), float(y1 - y0), MIN_SIDE) * (1 + 2 * MARGIN)
    return (x0 + x1) / 2 - side / 2, (y0 + y1) / 2 - side / 2, side


def crop_region(dec: Decomposition, label: int, extent: np.ndarray | None = None) -> np.ndarray:
    """uint8 (CHANNELS, CROP, CROP): region, brightness on the region, the rest of the object."""
    if extent is None:
        extent = dec.extent(label)
    x0, y0, side = region_window(extent)
    h, w = extent.shape
    c = (np.arange(CROP) + 0.5) / CROP * side
    ix = np.floor(x0 + c).astype(int)
    iy = np.floor(y0 + c).astype(int)
    inside = ((ix >= 0) & (ix < w))[None, :] & ((iy >= 0) & (iy < h))[:, None]
    ixc, iyc = np.clip(ix, 0, w - 1), np.clip(iy, 0, h - 1)
    ext = extent[iyc][:, ixc] & inside
    obj = dec.mask[iyc][:, ixc] & inside
    lit = dec.labels[iyc][:, ixc] != DARK
    val = np.where(ext & lit, dec.value[iyc][:, ixc], 0.0)
    out = np.zeros((CHANNELS, CROP, CROP), np.uint8)
    out[0] = ext * 255
    out[1] = np.clip(val * 255 + 0.5, 0, 255).astype(np.uint8)
    out[2] = (obj & ~ext) * 255
    return out


def crops_of(dec: Decomposition) -> tuple[list[int], np.ndarray]:
    """(region labels, crops (n, CHANNELS, CROP, CROP) uint8) of every region."""
    labels = [r.label for r in dec.regions]
    if not labels:
        return labels, np.zeros((0, CHANNELS, CROP, CROP), np.uint8)
    return labels, np.stack([crop_region(dec, k) for k in labels])


def labelled_crops(rgb: np.ndarray, ids: np.ndarray, scene) -> tuple[np.ndarray, np.ndarray]:
    """Training samples of one rendered scene: (crops, type indices) of the regions a single
    shape owns (``MIN_OWNER_SHARE`` of its identified pixels)."""
    from .decompose import decompose_image
    mask = ids > 0
    if mask.sum() < MIN_REGION_PIXELS:
        return np.zeros((0, CHANNELS, CROP, CROP), np.uint8), np.zeros(0, np.int64)
    dec = decompose_image(np.asarray(rgb, np.float32) / 255.0, mask, "render background")
    shapes = scene.visible_shapes()
    crops, types = [], []
    for r in dec.regions:
        own = (dec.labels == r.label) & mask
        if own.sum() < MIN_REGION_PIXELS:
            continue
        counts = np.bincount(ids[own].astype(np.int64), minlength=len(shapes) + 1)[1:]
        owner = int(np.argmax(counts))
        if counts[owner] < MIN_OWNER_SHARE * own.sum():
            continue
        crops.append(crop_region(dec, r.label))
        types.append(shapes[owner].index)
    if not crops:
        return np.zeros((0, CHANNELS, CROP, CROP), np.uint8), np.zeros(0, np.int64)
    return np.stack(crops), np.asarray(types, np.int64)


# scene mixes the parts are drawn from: single shapes and the two multi-shape strata's options
MIXES = ({"max_shapes": 1}, {"max_shapes": 4, "operations": (0,)}, {"max_shapes": 4})


def generate(seed: int, count: int, size: int = 128, chunk: int = 256):
    """Yield (crops, types) chunks from `count` fresh scenes of the MIXES in turn, seed `seed`
    (held-out strata use 7001-7011 and the CNN's training 1000: keep away from both)."""
    from ...dataset import DatasetOptions
    from .. import data
    from ...dataset.batch_render import render_batch
    made = 0
    k = 0
    while made < count:
        opts = DatasetOptions(seed=seed + k % len(MIXES) * 100_000, **MIXES[k % len(MIXES)])
        n = min(chunk, count - made)
        scenes = data.sample(opts, n, (k // len(MIXES)) * chunk)
        img, ids = render_batch(scenes, (size, size), masks=True)
        cs, ts = [], []
        for s, im, i in zip(scenes, img, ids):
            c, t = labelled_crops(im, i, s)
            cs.append(c)
            ts.append(t)
        made += n
        k += 1
        yield np.concatenate(cs), np.concatenate(ts)
