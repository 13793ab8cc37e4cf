"""A shape hypothesis in the camera's terms, and how it becomes a Shape.

The search moves what the image constrains: where the shape's centroid lies on the image
(tangent coordinates tx, ty of the ray through it), how far along the view it is (depth z,
weakly constrained: scaling a scene about the camera leaves its image unchanged), its rotation
(a unit quaternion) and the primitive's sampled slots in world units. Slots without a generator
range keep their defaults, as the generator does.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ... import primitives as prims
from ...dataset.sampling import centred_position, quaternion_matrix
from ...scene import Camera, Op, Scene, Shape, euler_from_matrix


def free_slots(index: int) -> list:
    """The slots the search moves: those the generator samples over a range."""
    return [s for s in prims.get(index).slots if s.gen is not None and s.gen[0] != s.gen[1]]


def random_quaternion(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def small_rotation(rng, sigma: float) -> np.ndarray:
    """A rotation by a Gaussian angle-axis vector of std `sigma` radians, as a quaternion."""
    w = rng.normal(0.0, sigma, 3)
    a = float(np.linalg.norm(w))
    if a < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * w / a])


def matrix_quaternion(r: np.ndarray) -> np.ndarray:
    """A unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    t = np.trace(r)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
        q = [0.0] * 4
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.asarray(q, float)
    return q / np.linalg.norm(q)


@dataclass(eq=False)
class ShapeHyp:
    index: int                    # primitive
    tx: float                     # centroid's ray, tangent units on the camera's right / up
    ty: float
    z: float                      # centroid's depth along the camera's forward axis
    q: np.ndarray                 # rotation, unit quaternion (w, x, y, z)
    dims: np.ndarray              # the free slots' values, in free_slots order
    region: int = 1               # the decomposition region it explains (its colour)
    op: Op = Op.UNION

    def copy(self, **kw) -> "ShapeHyp":
        kw.setdefault("q", self.q.copy())
        kw.setdefault("dims", self.dims.copy())
        return replace(self, **kw)

    @property
    def n_params(self) -> int:
        """What describing it costs: type, operation, 3 position, 3 rotation, the free slots."""
        return 8 + len(self.dims)

    def shape(self, camera: Camera, hsv, basis=None) -> Shape:
        p = prims.get(self.index)
        dims = p.defaults()
        for s, v in zip(free_slots(self.index), self.dims):
            dims[s.index] = float(np.clip(v, s.lo, s.hi))
        f, r, u = basis if basis is not None else camera.basis()
        centre = np.asarray(camera.position, float) + self.z * (f + self.tx * r + self.ty * u)
        rot = tuple(round(a, 3) for a in euler_from_matrix(quaternion_matrix(self.q)))
        return Shape(index=self.index, op=self.op, rotation=rot, dims=tuple(dims), hsv=tuple(hsv),
                     position=centred_position(p, dims, rot, centre))


def from_shape(shape: Shape, camera: Camera, region: int = 1) -> ShapeHyp:
    """The hypothesis of an existing shape (e.g. the CNN's), centroid by the generator's rule."""
    from ...dataset.sampling import centroid
    c = centroid(shape.index, shape.position, shape.rotation, shape.dims)
    f, r, u = camera.basis()
    rel = c - np.asarray(camera.position, float)
    z = float(rel @ f)
    z = max(z, 0.5)
    dims = np.array([shape.dims[s.index] for s in free_slots(shape.index)], float)
    return ShapeHyp(shape.index, float(rel @ r) / z, float(rel @ u) / z, z,
                    matrix_quaternion(shape.rotation_matrix()), dims, region, Op(int(shape.op)))


def sized_dims(index: int, radius: float) -> np.ndarray:
    """Mid-range free slots with the lengths scaled so the shape's mean projected radius
    (Cauchy: a convex body's mean shadow is a quarter of its surface; a primitive fills about
    0.6 of its box's) is `radius` world units."""
    p = prims.get(index)
    slots = free_slots(index)
    dims = p.defaults()
    for s in slots:
        dims[s.index] = 0.5 * (s.gen[0] + s.gen[1])
    lo, hi = (np.asarray(v, float) for v in p.bounds(dims))
    e = np.maximum((hi - lo) / 2, 1e-3)
    box_area = 2 * (e[0] * e[1] + e[1] * e[2] + e[2] * e[0])
    r0 = math.sqrt(0.6 * box_area * 4 / 4 / math.pi)
    k = radius / max(r0, 1e-6)
    out = []
    for s in slots:
        v = dims[s.index] * (k if s.length else 1.0)
        out.append(float(np.clip(v, s.lo, s.hi)))
    return np.asarray(out, float)


def scene_of(hyps: list[ShapeHyp], base: Scene, hsv_of) -> Scene:
    """A Scene of the hypotheses with `base`'s camera, light and settings; `hsv_of(region)`."""
    basis = base.camera.basis()
    shapes = [h.shape(base.camera, hsv_of(h.region), basis) for h in hyps]
    if shapes:
        shapes[0] = shapes[0].copy(op=Op.UNION)
    return Scene(shapes=shapes, camera=base.camera, light=base.light, settings=base.settings)
