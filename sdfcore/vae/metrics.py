"""Disentanglement scores of a representation on a factor grid: the FactorVAE metric and MIG.

Both take ``codes`` (N, D): the representation of every grid point, in the grid's order
(``FactorGrid``: image k is ``numpy.unravel_index(k, shape)``), so a fixed-factor batch is a
lookup. A VAE's representation is its encoder's mean (disentanglement_lib's choice); encoding
the grid once costs ~30 s here, where encoding every vote's batch would cost 15,000 batches.

FactorVAE metric (Kim and Mnih 2018; disentanglement_lib's protocol): global variances from
10,000 random points; dimensions with a standard deviation below 0.05 are inactive (the
study's ``prune_dims.threshold``). Each vote: a factor k and a value drawn uniformly, a batch
of 64 points with factor k at that value and the others uniform, the codes divided by their
global standard deviation, and the active dimension of least variance votes for k. A
majority-vote classifier (each dimension predicts the factor it got most votes for) is fitted
on 10,000 votes; the score is its accuracy on 5,000 fresh votes.

MIG (Chen et al. 2018; disentanglement_lib): 10,000 random points, each code dimension cut
into 20 equal-width bins over its range, I(z_j; v_k) from the counts; per factor the gap
between the largest and second-largest I over dimensions, divided by H(v_k); averaged.
"""
from __future__ import annotations

import numpy as np

BATCH = 64
TRAIN_VOTES = 10_000
EVAL_VOTES = 5_000
VARIANCE_SAMPLES = 10_000
PRUNE_STD = 0.05
MIG_SAMPLES = 10_000
MIG_BINS = 20


def _factors(shape, ks) -> np.ndarray:
    return np.stack(np.unravel_index(ks, shape), axis=-1)


def _votes(codes, shape, rng, count, batch, global_var, active):
    """(votes (F, D), normalised variance sums (F, D), batches per factor (F,))."""
    nf = len(shape)
    k = rng.integers(nf, size=count)
    fac = np.stack([rng.integers(0, n, (count, batch)) for n in shape], axis=-1)
    value = np.array([rng.integers(shape[f]) for f in k])
    fac[np.arange(count), :, k] = value[:, None]
    z = codes[np.ravel_multi_index(tuple(np.moveaxis(fac, -1, 0)), shape)]   # (count, batch, D)
    normvar = z.var(axis=1, ddof=1) / global_var                               # (count, D)
    masked = np.where(active[None, :], normvar, np.inf)
    winner = masked.argmin(axis=1)
    votes = np.zeros((nf, codes.shape[1]), np.int64)
    np.add.at(votes, (k, winner), 1)
    nv = np.zeros((nf, codes.shape[1]))
    np.add.at(nv, k, normvar)
    return votes, nv, np.bincount(k, minlength=nf)


def factor_vae_score(codes, shape, seed: int = 0, batch: int = BATCH,
                     train_votes: int = TRAIN_VOTES, eval_votes: int = EVAL_VOTES,
                     variance_samples: int = VARIANCE_SAMPLES, prune: float = PRUNE_STD) -> dict:
    """{"score": eval accuracy, "train_accuracy", "active", "votes", "labels", "normvar"}.

    ``labels[j]``: the factor index dimension j predicts (-1: inactive or never voted);
    ``normvar[k][j]``: mean normalised variance of dimension j in batches with factor k fixed
    (low: j follows k), the matrix of the heat map.
    """
    codes = np.asarray(codes, np.float64)
    shape = tuple(int(n) for n in shape)
    if codes.shape[0] != int(np.prod(shape)):
        raise ValueError(f"codes hold {codes.shape[0]} points; the grid {shape} has "
                         f"{int(np.prod(shape))}")
    rng = np.random.default_rng(seed)
    sample = codes[rng.integers(len(codes), size=variance_samples)]
    global_var = sample.var(axis=0, ddof=1)
    active = np.sqrt(global_var) >= prune
    d = codes.shape[1]
    if not active.any():
        return {"score": 0.0, "train_accuracy": 0.0, "active": [False] * d,
                "votes": np.zeros((len(shape), d), int).tolist(), "labels": [-1] * d,
                "normvar": np.ones((len(shape), d)).tolist()}
    safe_var = np.where(active, global_var, 1.0)
    tv, nv, counts = _votes(codes, shape, rng, train_votes, batch, safe_var, active)
    ev, _, _ = _votes(codes, shape, rng, eval_votes, batch, safe_var, active)
    classifier = tv.argmax(axis=0)
    dims = np.arange(d)
    labels = np.where(active & (tv.sum(axis=0) > 0), classifier, -1)
    return {"score": float(ev[classifier, dims].sum() / ev.sum()),
            "train_accuracy": float(tv[classifier, dims].sum() / tv.sum()),
            "active": active.tolist(), "votes": tv.tolist(), "labels": labels.tolist(),
            "normvar": (nv / np.maximum(counts, 1)[:, None]).tolist()}


def _discretise(z: np.ndarray, bins: int) -> np.ndarray:
    """Each column cut into `bins` equal-width bins over its range (np.histogram's edges)."""
    out = np.empty(z.shape, np.int64)
    for j in range(z.shape[1]):
        edges = np.histogram(z[:, j], bins)[1]
        out[:, j] = np.digitize(z[:, j], edges[:-1])
    return out


def _mutual_info(a: np.ndarray, b: np.ndarray) -> float:
    """I(a; b) in nats from the joint counts of two integer arrays."""
    _, ai = np.unique(a, return_inverse=True)
    _, bi = np.unique(b, return_inverse=True)
    joint = np.zeros((ai.max() + 1, bi.max() + 1))
    np.add.at(joint, (ai, bi), 1)
    p = joint / joint.sum()
    pa, pb = p.sum(1, keepdims=True), p.sum(0, keepdims=True)
    nz = p > 0
    return float((p[nz] * np.log(p[nz] / (pa @ pb)[nz])).sum())


def mig(codes, shape, seed: int = 0, samples: int | None = MIG_SAMPLES,
        bins: int = MIG_BINS) -> dict:
    """{"mig", "per_factor" gaps, "mi" (D, F) matrix, "entropy" (F,)}; samples None: the
    whole grid (exact independence of the factors: no estimation bias)."""
    codes = np.asarray(codes, np.float64)
    shape = tuple(int(n) for n in shape)
    rng = np.random.default_rng(seed)
    ks = np.arange(len(codes)) if samples is None else rng.integers(len(codes), size=samples)
    z, y = _discretise(codes[ks], bins), _factors(shape, ks)
    mi = np.array([[_mutual_info(z[:, j], y[:, k]) for k in range(len(shape))]
                   for j in range(z.shape[1])])
    h = np.array([_mutual_info(y[:, k], y[:, k]) for k in range(len(shape))])
    top = np.sort(mi, axis=0)[::-1]
    second = top[1] if len(top) > 1 else np.zeros_like(top[0])
    gaps = np.where(h > 0, (top[0] - second) / np.where(h > 0, h, 1.0), 0.0)
    return {"mig": float(gaps.mean()), "per_factor": gaps.tolist(), "mi": mi.tolist(),
            "entropy": h.tolist()}


def encode_codes(vae, images, batch: int = 512, progress=None, cancel=None) -> np.ndarray:
    """The encoder's means (N, latent) of uint8 images (N, H, W, 3)."""
    import torch

    from ..jobs import check
    out = []
    vae.eval()
    with torch.no_grad():
        for start in range(0, len(images), batch):
            check(cancel)
            x = torch.from_numpy(images[start:start + batch]).permute(0, 3, 1, 2).float() / 255
            out.append(vae.encode(x)[0].numpy())
            if progress:
                progress(min(1.0, (start + batch) / len(images)), "encoding the grid")
    return np.concatenate(out).astype(np.float64)
