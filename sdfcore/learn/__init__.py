"""Image to scene: the CNN, its training, prediction, refinement, baselines and the accuracy bench.

Modules import torch inside functions where the CLI imports them, so `sdfnet --help` stays fast.
"""
