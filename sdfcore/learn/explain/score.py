"""Render and compare: how badly a batch of hypothesis scenes explains the decomposed image.

The target is the decomposition sampled at the scoring tiles' pixel centres (nearest pixel, as
the renderer samples one ray per pixel centre): a region label and a brightness per pixel. A
hypothesis scene is rendered with its shape ids; each shape stands for a region, so the render
gives a label per pixel too. The error, in pixels of the tile:

- silhouette: object pixels left uncovered and background pixels covered, weight 1;
  (``DARK`` pixels, too dark to read a hue from, accept any shape; ``HIDDEN`` ones, a grey
  occluder's, cost nothing either way)
- regions: covered object pixels showing the wrong region, weight ``REGION_WEIGHT``;
- shading: where the regions agree, the brightness difference times ``SHADE_WEIGHT`` (Lambert
  light makes brightness the cosine between normal and light: the shape's 3D form).

`focus` scores a candidate against one region (or a few) of a many-region image: pixels of
other regions may hide it (it can lie behind them), so they cost little either way.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .decompose import DARK, HIDDEN, Decomposition
from .hyprender import Window

REGION_WEIGHT = 1.0
SHADE_WEIGHT = 1.0
OCCLUDED_WEIGHT = 0.3    # focus mode: per pixel of another region the shape covers
MARGIN = 1.15            # window side / the object's bounding-box side


@dataclass
class Target:
    labels: np.ndarray       # (R, R) int: 0 background, k region
    value: np.ndarray        # (R, R) float brightness
    window: Window
    res: int

    @property
    def object_pixels(self) -> int:
        return int((self.labels > 0).sum())


def make_target(dec: Decomposition, fov_y: float, max_res: int) -> Target:
    """The decomposition at the tile's pixels. A tile pixel stands for one image pixel every
    `k` (the smallest stride that fits the window in `max_res`), and its ray passes through
    that pixel's centre: a render of the true scene then reproduces the image's samples
    exactly, where sampling the image elsewhere (nearest or averaged) puts an error floor of
    about half the silhouette's perimeter under every hypothesis, the true one included."""
    h, w = dec.mask.shape
    from ..framing import object_window
    x0, y0, side = object_window(dec.mask, MARGIN, 0.0)
    k = max(1, math.ceil(side / max_res))
    res = max(8, math.ceil(side / k))
    c = k // 2
    x0, y0 = math.floor(x0), math.floor(y0)
    cols = x0 + k * np.arange(res) + c
    rows = y0 + k * np.arange(res) + c
    left, top = x0 + c + 0.5 - k / 2, y0 + c + 0.5 - k / 2
    win = Window.from_pixels(left, top, res * k, w, h, fov_y)
    inside = (cols[None, :] >= 0) & (cols[None, :] < w) & (rows[:, None] >= 0) & (rows[:, None] < h)
    xs, ys = np.clip(cols, 0, w - 1), np.clip(rows, 0, h - 1)
    labels = np.where(inside, dec.labels[ys][:, xs], 0).astype(np.int16)
    value = np.where(inside, dec.value[ys][:, xs], 0).astype(np.float32)
    return Target(labels, value, win, res)


def rendered_labels(ids: np.ndarray, region_of: np.ndarray) -> np.ndarray:
    """(B, R, R) region labels of renders: `region_of` (B, S + 1), column 0 = background."""
    b = np.arange(ids.shape[0])[:, None, None]
    return region_of[b, ids.astype(np.int64)]


def errors(target: Target, colour: np.ndarray, ids: np.ndarray, region_of: np.ndarray,
           focus: int | None = None) -> np.ndarray:
    """Error in tile pixels per hypothesis, (B,)."""
    lab = rendered_labels(ids, region_of)
    t = target.labels[None]
    open_ = t == HIDDEN                         # an occluder: covered or not, nothing known
    covered, obj = (lab > 0) & ~open_, (t > 0) & ~open_
    if focus is not None:
        # the regions in focus (one, or the ones a candidate's shapes explain so far); the rest
        # of the object may hide them
        obj = np.isin(t, np.atleast_1d(focus)) & ~open_
        care = (t == 0) | obj
        sil = ((covered != obj) & care).sum((1, 2))
        sil = sil + REGION_WEIGHT * (covered & obj & (lab != t)).sum((1, 2))
        # covering another region is allowed (the shape may pass behind it) but not free:
        # a free pass made any larger shape hidden behind the others as good as the right one
        sil = sil + OCCLUDED_WEIGHT * (covered & ~care & (t != DARK) & ~open_).sum((1, 2))
        agree = covered & obj & (lab == t)
    else:
        sil = (covered != obj).sum((1, 2))
        dark = t == DARK                        # any shape may show there: shading decides
        agree = covered & obj & ((lab == t) | dark)
        sil = sil + REGION_WEIGHT * (covered & obj & (lab != t) & ~dark).sum((1, 2))
    v = colour.max(-1).astype(np.float32) / 255.0
    shade = (np.abs(v - target.value[None]) * agree).sum((1, 2))
    return sil + SHADE_WEIGHT * shade


def iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0
