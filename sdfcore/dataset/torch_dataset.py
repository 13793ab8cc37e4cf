"""A torch ``Dataset`` over a generated dataset folder: image tensors and per-image targets.

Targets are fixed-size so a default DataLoader batches them: for up to ``max_shapes`` slots
(the dataset's option), ``present`` (1 where a slot holds a shape), ``shape`` (primitive
index, -1 when absent), ``type`` (position in the dataset's shape list, -1 when absent),
``operation``, ``dims`` (12 slots a..l), ``hsv``, ``rotation`` (degrees), ``position``,
``blend``, plus ``count``, ``camera`` (position, target, fov: 7 numbers) and ``index`` (k).
The factors preset adds ``factors`` (5 factor indices). Rows come from dataset.csv, read
once with pandas; the scenes themselves from ``sdfcore.csvio``. This module imports torch;
``sdfcore.dataset`` loads it only when ``SceneDataset`` is first used.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from .. import primitives as prims
from .generator import DatasetError, read_manifest
from .options import DatasetOptions
from .sampling import image_name


def load_targets(root, options: DatasetOptions) -> dict[str, np.ndarray]:
    """Per-image target arrays (N, max_shapes, ...) from ROOT/dataset.csv."""
    import pandas as pd
    from ..csvio import CAMERA_COLUMNS
    df = pd.read_csv(Path(root) / "dataset.csv")
    n, m = options.size, options.max_shapes
    t = {
        "present": np.zeros((n, m), np.float32), "shape": np.full((n, m), -1, np.int64),
        "type": np.full((n, m), -1, np.int64), "operation": np.full((n, m), -1, np.int64),
        "dims": np.zeros((n, m, 12), np.float32), "hsv": np.zeros((n, m, 3), np.float32),
        "rotation": np.zeros((n, m, 3), np.float32), "position": np.zeros((n, m, 3), np.float32),
        "blend": np.zeros((n, m), np.float32), "count": np.zeros(n, np.int64),
        "camera": np.zeros((n, 7), np.float32),
    }
    names = df["filename"].to_numpy()
    ks = np.array([int(s[6:-4]) for s in names])
    slot = df.groupby("filename", sort=False).cumcount().to_numpy()
    if len(ks) and (ks.max() >= n or slot.max() >= m):
        raise DatasetError(f"{root}/dataset.csv does not match its manifest (image or shape count)")
    t["present"][ks, slot] = 1.0
    t["shape"][ks, slot] = df["shape"].to_numpy()
    lookup = {s: i for i, s in enumerate(options.shapes)}
    t["type"][ks, slot] = [lookup.get(int(s), -1) for s in df["shape"]]
    t["operation"][ks, slot] = df["operation"].to_numpy()
    t["dims"][ks, slot] = df[list(prims.SLOT_KEYS)].to_numpy(np.float32)
    t["hsv"][ks, slot] = df[["hue", "sat", "val"]].to_numpy(np.float32)
    t["rotation"][ks, slot] = df[["rot_x", "rot_y", "rot_z"]].to_numpy(np.float32)
    t["position"][ks, slot] = df[["pos_x", "pos_y", "pos_z"]].to_numpy(np.float32)
    if "blend" in df:
        t["blend"][ks, slot] = df["blend"].to_numpy(np.float32)
    np.add.at(t["count"], ks, 1)
    first = slot == 0
    if all(c in df for c in CAMERA_COLUMNS):
        t["camera"][ks[first]] = df.loc[first, list(CAMERA_COLUMNS)].to_numpy(np.float32)
    else:
        from .sampling import fixed_camera
        c = fixed_camera(options)
        t["camera"][:] = (*c.position, *c.target, c.fov_y)
    if options.preset == "factors":
        from .factors import FactorGrid
        t["factors"] = FactorGrid.from_options(options).factors(np.arange(n)).astype(np.int64)
    return t


class SceneDataset(Dataset):
    """``dataset[i] -> (image float tensor (3, H, W) in [0, 1], {target name: tensor})``.

    ``transform`` maps the image tensor; ``indices`` selects a subset of images (k values).
    """

    def __init__(self, root, transform=None, indices=None):
        self.root = Path(root)
        manifest = read_manifest(self.root)
        if manifest is None:
            raise DatasetError(f"{self.root} has no manifest.json: not a generated dataset")
        if not manifest.get("complete"):
            raise DatasetError(f"{self.root} is incomplete (its generation did not finish); "
                               "run the same `sdfnet dataset` command again to finish it")
        self.options = DatasetOptions.from_dict(manifest["options"])
        self.targets = load_targets(self.root, self.options)
        self.indices = np.arange(self.options.size) if indices is None else np.asarray(indices)
        self.transform = transform

    def __len__(self) -> int:
        return len(self.indices)

    def image(self, k: int) -> np.ndarray:
        from PIL import Image
        with Image.open(self.root / "images" / image_name(int(k))) as im:
            return np.asarray(im.convert("RGB"))

    def mask(self, k: int) -> np.ndarray:
        from PIL import Image
        if not self.options.masks:
            raise DatasetError(f"{self.root} was generated without masks (option masks)")
        with Image.open(self.root / "masks" / image_name(int(k))) as im:
            return np.asarray(im)

    def scene(self, k: int):
        """Image k's scene as the generator rendered it (read back from dataset.csv)."""
        from .sampling import apply_dataset_look
        from ..csvio import read_scene
        return apply_dataset_look(read_scene(self.root / "dataset.csv", image_name(int(k))),
                                  self.options)

    def __getitem__(self, i):
        k = int(self.indices[i])
        img = torch.from_numpy(self.image(k).copy()).permute(2, 0, 1).float() / 255.0
        if self.transform is not None:
            img = self.transform(img)
        target = {name: torch.from_numpy(np.asarray(v[k])) for name, v in self.targets.items()}
        target["index"] = torch.tensor(k)
        return img, target
