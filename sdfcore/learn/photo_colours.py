"""The few flat colours a photographed object is made of, with its shading taken out.

A render's shapes are one saturated colour each, and ``hues.hue_clusters`` counts them from
a histogram of hue (``hues.flat_coloured`` says whether an image is such a render). A photo's
object is lit by more than one light, shows highlights and sensor noise, and went through JPEG,
whose colour is stored at half resolution: its pixels spread far beyond a 4-degree bin and
pale towards a highlight. So colours are clustered here in a chroma plane that ignores
brightness: each pixel's hue direction, at a length that grows with its saturation and
saturates at about 0.3 (a highlight's pale red stays next to the lit red, grey sits near the
middle). Shading scales r, g and b together, so it moves neither hue nor saturation: a red mug
with a darker side is one region. Not clustered: dark pixels (value under a third of the
object's bright end: no usable hue), the rim (blurred with the background) and clipped pixels
(a highlight that saturates one channel while the others still grow turns the hue); each takes
the region of its nearest clustered pixel. K comes from k-means for 1..max_colours scored by
a penalised criterion with a noise floor, n log(max(mean squared error, floor^2)) + 3 K log n
(BIC-like): once a cluster's spread is down to noise, splitting it gains nothing and the
penalty wins; then clusters nearer than MERGE in the plane (20 degrees of hue at full
saturation) are joined, and clusters under MIN_SHARE of the object are given to their nearest
neighbour; so are clusters under 10% that lie almost all along another's edge (the blend of
two parts' colours that lens blur and JPEG leave on their boundary). Brightness is ignored on purpose: a black and a white part of one object are one region.
Measured (tests/test_photo.py's scenes, 180 random scenes of 1-3 shapes whose hues are 60+
degrees apart, on the "photo-like" background with the true mask): count right on all 180
without a colour cast (hue error mean 1.8 degrees, worst 7.1), on 179 with one (mean 3.2,
worst 15.6: a cast moves hues and only a white balance could move them back); ~7 ms at
128x128.
"""
from __future__ import annotations

import numpy as np

from .hues import hue_degrees

SAT_SCALE = 0.15          # saturation at which a chroma vector is tanh(1) = 76% long
DARK = 1 / 3              # of the object's bright end (95th percentile of value)
NOISE_FLOOR = 0.1         # spread of one colour in a photo (lighting, JPEG, noise): ~6 degrees
MERGE = 0.35              # centres nearer than this are one colour (2 sin(10 deg) = 0.35)
MIN_SHARE = 0.03          # of the object: a smaller cluster is a fringe, not a colour
FRINGE_SHARE = 0.1        # of the object: a larger cluster is a colour even if it is thin
FRINGE_EDGE = 0.7         # of a cluster's pixels touching another cluster: a boundary's blend
CLIPPED = 0.98            # value at which a channel is taken as clipped
SAMPLE = 2000             # pixels k-means sees; the rest are assigned to its centres
WORK_SIDE = 256           # larger images are read from a copy this size


def _plane(rgb: np.ndarray) -> np.ndarray:
    """(N, 2) chroma vectors of (N, 3) colours: hue direction, length tanh(saturation/scale)."""
    mx, mn = rgb.max(-1), rgb.min(-1)
    sat = (mx - mn) / np.maximum(mx, 1e-6)
    ang = np.radians(hue_degrees(rgb))
    length = np.tanh(sat / SAT_SCALE)
    return np.stack([np.cos(ang), np.sin(ang)], -1) * length[:, None]


def _kmeans(x: np.ndarray, k: int):
    """(centres kx2, sum of squared errors): OpenCV's k-means++, best of 3 starts."""
    import cv2
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-4)
    sse, _, c = cv2.kmeans(x.astype(np.float32), k, None, crit, 3, cv2.KMEANS_PP_CENTERS)
    return c.astype(np.float64), float(sse)


def _choose_k(x: np.ndarray, max_colours: int) -> np.ndarray:
    """The centres of the K that minimises the penalised criterion (module docstring)."""
    n = len(x)
    best, best_cost = None, np.inf
    for k in range(1, min(max_colours, n) + 1):
        c, sse = _kmeans(x, k)
        cost = n * np.log(max(sse / n, NOISE_FLOOR ** 2)) + 3 * k * np.log(n)
        if cost < best_cost:
            best, best_cost = c, cost
    return best


def _merge(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Join centres nearer than MERGE (nearest pair first), then drop those holding under
    MIN_SHARE of the pixels; the remaining centres are recomputed from their pixels."""
    c = list(c)
    while len(c) > 1:
        d = np.array([[np.hypot(*(a - b)) if i < j else np.inf for j, b in enumerate(c)]
                      for i, a in enumerate(c)])
        i, j = np.unravel_index(np.argmin(d), d.shape)
        if d[i, j] >= MERGE:
            break
        lab = ((x[:, None] - np.array(c)[None]) ** 2).sum(-1).argmin(1)
        wi, wj = (lab == i).sum(), (lab == j).sum()
        c[i] = (c[i] * wi + c[j] * wj) / max(wi + wj, 1)
        del c[j]
    c = np.array(c)
    while len(c) > 1:
        lab = ((x[:, None] - c[None]) ** 2).sum(-1).argmin(1)
        share = np.bincount(lab, minlength=len(c)) / len(x)
        if share.min() >= MIN_SHARE:
            break
        c = np.delete(c, int(share.argmin()), 0)
    lab = ((x[:, None] - c[None]) ** 2).sum(-1).argmin(1)
    return np.array([x[lab == j].mean(0) for j in range(len(c))])


def _drop_fringes(lit: np.ndarray, x: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Labels (0..K'-1) of the lit pixels `x` after dropping fringe clusters: small (under
    FRINGE_SHARE of the lit pixels) and nearly all (FRINGE_EDGE) next to another cluster's
    pixels, the mixed colour of a boundary (two parts' colours blurred by the lens, JPEG's half-
    resolution colour). Each fringe pixel goes to its nearest other centre."""
    from scipy import ndimage
    d = ((x[:, None] - centres[None]) ** 2).sum(-1)
    lab = d.argmin(1)
    img = np.full(lit.shape, -1)
    while len(centres) > 1:
        img[lit] = lab
        worst = None
        for j in range(len(centres)):
            own = img == j
            n = own.sum()
            if n == 0 or n >= FRINGE_SHARE * len(x):
                continue
            other = (img >= 0) & ~own
            near = own & ndimage.binary_dilation(other, np.ones((3, 3), bool))
            if near.sum() >= FRINGE_EDGE * n and (worst is None or n < worst[1]):
                worst = (j, n)
        if worst is None:
            break
        keep = np.arange(len(centres)) != worst[0]
        centres, d = centres[keep], d[:, keep]
        lab = d.argmin(1)
    return lab


def flat_regions(rgb: np.ndarray, mask: np.ndarray, max_colours: int = 6, seed: int = 0):
    """(labels int HxW: 0 background, 1..K by size; hues: K floats, degrees 0-360, each
    region's mean chroma direction with brighter pixels weighing more (for a near-grey region
    the hue of its faint tint: look at its colour); colours: Kx3 RGB 0..1, each region's lit colour, the median of its pixels between
    the 50th and 90th percentile of brightness). `rgb` float 0..1 or uint8 HxWx3, `mask` bool
    HxW. An object of fewer than 20 pixels gives K = 0."""
    from scipy import ndimage
    rgb = np.asarray(rgb, np.float32)
    if rgb.max() > 1.5:
        rgb = rgb / 255.0
    mask = np.asarray(mask, bool)
    h, w = mask.shape
    if max(h, w) > WORK_SIDE:              # bounded work: regions of a smaller copy, upscaled
        import cv2
        s = WORK_SIDE / max(h, w)
        sw, sh = max(1, round(w * s)), max(1, round(h * s))
        small = cv2.resize(rgb, (sw, sh), interpolation=cv2.INTER_AREA)
        smask = cv2.resize(mask.astype(np.float32), (sw, sh), interpolation=cv2.INTER_AREA) > 0.5
        lab, hues, colours = flat_regions(small, smask, max_colours, seed)
        lab = cv2.resize(lab, (w, h), interpolation=cv2.INTER_NEAREST)
        return np.where(mask, lab, 0), hues, colours
    labels = np.zeros((h, w), np.int32)
    if mask.sum() < 20:
        return labels, [], np.zeros((0, 3))
    value = rgb.max(-1)
    bright = np.percentile(value[mask], 95)
    lit = mask & (value > max(DARK * bright, 0.03))
    # rim and clipped pixels left out as long as enough is left (a saturated render's lit
    # side is all at 255 in one channel)
    inner = ndimage.binary_erosion(mask, np.ones((3, 3), bool))
    for extra in (inner & (value < CLIPPED), inner):
        if (lit & extra).sum() >= max(20, 0.3 * lit.sum()):
            lit = lit & extra
            break
    if lit.sum() < 20:                     # all dark: one region, whatever its hue
        lit = mask
    import cv2
    rng = np.random.default_rng(seed)
    cv2.setRNGSeed(seed)            # k-means++ starts: the same image, the same regions
    x = _plane(rgb[lit])
    sample = x[rng.choice(len(x), SAMPLE, replace=False)] if len(x) > SAMPLE else x
    centres = _merge(_choose_k(sample, max(1, int(max_colours))), sample)
    lab = _drop_fringes(lit, x, centres)
    lab = np.unique(lab, return_inverse=True)[1].ravel()     # no centre left without pixels
    centres = np.array([x[lab == j].mean(0) for j in range(lab.max() + 1)])
    order = np.argsort(-np.bincount(lab, minlength=len(centres)))
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    labels[lit] = rank[lab] + 1
    centres = centres[order]
    # dark pixels of the object: the region of the nearest clustered pixel (shading)
    _, (iy, ix) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
    labels = np.where(mask, labels[iy, ix], 0)
    colours = np.zeros((len(centres), 3))
    for j in range(len(centres)):
        px = rgb[labels == j + 1]
        v = px.max(-1)
        lo, hi = np.percentile(v, [50, 90])
        sel = px[(v >= lo) & (v <= hi)]
        colours[j] = np.median(sel if len(sel) else px, 0)
    # hue: the regions' mean chroma direction, brighter pixels weighing more (the sun-lit
    # side shows the paint; the side lit by a bluish sky only, less of it)
    wt = value[lit] ** 2
    hues = []
    for j in range(len(centres)):
        sel = rank[lab] == j
        cx, cy = (x[sel] * wt[sel, None]).sum(0)
        hues.append(float(np.degrees(np.arctan2(cy, cx)) % 360.0 % 360.0))   # -1e-15 -> 0, not 360
    return labels, hues, colours
