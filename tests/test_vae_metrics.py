"""The disentanglement scores on latents built by hand: the true factors, rotations of them
and noise (sdfcore.vae.metrics; no model, no rendering)."""
import numpy as np

from sdfcore.vae.metrics import factor_vae_score, mig

SHAPE = (3, 6, 5, 4, 6)          # a small factor grid: 2,160 points


def factors():
    n = int(np.prod(SHAPE))
    return np.stack(np.unravel_index(np.arange(n), SHAPE), -1).astype(float)


def standardised():
    f = factors()
    return (f - f.mean(0)) / f.std(0)


def test_true_factors_score_one_with_the_full_protocol():
    f = factors()
    codes = np.concatenate([f, np.zeros((len(f), 5))], 1)      # 5 collapsed latents
    fv = factor_vae_score(codes, SHAPE)                         # 10,000 / 5,000 votes, batch 64
    assert fv["score"] == 1.0 and fv["train_accuracy"] == 1.0
    assert fv["active"] == [True] * 5 + [False] * 5
    assert fv["labels"] == [0, 1, 2, 3, 4, -1, -1, -1, -1, -1]
    # the normalised variance is 0 where the fixed factor is the latent, ~1 elsewhere
    nv = np.asarray(fv["normvar"])[:, :5]
    assert np.allclose(np.diag(nv), 0) and (nv[~np.eye(5, dtype=bool)] > 0.7).all()
    assert mig(codes, SHAPE, samples=None)["mig"] == 1.0       # the whole grid: exact
    assert mig(codes, SHAPE)["mig"] > 0.97                     # 10,000 samples: a small bias


def test_a_rotation_scores_well_below():
    std = standardised()
    fvs, migs = [], []
    for seed in range(6):
        q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(5, 5)))
        fvs.append(factor_vae_score(std @ q, SHAPE, train_votes=2000, eval_votes=1000)["score"])
        migs.append(mig(std @ q, SHAPE)["mig"])
    # MIG sees every rotation; the FactorVAE metric only those that move a factor's largest
    # component off its own latent (its majority vote forgives the rest)
    assert max(migs) < 0.45 and np.median(migs) < 0.3
    assert np.mean(fvs) < 0.92 and min(fvs) < 0.85
    # a rotation that spreads four factors evenly over four latents defeats both
    h = np.array([[1, 1, 1, 1], [1, -1, 1, -1], [1, 1, -1, -1], [1, -1, -1, 1]]) / 2.0
    even = np.eye(5)
    even[:4, :4] = h
    assert factor_vae_score(std @ even, SHAPE, train_votes=2000, eval_votes=1000)["score"] < 0.6
    assert mig(std @ even, SHAPE)["mig"] < 0.25


def test_noise_scores_near_chance():
    noise = np.random.default_rng(3).normal(size=(int(np.prod(SHAPE)), 10))
    fv = factor_vae_score(noise, SHAPE, train_votes=2000, eval_votes=1000)["score"]
    assert 0.12 < fv < 0.32                                    # 1 / 5 factors = 0.2
    assert mig(noise, SHAPE)["mig"] < 0.03


def test_all_collapsed_scores_zero():
    codes = np.zeros((int(np.prod(SHAPE)), 10))
    assert factor_vae_score(codes, SHAPE)["score"] == 0.0
