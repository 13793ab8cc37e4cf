"""FactorVAE training on a tiny factor grid: the permutations, the loss going down, a saved
run that loads (safetensors; the checkpoint with weights_only=True), resumes and scores."""
import json

import numpy as np
import pytest
import torch

from sdfcore.vae.losses import permute_dims, variant
from sdfcore.vae.train import TrainConfig, train

TINY = dict(data_types=[13, 0], data_levels=[2, 2, 2, 3], batch=16, lr=1e-3,
            model={"channels": [8, 8, 16, 16], "hidden": 32, "disc_units": 64, "disc_layers": 2},
            log_every=5, checkpoint_every=20)        # a narrow model: the loop is under test


def test_all_permutes_every_dimension_and_one_exactly_one():
    z = torch.arange(80, dtype=torch.float32).reshape(8, 10)     # every entry distinct
    for seed in range(5):
        g = torch.Generator().manual_seed(seed)
        zp, dims = permute_dims(z, "all", g)
        assert dims == list(range(10))
        assert all(sorted(zp[:, j].tolist()) == z[:, j].tolist() for j in range(10))
        assert all(not torch.equal(zp[:, j], z[:, j]) for j in range(10))
        zo, (j,) = permute_dims(z, "one", g)
        changed = [k for k in range(10) if not torch.equal(zo[:, k], z[:, k])]
        assert changed == [j]
        assert sorted(zo[:, j].tolist()) == z[:, j].tolist()
    with pytest.raises(ValueError, match="permutation"):
        permute_dims(z, "two")
    assert variant("one").permute == "one" and variant("beta").beta == 4.0
    with pytest.raises(ValueError, match="no discriminator"):
        variant("vae", gamma=10)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("vae") / "run"
    res = train(TrainConfig(variant="one", steps=40, **TINY), run, figures=False)
    return run, res


def test_a_few_dozen_steps_lower_the_loss(tiny_run):
    run, res = tiny_run
    c = json.loads((run / "curves.json").read_text())
    assert c["step"] == [5, 10, 15, 20, 25, 30, 35, 40]
    assert np.mean(c["loss"][-2:]) < 0.9 * np.mean(c["loss"][:2])
    assert np.mean(c["recon"][-2:]) < np.mean(c["recon"][:2])
    assert all(0.0 <= a <= 1.0 for a in c["disc_acc"]) and any(c["tc"])
    assert res["steps"] == 40 and res["cpu_seconds"] > 0


def test_saved_run_loads_resumes_and_scores(tiny_run, capsys):
    run, _ = tiny_run
    from sdfcore.vae.runs import load_vae, read_checkpoint
    vae, meta = load_vae(run)                                  # model.safetensors
    assert meta["train_config"]["variant"] == "one" and meta["step"] == 40
    ck = read_checkpoint(run / "checkpoint.pt")                # torch.load(weights_only=True)
    assert ck["step"] == 40 and "disc" in ck
    x = torch.rand(2, 3, 64, 64)
    assert vae.image(vae.encode(x)[0]).shape == (2, 3, 64, 64)
    # resuming continues from the checkpoint, not from step 0
    res = train(TrainConfig(variant="one", steps=45, **TINY), run, figures=False)
    assert res["steps"] == 45 and json.loads((run / "curves.json").read_text())["step"][-1] == 45
    with pytest.raises(ValueError, match="other settings"):
        train(TrainConfig(variant="all", steps=50, **TINY), run, figures=False)
    from sdfcore.cli import main
    assert main(["vae", "score", str(run), "--json"]) == 0
    scores = json.loads(capsys.readouterr().out)
    assert 0.0 <= scores["factorvae"] <= 1.0 and 0.0 <= scores["mig"] <= 1.0
    assert scores["grid"] == [2, 2, 2, 2, 3] and len(scores["labels"]) == 10
    assert 0.0 < scores["recon_mse"] < 0.2 and "disc_acc_final" in scores
    assert (run / "scores.json").exists()
