"""Object / background separation without learned weights.

In order: an alpha channel if the image has one; the renderer's own sky gradient when the
border matches it (our renders, and the editor's screenshots); otherwise a photo: two passes of
OpenCV's GrabCut (``grabcut_mask``). Border-colour statistics (the border is background: a
Mahalanobis threshold, then two rounds of a foreground/background Gaussian colour model, a
GrabCut-like refinement without the graph cut) seed it on a copy at most 64 pixels wide; of
what GrabCut keeps, the parts near the frame's centre win (a poster on the wall is often as
large as the object); then GrabCut again on a crop around them at most 96 pixels wide, seeded
with that box (a ring 20% of its side around it is certain background), upscaled. Holes are
filled only there, and only small ones (under 5% of the object: specks of shading): a hole in
an alpha mask is transparent and a hole in a render is the sky seen through the object (a
torus, a link, a box frame), so both stay background (filling them made a box frame's target
a solid square: its mask IoU against the truth was 0.33).

Photo path, side by side on the "photo-like" stratum (``strata``: its first 110 images,
128x128, seed 7011, objects >= 2% of the frame; silhouette IoU against the true mask; time per
image, median, 2 shared cores): border colour statistics alone mean 0.73, median 0.80, worst
0.10, 9 ms (33 ms at 256x256); GrabCut as above mean 0.82, median 0.93, worst 0.09, 23 ms
(24 ms at 256x256), so GrabCut is the photo path. One GrabCut pass on the same set (same
seeds, the largest part kept, holes filled): at 64 px mean 0.81, median 0.90; at 96 px 0.79,
0.90; seeded with the frame less its border instead of the statistics 0.80, 0.90. What still
fails: clutter that touches the object (a picture frame behind it joins it), dark unlit faces
on a dark table (taken for table), and objects under ~1% of the frame (lost at 64 px; on a
draw that kept them the mean fell to 0.78).
"""
from __future__ import annotations

import numpy as np

from .framing import sky


def _clean(mask: np.ndarray, opening: bool = False, fill: bool = True) -> np.ndarray:
    from scipy import ndimage
    if not mask.any():
        return mask
    if opening and mask.sum() > 50:      # photos: drop speckle; renders keep thin parts
        mask = ndimage.binary_opening(mask, iterations=1)
    lab, n = ndimage.label(mask)
    if n == 0:
        return mask
    sizes = ndimage.sum(mask, lab, range(1, n + 1))
    keep = np.zeros(n + 1, bool)
    big = sizes.max()
    keep[1:] = sizes >= 0.2 * big          # the largest part and any part of similar size
    return ndimage.binary_fill_holes(keep[lab]) if fill else keep[lab]


def border_pixels(rgb: np.ndarray, width: int) -> np.ndarray:
    return np.concatenate([rgb[:width].reshape(-1, 3), rgb[-width:].reshape(-1, 3),
                           rgb[:, :width].reshape(-1, 3), rgb[:, -width:].reshape(-1, 3)])


def sky_mask(rgb: np.ndarray, tol: float = 0.03) -> np.ndarray | None:
    """Foreground mask if the background is the renderer's sky, else None."""
    h, w = rgb.shape[:2]
    diff = np.abs(rgb - sky(h, w)).max(-1)
    b = max(1, min(h, w) // 32)
    border = np.concatenate([diff[:b].ravel(), diff[-b:].ravel(), diff[:, :b].ravel(),
                             diff[:, -b:].ravel()])
    if np.mean(border < tol) < 0.9:
        return None
    return diff > tol * 2


def _gauss_logpdf(x, mean, cov):
    cov = cov + np.eye(3) * 1e-4
    inv = np.linalg.inv(cov)
    d = x - mean
    return -0.5 * np.einsum("ni,ij,nj->n", d, inv, d) - 0.5 * np.log(np.linalg.det(cov))


def _border_statistics(rgb: np.ndarray) -> np.ndarray:
    """Pixels the border's colours explain badly, before any clean-up (HxW bool)."""
    h, w = rgb.shape[:2]
    b = max(2, min(h, w) // 20)
    bg = border_pixels(rgb, b)
    x = rgb.reshape(-1, 3)
    # a pixel is foreground when the border's colour distribution explains it badly:
    # squared Mahalanobis distance beyond the chi-square(3) 99.9% point
    mean, cov = bg.mean(0), np.cov(bg.T) + np.eye(3) * 4e-4
    dx = x - mean
    maha = np.einsum("ni,ij,nj->n", dx, np.linalg.inv(cov), dx)
    mask = maha > 16.3
    for _ in range(2):
        if mask.sum() < 20 or (~mask).sum() < 20:
            break
        fg, bgp = x[mask], np.concatenate([x[~mask], bg])
        lf = _gauss_logpdf(x, fg.mean(0), np.cov(fg.T))
        lb = _gauss_logpdf(x, bgp.mean(0), np.cov(bgp.T))
        mask = lf > lb
    mask = mask.reshape(h, w)
    mask[:1], mask[-1:], mask[:, :1], mask[:, -1:] = False, False, False, False
    return mask


def border_statistics_mask(rgb: np.ndarray) -> np.ndarray:
    """The statistics' own mask: the largest part (and parts of similar size), holes filled."""
    return _clean(_border_statistics(rgb), opening=True)


def _resized(img: np.ndarray, width: int, height: int) -> np.ndarray:
    import cv2
    if img.shape[1] == width and img.shape[0] == height:
        return img
    shrink = width < img.shape[1]
    return cv2.resize(img, (width, height),
                      interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def _working_size(h: int, w: int, side: int) -> tuple[int, int]:
    """(height, width) with the longer side at most `side`, the shorter at least 8 pixels."""
    s = min(1.0, side / max(h, w))
    s = max(s, min(1.0, 8 / min(h, w)))
    return max(1, round(h * s)), max(1, round(w * s))


def _grabcut(rgb: np.ndarray, seeds: np.ndarray, iterations: int) -> np.ndarray | None:
    """GrabCut from a seed mask (cv2.GC_* labels); None when OpenCV cannot start (a class
    without samples)."""
    import cv2
    u8 = np.clip(rgb * 255 + 0.5, 0, 255).astype(np.uint8)
    m = seeds.astype(np.uint8).copy()
    if not ((m == cv2.GC_BGD) | (m == cv2.GC_PR_BGD)).any() or \
            not ((m == cv2.GC_FGD) | (m == cv2.GC_PR_FGD)).any():
        return None
    bgd, fgd = np.zeros((1, 65)), np.zeros((1, 65))
    cv2.setRNGSeed(0)       # its colour models start from k-means: the same image, the same mask
    try:
        cv2.grabCut(u8, m, None, bgd, fgd, iterations, cv2.GC_INIT_WITH_MASK)
    except cv2.error:
        return None
    return (m == cv2.GC_FGD) | (m == cv2.GC_PR_FGD)


def _central_parts(fg: np.ndarray, frame=None, sigma: float = 0.3,
                   keep: float = 0.25) -> np.ndarray:
    """The parts whose area weighted by closeness to the frame's centre is at least `keep` of
    the best one's: the object is what the photo is centred on, not the largest blob.
    `frame`: (top, left, height, width) of the whole frame in `fg`'s pixels (fg a crop)."""
    from scipy import ndimage
    lab, n = ndimage.label(fg)
    if n == 0:
        return fg
    top, left, h, w = frame or (0.0, 0.0) + fg.shape
    idx = np.arange(1, n + 1)
    area = ndimage.sum(fg, lab, idx)
    cy, cx = np.array(ndimage.center_of_mass(fg, lab, idx)).reshape(-1, 2).T
    d2 = ((cx + 0.5 - left) / w - 0.5) ** 2 + ((cy + 0.5 - top) / h - 0.5) ** 2
    score = area * np.exp(-d2 / (2 * sigma ** 2))
    ok = np.zeros(n + 1, bool)
    ok[1:] = score >= keep * score.max()
    return ok[lab]


def _despeckle(mask: np.ndarray) -> np.ndarray:
    """An opening, without _clean's size filter: a poster may outsize the object."""
    from scipy import ndimage
    return ndimage.binary_opening(mask) if mask.sum() > 50 else mask


def _fill_small_holes(mask: np.ndarray, fraction: float = 0.05) -> np.ndarray:
    from scipy import ndimage
    holes = ndimage.binary_fill_holes(mask) & ~mask
    lab, n = ndimage.label(holes)
    if n == 0:
        return mask
    sizes = ndimage.sum(holes, lab, np.arange(1, n + 1))
    small = np.zeros(n + 1, bool)
    small[1:] = sizes < fraction * mask.sum()
    return mask | small[lab]


def grabcut_mask(rgb: np.ndarray, first_side: int = 64, second_side: int = 96,
                 margin: float = 0.2) -> np.ndarray:
    """Object mask (bool HxW) of a photo: two GrabCut passes on small copies (see the module
    docstring); all-False when nothing separates from the background. The work is bounded by
    the two small copies whatever the input size; only resizing touches every pixel."""
    import cv2
    h, w = rgb.shape[:2]
    rgb = np.asarray(rgb, np.float32)
    sh, sw = _working_size(h, w, first_side)
    small = _resized(rgb, sw, sh)
    # seeds: every part the statistics find (a size filter here dropped objects smaller than a
    # poster behind them before GrabCut could see them)
    seeds = np.where(_border_statistics(small), cv2.GC_PR_FGD, cv2.GC_PR_BGD)
    seeds[[0, -1]], seeds[:, [0, -1]] = cv2.GC_BGD, cv2.GC_BGD
    fg = _grabcut(small, seeds, 3)
    if fg is None:
        return np.zeros((h, w), bool)
    fg = _central_parts(_despeckle(fg))
    if not fg.any():
        return np.zeros((h, w), bool)
    # second pass on the box around the kept parts, at a finer scale for small objects
    ys, xs = np.nonzero(fg)
    y0, y1 = int(ys.min() * h / sh), int(np.ceil((ys.max() + 1) * h / sh))
    x0, x1 = int(xs.min() * w / sw), int(np.ceil((xs.max() + 1) * w / sw))
    pad = int(margin * max(y1 - y0, x1 - x0)) + 3
    Y0, Y1, X0, X1 = max(0, y0 - pad), min(h, y1 + pad), max(0, x0 - pad), min(w, x1 + pad)
    ch, cw = _working_size(Y1 - Y0, X1 - X0, second_side)
    crop = _resized(rgb[Y0:Y1, X0:X1], cw, ch)
    ky, kx = ch / (Y1 - Y0), cw / (X1 - X0)
    seeds = np.full((ch, cw), cv2.GC_BGD)
    seeds[int((y0 - Y0) * ky):int(np.ceil((y1 - Y0) * ky)),
          int((x0 - X0) * kx):int(np.ceil((x1 - X0) * kx))] = cv2.GC_PR_FGD
    fg2 = _grabcut(crop, seeds, 4) if (seeds == cv2.GC_BGD).sum() >= 8 else None
    if fg2 is None or not fg2.any():       # the object fills the frame: keep the first pass
        return _resized(_fill_small_holes(fg).astype(np.float32), w, h) > 0.5
    fg2 = _fill_small_holes(_central_parts(_despeckle(fg2), (-Y0 * ky, -X0 * kx, h * ky, w * kx)))
    out = np.zeros((h, w), bool)
    out[Y0:Y1, X0:X1] = _resized(fg2.astype(np.float32), X1 - X0, Y1 - Y0) > 0.5
    return out


def object_mask(rgb: np.ndarray, alpha: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """(mask bool HxW, method name: "alpha", "render background" or "grabcut"). Never raises
    for an image: one with nothing to separate gives an empty or whole-frame mask, which
    ``predict.prepare`` reports."""
    if alpha is not None:
        return _clean(alpha > 0.5, fill=False), "alpha"
    m = sky_mask(rgb)
    if m is not None:
        return _clean(m, fill=False), "render background"
    try:
        import cv2  # noqa: F401
    except ImportError:     # a venv made before the pin: the statistics alone still work
        return border_statistics_mask(rgb), "border colour statistics"
    return grabcut_mask(rgb), "grabcut"
