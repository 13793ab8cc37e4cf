"""Training and test images: scenes from ``sdfcore.dataset``, rendered, framed around the object.

A set is described by ``DatasetOptions`` (plus a stratum's image effects, see ``strata``); the
renders are full frames of ``RENDER_SIZE``, and each is framed (``framing.frame``) to the CNN's
128x128 window, exactly as ``predict`` frames any other image.
"""
from __future__ import annotations

import numpy as np

from . import framing

RENDER_SIZE = 160       # rendered full frame; the object window is resampled to INPUT_SIZE
CHUNK = 96              # images per batched render call (one atlas)


def sample(options, count: int, start: int = 0) -> list:
    from ..dataset import sample_scene
    opts = options.replace(size=max(options.size, start + count))
    return [sample_scene(opts, k) for k in range(start, start + count)]


def render_scenes(scenes: list, size: int = RENDER_SIZE, progress=None, cancel=None):
    """(colour uint8 NxHxWx3, mask bool NxHxW) of full frames, one slot program for all."""
    from ..dataset.batch_render import key_for, render_batch
    from ..jobs import check
    colour = np.zeros((len(scenes), size, size, 3), np.uint8)
    mask = np.zeros((len(scenes), size, size), bool)
    if not scenes:
        return colour, mask
    key = key_for(scenes)
    for start in range(0, len(scenes), CHUNK):
        check(cancel)
        part = scenes[start:start + CHUNK]
        img, ids = render_batch(part, (size, size), masks=True, key=key)
        colour[start:start + len(part)] = img
        mask[start:start + len(part)] = ids > 0
        if progress:
            progress(min(1.0, (start + len(part)) / len(scenes)), f"rendered {start + len(part)}")
    return colour, mask


def frame_batch(colour: np.ndarray, mask: np.ndarray, size: int = framing.INPUT_SIZE):
    """Framed crops (uint8 NxSxSx3), cropped masks (uint8), windows (Nx3), descriptors (Nx3)."""
    n = len(colour)
    crops = np.zeros((n, size, size, 3), np.uint8)
    masks = np.zeros((n, size, size), np.uint8)
    wins = np.zeros((n, 3), np.float32)
    descs = np.zeros((n, 3), np.float32)
    for i in range(n):
        c, m, w, d = framing.frame(colour[i], mask[i], size)
        crops[i] = np.clip(c * 255 + 0.5, 0, 255).astype(np.uint8)
        masks[i] = np.clip(m * 255 + 0.5, 0, 255).astype(np.uint8)
        wins[i], descs[i] = w, d
    return crops, masks, wins, descs


def make_set(options, count: int, min_pixels: int = 30, progress=None, cancel=None) -> dict:
    """`count` scenes of `options` whose render is not (nearly) empty, rendered and framed.

    Empty renders (an intersect of disjoint shapes) are skipped: an image of nothing has no
    answer to learn. Scene k of the result is dataset image ``indices[k]``.
    """
    scenes, colours, masks, indices = [], [], [], []
    start = 0
    while len(scenes) < count:
        want = int((count - len(scenes)) * 1.15) + 8
        batch = sample(options, want, start)
        col, msk = render_scenes(batch, cancel=cancel,
                                 progress=(lambda f, m: progress(len(scenes) / count, m))
                                 if progress else None)
        keep = [i for i in range(len(batch)) if msk[i].sum() >= min_pixels]
        scenes += [batch[i] for i in keep]
        indices += [start + i for i in keep]
        colours.append(col[keep])
        masks.append(msk[keep])
        start += want
    colour = np.concatenate(colours)[:count]
    mask = np.concatenate(masks)[:count]
    crops, cmasks, wins, descs = frame_batch(colour, mask)
    return {"scenes": scenes[:count], "indices": np.asarray(indices[:count]), "crops": crops,
            "crop_masks": cmasks, "windows": wins, "descriptors": descs, "full": colour,
            "full_masks": mask}
