"""`sdfnet bench accuracy`: every stratum through the CNN, refinement, baselines; table + chart.

Time is per image at batch 1 after a warm-up, on this machine, for the whole ``predict_image``
(reading, separating, framing, CNN, silhouette check); the CNN forward alone is listed too.
Refinement and the optimisation baseline run on the first ``refine_scenes`` scenes of the
in-distribution strata (they cost seconds each); the NeRF on ``nerf_scenes`` scenes of
"2-4 with ops" (minutes each), with 1, 4 and 40 posed views.
"""
from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from . import strata as S

REFINE_STRATA = ("1 shape", "2-4 with ops")


def _nanmean(v):
    v = [x for x in v if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return float(np.mean(v)) if v else math.nan


def _summary(rows: list[dict]) -> dict:
    times = [r["time"] for r in rows]
    out = {"n": len(rows), "time_median": float(np.median(times)), "time_p90": float(np.percentile(times, 90))}
    for k in ("type_acc", "count_exact", "vol_iou", "chamfer_l1", "novel_iou", "input_iou", "psnr",
              "ssim", "cnn_time", "confidence", "low_confidence"):
        if any(k in r for r in rows):
            out[k] = _nanmean([r.get(k) for r in rows])
    return out


def score_scenes(preds, gts, images, times, extra=None) -> list[dict]:
    """Per-scene metrics of predictions against ground truth (images are the inputs, uint8)."""
    from .decode import iou, renders
    from .metrics import novel_view_iou, psnr, ssim, type_accuracy, volume_metrics
    n = len(preds)
    res = images.shape[1]
    pc, pm = renders(preds, res, res) if n else (None, None)
    gc, gm = renders(gts, res, res) if n else (None, None)
    novel = novel_view_iou(preds, gts)
    rows = []
    for i in range(n):
        r = {"time": times[i], "type_acc": type_accuracy(preds[i], gts[i]),
             "count_exact": float(len(preds[i].shapes) == len(gts[i].shapes)),
             "novel_iou": novel[i], "input_iou": iou(pm[i], gm[i]) if preds[i].shapes else 0.0,
             "psnr": S_psnr(pc[i], gc[i], psnr), "ssim": ssim(pc[i], gc[i])}
        r.update(volume_metrics(preds[i], gts[i]))
        if extra:
            r.update(extra[i])
        rows.append(r)
    return rows


def S_psnr(a, b, fn):
    return fn(a, b)


def run_cnn(stratum_data, weights=None, max_shapes=None):
    from .predict import predict_image
    preds, times, extra = [], [], []
    predict_image(stratum_data["images"][0], weights=weights)          # warm-up
    for img in stratum_data["images"]:
        t = time.perf_counter()
        scene, info = predict_image(img, weights=weights, max_shapes=max_shapes)
        times.append(time.perf_counter() - t)
        preds.append(scene)
        extra.append({"cnn_time": info["timings"].get("cnn", math.nan),
                      "confidence": info["confidence"], "low_confidence": float(info["low_confidence"])})
    return preds, times, extra


def run_refined(stratum_data, budget, count, weights=None):
    from .predict import predict_image
    preds, times = [], []
    for img in stratum_data["images"][:count]:
        t = time.perf_counter()
        scene, _ = predict_image(img, weights=weights, refine_seconds=budget)
        times.append(time.perf_counter() - t)
        preds.append(scene)
    return preds, times


def run_scratch(stratum_data, budget, count, restarts=4):
    from .predict import prepare
    from .refine import optimise_from_scratch
    from .decode import dataset_look
    from ..scene import Scene
    preds, times = [], []
    for k, img in enumerate(stratum_data["images"][:count]):
        t = time.perf_counter()
        prep = prepare(img.astype(np.float32) / 255.0, None)
        if isinstance(prep, str):
            preds.append(Scene())
        else:
            crop, cmask, window, _d, mask, _m = prep
            cam = dataset_look(Scene()).camera
            sc, _ = optimise_from_scratch(crop, cmask, window, mask.shape, cam,
                                          stratum_data["scenes"][k].light.direction, budget,
                                          restarts=restarts, seed=k)
            preds.append(sc)
        times.append(time.perf_counter() - t)
    return preds, times


def _fmt(v, digits=3):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return f"{v:.{digits}f}"


COLUMNS = (("type_acc", "type acc"), ("count_exact", "exact count"), ("vol_iou", "vol IoU"),
           ("novel_iou", "novel-view sil IoU"), ("input_iou", "input-view sil IoU"),
           ("chamfer_l1", "Chamfer-L1"), ("psnr", "PSNR dB"), ("ssim", "SSIM"),
           ("time_median", "time median s"), ("time_p90", "time p90 s"))


def table(results: dict) -> str:
    lines = []
    for stratum, methods in results.items():
        lines.append(f"\n### {stratum}\n")
        lines.append("| method | n | " + " | ".join(c[1] for c in COLUMNS) + " |")
        lines.append("|---|---|" + "---|" * len(COLUMNS))
        for method, s in methods.items():
            lines.append(f"| {method} | {s['n']} | " + " | ".join(
                _fmt(s.get(k), 4 if k.startswith("time") else (1 if k == "psnr" else 3))
                for k, _ in COLUMNS) + " |")
    return "\n".join(lines)


def chart(results: dict, path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..io_utils import atomic_path
    names = [n for n in ("1 shape", "2-4 with ops") if n in results]
    fig, axes = plt.subplots(1, max(1, len(names)), figsize=(6.5 * max(1, len(names)), 4.6), squeeze=False)
    markers = {"CNN": "o", "CNN + refine": "s", "optimise from scratch": "^", "NeRF": "D"}
    for ax, name in zip(axes[0], names):
        for method, s in results[name].items():
            family = next((f for f in markers if method.startswith(f)), "CNN")
            if family == "CNN" and method != "CNN":
                family = "CNN + refine" if "refine" in method else family
            for metric, fill in (("vol_iou", True), ("novel_iou", False)):
                if metric not in s or math.isnan(s[metric]):
                    continue
                ax.scatter(s["time_median"], s[metric], marker=markers[family], s=55,
                           facecolors=None if fill else "none",
                           edgecolors="C%d" % list(markers).index(family),
                           c="C%d" % list(markers).index(family) if fill else None)
                if fill:
                    ax.annotate(method, (s["time_median"], s[metric]), fontsize=7,
                                xytext=(4, 4), textcoords="offset points")
        ax.set_xscale("log")
        ax.set_xlabel("time per image, s (log; median, batch 1, 2-core CPU)")
        ax.set_ylabel("accuracy: volumetric IoU (filled), novel-view silhouette IoU (hollow)")
        ax.set_ylim(0, 1)
        ax.set_title(f"held-out: {name}")
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


def machine() -> str:
    import os
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs visible, "
            f"Python {platform.python_version()}, torch threads <= 2; GL: llvmpipe (EGL)")


def run_accuracy_bench(per_stratum=60, strata=None, budgets=(0.5, 2.0), refine_scenes=12,
                       nerf_scenes=3, out_dir="docs", weights=None, progress=None, cancel=None):
    import torch
    from ..jobs import check, no_progress
    progress = progress or no_progress
    torch.set_num_threads(1)     # 2 shared cores: one thread is faster than two contending
    chosen = [s for s in S.STRATA if strata is None or s.name in strata]
    unknown = set(strata or ()) - {s.name for s in S.STRATA}
    if unknown:
        raise ValueError(f"unknown strata {sorted(unknown)}; known: {[s.name for s in S.STRATA]}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results, t0 = {}, time.time()
    for si, st in enumerate(chosen):
        check(cancel)
        progress(si / len(chosen), f"{st.name}: rendering")
        d = S.build(st, per_stratum, cancel=cancel)
        res = {}
        progress(si / len(chosen), f"{st.name}: CNN")
        preds, times, extra = run_cnn(d, weights)
        res["CNN"] = _summary(score_scenes(preds, d["scenes"], d["images"], times, extra))
        if st.name in REFINE_STRATA and refine_scenes > 0:
            sub = {k: v[:refine_scenes] for k, v in d.items()}
            res[f"CNN (same {refine_scenes} scenes)"] = _summary(score_scenes(
                preds[:refine_scenes], sub["scenes"], sub["images"], times[:refine_scenes]))
            for b in budgets:
                progress(si / len(chosen), f"{st.name}: refine {b}s")
                p, t = run_refined(d, b, refine_scenes, weights)
                res[f"CNN + refine {b:g}s"] = _summary(score_scenes(p, sub["scenes"], sub["images"], t))
            b = max(budgets)
            progress(si / len(chosen), f"{st.name}: optimise from scratch")
            p, t = run_scratch(d, b, refine_scenes)
            res[f"optimise from scratch {b:g}s (best of 4)"] = _summary(
                score_scenes(p, sub["scenes"], sub["images"], t))
        if st.name == "2-4 with ops" and nerf_scenes > 0:
            from .nerf import nerf_rows
            progress(si / len(chosen), f"{st.name}: NeRF")
            for views, row in nerf_rows(d["scenes"][:nerf_scenes], (1, 4, 40)).items():
                res[f"NeRF {views} views"] = row
        results[st.name] = res
        (out / "accuracy.json").write_text(json.dumps({"machine": machine(), "results": results,
                                                       "per_stratum": per_stratum}, indent=1))
    chart(results, out / "accuracy_chart.png")
    text = (f"Machine: {machine()}. Bench wall time {time.time() - t0:.0f} s.\n" + table(results))
    (out / "accuracy_tables.md").write_text(text + "\n")
    progress(1.0, "done")
    print(text)
    return results
