"""Photo-like test images: a rendered object put on a procedural table in front of a wall.

There are no photos offline, so the "photo-like" stratum makes its own: the rendered object
(kept pixel for pixel, so its true mask is still the truth) sits on a table surface seen in
perspective (wood grain, tiles or a cloth) in front of a cluttered wall (a muted gradient,
blurred rectangles for frames, books and furniture, a noise texture), with a soft contact shadow
under it; then the camera: slight blur, vignetting, a white-balance cast, sensor noise and JPEG
at quality 50-85. Every choice is drawn from the caller's rng, so no picture is special and a
segmentation cannot be tuned to one of them. What a real photo has that this lacks: textured
objects, reflections, true depth of field (the wall is blurred whole), fill light (a render's
unlit side stays dark, even with the renderer's full lighting that the stratum uses), a shadow
cast by a real light.
"""
from __future__ import annotations

import io

import numpy as np


def _smooth_field(rng, h: int, w: int, cells: int, channels: int = 1) -> np.ndarray:
    """A low-frequency random field (HxWxC, about 0..1): bilinear from a cells x cells grid."""
    from scipy import ndimage
    low = rng.random((cells, cells, channels))
    zoom = (h / cells, w / cells, 1)
    return np.clip(ndimage.zoom(low, zoom, order=1, mode="nearest")[:h, :w], 0, 1)


def _wall(rng, h: int, w: int) -> np.ndarray:
    """A muted wall (HxWx3 float 0..1) with clutter: rectangles, blurred as if out of focus."""
    from scipy import ndimage
    grey = rng.uniform(0.35, 0.85)
    base = grey * (1 + rng.uniform(0.0, 0.35) * (rng.random(3) - 0.5))   # off-white to tinted
    tint = 0.12 * (_smooth_field(rng, h, w, 3, 3) - 0.5)
    shade = 0.25 * (_smooth_field(rng, h, w, 2) - 0.5)           # light falling off the wall
    wall = np.broadcast_to(base, (h, w, 3)) + tint + shade
    for _ in range(rng.integers(3, 13)):
        rw, rh = int(w * rng.uniform(0.08, 0.45)), int(h * rng.uniform(0.06, 0.5))
        x0, y0 = rng.integers(-rw // 2, w), rng.integers(-rh // 2, h)
        sat = rng.uniform(0.0, 0.55)                    # mostly muted, now and then a poster
        tone = rng.uniform(0.1, 0.95)
        col = np.clip(tone * (1 - sat + sat * rng.random(3) * 2), 0, 1)
        wall[max(0, y0):y0 + rh, max(0, x0):x0 + rw] = col
    wall = ndimage.gaussian_filter(wall, (rng.uniform(0.5, 3.0),) * 2 + (0,))
    grain = rng.uniform(0.0, 0.06)
    return wall + grain * (_smooth_field(rng, h, w, max(4, w // 6)) - 0.5)


def _table(rng, h: int, w: int, horizon: float) -> np.ndarray:
    """The table top below `horizon` (rows), in perspective: u across, v into the picture."""
    y = np.arange(h)[:, None] + 0.5
    x = np.arange(w)[None, :] + 0.5
    depth = h / np.maximum(y - horizon, 0.5)             # 1 / distance below the horizon
    u = (x - w * rng.uniform(0.3, 0.7)) / h * depth
    v = depth
    # texture cycles per pixel grow towards the horizon: fade the pattern out there instead
    # of letting it alias into a moire no camera would record
    du, dv = depth / h, depth * depth / h
    kind = rng.choice(["wood", "tiles", "cloth"])
    if kind == "wood":
        col = np.array([0.55, 0.35, 0.18]) * rng.uniform(0.5, 1.4) + rng.normal(0, 0.04, 3)
        angle = rng.uniform(-0.3, 0.3)
        along = u * np.cos(angle) + v * np.sin(angle) * 0.1
        f = rng.uniform(6, 18)
        grain = np.sin(along * f + 2.0 * np.sin(v * rng.uniform(0.5, 2.0)))
        cpp = (f * du + 2.0 * dv) / (2 * np.pi)
        lum = 1 + rng.uniform(0.08, 0.25) * grain * np.exp(-(3 * cpp) ** 2)
    elif kind == "tiles":
        col = rng.uniform(0.35, 0.95) * (1 - 0.2 * rng.random(3))
        f = rng.uniform(1.0, 3.0)
        check = (np.floor(u * f) + np.floor(v * f * 0.5)) % 2
        contrast = rng.uniform(0.05, 0.35)
        lum = 1 - contrast * check
        grout = (np.minimum(np.abs((u * f) % 1 - 0.5), np.abs((v * f * 0.5) % 1 - 0.5)) > 0.46)
        lum = np.where(grout, lum * 0.7, lum)
        fade = np.exp(-(3 * f * np.maximum(du, 0.5 * dv)) ** 2)
        lum = 1 - contrast * 0.6 + (lum - 1 + contrast * 0.6) * fade
    else:
        col = rng.uniform(0.25, 0.9) * (1 + 0.7 * (rng.random(3) - 0.5))   # a muted cloth
        lum = 1 + 0.05 * (_smooth_field(rng, h, w, 8)[..., 0] - 0.5)
    fade = np.clip((y - horizon) / h, 0, 1) * rng.uniform(0.0, 0.4)   # nearer is brighter
    return np.clip(col[None, None] * (lum * (0.8 + fade))[..., None], 0, 1)


def _contact_shadow(mask: np.ndarray, rng) -> np.ndarray:
    """A soft dark ellipse under the object's lowest row (HxW, 0 = none, 1 = full)."""
    from scipy import ndimage
    h, w = mask.shape
    ys, xs = np.nonzero(mask)
    bottom = ys.max()
    cols = xs[ys >= bottom - max(2, (ys.max() - ys.min()) // 5)]
    cx = cols.mean() + rng.normal(0, 0.05) * (xs.max() - xs.min())
    rx = max(3.0, (xs.max() - xs.min() + 1) * rng.uniform(0.45, 0.7))
    ry = max(2.0, rx * rng.uniform(0.12, 0.3))
    yy, xx = np.mgrid[0:h, 0:w]
    e = ((xx - cx) / rx) ** 2 + ((yy - bottom - ry * 0.3) / ry) ** 2
    shadow = np.clip(1.2 - e, 0, 1)
    return ndimage.gaussian_filter(shadow, max(1.0, ry * 0.6))


def _camera(img: np.ndarray, rng, colour_cast: bool = True) -> np.ndarray:
    """Lens blur, vignetting, white balance, exposure, sensor noise, JPEG (uint8 out)."""
    from PIL import Image
    from scipy import ndimage
    h, w = img.shape[:2]
    img = ndimage.gaussian_filter(img, (rng.uniform(0.3, 1.0),) * 2 + (0,))
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / (0.5 * (h * h + w * w))
    img = img * (1 - rng.uniform(0.0, 0.35) * r2)[..., None]
    cast = np.exp(rng.normal(0, 0.07, 3))              # a white balance a little off
    if not colour_cast:                                # drawn all the same: the same rng use
        cast = np.full(3, cast.mean())
    img = img * cast * rng.uniform(0.85, 1.15)
    img = img + rng.normal(0, rng.uniform(0.008, 0.03), img.shape)
    out = np.clip(img * 255 + 0.5, 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(out).save(buf, "JPEG", quality=int(rng.integers(50, 86)))
    return np.asarray(Image.open(io.BytesIO(buf.getvalue())).convert("RGB"))


def photo_like(img: np.ndarray, mask: np.ndarray, rng, colour_cast: bool = True) -> np.ndarray:
    """uint8 HxWx3: the object of `img` (where `mask`) on a table in front of a wall.
    `colour_cast` False keeps the camera's white balance true (grey stays grey), for
    tests of hue: a cast of a few percent per channel moves hues by up to ~15 degrees, which
    nothing that sees only the object can undo."""
    h, w = mask.shape
    obj = img.astype(np.float64) / 255.0
    if mask.any():
        ys = np.nonzero(mask)[0]
        top, bottom = ys.min(), ys.max()
        # the table's far edge crosses the object, so it stands on the table
        horizon = bottom - (bottom - top) * rng.uniform(0.3, 0.9) - rng.uniform(0, 0.1) * h
    else:
        horizon = h * rng.uniform(0.4, 0.7)
    horizon = float(np.clip(horizon, 0.15 * h, 0.8 * h))
    bg = _wall(rng, h, w)
    table = _table(rng, h, w, horizon)
    below = (np.arange(h) + 0.5 > horizon)[:, None, None]
    bg = np.where(below, table, bg)
    edge = np.abs(np.arange(h) + 0.5 - horizon) < 1.0     # the table's front edge darker
    bg[edge] *= rng.uniform(0.6, 0.9)
    if mask.any():
        bg = bg * (1 - rng.uniform(0.35, 0.75) * _contact_shadow(mask, rng))[..., None]
    out = np.where(mask[..., None], obj, bg)
    return _camera(out, rng, colour_cast)
