"""Viewport camera navigation and the matrices the gizmo and overlays need.

The scene is Unity-like: y up, left-handed, screen x along ``Camera.basis()``'s right vector.
ImGuizmo expects a right-handed OpenGL world, so it is shown the scene mirrored in z
(``MIRROR``): the view gets determinant +1, rotations stay proper, and every matrix going to
or coming back from the gizmo is conjugated by the mirror.
"""
from __future__ import annotations

import math

import numpy as np

from sdfcore.scene import Camera, Scene, euler_matrix
from sdfcore.scene import euler_from_matrix as scene_euler_from_matrix

MIRROR = np.diag([1.0, 1.0, -1.0, 1.0])
NEAR, FAR = 0.05, 1000.0

PRESETS = {
    # name: (direction from target to camera, distance or None to keep)
    "Original (5, 5, -10)": None,
    "Front": (0.0, 0.0, -1.0),
    "Back": (0.0, 0.0, 1.0),
    "Left": (-1.0, 0.0, 0.0),
    "Right": (1.0, 0.0, 0.0),
    "Top": (0.0, 1.0, -1e-3),
}


def _vec(v) -> np.ndarray:
    return np.asarray(v, float)


def copy_camera(cam: Camera, **changes) -> Camera:
    return Camera(position=tuple(changes.get("position", cam.position)),
                  target=tuple(changes.get("target", cam.target)),
                  up=tuple(changes.get("up", cam.up)), fov_y=changes.get("fov_y", cam.fov_y))


def orbit(cam: Camera, dx_pixels: float, dy_pixels: float, speed: float = 0.3) -> Camera:
    """Turn around the target: horizontal drag = yaw about world y, vertical = pitch."""
    target = _vec(cam.target)
    offset = _vec(cam.position) - target
    r = np.linalg.norm(offset)
    yaw = math.atan2(offset[0], offset[2]) + math.radians(dx_pixels * speed)
    pitch = math.asin(np.clip(offset[1] / r, -1, 1)) + math.radians(dy_pixels * speed)
    pitch = float(np.clip(pitch, math.radians(-89), math.radians(89)))
    new = r * np.array([math.cos(pitch) * math.sin(yaw), math.sin(pitch), math.cos(pitch) * math.cos(yaw)])
    return copy_camera(cam, position=tuple(target + new))


def pan(cam: Camera, dx_pixels: float, dy_pixels: float, height_pixels: int) -> Camera:
    """Move camera and target together so the point under the cursor follows it."""
    f, r, u = cam.basis()
    dist = np.linalg.norm(_vec(cam.position) - _vec(cam.target))
    per_pixel = 2 * dist * math.tan(math.radians(cam.fov_y) / 2) / max(height_pixels, 1)
    shift = (-dx_pixels * r + dy_pixels * u) * per_pixel
    return copy_camera(cam, position=tuple(_vec(cam.position) + shift),
                       target=tuple(_vec(cam.target) + shift))


def zoom(cam: Camera, wheel: float) -> Camera:
    target = _vec(cam.target)
    offset = _vec(cam.position) - target
    factor = 0.85 ** wheel
    dist = float(np.clip(np.linalg.norm(offset) * factor, 0.2, 500.0))
    return copy_camera(cam, position=tuple(target + offset / np.linalg.norm(offset) * dist))


def frame(cam: Camera, centre, radius: float) -> Camera:
    """Look at a sphere so its silhouette fills about three quarters of the view's height."""
    centre = _vec(centre)
    radius = max(float(radius), 0.1) if math.isfinite(radius) else 5.0
    direction = _vec(cam.position) - _vec(cam.target)
    direction /= np.linalg.norm(direction)
    dist = radius / math.sin(math.radians(cam.fov_y) / 2) / 0.8
    return copy_camera(cam, position=tuple(centre + direction * dist), target=tuple(centre))


def preset(cam: Camera, name: str, scene: Scene) -> Camera:
    if PRESETS[name] is None:
        return copy_camera(Camera(), fov_y=cam.fov_y)
    dist = np.linalg.norm(_vec(cam.position) - _vec(cam.target))
    direction = _vec(PRESETS[name])
    direction /= np.linalg.norm(direction)
    return copy_camera(cam, position=tuple(_vec(cam.target) + direction * dist))


def view_matrix(cam: Camera) -> np.ndarray:
    """World -> OpenGL eye space (x right, y up, looking down -z), as the raymarcher sees it."""
    f, r, u = cam.basis()
    eye = _vec(cam.position)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def projection_matrix(cam: Camera, aspect: float) -> np.ndarray:
    t = 1.0 / math.tan(math.radians(cam.fov_y) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2] = (FAR + NEAR) / (NEAR - FAR)
    m[2, 3] = 2 * FAR * NEAR / (NEAR - FAR)
    m[3, 2] = -1.0
    return m


def project(cam: Camera, point, width: int, height: int):
    """Pixel (x from the left, y from the top) of a world point, or None behind the camera."""
    p = projection_matrix(cam, width / height) @ view_matrix(cam) @ np.append(_vec(point), 1.0)
    if p[3] <= 1e-6:
        return None
    ndc = p[:3] / p[3]
    return (ndc[0] + 1) / 2 * width, (1 - ndc[1]) / 2 * height


def project_many(cam: Camera, points: np.ndarray, width: int, height: int):
    """Pixels (N, 2) of world points (N, 3) and a mask of those in front of the camera."""
    pts = np.asarray(points, float)
    clip = np.c_[pts, np.ones(len(pts))] @ (projection_matrix(cam, width / height) @ view_matrix(cam)).T
    front = clip[:, 3] > 1e-6
    w = np.where(front, clip[:, 3], 1.0)
    px = np.c_[(clip[:, 0] / w + 1) / 2 * width, (1 - clip[:, 1] / w) / 2 * height]
    return px, front


def model_matrix(position, rotation_degrees) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = euler_matrix(rotation_degrees)
    m[:3, 3] = position
    return m


def euler_from_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """``scene.euler_from_matrix`` as the inspector shows it: 6 decimals, no -0.0."""
    return tuple(round(a, 6) + 0.0 for a in scene_euler_from_matrix(r))


def euler_near(r: np.ndarray, reference) -> tuple[float, float, float]:
    """The Euler angles of `r` closest to `reference` (the shape's angles before a gizmo step).

    Z-X-Y angles are not unique: (x, y, z) and (180 - x, y + 180, z + 180) are one rotation,
    every angle may take whole turns, and at x = +-90 only y and z together are fixed.
    ``euler_from_matrix`` picks x in [-90, 90], so a pure X turn past 90 degrees came back
    as (57.3, 180, 180); the user's (122.7, 0, 0) is kept by taking the candidate nearest
    the angles they had."""
    r = np.asarray(r, float)[:3, :3]
    ref = np.asarray(reference, float)
    x, y, z = euler_from_matrix(r)
    candidates = [(x, y, z), (180.0 - x, y + 180.0, z + 180.0)]
    # gimbal lock (or near it): keep the user's z and solve y for each x
    for xx in (x, 180.0 - x):
        rest = r @ euler_matrix((0.0, 0.0, ref[2])).T @ euler_matrix((xx, 0.0, 0.0)).T
        candidates.append((xx, math.degrees(math.atan2(rest[0, 2], rest[2, 2])), float(ref[2])))
    best, best_d = None, math.inf
    for c in candidates:
        c = np.asarray(c, float)
        c = c + 360.0 * np.round((ref - c) / 360.0)          # whole turns toward the reference
        if np.abs(euler_matrix(tuple(c)) - r).max() > 1e-4:   # not this rotation
            continue
        d = float(np.abs(c - ref).sum())
        if d < best_d:
            best, best_d = c, d
    if best is None:
        return x, y, z
    return tuple(round(float(a), 6) + 0.0 for a in best)


def to_gizmo(m: np.ndarray) -> list[float]:
    """A world-space 4x4 as ImGuizmo's column-major 16 floats, in the mirrored world."""
    return list((MIRROR @ m @ MIRROR).T.ravel())


def view_to_gizmo(cam: Camera) -> list[float]:
    return list((view_matrix(cam) @ MIRROR).T.ravel())


def from_gizmo(values) -> np.ndarray:
    m = np.asarray(values, float).reshape(4, 4).T
    return MIRROR @ m @ MIRROR


def projection_to_gizmo(cam: Camera, aspect: float) -> list[float]:
    return list(projection_matrix(cam, aspect).T.ravel())
