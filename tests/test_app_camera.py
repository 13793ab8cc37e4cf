"""Viewport camera math without a window: projection matches the raymarcher's rays, Euler
conversion inverts the scene's convention, navigation keeps its invariants, the gizmo mirror
round-trips."""
import numpy as np
import pytest

from app import camera as cm
from sdfcore.scene import Camera, Scene, Shape, euler_matrix


def test_projection_matches_the_raymarchers_pixel_rays():
    cam = Camera(position=(3.0, 4.0, -9.0), target=(0.5, 0.2, 0.0), fov_y=50.0)
    w, h = 320, 200
    origins, dirs = cam.rays(w, h)
    for (row, col, t) in ((0, 0, 3.0), (57, 211, 9.5), (199, 319, 20.0), (100, 160, 1.0)):
        p = origins[row, col] + dirs[row, col] * t
        x, y = cm.project(cam, p, w, h)
        assert (x, y) == pytest.approx((col + 0.5, row + 0.5), abs=1e-6)
    px, front = cm.project_many(cam, origins[::50, ::80].reshape(-1, 3) + dirs[::50, ::80].reshape(-1, 3) * 5, w, h)
    assert front.all()
    assert cm.project(cam, np.asarray(cam.position) - np.asarray(cam.basis()[0]), w, h) is None


def test_euler_from_matrix_inverts_the_scene_convention():
    rng = np.random.default_rng(3)
    for _ in range(200):
        e = (rng.uniform(-89, 89), rng.uniform(-179, 179), rng.uniform(-179, 179))
        back = cm.euler_from_matrix(euler_matrix(e))
        assert np.allclose(euler_matrix(back), euler_matrix(e), atol=1e-6)
        assert back == pytest.approx(e, abs=1e-5)
    # gimbal lock (x = 90): a different triple, the same rotation
    e = (90.0, 30.0, 40.0)
    assert np.allclose(euler_matrix(cm.euler_from_matrix(euler_matrix(e))), euler_matrix(e), atol=1e-6)


def test_orbit_pan_zoom_frame_invariants():
    cam = Camera()
    dist = np.linalg.norm(np.subtract(cam.position, cam.target))
    o = cm.orbit(cam, 40, -25)
    assert np.linalg.norm(np.subtract(o.position, o.target)) == pytest.approx(dist)
    assert o.target == cam.target and o.position != pytest.approx(cam.position)
    for _ in range(100):                      # pitch is clamped short of the pole
        o = cm.orbit(o, 0, 50)
    assert np.subtract(o.position, o.target)[1] / dist < np.sin(np.radians(89.5))
    p = cm.pan(cam, 100, 0, 600)
    shift = np.subtract(p.position, cam.position)
    assert np.subtract(p.target, cam.target) == pytest.approx(shift)
    assert np.dot(shift, cam.basis()[1]) < 0           # drag right: the view moves left
    z = cm.zoom(cam, 2)
    assert np.linalg.norm(np.subtract(z.position, z.target)) == pytest.approx(dist * 0.85 ** 2)
    f = cm.frame(cam, (1.0, 2.0, 3.0), 1.5)
    assert f.target == (1.0, 2.0, 3.0)
    # the framed sphere's silhouette (half-angle asin(r/d)) spans about 3/4 of the view height
    d = np.linalg.norm(np.subtract(f.position, f.target))
    fraction = np.tan(np.arcsin(1.5 / d)) / np.tan(np.radians(f.fov_y / 2))
    assert fraction == pytest.approx(0.756, abs=0.01)
    assert np.subtract(f.position, f.target) / d == pytest.approx(
        np.subtract(cam.position, cam.target) / dist)          # same viewing direction


def test_presets_include_the_original_camera():
    scene = Scene(shapes=[Shape.of(2)])
    moved = cm.orbit(Camera(), 30, 10)
    assert cm.preset(moved, "Original (5, 5, -10)", scene).position == (5.0, 5.0, -10.0)
    top = cm.preset(moved, "Top", scene)
    d = np.subtract(top.position, top.target)
    assert d[1] / np.linalg.norm(d) > 0.999


def test_gizmo_matrices_are_mirrored_right_handed_and_round_trip():
    cam = Camera(position=(4.0, 3.0, -7.0))
    view = np.asarray(cm.view_to_gizmo(cam)).reshape(4, 4).T
    assert np.linalg.det(cm.view_matrix(cam)[:3, :3]) == pytest.approx(-1.0)   # the left-handed scene
    assert np.linalg.det(view[:3, :3]) == pytest.approx(1.0)                  # what ImGuizmo sees
    m = cm.model_matrix((1.0, -2.0, 3.0), (10.0, 20.0, 30.0))
    g = cm.to_gizmo(m)
    assert np.allclose(cm.from_gizmo(g), m)
    # a point maps to the same eye-space position through both paths
    p = np.array([1.0, -2.0, 3.0, 1.0])
    assert np.allclose(view @ (cm.MIRROR @ p), cm.view_matrix(cam) @ p)
    gm = np.asarray(g).reshape(4, 4).T
    assert np.linalg.det(gm[:3, :3]) == pytest.approx(1.0)                    # still a rotation
