"""Any image in, a clean RGB float image out, or a ``ValueError`` that says what is wrong.

Handles paths and arrays; corrupt or truncated files, grey, palette, alpha, 16-bit and float
images; huge images (downsampled while decoding) and tiny ones (refused: nothing to see).
"""
from __future__ import annotations

import os
import warnings

import numpy as np

MAX_SIDE = 1024         # larger images are downsampled: the CNN sees 128 pixels anyway
MIN_SIDE = 16
MAX_FILE_PIXELS = 400_000_000


class ImageInputError(ValueError):
    """The image cannot be used; the message says why, for the user."""


def _from_pil(img) -> tuple[np.ndarray, np.ndarray | None]:
    from PIL import Image
    if img.mode in ("I;16", "I;16B", "I;16L", "I"):
        arr = np.asarray(img, dtype=np.float64)
        hi = 65535.0 if img.mode.startswith("I;16") or arr.max() > 255 else 255.0
        g = np.clip(arr / hi, 0, 1).astype(np.float32)
        return np.stack([g] * 3, -1), None
    if img.mode == "F":
        arr = np.nan_to_num(np.asarray(img, np.float32))
        lo, hi = float(arr.min()), float(arr.max())
        g = (arr - lo) / (hi - lo) if hi > lo else np.zeros_like(arr)
        return np.stack([g] * 3, -1), None
    has_alpha = img.mode in ("RGBA", "LA", "PA") or (img.mode == "P" and "transparency" in img.info)
    img = img.convert("RGBA" if has_alpha else "RGB")
    arr = np.asarray(img, np.float32) / 255.0
    if has_alpha:
        return arr[..., :3], arr[..., 3]
    return arr, None


def _from_array(a) -> tuple[np.ndarray, np.ndarray | None]:
    a = np.asarray(a)
    if a.dtype == object or a.size == 0:
        raise ImageInputError("the image array is empty or not numeric")
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 2, 3, 4):
        raise ImageInputError(f"expected an HxW, HxWx3 or HxWx4 image, got shape {a.shape}")
    if a.dtype == np.uint8:
        f = a.astype(np.float32) / 255.0
    elif a.dtype == np.uint16:
        f = a.astype(np.float32) / 65535.0
    elif np.issubdtype(a.dtype, np.integer):
        f = a.astype(np.float32) / max(float(a.max()), 1.0)
    elif np.issubdtype(a.dtype, np.floating) or a.dtype == bool:
        f = np.nan_to_num(a.astype(np.float32), nan=0.0, posinf=1.0, neginf=0.0)
        if f.max() > 1.0 + 1e-6:
            f = f / 255.0 if f.max() <= 255.0 else f / f.max()
    else:
        raise ImageInputError(f"unsupported image data type {a.dtype}")
    f = np.clip(f, 0, 1)
    c = f.shape[2]
    if c == 1:
        return np.repeat(f, 3, 2), None
    if c == 2:
        return np.repeat(f[..., :1], 3, 2), f[..., 1]
    if c == 4:
        return f[..., :3], f[..., 3]
    return f, None


def _downsample(rgb, alpha):
    h, w = rgb.shape[:2]
    side = max(h, w)
    if side <= MAX_SIDE:
        return rgb, alpha
    import torch
    import torch.nn.functional as F
    size = (max(1, round(h * MAX_SIDE / side)), max(1, round(w * MAX_SIDE / side)))
    chans = np.concatenate([rgb, alpha[..., None]], 2) if alpha is not None else rgb
    t = torch.from_numpy(np.ascontiguousarray(chans)).permute(2, 0, 1)[None]
    t = F.interpolate(t, size=size, mode="area")[0].permute(1, 2, 0).numpy()
    return (t[..., :3], t[..., 3]) if alpha is not None else (t, None)


def _shrunk(size: tuple[int, int], side: int) -> tuple[int, int]:
    w, h = size
    scale = side / max(w, h)
    return max(1, round(w * scale)), max(1, round(h * scale))


def load_image(source) -> tuple[np.ndarray, np.ndarray | None]:
    """(rgb float32 HxWx3 in 0..1, alpha HxW or None) from a path or an array."""
    if isinstance(source, (str, os.PathLike)):
        from PIL import Image, UnidentifiedImageError
        path = os.fspath(source)
        if not os.path.exists(path):
            raise ImageInputError(f"image file {path} does not exist")
        if os.path.isdir(path):
            raise ImageInputError(f"{path} is a folder, not an image")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                old = Image.MAX_IMAGE_PIXELS
                Image.MAX_IMAGE_PIXELS = MAX_FILE_PIXELS
                try:
                    with Image.open(path) as img:
                        if img.width * img.height > 4 * MAX_SIDE * MAX_SIDE:
                            img.draft("RGB", (MAX_SIDE, MAX_SIDE))   # JPEG: decode smaller
                        img.load()
                        if max(img.size) > 4 * MAX_SIDE and img.mode in ("RGB", "RGBA", "L", "LA", "P"):
                            img.thumbnail((2 * MAX_SIDE, 2 * MAX_SIDE))
                        elif max(img.size) > 4 * MAX_SIDE:
                            # 16-bit, 32-bit and float modes too (thumbnail takes only 8-bit):
                            # as float64 a 20000^2 16-bit PNG of 811 KB passed 8 GB (issue 13
                            # item 5); a box filter keeps the mean, as the later area resample
                            img = img.resize(_shrunk(img.size, 2 * MAX_SIDE), Image.BOX)
                        rgb, alpha = _from_pil(img)
                finally:
                    Image.MAX_IMAGE_PIXELS = old
        except UnidentifiedImageError:
            raise ImageInputError(f"{path} is not an image file this program can read "
                                  "(PNG, JPEG, BMP, TIFF, WebP ...)") from None
        except Image.DecompressionBombError:
            raise ImageInputError(f"{path} is too large to open safely "
                                  f"(over {MAX_FILE_PIXELS} pixels)") from None
        except (OSError, SyntaxError, ValueError, MemoryError) as e:
            raise ImageInputError(f"{path} is corrupt or truncated: {e}") from None
    else:
        rgb, alpha = _from_array(source)
    h, w = rgb.shape[:2]
    if min(h, w) < MIN_SIDE:
        raise ImageInputError(f"the image is {w}x{h} pixels; at least {MIN_SIDE}x{MIN_SIDE} "
                              "is needed to see a shape")
    if max(h, w) > 20 * min(h, w):
        raise ImageInputError(f"the image is {w}x{h} pixels: too elongated to hold one object")
    rgb, alpha = _downsample(rgb, alpha)
    if alpha is not None and alpha.min() > 0.99:
        alpha = None                       # an opaque alpha channel says nothing
    return np.ascontiguousarray(rgb, np.float32), alpha
