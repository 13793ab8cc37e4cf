"""FactorVAE on the generated shapes (paper 2's experiment): model, losses, training, scores.

    sdfnet vae train --variant all|one|beta|vae --out RUN     # resumable
    sdfnet vae score RUN --json                               # FactorVAE metric, MIG, recon
    sdfnet vae traverse RUN -o FIG.png                        # latent traversals
    sdfnet bench vae                                          # docs/vae.md's table, figures

Modules: model (networks), losses (objective, permutations, variants), data (images from
sdfcore.dataset, cached), train (loop, checkpoints), metrics (scores on any codes), score
(a model or run on the grid), figures, runs (files on disk), bench, cli. torch loads only
with the modules that need it; importing this package costs nothing.
"""
