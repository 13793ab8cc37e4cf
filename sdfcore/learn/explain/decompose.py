"""Decompose an image into the parts a scene must explain: the object mask and its colour regions.

Every generated shape has one saturated hue and Lambert light only scales it, so on a render the
object's lit pixels fall into a few hue clusters (``hues.hue_clusters``), one per shape the image
shows (a subtracted shape shows too: its cut face takes the cutter's colour). Each object pixel
takes the cluster of the nearest hue. Pixels too dark to read a hue from (facing away from the
light: black under the original look) are labelled ``DARK``: any shape may show there, which
scoring leaves to the shading (giving them the nearest region's label instead put a box's
unlit face in the region of a shape behind it). Desaturated pixels (a blend's mixed band)
take the region of the nearest readable pixel. Photos (not flat-coloured) go through ``photo_colours.flat_regions`` when it is
there: colours quantised to the few flat colours the segment holds.

A pixel's brightness is kept too: for the original look it is the cosine between the surface's
normal and the light (the shape's value is 1), a cue to the 3D shape that scoring compares.
"""
from __future__ import annotations

import colorsys
from dataclasses import dataclass, field

import numpy as np

from ..hues import MIN_SATURATION, MIN_VALUE, hue_clusters, hue_degrees


DARK = 255                # label of object pixels whose hue cannot be read
HIDDEN = 253              # ... of a flat grey patch: something in front that no shape explains
GREY_SATURATION = 0.15    # no generated colour is this grey (blend bands are, but thin)
HIDDEN_MIN = 0.03         # of the object: a smaller grey patch is a blend band or a highlight


@dataclass
class Region:
    label: int                    # 1..K in `labels`
    hsv: tuple[float, float, float]   # the colour a shape explaining it gets (0..1 each)
    pixels: int
    components: int = 1           # connected pieces of at least 2% of the region


@dataclass
class Decomposition:
    rgb: np.ndarray               # float32 HxWx3, 0..1
    mask: np.ndarray              # bool HxW: the object
    labels: np.ndarray            # int16 HxW: 0 background, k = regions[k - 1], DARK
    value: np.ndarray             # float32 HxW: brightness (max channel), 0..1
    regions: list[Region] = field(default_factory=list)
    method: str = ""              # how the object was separated
    flat: bool = True             # a render of flat saturated shapes (else a photo)

    def extent(self, label: int) -> np.ndarray:
        """A region's pixels with the DARK pixels nearest to it: where a shape explaining it
        starts (its lit pixels alone sit off-centre, towards the light)."""
        known = (self.labels > 0) & (self.labels != DARK) & (self.labels != HIDDEN)
        if not known.any():
            return self.mask & (self.labels != HIDDEN)
        from scipy import ndimage
        _, (iy, ix) = ndimage.distance_transform_edt(~known, return_indices=True)
        nearest = self.labels[iy, ix]
        return self.mask & (nearest == label) & (self.labels != HIDDEN)

    @property
    def hues(self) -> list[float]:
        return [r.hsv[0] * 360.0 for r in self.regions]


def _fill_unlabelled(labels: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Object pixels without a label take the nearest labelled pixel's label."""
    from scipy import ndimage
    todo = mask & (labels == 0)
    known = (labels > 0) & (labels != DARK) & (labels != HIDDEN)
    if not todo.any() or not known.any():
        return labels
    _, (iy, ix) = ndimage.distance_transform_edt(~known, return_indices=True)
    out = labels.copy()
    out[todo] = labels[iy[todo], ix[todo]]
    return out


def _components(labels: np.ndarray, k: int) -> int:
    from scipy import ndimage
    m = labels == k
    lab, n = ndimage.label(m)
    if n <= 1:
        return n
    sizes = np.bincount(lab.ravel())[1:]
    return int((sizes >= 0.02 * m.sum()).sum())


def label_by_hue(rgb: np.ndarray, mask: np.ndarray, centres_deg: list[float]) -> np.ndarray:
    """Regions 1..K of the object's pixels by the nearest of the hue centres."""
    labels = np.zeros(mask.shape, np.int16)
    if not centres_deg:
        labels[mask] = 1
        return labels
    mx, mn = rgb.max(-1), rgb.min(-1)
    sat = (mx - mn) / np.maximum(mx, 1e-6)
    readable = mask & (mx > MIN_VALUE) & (sat > 0.5 * MIN_SATURATION)
    h = hue_degrees(rgb[readable])
    c = np.asarray(centres_deg, float)
    d = np.abs(h[:, None] - c[None, :]) % 360.0
    d = np.minimum(d, 360.0 - d)
    labels[readable] = 1 + np.argmin(d, 1)
    dark = mask & (mx <= MIN_VALUE)
    labels[dark] = DARK
    labels[hidden_pixels(rgb, mask)] = HIDDEN
    return _fill_unlabelled(labels, mask)


def hidden_pixels(rgb: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Object pixels of large, lit, grey patches (bool HxW): an occluder in front of the
    object (every generated shape is saturated). Labelled as a region, a patch drew extra
    shapes to explain it; here scoring leaves it open (the object may go on behind it)."""
    from scipy import ndimage
    mx, mn = rgb.max(-1), rgb.min(-1)
    grey = mask & (mx > MIN_VALUE) & ((mx - mn) / np.maximum(mx, 1e-6) < GREY_SATURATION)
    if grey.sum() < HIDDEN_MIN * mask.sum():
        return np.zeros_like(mask)
    grey = ndimage.binary_opening(grey, np.ones((3, 3), bool))    # thin blend bands go
    lab, n = ndimage.label(grey)
    if n == 0:
        return grey
    big = np.concatenate([[False], np.bincount(lab.ravel())[1:] >= HIDDEN_MIN * mask.sum()])
    return big[lab]


def decompose_image(rgb: np.ndarray, mask: np.ndarray, method: str = "") -> Decomposition:
    """The object's regions; `mask` from ``segment.object_mask``."""
    from ..hues import flat_coloured
    rgb = np.asarray(rgb, np.float32)
    mask = np.asarray(mask, bool)
    value = rgb.max(-1)
    seen = mask & ~hidden_pixels(rgb, mask)     # a grey occluder does not make it a photo
    flat = flat_coloured(rgb, seen)
    regions: list[Region] = []
    if flat:
        clusters = hue_clusters(rgb, seen)
        labels = label_by_hue(rgb, mask, [c.hue for c in clusters])
        mx, mn = rgb.max(-1), rgb.min(-1)
        sat = (mx - mn) / np.maximum(mx, 1e-6)
        for k, c in enumerate(clusters, 1):
            mine = (labels == k) & (mx > MIN_VALUE)
            regions.append(Region(k, (c.hue / 360.0, *_sat_val(sat[mine], mx[mine])),
                                  int((labels == k).sum())))
    else:
        labels, regions = _photo_regions(rgb, mask)
    regions = [r for r in regions if r.pixels > 0]
    keep = {r.label: i + 1 for i, r in enumerate(regions)}
    relabel = np.zeros(DARK + 1, np.int16)
    for old, new in keep.items():
        relabel[old] = new
    relabel[DARK] = DARK
    relabel[HIDDEN] = HIDDEN
    labels = relabel[np.clip(labels, 0, DARK)]
    for i, r in enumerate(regions, 1):
        r.label = i
        r.components = _components(labels, i)
    return Decomposition(rgb, mask, labels, value.astype(np.float32), regions, method, flat)


def _sat_val(sat: np.ndarray, value: np.ndarray) -> tuple[float, float]:
    """A flat colour's saturation and value from its lit pixels: Lambert light scales a colour
    without changing its saturation, so the median saturation is the colour's; its brightest
    pixels face the light most, so their value is about the colour's."""
    if not len(sat):
        return 1.0, 1.0
    s = float(np.clip(np.median(sat), 0.0, 1.0))
    if s > 0.97:
        # the generator's colours (s = v = 1): a shape's brightest face need not face the
        # light squarely (an octahedron's), so its value would read low and the true scene
        # would no longer reproduce the image
        return 1.0, 1.0
    v = float(np.clip(np.percentile(value, 98), 0.05, 1.0))
    return s, (1.0 if v > 0.97 else v)


def _photo_regions(rgb, mask):
    """Flat colours of a photo's object: ``photo_colours.flat_regions`` when present, else one
    region of the object's median lit colour."""
    try:
        from ..photo_colours import flat_regions
    except ImportError:
        flat_regions = None
    if flat_regions is not None and mask.any():
        labels, hues, colours = flat_regions(rgb, mask)
        regions = []
        for k, col in enumerate(np.asarray(colours, float), 1):
            h, s, v = colorsys.rgb_to_hsv(*np.clip(col, 0, 1))
            regions.append(Region(k, (h, max(s, 0.0), 1.0), int((labels == k).sum())))
        return np.asarray(labels, np.int16), regions
    labels = mask.astype(np.int16)
    if not mask.any():
        return labels, []
    px = rgb[mask]
    bright = px[px.max(-1) >= np.quantile(px.max(-1), 0.5)]
    h, s, v = colorsys.rgb_to_hsv(*np.median(bright, 0))
    return labels, [Region(1, (h, s, 1.0), int(mask.sum()))]
