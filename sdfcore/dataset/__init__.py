"""Dataset generation (paper 2's tool): sampling, presets, batched rendering, shards, Ray.

    from sdfcore.dataset import DatasetOptions, generate, SceneDataset
    manifest = generate(DatasetOptions(size=1000, seed=7), "out/ds")
    ds = SceneDataset("out/ds")          # torch Dataset: (image (3, H, W), targets)

Heavy modules (moderngl through the renderer, torch for ``SceneDataset``) load when used.
"""
from .batch_render import render_batch
from .generator import DatasetError, finalize, generate, load_options, parse_shard
from .options import LIGHTING, OPTION_HELP, PRESETS, DatasetOptions, preset_options
from .preview import dataset_grid, grid, preview_images
from .sampling import image_name, sample_scene

__all__ = ["DatasetOptions", "preset_options", "PRESETS", "LIGHTING", "OPTION_HELP", "sample_scene",
           "image_name", "render_batch", "generate", "finalize", "load_options", "parse_shard",
           "DatasetError", "SceneDataset", "FactorGrid", "FACTOR_NAMES", "preview_images",
           "grid", "dataset_grid"]


def __getattr__(name):
    # torch loads on first use of SceneDataset, not on `import sdfcore.dataset`
    if name == "SceneDataset":
        from .torch_dataset import SceneDataset
        return SceneDataset
    if name in ("FactorGrid", "FACTOR_NAMES"):
        from . import factors
        return getattr(factors, name)
    raise AttributeError(f"module 'sdfcore.dataset' has no attribute {name!r}")
