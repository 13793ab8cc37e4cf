"""Alternatives for the CNN's unsure discrete choices (a shape's type, its operation).

Gradients cannot change a primitive's type or a CSG operation, so refinement tries them: for
every shape whose chosen type (or operation) has a probability below ``UNSURE``, the CNN's next
most likely ones (up to ``TOP_K`` in all, each at least ``MIN_PROB``) become candidate shapes.
A candidate keeps the fitted shape's centroid, rotation, colour, operation and blend; its
dimensions are the slot's own normalised dims read for the new type (what the CNN would have
said had it picked that type). ``refine.refine_scene`` fits each briefly and keeps the best.
Candidates are built when they are tried, from the scene fitted so far.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import primitives as prims
from ..scene import Shape, euler_matrix

UNSURE = 0.9          # probabilities below this get alternatives (errors at >= 0.9 were 2 of 11)
TOP_K = 3             # candidates per choice including the current one (top 3 held 99% of types)
MIN_PROB = 0.03       # alternatives the CNN finds less likely than this are not worth a fit


@dataclass
class Choice:
    shape: int                    # index into the scene's shapes
    kind: str                     # "type" | "op"
    prob: float                   # the current choice's probability
    options: list                 # alternative primitive indices or Ops (not the current one)
    option_probs: list            # the CNN's probability of each option
    dims_n: tuple = ()            # the slot's normalised dims (for "type")

    def candidates(self, shape: Shape) -> list[Shape]:
        """The alternatives as shapes built from `shape` (the current, fitted one)."""
        if self.kind == "type":
            return [retype(shape, index, self.dims_n) for index in self.options]
        return [shape.copy(op=op) for op in self.options]


def retype(shape: Shape, index: int, dims_n) -> Shape:
    """`shape` as primitive `index`, same centroid, rotation and look, dims from `dims_n`."""
    from .encoding import centroid_offset, denormalise_dims
    r = euler_matrix(shape.rotation)
    centroid = np.asarray(shape.position, float) - centroid_offset(shape.index, shape.dims, r)
    dims = denormalise_dims(index, dims_n)
    pos = centroid + centroid_offset(index, dims, r)
    return shape.copy(index=index, dims=dims, position=tuple(float(v) for v in pos),
                      name=prims.get(index).name.lower())


def _ranked(probs, current: int, k: int, min_prob: float) -> list[int]:
    order = [int(i) for i in np.argsort(probs)[::-1] if probs[int(i)] >= min_prob]
    return [i for i in order if i != current][:max(0, k - 1)]


def _choice(j: int, kind: str, probs, current: int, labels, unsure: float, top_k: int,
            min_prob: float, dims_n: tuple = ()) -> Choice | None:
    """Choice `kind` of shape j when its current option (`probs` over `labels`) is unsure and
    has alternatives; else None."""
    if not probs[current] < unsure:      # (a NaN probability is not unsure)
        return None
    alts = _ranked(probs, current, top_k, min_prob)
    if not alts:
        return None
    return Choice(j, kind, float(probs[current]), [labels[i] for i in alts],
                  [float(probs[i]) for i in alts], dims_n)


def discrete_choices(scene, shape_info, types, unsure: float = UNSURE, top_k: int = TOP_K,
                     min_prob: float = MIN_PROB) -> list[Choice]:
    """The unsure choices of `scene` (shape_info aligned with its shapes), least sure first."""
    from .encoding import OPS
    out = []
    if not shape_info or not types or len(shape_info) != len(scene.shapes):
        return out
    for j, (shape, info) in enumerate(zip(scene.shapes, shape_info)):
        tp = np.asarray(info.get("type_probs", ()), float)
        if len(tp) == len(types) and shape.index in types:
            out.append(_choice(j, "type", tp, types.index(shape.index), types, unsure, top_k,
                               min_prob, tuple(info.get("dims_n") or [0.5] * 12)))
        op_p = np.asarray(info.get("op_probs", ()), float)
        if j > 0 and len(op_p) == len(OPS) and shape.op in OPS:
            out.append(_choice(j, "op", op_p, OPS.index(shape.op), OPS, unsure, top_k, min_prob))
    return sorted((c for c in out if c is not None), key=lambda c: c.prob)
