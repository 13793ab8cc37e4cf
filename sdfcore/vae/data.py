"""Training and scoring images for the VAEs, from the project's own generator.

A data spec names what to train on:

- ``factors``: the factors preset (one shape per image on the grid type x hue x size x
  position x rotation) at 64x64, four types (box, cylinder, cone, torus), the camera at 9.5
  units (at the default 12.25 a shape covers about 12 pixels of 64) and the paper's fix for
  dark images, ``face_shapes`` (light from the camera). Every grid point once: 28,800 images.
- ``factors-dark``: the same grid without the fix (the original's light, from behind the
  faces the camera sees).
- ``random`` / ``random-dark``: the paper's random dataset (up to 4 of the 17 types, all three
  operations) at 64x64, 20,000 images, with / without ``face_shapes`` and a hue range
  restricted to 0.0-0.5 (the paper's other fix; red to cyan: fully saturated blue and violet
  have a luma of 0.11-0.2, the darkest colours of the hue circle).
- a folder made by ``sdfnet dataset`` (any preset, 64x64): its PNGs are read.

Images are rendered through ``sdfcore.dataset``'s batch renderer (``sample_scene`` +
``render_batch``, the generator's own path) once and cached as a uint8 .npy under the run
folder: a batch of 64 from the cache costs 0.7 ms, rendering it afresh 181 ms (measured here,
docs/vae.md), half a training step; the grid renders once in ~80 s and every later run and
score reads it back in under a second.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dataset.options import DatasetOptions, preset_options
from ..jobs import check, no_progress

VAE_TYPES = (13, 0, 6, 3)               # box, cylinder, cone, torus: no shared symmetry
VAE_CAMERA_DISTANCE = 9.5
RANDOM_SIZE = 20000
RESTRICTED_HUE = (0.0, 0.5)
SPECS = ("factors", "factors-dark", "random", "random-dark")
DARK_LUMA = 0.25                        # an image is dark when its object's mean luma is below


def spec_options(spec: str, seed: int = 0, size: int | None = None,
                 levels: tuple[int, int, int, int] | None = None,
                 types: tuple[int, ...] = VAE_TYPES) -> DatasetOptions:
    """The dataset options a named spec stands for (see the module docstring)."""
    if spec in ("factors", "factors-dark"):
        kw = dict(shapes=types, resolution=(64, 64), seed=seed,
                  camera_distance=VAE_CAMERA_DISTANCE, face_shapes=spec == "factors")
        if levels is not None:
            kw["factor_levels"] = tuple(levels)
        o = preset_options("factors", **kw)
        return o.replace(size=min(size, o.size)) if size else o
    if spec in ("random", "random-dark"):
        fixed = spec == "random"
        return DatasetOptions(size=size or RANDOM_SIZE, resolution=(64, 64), seed=seed,
                              face_shapes=fixed,
                              hue_range=RESTRICTED_HUE if fixed else (0.0, 1.0))
    raise ValueError(f"unknown data spec {spec!r}; known: {', '.join(SPECS)} or a dataset folder")


@dataclass
class ImageSet:
    """uint8 images (N, H, W, 3) with the options that made them; ``grid`` for factors data."""
    images: np.ndarray
    options: DatasetOptions
    source: str

    @property
    def grid(self):
        if self.options.preset != "factors":
            return None
        from ..dataset.factors import FactorGrid
        return FactorGrid.from_options(self.options)

    def __len__(self) -> int:
        return len(self.images)

    def batch(self, idx):
        """Float tensor (B, 3, H, W) in [0, 1] of images idx."""
        import torch
        x = torch.from_numpy(self.images[np.asarray(idx)])
        return x.permute(0, 3, 1, 2).float().div_(255.0)


def options_digest(o: DatasetOptions) -> str:
    return hashlib.sha256(json.dumps(o.to_dict(), sort_keys=True).encode()).hexdigest()[:12]


def render_images(options: DatasetOptions, ks=None, progress=None, cancel=None,
                  chunk: int = 1024, masks: bool = False):
    """Images ks (default all) of `options`, rendered now as the generator renders them."""
    from ..dataset.batch_render import render_batch
    from ..dataset.generator import program_key
    from ..dataset.sampling import sample_scene
    progress = progress or no_progress
    o = options.resolved()
    ks = np.arange(o.size) if ks is None else np.asarray(ks)
    key = program_key(o)
    out = np.empty((len(ks), o.resolution[1], o.resolution[0], 3), np.uint8)
    ids = np.empty(out.shape[:3], np.uint8) if masks else None
    for start in range(0, len(ks), chunk):
        check(cancel)
        part = ks[start:start + chunk]
        r = render_batch([sample_scene(o, int(k)) for k in part], o.resolution, masks=masks,
                         key=key)
        if masks:
            out[start:start + len(part)], ids[start:start + len(part)] = r
        else:
            out[start:start + len(part)] = r
        progress((start + len(part)) / len(ks), f"rendered {start + len(part)} of {len(ks)}")
    return (out, ids) if masks else out


def _read_folder(root: Path, progress, cancel) -> tuple[np.ndarray, DatasetOptions]:
    from concurrent.futures import ThreadPoolExecutor

    from ..dataset.generator import DatasetError, read_manifest
    from ..dataset.sampling import image_name
    from PIL import Image
    manifest = read_manifest(root)
    if manifest is None or not manifest.get("complete"):
        raise DatasetError(f"{root} is not a complete dataset made by `sdfnet dataset`")
    o = DatasetOptions.from_dict(manifest["options"])
    if tuple(o.resolution) != (64, 64):
        raise DatasetError(f"{root} is {o.resolution[0]}x{o.resolution[1]}; the VAE takes 64x64 "
                           "(make it with `sdfnet dataset --resolution 64 ...`)")
    out = np.empty((o.size, 64, 64, 3), np.uint8)

    def load(k):
        with Image.open(root / "images" / image_name(k)) as im:
            out[k] = np.asarray(im.convert("RGB"))
    with ThreadPoolExecutor(2) as pool:
        for n, _ in enumerate(pool.map(load, range(o.size))):
            if n % 512 == 0:
                check(cancel)
                progress(n / o.size, f"read {n} of {o.size} images")
    return out, o


def load_data(spec, cache_dir=None, seed: int = 0, progress=None, cancel=None,
              size: int | None = None, levels=None, types=VAE_TYPES) -> ImageSet:
    """The images of `spec` (a name of SPECS or a dataset folder), cached under cache_dir."""
    progress = progress or no_progress
    path = Path(str(spec))
    if str(spec) not in SPECS:
        if not path.is_dir():
            raise FileNotFoundError(f"data {spec!r} is neither a folder made by `sdfnet dataset` "
                                    f"nor one of {', '.join(SPECS)}")
        from ..dataset.generator import load_options
        options, source = load_options(path), str(path.resolve())
    else:
        options, source = spec_options(spec, seed, size, levels, types), str(spec)
    cache = None
    if cache_dir is not None:
        cache = Path(cache_dir) / f"{path.name if str(spec) not in SPECS else spec}-" \
                                  f"{options_digest(options)}.npy"
        if cache.exists():
            return ImageSet(np.load(cache), options, source)
    if str(spec) in SPECS:
        images = render_images(options, progress=progress, cancel=cancel)
    else:
        images, options = _read_folder(path, progress, cancel)
    if cache is not None:
        from ..io_utils import atomic_path
        cache.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(cache) as tmp:
            with open(tmp, "wb") as f:
                np.save(f, images)
        (cache.with_suffix(".json")).write_text(json.dumps(options.to_dict(), indent=1))
    return ImageSet(images, options, source)


def dark_share(images: np.ndarray, ids: np.ndarray, threshold: float = DARK_LUMA) -> dict:
    """The share of images whose object pixels (ids > 0) have a mean luma below `threshold`
    (Rec. 601 weights, 0..1), and that mean's quartiles: the paper's "dark images"."""
    luma = images.astype(np.float32) @ np.array([0.299, 0.587, 0.114], np.float32) / 255.0
    obj = ids > 0
    n = obj.sum(axis=(1, 2))
    mean = np.where(n > 0, (luma * obj).sum(axis=(1, 2)) / np.maximum(n, 1), np.nan)
    valid = mean[np.isfinite(mean)]
    return {"images": int(len(images)), "with_object": int(len(valid)),
            "dark_share": float((valid < threshold).mean()) if len(valid) else 0.0,
            "object_luma_quartiles": [float(q) for q in np.quantile(valid, [0.25, 0.5, 0.75])]
            if len(valid) else [], "threshold": threshold}


def load_image64(source) -> np.ndarray:
    """Any picture (path or array) as the VAE sees it: RGB, centre square, 64x64 uint8."""
    from PIL import Image
    if isinstance(source, np.ndarray):
        im = Image.fromarray(np.ascontiguousarray(source[..., :3]).astype(np.uint8))
    else:
        with Image.open(source) as f:
            im = f.convert("RGB")
    w, h = im.size
    side = min(w, h)
    im = im.crop(((w - side) // 2, (h - side) // 2, (w - side) // 2 + side, (h - side) // 2 + side))
    return np.asarray(im.resize((64, 64), Image.LANCZOS).convert("RGB"))
