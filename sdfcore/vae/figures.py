"""Figures of a VAE run: training curves, latent traversals, the normalised-variance heat map.

The traversal is the paper's Figure 6 for every latent: for each input image, its code (the
encoder's mean) with one latent set to each of ``values`` (-2 to +2) in turn, decoded; one row
per latent, labelled with the factor it follows (from the score), one block per image.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..dataset.factors import FACTOR_NAMES

TRAVERSE_VALUES = tuple(np.linspace(-2.0, 2.0, 9).round(2))


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_curves(runs: dict, path, smooth: int = 10) -> None:
    """runs: {name: curves dict (step, recon, kl, tc, disc_acc ...)}; a 2x2 panel PNG."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    panels = (("recon", "reconstruction (nats / image)"), ("kl", "KL (nats)"),
              ("tc", "TC estimate (discriminator)"), ("disc_acc", "discriminator accuracy"))
    colour = {name: f"C{i % 10}" for i, name in enumerate(runs)}   # one per run in every panel
    for ax, (key, title) in zip(axes.flat, panels):
        for name, c in runs.items():
            if not c.get(key) or (key in ("tc", "disc_acc") and not any(c[key])):
                continue
            y = np.asarray(c[key], float)
            if len(y) > smooth:
                y = np.convolve(y, np.ones(smooth) / smooth, mode="valid")
            ax.plot(np.asarray(c["step"])[-len(y):], y, label=name, lw=1.2, color=colour[name])
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
        if key == "recon":
            ax.set_yscale("log")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


def latent_label(labels, j: int) -> str:
    if labels is None or j >= len(labels) or labels[j] is None or labels[j] < 0:
        return "inactive" if labels is not None else ""
    return FACTOR_NAMES[labels[j]]


def traversal(vae, images: np.ndarray, values=TRAVERSE_VALUES) -> np.ndarray:
    """uint8 (n_images, latent, len(values), H, W, 3): each latent of each image traversed."""
    import torch
    x = torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        mu = vae.encode(x)[0]
        d = mu.shape[1]
        z = mu[:, None, None, :].repeat(1, d, len(values), 1)
        for j in range(d):
            z[:, j, :, j] = torch.tensor(values, dtype=z.dtype)
        out = vae.image(z.reshape(-1, d))
    out = (out.permute(0, 2, 3, 1).numpy() * 255).round().clip(0, 255).astype(np.uint8)
    return out.reshape(len(images), d, len(values), *out.shape[1:])


def traversal_figure(vae, images: np.ndarray, path, labels=None, values=TRAVERSE_VALUES,
                     title: str = "", scale: int = 1) -> None:
    """The traversal grid as one PNG: per image a block with the input above its rows."""
    from PIL import Image, ImageDraw
    t = traversal(vae, images, values)
    n, d, v, h, w, _ = t.shape
    label_w, gap, top = 84, 10, 18 + h + 4
    block_w = v * w
    width = label_w + n * block_w + (n - 1) * gap
    height = top + d * h + 16
    canvas = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(canvas)
    draw.text((4, 2), title or f"latent traversals, {values[0]:+.0f} .. {values[-1]:+.0f}",
              fill=(0, 0, 0))
    for i in range(n):
        x0 = label_w + i * (block_w + gap)
        canvas.paste(Image.fromarray(images[i]), (x0 + (block_w - w) // 2, 18))
        for j in range(d):
            for c in range(v):
                canvas.paste(Image.fromarray(t[i, j, c]), (x0 + c * w, top + j * h))
    for j in range(d):
        draw.text((4, top + j * h + h // 2 - 6), f"z{j} {latent_label(labels, j)}", fill=(0, 0, 0))
    for c in range(v):
        for i in range(n):
            x0 = label_w + i * (block_w + gap) + c * w
            draw.text((x0 + w // 2 - 10, top + d * h + 2), f"{values[c]:+.1f}", fill=(90, 90, 90))
    if scale != 1:
        canvas = canvas.resize((width * scale, height * scale), Image.NEAREST)
    # 256 colours: decoded images are noisy and a full-colour PNG of one grid is ~1.7 MB; the
    # palette keeps every shape and hue readable at ~0.45 MB (the figures live in git)
    canvas.quantize(256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        path, optimize=True)


def heatmap(normvar, path, title: str = "", factor_names=FACTOR_NAMES) -> None:
    """The mean normalised variance per (factor held fixed, latent): dark = follows."""
    plt = _plt()
    m = np.asarray(normvar, float)
    fig, ax = plt.subplots(figsize=(1.0 + 0.55 * m.shape[1], 0.9 + 0.5 * m.shape[0]))
    im = ax.imshow(m, cmap="viridis", vmin=0, vmax=max(1.0, float(np.nanmax(m))))
    ax.set_yticks(range(m.shape[0]), factor_names[:m.shape[0]])
    ax.set_xticks(range(m.shape[1]), [f"z{j}" for j in range(m.shape[1])])
    for (r, c), val in np.ndenumerate(m):
        ax.text(c, r, f"{val:.2f}", ha="center", va="center", fontsize=7,
                color="white" if val < 0.5 else "black")
    ax.set_title(title or "normalised variance with the factor fixed (low: the latent follows it)",
                 fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.03)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_grid(images: np.ndarray, path, cols: int = 8) -> None:
    from PIL import Image
    n = len(images)
    rows = (n + cols - 1) // cols
    h, w = images.shape[1:3]
    out = np.full((rows * h, cols * w, 3), 255, np.uint8)
    for i, im in enumerate(images):
        out[(i // cols) * h:(i // cols + 1) * h, (i % cols) * w:(i % cols + 1) * w] = im
    Image.fromarray(out).save(Path(path))
