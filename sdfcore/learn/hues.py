"""How many flat-coloured parts an image shows: hue clusters, a count the CNN can be checked by.

Generated scenes give every shape one fully saturated colour (saturation = value = 1, hue
uniform), and the original look's Lambert light only scales a colour, so every lit pixel of a
shape has that shape's hue. Clusters of hue over the object's lit, saturated pixels are then
the shapes the image shows (two shapes of nearly the same hue make one cluster, so the count is
a lower bound: on 120 held-out 2-4-shape scenes it never counted more shapes than the image
shows, and counted exactly that number on 70-80% of them). Dropping unsure slots beyond the
count when the image has one hue was tried (fresh seeds 8001-8004, 150 scenes each): shown
count +0.01-0.03, exact count -0.01, vol IoU -0.001: within noise, not kept. Images whose
object is not flat and saturated (photos, heavy noise) give no clusters (``flat_coloured``):
the CNN alone decides.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BINS = 90                # 4 degrees of hue per bin
MIN_VALUE = 0.12         # darker pixels (facing away from the light) carry no usable hue
MIN_SATURATION = 0.6
MIN_FRACTION = 0.02      # of the object's pixels: the share that makes a shape "shown"
FLAT_SHARE = 0.6         # of the object's lit pixels that must be saturated to trust the hues
OCC = 0.005              # of the object: a hue bin with fewer pixels is empty (edges mix hues)
MATCH_DEGREES = 14.0     # a slot's colour explains a cluster whose mean hue is this close


@dataclass(frozen=True)
class HueCluster:
    hue: float           # degrees, 0-360
    fraction: float      # of the object's pixels


def hue_degrees(rgb: np.ndarray) -> np.ndarray:
    """Hue in degrees of (..., 3) colours in 0..1 (the hexagonal hue, close to HSV's)."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return np.degrees(np.arctan2(np.sqrt(3.0) * (g - b), 2 * r - g - b)) % 360.0


def _lit_saturated(rgb: np.ndarray, mask: np.ndarray):
    mx, mn = rgb.max(-1), rgb.min(-1)
    sat = (mx - mn) / np.maximum(mx, 1e-6)
    lit = mask & (mx > MIN_VALUE)
    return lit, lit & (sat > MIN_SATURATION)


def flat_coloured(rgb: np.ndarray, mask: np.ndarray) -> bool:
    """Whether the object looks like a render of flat saturated shapes."""
    lit, ok = _lit_saturated(rgb, mask)
    return lit.sum() >= 20 and ok.sum() >= FLAT_SHARE * lit.sum()


def hue_clusters(rgb: np.ndarray, mask: np.ndarray) -> list[HueCluster]:
    """Clusters of hue (runs of occupied 4-degree bins) holding >= MIN_FRACTION of the object;
    [] when the object is not flat-coloured. `rgb` float in 0..1 or uint8, `mask` bool."""
    rgb = np.asarray(rgb, np.float32)
    if rgb.max() > 1.5:
        rgb = rgb / 255.0
    mask = np.asarray(mask, bool)
    if not flat_coloured(rgb, mask):
        return []
    _, ok = _lit_saturated(rgb, mask)
    h = hue_degrees(rgb[ok])
    hist = np.bincount((h / 360.0 * BINS).astype(int) % BINS, minlength=BINS).astype(float)
    total = float(mask.sum())
    occupied = hist > max(1.0, OCC * total)
    if occupied.all():
        return []           # a rainbow: no separable parts
    start = int(np.argmin(occupied))        # an empty bin: runs never wrap around it
    runs, cur = [], []
    for k in range(BINS):
        j = (start + k) % BINS
        if occupied[j]:
            cur.append(j)
        elif cur:
            runs.append(cur)
            cur = []
    if cur:
        runs.append(cur)
    out = []
    for run in runs:
        mass = hist[run].sum()
        if mass < MIN_FRACTION * total:
            continue
        ang = np.radians((np.asarray(run) + 0.5) * 360.0 / BINS)
        mean = np.degrees(np.arctan2((hist[run] * np.sin(ang)).sum(),
                                     (hist[run] * np.cos(ang)).sum())) % 360.0
        out.append(HueCluster(float(mean), float(mass / total)))
    return out


def hue_distance(a: float, b: float) -> float:
    d = abs(a - b) % 360.0
    return min(d, 360.0 - d)


def colour_consistent(keep: list[int], candidates: list[int], slot_hues: np.ndarray,
                      clusters: list[HueCluster]) -> list[int]:
    """The kept slots topped up to the number of hue clusters (a lower bound on the shapes the
    image shows): for each cluster no kept slot's colour explains, largest first, the likeliest
    remaining candidate whose colour does, else the likeliest remaining one (candidates are
    ordered by existence). Nothing is removed, and no slot is added beyond the cluster count:
    adding one per unexplained cluster instead, whatever the count, added shapes whenever the
    CNN's colours were off (held-out 2-4 shapes: shown count 0.63 -> 0.35)."""
    keep = list(keep)
    for c in sorted(clusters, key=lambda c: -c.fraction):
        if len(keep) >= len(clusters):
            break
        if any(hue_distance(slot_hues[k], c.hue) <= MATCH_DEGREES for k in keep):
            continue
        rest = [k for k in candidates if k not in keep]
        if not rest:
            break
        match = [k for k in rest if hue_distance(slot_hues[k], c.hue) <= MATCH_DEGREES]
        keep.append(match[0] if match else rest[0])
    while len(keep) < len(clusters):     # every cluster explained, still too few: likeliest next
        rest = [k for k in candidates if k not in keep]
        if not rest:
            break
        keep.append(rest[0])
    return keep
