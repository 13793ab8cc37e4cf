"""The shipped weights reach their stated accuracy on a small frozen held-out set.

Thresholds sit below what the shipped model measured on these exact scenes (see
docs/model_card.md), with margin for driver and BLAS differences.
"""
import numpy as np
import pytest

from sdfcore.learn import strata
from sdfcore.learn.model_io import DEFAULT_WEIGHTS, load_model

# (stratum, scenes, {metric: minimum mean})
# measured with the shipped weights (session 4: 96x96 input) and the hue-count decoding
# (llvmpipe, this VM) on these exact scenes: 1 shape: type 0.90, exact count 0.95, vol IoU
# 0.56, at the true depth 0.64, input-view silhouette IoU 0.78, novel-view 0.70; 2-4 with ops:
# input-view 0.68, novel-view 0.59, count of the shapes the image shows 0.81
THRESHOLDS = (
    ("1 shape", 20, {"type_acc": 0.80, "count_exact": 0.90, "vol_iou": 0.49,
                     "vol_iou_true_depth": 0.56, "input_iou": 0.70, "novel_iou": 0.62}),
    ("2-4 with ops", 16, {"input_iou": 0.60, "novel_iou": 0.52, "count_shown": 0.70}),
)


def test_shipped_weights_load_and_are_small():
    model, meta = load_model()
    assert DEFAULT_WEIGHTS.stat().st_size <= 20 * 2 ** 20
    assert model.cfg.slots >= 8 and len(model.cfg.types) == 17
    assert "train_config" in meta and model.cfg.pos_target == "centroid"


@pytest.mark.parametrize("name,count,minimum", THRESHOLDS)
def test_shipped_model_reaches_its_thresholds(gl_ctx, name, count, minimum):
    from sdfcore.learn.bench import run_cnn, score_scenes
    d = strata.build(strata.BY_NAME[name], count)
    preds, times, extra = run_cnn(d)
    rows = score_scenes(preds, d["scenes"], d["images"], times, extra)
    for metric, lo in minimum.items():
        value = float(np.nanmean([r[metric] for r in rows]))
        assert value >= lo, f"{name}: {metric} = {value:.3f} < {lo}"
