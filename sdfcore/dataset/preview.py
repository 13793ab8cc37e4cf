"""A contact sheet of images, for a quick look at a dataset (and the editor's preview)."""
from __future__ import annotations

import numpy as np


def grid(images: np.ndarray, cols: int | None = None, gap: int = 2,
         background: int = 255) -> np.ndarray:
    """(B, H, W, 3) uint8 -> one (rows*H + gaps, cols*W + gaps, 3) uint8 sheet."""
    images = np.asarray(images)
    b, h, w = images.shape[:3]
    if b == 0:
        return np.full((h, w, 3), background, np.uint8)
    cols = cols or int(np.ceil(np.sqrt(b)))
    rows = -(-b // cols)
    sheet = np.full((rows * h + (rows - 1) * gap, cols * w + (cols - 1) * gap, 3), background,
                    np.uint8)
    for i, im in enumerate(images):
        r, c = divmod(i, cols)
        sheet[r * (h + gap):r * (h + gap) + h, c * (w + gap):c * (w + gap) + w] = im[..., :3]
    return sheet


def dataset_grid(root, count: int = 64, cols: int | None = None) -> np.ndarray:
    """The first `count` images of a generated dataset folder as one sheet."""
    from pathlib import Path

    from PIL import Image

    from .sampling import image_name
    root = Path(root)
    ims = []
    for k in range(count):
        path = root / "images" / image_name(k)
        if not path.exists():
            break
        with Image.open(path) as im:
            ims.append(np.asarray(im.convert("RGB")))
    if not ims:
        raise FileNotFoundError(f"{root}/images holds no shape_<k>.png")
    return grid(np.stack(ims), cols)


def preview_images(options, count: int = 16, start: int = 0, renderer=None) -> np.ndarray:
    """Images start..start+count-1 of the dataset `options` describes, rendered now, exactly as
    `generate` would write them (same program, same tiles); nothing touches the disk. For the
    editor's live preview: call it again after each option change (options.resolved() first
    when the seed is None, and keep that seed)."""
    from .batch_render import atlas_grid, default_batch_renderer
    from .generator import program_key
    from .sampling import sample_scene
    options.validate()
    if options.seed is None:
        raise ValueError("dataset option 'seed' is None: call options.resolved() first")
    ks = list(range(start, min(options.size, start + count)))
    w, h = options.resolution
    cols, rows = atlas_grid(w, h)
    br = renderer or default_batch_renderer()
    scenes = [sample_scene(options, k) for k in ks]
    return br.render(scenes, w, h, program_key(options), tiles=[k % (cols * rows) for k in ks])[0]
