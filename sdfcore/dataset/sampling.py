"""Image k's scene from (seed, k, options) alone.

Each image draws from its own generator, ``numpy.random.default_rng([seed, k])``, so any
subset of images (a shard, a resumed run, the editor's preview) is sampled without the others.
Every draw happens in a fixed order and shape, whatever the flags: switching orientation off
keeps the same shape types, sizes, colours and positions and only zeroes the rotations.
Numbers are rounded (4 decimals, degrees 3) so the CSV is short and re-reads exactly.
"""
from __future__ import annotations

import math

import numpy as np

from .. import primitives as prims
from ..scene import Camera, Light, Op, RenderSettings, Scene, Shape, euler_from_matrix, euler_matrix
from .options import DatasetOptions

ORIGINAL_LIGHT = (0.5, -0.707, 0.5)


def image_rng(seed: int, k: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), int(k)])


def light_rng(seed: int, k: int) -> np.random.Generator:
    # its own stream: vary_light changes nothing else in the image
    return np.random.default_rng([int(seed), int(k), 1])


def image_name(k: int) -> str:
    return f"shape_{k}.png"


def sample_scene(options: DatasetOptions, k: int) -> Scene:
    """The scene of image k (0 <= k < options.size)."""
    if options.seed is None:
        raise ValueError("dataset option 'seed' is None: call options.resolved() first")
    if not 0 <= k < options.size:
        raise ValueError(f"image index {k} outside 0..{options.size - 1}")
    if options.preset == "bottles":
        from .bottles import sample_bottle
        scene = sample_bottle(options, k)
    elif options.preset == "factors":
        from .factors import FactorGrid
        scene = FactorGrid.from_options(options).scene(k)
    else:
        scene = _sample_random(options, k)
    scene.name = image_name(k)
    if options.face_shapes:
        face_shapes(scene, options)
    finish_scene(scene, options, light_rng(options.seed, k) if options.vary_light else None)
    return scene


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    # The norm summed in a fixed order, not np.linalg.norm: BLAS picks its kernel by CPU, so the
    # batch form (packed.quaternion_matrices) would differ from this in the last bit on some.
    w, x, y, z = q / np.sqrt(((q[0] * q[0] + q[1] * q[1]) + q[2] * q[2]) + q[3] * q[3])
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _r(v, nd=4) -> float:
    out = round(float(v), nd)
    return 0.0 if out == 0 else out       # no "-0" in the CSV


def sample_dims(p: prims.Primitive, u: np.ndarray) -> list[float]:
    """Dimensions of primitive p from 12 uniforms in [0, 1): the generator range, else default."""
    dims = p.defaults()
    for s in p.slots:
        if s.gen is not None:
            lo, hi = s.gen
            dims[s.index] = _r(lo + u[s.index] * (hi - lo))
    return dims


def centroid_offset(index: int, dims, r: np.ndarray) -> np.ndarray:
    """World offset from a primitive's centroid to its origin, the primitive rotated by the
    matrix r (the generator's ``gen_center``: a cone's or pyramid's origin sits at its tip or
    base, up to 6 units from its middle)."""
    p = prims.get(index)
    if p.gen_center is None:
        return np.zeros(3)
    return r @ np.asarray(p.gen_center(list(dims)), float)


def centroid(index: int, position, rotation, dims) -> np.ndarray:
    """World centroid of a primitive given its origin `position` and Euler `rotation` (degrees)."""
    return np.asarray(position, float) - centroid_offset(index, dims, euler_matrix(rotation))


def centred_position(p: prims.Primitive, dims, rotation, centre) -> tuple[float, float, float]:
    """Where to put the primitive's origin so its centroid lands on `centre` (paper 2, 3.1)."""
    pos = np.asarray(centre, float)
    if p.gen_center is not None:
        pos = pos + centroid_offset(p.index, dims, euler_matrix(rotation))
    return tuple(_r(v) for v in pos)


def _sample_random(o: DatasetOptions, k: int) -> Scene:
    rng = image_rng(o.seed, k)
    m = o.max_shapes
    # fixed draw order and sizes: see the module docstring
    count = int(rng.integers(1, m + 1))
    types = rng.integers(0, len(o.shapes), m)
    ops = rng.integers(0, len(o.operations), m)
    dim_u = rng.random((m, 12))
    quats = rng.normal(size=(m, 4))
    pos_u = rng.uniform(-1.0, 1.0, (m, 3))
    hsv_u = rng.random((m, 3))
    blend_on = rng.random(m)
    blend_u = rng.random(m)
    cam_dir = rng.normal(size=3)

    n = count if o.randomize_count else m
    shapes = []
    for j in range(n):
        p = prims.get(o.shapes[types[j]])
        op = Op.UNION if j == 0 else Op(o.operations[ops[j]])
        dims = sample_dims(p, dim_u[j])
        rot = (0.0, 0.0, 0.0)
        if o.vary_orientation:
            rot = tuple(_r(a, 3) for a in euler_from_matrix(quaternion_matrix(quats[j])))
        centre = pos_u[j] if o.vary_position else np.zeros(3)
        hsv = tuple(_r(lo + u * (hi - lo)) for u, (lo, hi) in
                    zip(hsv_u[j], (o.hue_range, o.sat_range, o.val_range)))
        blend = 0.0
        if o.blend_range[1] > 0 and blend_on[j] < o.blend_probability:
            lo, hi = o.blend_range
            blend = _r(lo + blend_u[j] * (hi - lo))
        shapes.append(Shape(index=p.index, op=op, blend=blend, rotation=rot,
                            position=centred_position(p, dims, rot, centre), dims=tuple(dims),
                            hsv=hsv))
    scene = Scene(shapes=shapes)
    if o.vary_camera:
        d = cam_dir / np.linalg.norm(cam_dir)
        scene.camera = Camera(position=tuple(_r(v) for v in d * o.camera_distance), fov_y=o.fov)
    else:
        scene.camera = fixed_camera(o)
    return scene


def fixed_camera(o: DatasetOptions) -> Camera:
    """The original's camera direction (5, 5, -10) at the options' distance and field of view."""
    d = np.array([5.0, 5.0, -10.0]) / math.sqrt(150.0)
    if abs(o.camera_distance - math.sqrt(150.0)) < 1e-9:
        return Camera(fov_y=o.fov)
    return Camera(position=tuple(_r(v) for v in d * o.camera_distance), fov_y=o.fov)


def face_shapes(scene: Scene, o: DatasetOptions) -> Scene:
    """Aim the camera at the union shapes' mean centroid (paper 2's fix for dark images,
    Unity's ``Camera.main.transform.LookAt(shape)``); the light follows in ``finish_scene``.

    The factors preset keeps the camera on the grid's centre: following the shape would turn
    the position factor into a change of perspective only.
    """
    centre = np.zeros(3)
    if o.preset != "factors":
        union = [s for s in scene.visible_shapes() if s.op == Op.UNION] or scene.shapes[:1]
        centre = np.mean([centroid(s.index, s.position, s.rotation, s.dims) for s in union], axis=0)
    cam = scene.camera
    scene.camera = Camera(position=cam.position, target=tuple(_r(v) for v in centre), up=cam.up,
                          fov_y=cam.fov_y)
    return scene


def facing_light(camera: Camera) -> tuple[float, float, float]:
    """The light of ``face_shapes``: it travels from the camera to what the camera looks at.
    The paper turns its directional light to the shape too but gives no light position; at the
    camera, every face the camera sees is lit (Lambert: none darker than its angle to the view)."""
    d = np.asarray(camera.target, float) - np.asarray(camera.position, float)
    d /= np.linalg.norm(d)
    return tuple(_r(v) for v in d)


def render_settings(o: DatasetOptions) -> RenderSettings:
    st = RenderSettings()
    st.original_look = o.lighting == "original"
    st.shadows = st.ambient_occlusion = o.lighting == "full"
    return st


def finish_scene(scene: Scene, o: DatasetOptions, rng=None) -> Scene:
    """Lighting and marching settings of the dataset (they live in the manifest, not the CSV)."""
    scene.settings = render_settings(o)
    scene.light = Light(direction=ORIGINAL_LIGHT)
    if rng is not None:
        d = rng.normal(size=3)
        d[1] = -abs(d[1]) - 0.5
        d /= np.linalg.norm(d)
        scene.light = Light(direction=tuple(_r(v) for v in d))
    if o.face_shapes:
        scene.light = Light(direction=facing_light(scene.camera))
    scene.settings.max_distance = march_limit(scene)
    scene.settings.hit_epsilon = hit_epsilon(o)
    return scene


def hit_epsilon(o: DatasetOptions) -> float:
    """A quarter of a pixel's footprint (relative to distance): no visible change, and rays
    that graze a surface stop after a few steps instead of dozens."""
    return 0.25 * 2.0 * math.tan(math.radians(o.fov) / 2.0) / o.resolution[1]


def march_limit(scene: Scene) -> float:
    """No surface lies farther than this from the camera: missed rays stop early, not at 1000."""
    cam = np.asarray(scene.camera.position, float)
    far = 0.0
    for s in scene.visible_shapes():
        c, r = s.bounding_sphere()
        if not math.isfinite(r):
            return RenderSettings().max_distance
        far = max(far, float(np.linalg.norm(c - cam)) + r)
    return float(math.ceil(far + 1.0))


def apply_dataset_look(scene: Scene, o: DatasetOptions) -> Scene:
    """A scene read back from dataset.csv, lit and marched as the generator rendered it."""
    k = _index_from_name(scene.name)
    rng = light_rng(o.seed, k) if (o.vary_light and k is not None) else None
    return finish_scene(scene, o, rng)


def _index_from_name(name: str):
    stem = name.rsplit(".", 1)[0]
    if stem.startswith("shape_") and stem[6:].isdigit():
        return int(stem[6:])
    return None
