"""CNN outputs -> scenes (existence threshold, slot order, first shape a union) and silhouettes."""
from __future__ import annotations

import numpy as np

from ..scene import Op, Scene

EXIST_THRESHOLD = 0.5
# Two slots closer than this (world units) describe one shape: keep the more certain one.
# Dataset positions are uniform in a 2-unit cube, so real pairs this close are ~1% of pairs.
NMS_DISTANCE = 0.3


def dataset_look(scene: Scene) -> Scene:
    """The light, camera and marching settings the training images were rendered with."""
    from ..dataset import DatasetOptions
    from ..dataset.sampling import finish_scene
    return finish_scene(scene, DatasetOptions(seed=0))


def decode_fields(fields: dict, types, b: int = 0, max_shapes: int | None = None,
                  threshold: float = EXIST_THRESHOLD, centroid: bool = False,
                  hues=None) -> tuple[Scene, list[dict]]:
    """Image b's scene and, per kept shape, its probabilities (existence, type, op);
    `centroid`: the position head predicts centroids (ModelConfig.pos_target); `hues`: the
    image's hue clusters (``hues.hue_clusters``), a lower bound on the shapes it shows: a
    cluster no kept slot's colour explains adds the likeliest slot that does."""
    from .encoding import OPS, slot_to_shape
    ex = 1 / (1 + np.exp(-fields["exist"][b].detach().numpy()))
    type_p = fields["type"][b].detach().softmax(-1).numpy()
    op_p = fields["op"][b].detach().softmax(-1).numpy()
    pos = fields["pos"][b].detach().numpy()
    candidates = []          # slots by existence, without near-duplicates of likelier ones
    for k in np.argsort(-ex):
        if all(np.linalg.norm(pos[k] - pos[j]) >= NMS_DISTANCE for j in candidates):
            candidates.append(int(k))
    keep = [k for k in candidates if ex[k] >= threshold] or candidates[:1]
    if hues:
        from .hues import colour_consistent, hue_degrees
        keep = colour_consistent(keep, candidates, hue_degrees(fields["rgb"][b].detach().numpy()),
                                 hues)
    if max_shapes is not None:
        keep = keep[:max(1, int(max_shapes))]
    order = fields["order"][b].detach().numpy()
    keep = sorted(keep, key=lambda k: order[k])
    shapes, info = [], []
    for j, k in enumerate(keep):
        t, o = int(np.argmax(type_p[k])), int(np.argmax(op_p[k]))
        if j == 0:
            o = OPS.index(Op.UNION)      # a leading intersect or subtract would leave nothing
        shapes.append(slot_to_shape(types, t, o, fields["pos"][b, k].detach().numpy(),
                                    fields["rot"][b, k].detach().numpy(),
                                    fields["dims"][b, k].detach().numpy(),
                                    fields["rgb"][b, k].detach().numpy(),
                                    float(fields["blend"][b, k]), centroid))
        info.append({"slot": int(k), "exist": float(ex[k]), "type": types[t],
                     "type_prob": float(type_p[k, t]), "op_prob": float(op_p[k, o]),
                     "type_probs": type_p[k].tolist(), "op_probs": op_p[k].tolist(),
                     # the slot's normalised dims: refinement reads them for another type
                     "dims_n": fields["dims"][b, k].detach().numpy().tolist()})
    return dataset_look(Scene(shapes=shapes)), info


def silhouettes(scenes: list[Scene], width: int, height: int) -> np.ndarray:
    """Masks (N, H, W) bool of scenes rendered through one slot program for all types."""
    from .. import primitives as prims
    from ..dataset.batch_render import SlotProgramKey, render_batch
    if not scenes:
        return np.zeros((0, height, width), bool)
    types = sorted(set(prims.DATASET_SHAPES) | {s.index for sc in scenes for s in sc.shapes})
    slots = max([8] + [len(sc.shapes) for sc in scenes])
    key = SlotProgramKey(tuple(types), (0, 1, 2), slots)
    out = []
    for start in range(0, len(scenes), 64):
        _, ids = render_batch(scenes[start:start + 64], (width, height), masks=True, key=key)
        out.append(ids > 0)
    return np.concatenate(out)


def silhouette_like(scene: Scene, mask: np.ndarray, side: int = 256) -> np.ndarray:
    """The scene's silhouette in `mask`'s frame, rendered at most `side` pixels a side and
    sampled up (a 4000-pixel photo costs no more to check than a 256 one)."""
    h, w = mask.shape
    scale = min(1.0, side / max(h, w))
    sw, sh = max(16, round(w * scale)), max(16, round(h * scale))
    sil = silhouettes([scene], sw, sh)[0] if scene.shapes else np.zeros((sh, sw), bool)
    if (sh, sw) != (h, w):
        yi = np.minimum((np.arange(h) * sh / h).astype(int), sh - 1)
        xi = np.minimum((np.arange(w) * sw / w).astype(int), sw - 1)
        sil = sil[yi][:, xi]
    return sil


def renders(scenes: list[Scene], width: int, height: int):
    """(colour uint8 (N, H, W, 3), masks) through the same all-types slot program."""
    from .. import primitives as prims
    from ..dataset.batch_render import SlotProgramKey, render_batch
    types = sorted(set(prims.DATASET_SHAPES) | {s.index for sc in scenes for s in sc.shapes})
    slots = max([8] + [len(sc.shapes) for sc in scenes])
    key = SlotProgramKey(tuple(types), (0, 1, 2), slots)
    cols, masks = [], []
    for start in range(0, len(scenes), 64):
        img, ids = render_batch(scenes[start:start + 64], (width, height), masks=True, key=key)
        cols.append(img)
        masks.append(ids > 0)
    return np.concatenate(cols), np.concatenate(masks)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0
