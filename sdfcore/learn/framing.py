"""Crop and resize around the object, the same way for training renders and any input image.

The CNN sees a square window around the object (resized to ``INPUT_SIZE``) plus a descriptor of
where that window lies in the camera frame (centre and side, in units of half the frame height),
so it sees small objects at full resolution and still knows their place and apparent size.
"""
from __future__ import annotations

import numpy as np

from ..scene import RenderSettings

INPUT_SIZE = 128
MARGIN = 1.3            # window side / object bounding-box side
MIN_SIDE = 0.15         # of the frame height: tiny specks are not blown up to full size


def sky(height: int, width: int, settings: RenderSettings | None = None) -> np.ndarray:
    """The renderer's background gradient (float 0..1, HxWx3): white at the top."""
    st = settings or RenderSettings()
    v = 1.0 - (np.arange(height) + 0.5) / height
    bottom, top = np.asarray(st.sky_bottom), np.asarray(st.sky_top)
    col = bottom[None, :] + (top - bottom)[None, :] * v[:, None]
    return np.broadcast_to(col[:, None, :], (height, width, 3)).astype(np.float32)


def object_window(mask: np.ndarray, margin: float = MARGIN,
                  min_side: float = MIN_SIDE) -> tuple[float, float, float]:
    """(x0, y0, side) in source pixels of the square window around the mask's bounding box:
    `margin` times its longer side (plus 2 px), at least `min_side` of the frame's height."""
    h, w = mask.shape
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        side = float(min(h, w))
        return (w - side) / 2, (h - side) / 2, side
    x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
    side = max(x1 - x0, y1 - y0) * margin + 2
    side = float(max(side, min_side * h))
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return cx - side / 2, cy - side / 2, side


def descriptor(window, height: int, width: int) -> np.ndarray:
    """Window centre and side in units of half the frame height (y up), as the net's extra input."""
    x0, y0, side = window
    half = height / 2
    return np.array([(x0 + side / 2 - width / 2) / half, (height / 2 - (y0 + side / 2)) / half,
                     side / half], np.float32)


def crop(image: np.ndarray, window, size: int = INPUT_SIZE) -> np.ndarray:
    """Resample the window of an HxWxC float image to size x size (edge pixels extend outside)."""
    import torch
    import torch.nn.functional as F
    h, w = image.shape[:2]
    x0, y0, side = window
    img = torch.as_tensor(np.ascontiguousarray(image), dtype=torch.float32)
    if img.dim() == 2:
        img = img[..., None]
    img = img.permute(2, 0, 1)[None]
    # affine_grid maps output [-1, 1] to input [-1, 1] (align_corners=False convention)
    sx, sy = side / w, side / h
    tx = (x0 + side / 2) / w * 2 - 1
    ty = (y0 + side / 2) / h * 2 - 1
    theta = torch.tensor([[[sx, 0, tx], [0, sy, ty]]], dtype=torch.float32)
    grid = F.affine_grid(theta, (1, img.shape[1], size, size), align_corners=False)
    # antialias when shrinking a lot: pre-blur by average pooling
    factor = int(side // size)
    if factor >= 2:
        img = F.avg_pool2d(img, factor, factor, ceil_mode=True)
    out = F.grid_sample(img, grid, mode="bilinear", padding_mode="border", align_corners=False)
    return out[0].permute(1, 2, 0).numpy()


def frame(rgb: np.ndarray, mask: np.ndarray, size: int = INPUT_SIZE):
    """(crop float HxWx3 in 0..1, cropped mask float, window, descriptor) for one image."""
    img = rgb.astype(np.float32) / 255.0 if rgb.dtype == np.uint8 else rgb.astype(np.float32)
    win = object_window(mask)
    return (crop(img, win, size), crop(mask.astype(np.float32), win, size)[..., 0], win,
            descriptor(win, *mask.shape))
