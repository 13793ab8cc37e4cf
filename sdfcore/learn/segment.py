"""Object / background separation without learned weights.

In order: an alpha channel if the image has one; the renderer's own sky gradient when the
border matches it (our renders, and the editor's screenshots); otherwise border-colour
statistics (the border is assumed to be background), a threshold on the colour distance,
two rounds of a foreground/background Gaussian colour model (a GrabCut-like refinement without
the graph cut), then the largest connected component with its holes filled. Holes are filled
only there: a hole in an alpha mask is transparent and a hole in a render is the sky seen
through the object (a torus, a link, a box frame), so both stay background (filling them
made a box frame's target a solid square: its mask IoU against the truth was 0.33).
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


def border_statistics_mask(rgb: np.ndarray) -> np.ndarray:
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
    return _clean(mask, opening=True)


def object_mask(rgb: np.ndarray, alpha: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """(mask bool HxW, method name)."""
    if alpha is not None:
        return _clean(alpha > 0.5, fill=False), "alpha"
    m = sky_mask(rgb)
    if m is not None:
        return _clean(m, fill=False), "render background"
    return border_statistics_mask(rgb), "border colour statistics"
