"""The explain method in `sdfnet bench accuracy`: its rows per stratum and budget, the bundled
examples, and the goals of the image-to-model redesign next to what a run measured.

Times are whole ``predict_image`` calls in-process after a warm-up (reading, separating,
decomposing, the CNN's proposals, the search, the final silhouette check), batch 1, on this
machine; a budget of 0 is the proposal stage alone (every type's starts and the CNN's shapes
scored once, the best kept).
"""
from __future__ import annotations

import glob
import math
import time

EXPLAIN_STRATA = ("1 shape", "2-4 union", "2-4 with ops")
EXAMPLE_SIZE = 256


# proposer side by side at 2 s on the in-distribution strata (issue 12: keep the multi-slot
# CNN only if it wins): the default uses both, these rows one each
PROPOSER_ROWS = {"explain 2s, CNN proposals only": {"part_priors": False},
                 "explain 2s, part network only": {"cnn_seeds": False}}


def run_explain(stratum_data, budget: float, count: int, weights=None, **options):
    """(predictions, times) of the explain method on the first `count` images."""
    from .predict import predict_image
    from .. import primitives as prims
    from .explain.hyprender import warm_up
    preds, times = [], []
    warm_up(prims.DATASET_SHAPES)      # the one-type programs compile once, not in a budget
    predict_image(stratum_data["images"][0], refine_seconds=min(budget, 0.2), weights=weights)
    for i, img in enumerate(stratum_data["images"][:count]):
        t = time.perf_counter()
        scene, _ = predict_image(img, refine_seconds=budget, weights=weights, seed=i, **options)
        times.append(time.perf_counter() - t)
        preds.append(scene)
    return preds, times


def hue_error(pred, gt) -> float:
    """The largest hue difference (turns, 0..0.5) between a predicted shape and the true
    shape of nearest hue: each region's colour against the file's."""
    from .hues import hue_distance
    if not pred.shapes or not gt.shapes:
        return math.nan
    return max(min(hue_distance(p.hsv[0] * 360, g.hsv[0] * 360) for g in gt.shapes) / 360.0
               for p in pred.shapes)


def run_examples(budget: float = 2.0, weights=None) -> list[dict]:
    """Every examples/*.csv rendered at 256x256 with the default camera, explained."""
    from ..csvio import read_scenes
    from ..render import default_renderer
    from .decode import iou, silhouettes
    from .predict import predict_image
    rows = []
    r = default_renderer()
    for path in sorted(glob.glob("examples/*.csv")):
        gt = next(iter(read_scenes(path).values()))
        res = r.render(gt, EXAMPLE_SIZE, EXAMPLE_SIZE)
        t = time.perf_counter()
        scene, info = predict_image(res.colour, refine_seconds=budget, weights=weights)
        dt = time.perf_counter() - t
        truth = silhouettes([gt], EXAMPLE_SIZE, EXAMPLE_SIZE)[0]
        pred = silhouettes([scene], EXAMPLE_SIZE, EXAMPLE_SIZE)[0] if scene.shapes else truth & False
        rows.append({"example": path.split("/")[-1], "shapes": len(gt.shapes),
                     "truth": ", ".join(s.primitive.name for s in gt.shapes),
                     "predicted": ", ".join(s.primitive.name for s in scene.shapes),
                     "count": len(scene.shapes), "input_iou": iou(pred, truth),
                     "hue_error": hue_error(scene, gt), "time": dt})
    return rows


def examples_table(rows) -> str:
    lines = ["| example | file's shapes | explained as | shapes (<= file) | input-view sil IoU "
             "| worst hue error (turns) | time s |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['example']} | {r['truth']} | {r['predicted']} | {r['count']} / "
                     f"{r['shapes']} | {r['input_iou']:.3f} | {r['hue_error']:.3f} | "
                     f"{r['time']:.2f} |")
    return "\n".join(lines)


def goals(results: dict, examples: list[dict], budget_name: str) -> str:
    """The redesign's goals (issue 12), at the 2 s budget, next to what this run measured."""
    def get(stratum, key, method=budget_name):
        return results.get(stratum, {}).get(method, {}).get(key, math.nan)

    def f(v, d=3):
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{d}f}"

    def n(stratum, method=budget_name):
        return results.get(stratum, {}).get(method, {}).get("n", 0)

    over = {s: get(s, "count_over") for s in results if budget_name in results[s]}
    worst_over = max(over.values(), default=math.nan)
    ex_iou = min((r["input_iou"] for r in examples), default=math.nan)
    ex_hue = max((r["hue_error"] for r in examples), default=math.nan)
    ex_count = all(r["count"] <= r["shapes"] for r in examples) if examples else None
    bottle = next((r for r in examples if r["example"] == "bottle.csv"), None)
    proposal = results.get("1 shape", {}).get("explain 0s", {}).get("time_median", math.nan)
    rows = [
        ("1 shape: type acc >= 0.95", f"{f(get('1 shape', 'type_acc'))} (n {n('1 shape')})"),
        ("1 shape: aligned vol IoU >= 0.85", f(get("1 shape", "vol_iou_true_depth"))),
        ("1 shape: input-view sil IoU >= 0.97", f(get("1 shape", "input_iou"))),
        ("1 shape: novel-view sil IoU >= 0.85", f(get("1 shape", "novel_iou"))),
        ("2-4 union: matched type acc >= 0.85 (over the shapes the image shows)",
         f"{f(get('2-4 union', 'type_acc_shown'))} (n {n('2-4 union')}; over every shape, "
         f"hidden ones too: {f(get('2-4 union', 'type_acc'))})"),
        ("2-4 union: shown count exact >= 0.90", f(get("2-4 union", "count_shown"))),
        ("2-4 union: aligned vol IoU >= 0.75", f(get("2-4 union", "vol_iou_true_depth"))),
        ("2-4 union: input-view sil IoU >= 0.95", f(get("2-4 union", "input_iou"))),
        ("2-4 with ops: shown count exact >= 0.80",
         f"{f(get('2-4 with ops', 'count_shown'))} (n {n('2-4 with ops')})"),
        ("2-4 with ops: aligned vol IoU >= 0.65", f(get("2-4 with ops", "vol_iou_true_depth"))),
        ("2-4 with ops: input-view sil IoU >= 0.93", f(get("2-4 with ops", "input_iou"))),
        ("examples: sil IoU >= 0.95, hue within 0.03, no more shapes than the file",
         f"worst sil IoU {f(ex_iou)}, worst hue error {f(ex_hue)}, count within the file's: "
         f"{ex_count} ({len(examples)} examples)"),
        ("the bottle: two cylinders and a frustum (or cones) in its three colours",
         bottle["predicted"] if bottle else "-"),
        ("photo-like: object sil IoU >= 0.80",
         f"{f(get('photo-like', 'input_iou'))} (n {n('photo-like')})"),
        ("over-modelling: more than the shown count in <= 5% of images, every stratum",
         f"worst stratum {f(worst_over)}"),
        ("proposal stage (no refinement) <= 50 ms in-process",
         f"{f(proposal * 1000, 0)} ms median, whole predict at budget 0 (1 shape)"),
        ("--refine S never more than S + 0.3 s",
         "; ".join(f"{m}: max {v['time_max']:.2f} s" for m, v in
                   results.get("1 shape", {}).items() if m.startswith("explain ")
                   and "time_max" in v) or "-"),
    ]
    return ("| goal (issue 12) | measured |\n|---|---|\n"
            + "\n".join(f"| {g} | {m} |" for g, m in rows))


def explain_rows(d, stratum_name: str, budgets, count: int, score, summary, weights=None) -> dict:
    """Rows 'explain Ns' for a stratum: all budgets on the in-distribution strata, the 2 s
    budget (and the proposal stage) elsewhere."""
    out = {}
    chosen = budgets if stratum_name in EXPLAIN_STRATA else [b for b in budgets if b in (0, 2)]
    sub = {k: v[:count] for k, v in d.items()}
    for b in chosen:
        p, t = run_explain(d, b, count, weights)
        out[f"explain {b:g}s"] = summary(score(p, sub["scenes"], sub["images"], t))
    if stratum_name in EXPLAIN_STRATA:
        for name, options in PROPOSER_ROWS.items():
            p, t = run_explain(d, 2.0, count, weights, **options)
            out[name] = summary(score(p, sub["scenes"], sub["images"], t))
    return out
