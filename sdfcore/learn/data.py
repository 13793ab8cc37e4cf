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


def make_set(options, count: int, min_pixels: int = 30, progress=None, cancel=None,
             render_size: int = RENDER_SIZE) -> dict:
    """`count` scenes of `options` whose render is not (nearly) empty, rendered and framed.

    Empty renders (an intersect of disjoint shapes) are skipped: an image of nothing has no
    answer to learn. Scene k of the result is dataset image ``indices[k]``.
    """
    scenes, colours, masks, indices = [], [], [], []
    start = 0
    while len(scenes) < count:
        want = int((count - len(scenes)) * 1.15) + 8
        batch = sample(options, want, start)
        col, msk = render_scenes(batch, render_size, cancel=cancel,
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


VISIBILITY_SIZE = 80        # frame for the per-shape pixel counts (99% agree with 160x160)
MIN_SHARE = 0.02            # of the object's pixels: a shape owning less is not in the image


def shape_visibility(scenes: list, size: int = VISIBILITY_SIZE, min_share: float = MIN_SHARE,
                     cancel=None) -> list[np.ndarray]:
    """Per scene, one bool per shape: does the image show it?

    Generated CSG scenes often hold shapes that leave no trace: a subtraction that misses, a
    union inside or behind another, an intersection that contains the rest. No net can see
    them; as targets they are label noise (a type, position and count from nothing). A shape
    counts as shown when it owns at least `min_share` of the object's pixels (the renderer's
    shape ids: a cut surface belongs to the shape that cuts); the largest one always does.
    """
    from ..dataset.batch_render import key_for, render_batch
    from ..jobs import check
    out = []
    if not scenes:
        return out
    key = key_for(scenes)
    for start in range(0, len(scenes), CHUNK):
        check(cancel)
        part = scenes[start:start + CHUNK]
        _, ids = render_batch(part, (size, size), masks=True, key=key)
        for sc, im in zip(part, ids):
            k = len(sc.visible_shapes())
            px = np.bincount(im.ravel(), minlength=k + 1)[1:k + 1]
            seen = px >= max(1.0, min_share * px.sum())
            seen[int(np.argmax(px))] = True
            out.append(seen)
    return out
