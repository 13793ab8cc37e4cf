"""Dataset generation (paper 2's tool): sampling, presets, batched rendering, shards, Ray.

    from sdfcore.dataset import DatasetOptions, generate, SceneDataset
    manifest = generate(DatasetOptions(size=1000, seed=7), "out/ds")
    ds = SceneDataset("out/ds")          # torch Dataset: (image (3, H, W), targets)

Heavy modules (moderngl through the renderer, torch for ``SceneDataset``) load when used.
"""
__all__ = ["DatasetOptions", "preset_options", "PRESETS", "LIGHTING", "OPTION_HELP", "sample_scene",
           "image_name", "render_batch", "generate", "finalize", "load_options", "parse_shard",
           "DatasetError", "SceneDataset", "FactorGrid", "FACTOR_NAMES", "preview_images",
           "grid", "dataset_grid"]

# Where each name lives. They load on first use (PEP 562), so `import sdfcore.dataset` - which
# every `sdfnet` start does for its subcommand - costs nothing: numpy, the GLSL codegen,
# moderngl and torch come only with the functions that need them.
_HOME = {
    "render_batch": "batch_render",
    "DatasetError": "generator", "finalize": "generator", "generate": "generator",
    "load_options": "generator", "parse_shard": "generator",
    "LIGHTING": "options", "OPTION_HELP": "options", "PRESETS": "options",
    "DatasetOptions": "options", "preset_options": "options",
    "dataset_grid": "preview", "grid": "preview", "preview_images": "preview",
    "image_name": "sampling", "sample_scene": "sampling",
    "SceneDataset": "torch_dataset", "FactorGrid": "factors", "FACTOR_NAMES": "factors",
}


def __getattr__(name):
    if name not in _HOME:
        raise AttributeError(f"module 'sdfcore.dataset' has no attribute {name!r}")
    import importlib
    return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
