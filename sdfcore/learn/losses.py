"""Set loss: Hungarian matching of slots to ground-truth shapes, then per-field losses.

Matching cost (DETR-style): - type probability + position L1 + colour L1 - existence, plus a
slot prior ``ORDER_PRIOR * |slot - screen rank|`` (screen rank: the shape's place from left to
right in the image). Without a prior, early matchings flip between slots from step to step and
on this budget (a few thousand steps) the type head stayed at chance on multi-shape images; a
fold-order prior made slot targets that the image cannot tell apart (which union came first?)
and the net memorised them. Left-to-right is visible, and the matching still lets slots swap
when position, type and colour clearly say so. The fold order has its own head ("order").
Unmatched slots are trained to "no shape". Rotation losses respect the ground-truth type's
symmetry (``encoding.symmetry``), so a correct answer of a symmetric primitive is never
punished. Matching runs per image (scipy); the losses run on all matched pairs at once.
"""
from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from scipy.optimize import linear_sum_assignment

from .encoding import sixd_to_matrix, symmetry

WEIGHTS = {"exist": 1.0, "type": 1.0, "op": 0.5, "order": 0.5, "pos": 2.0, "rot": 1.0,
           "dims": 2.0, "rgb": 1.0, "blend": 0.5}
G_MAX = 24
ORDER_PRIOR = 1.0


def _screen_right():
    from ..scene import Camera
    return np.asarray(Camera().basis()[1], np.float32)


SCREEN_RIGHT = _screen_right()      # the training camera's screen-x axis


class SymmetryTable:
    """Per model type: kind (0 none/group, 1 axis, 2 full), axis, flip, padded group (24,3,3)."""

    def __init__(self, types):
        n = len(types)
        self.kind = torch.zeros(n, dtype=torch.long)
        self.axis = torch.zeros(n, dtype=torch.long)
        self.flip = torch.zeros(n, dtype=torch.bool)
        self.group = torch.eye(3).repeat(n, G_MAX, 1, 1)
        for i, t in enumerate(types):
            s = symmetry(t)
            if s[0] == "full":
                self.kind[i] = 2
            elif s[0] == "axis":
                self.kind[i], self.axis[i], self.flip[i] = 1, s[1], bool(s[2])
            else:
                g = np.stack(s[1])
                g = np.concatenate([g, np.repeat(g[:1], G_MAX - len(g), 0)])
                self.group[i] = torch.tensor(g, dtype=torch.float32)


_TABLES: dict = {}


def symmetry_table(types) -> SymmetryTable:
    key = tuple(types)
    if key not in _TABLES:
        _TABLES[key] = SymmetryTable(key)
    return _TABLES[key]


def rotation_loss(r_pred: torch.Tensor, r_gt: torch.Tensor, type_idx: torch.Tensor,
                  table: SymmetryTable) -> torch.Tensor:
    """(M,) rotation errors of (M,3,3) predictions modulo each ground-truth type's symmetry."""
    cand = r_gt.unsqueeze(1) @ table.group[type_idx]                       # (M, G, 3, 3)
    lg = ((r_pred.unsqueeze(1) - cand) ** 2).sum((2, 3)).min(1).values / 4.0
    ax = table.axis[type_idx]
    ar = torch.gather(r_pred, 2, ax.view(-1, 1, 1).expand(-1, 3, 1))[..., 0]
    ag = torch.gather(r_gt, 2, ax.view(-1, 1, 1).expand(-1, 3, 1))[..., 0]
    dot = (ar * ag).sum(-1)
    la = 1.0 - torch.where(table.flip[type_idx], dot.abs(), dot)
    kind = table.kind[type_idx]
    return torch.where(kind == 0, lg, torch.where(kind == 1, la, torch.zeros_like(la)))


def pack_targets(targets: list[dict]) -> dict:
    """One image's ground truth as arrays (n shapes first)."""
    n = len(targets)
    if n == 0:
        return {"n": 0}
    out = {k: np.stack([np.asarray(t[k], np.float32) for t in targets])
           for k in ("pos", "rot", "dims", "dims_mask", "rgb", "order", "blend")}
    out["type"] = np.array([t["type"] for t in targets], np.int64)
    out["op"] = np.array([t["op"] for t in targets], np.int64)
    out["screen_rank"] = np.argsort(np.argsort(out["pos"] @ SCREEN_RIGHT, kind="stable"),
                                    kind="stable").astype(np.float32)
    out["n"] = n
    return out


def match(fields: dict, packed: list[dict]) -> list[tuple[np.ndarray, np.ndarray]]:
    with torch.no_grad():
        prob = fields["type"].softmax(-1).numpy()
        pos = fields["pos"].numpy()
        rgb = fields["rgb"].numpy()
        ex = torch.sigmoid(fields["exist"]).numpy()
    out = []
    for b, t in enumerate(packed):
        if t["n"] == 0:
            out.append((np.zeros(0, int), np.zeros(0, int)))
            continue
        cost = (-prob[b][:, np.maximum(t["type"], 0)]
                + np.abs(pos[b][:, None, :] - t["pos"][None]).sum(-1)
                + 0.5 * np.abs(rgb[b][:, None, :] - t["rgb"][None]).sum(-1)
                - 0.5 * ex[b][:, None]
                + ORDER_PRIOR * np.abs(np.arange(len(pos[b]))[:, None] - t["screen_rank"][None]))
        out.append(linear_sum_assignment(cost))
    return out


def set_loss(fields: dict, packed: list[dict], types) -> tuple[torch.Tensor, dict[str, float]]:
    """Mean loss over the batch and its parts (floats, for the curves)."""
    B, K = fields["exist"].shape
    pairs = match(fields, packed)
    exist_t = torch.zeros(B, K)
    bi, si, gt = [], [], {k: [] for k in ("pos", "rot", "dims", "dims_mask", "rgb", "order",
                                           "blend", "type", "op", "first")}
    for b, ((rows, cols), t) in enumerate(zip(pairs, packed)):
        exist_t[b, rows] = 1.0
        bi += [b] * len(rows)
        si += list(rows)
        for k in ("pos", "rot", "dims", "dims_mask", "rgb", "order", "blend", "type", "op"):
            if len(rows):
                gt[k].append(t[k][cols])
        gt["first"].append(np.asarray(cols) == 0)
    parts = {"exist": F.binary_cross_entropy_with_logits(fields["exist"], exist_t)}
    if bi:
        b_idx, s_idx = torch.tensor(bi), torch.tensor(si)
        g = {k: torch.from_numpy(np.concatenate(v)) for k, v in gt.items() if v}
        sel = {k: fields[k][b_idx, s_idx] for k in ("type", "op", "order", "pos", "rot", "dims",
                                                    "rgb", "blend")}
        known = g["type"] >= 0
        if known.any():
            parts["type"] = F.cross_entropy(sel["type"][known], g["type"][known])
        not_first = ~g["first"]
        if not_first.any():    # the first shape is always a union: its op says nothing
            parts["op"] = F.cross_entropy(sel["op"][not_first], g["op"][not_first])
        parts["order"] = (sel["order"] - g["order"]).abs().mean()
        parts["pos"] = F.smooth_l1_loss(sel["pos"], g["pos"], beta=0.1)
        if known.any():
            table = symmetry_table(types)
            rp = sixd_to_matrix(sel["rot"][known])
            parts["rot"] = rotation_loss(rp, g["rot"][known], g["type"][known], table).mean()
        m = g["dims_mask"]
        if m.sum() > 0:
            parts["dims"] = ((sel["dims"] - g["dims"]).abs() * m).sum() / m.sum()
        parts["rgb"] = (sel["rgb"] - g["rgb"]).abs().mean()
        parts["blend"] = (sel["blend"] - g["blend"]).abs().mean()
    total = sum(WEIGHTS[k] * v for k, v in parts.items())
    report = {k: float(v.detach()) for k, v in parts.items()}
    report["total"] = float(total.detach())
    return total, report
