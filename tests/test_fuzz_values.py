"""Property-based: any scene values, through validation and the renderer's CPU setup (issue 13's
"done when"). A scene of plausible values gets zero to three wild ones (NaN, inf, 1e155, the
world's edge and just past it, a subnormal, the wrong type); validation either refuses it with
SceneError or passes it, and a scene that passes must set up a frame: uniforms, shape records,
screen rectangles and tiles all finite, no exception at all, and the CSV round trip exact.
No GL: this is the work before a draw call, where the NaN tracebacks came from."""
import math

import numpy as np
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from sdfcore import codegen, csvio, deferred_codegen
from sdfcore import primitives as prims
from sdfcore.render import Renderer
from sdfcore.scene import WORLD_SIZE, Camera, Light, RenderSettings, Scene, SceneError, Shape

WILD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e155, -1e300, 5e-324, -0.0, 0.0,
                     WORLD_SIZE, -WORLD_SIZE, math.nextafter(WORLD_SIZE, math.inf), 1e5 + 1,
                     179.0, 1.0, 1e-12, 2**31, -1]),
    st.integers(-10**6, 10**6),
    st.sampled_from([None, "1.5", True, (1.0,), np.float32("nan"), np.float64(2.0),
                     np.int64(3)]),
)
PLAIN = st.floats(-3.0, 3.0)


@st.composite
def shapes(draw):
    p = prims.get(draw(st.sampled_from(sorted(prims.BY_INDEX))))
    dims = p.defaults()
    for slot in p.slots:
        lo, hi = max(slot.lo, -5.0), min(slot.hi, 5.0)
        if slot.whole:
            dims[slot.index] = float(draw(st.integers(math.ceil(lo), math.floor(hi))))
        else:
            dims[slot.index] = draw(st.floats(lo, hi))
    return Shape(index=p.index, op=draw(st.sampled_from([0, 0, 0, 1, 2])),
                 blend=draw(st.sampled_from([0.0, 0.0, 0.3, 1.0])),
                 position=tuple(draw(PLAIN) for _ in range(3)),
                 rotation=tuple(draw(st.floats(-720, 720)) for _ in range(3)),
                 dims=tuple(dims), hsv=tuple(draw(st.floats(0, 1)) for _ in range(3)))


# (object chooser, attribute, length of a tuple attribute or None)
FIELDS = [("shape", "index", None), ("shape", "op", None), ("shape", "blend", None),
          ("shape", "position", 3), ("shape", "rotation", 3), ("shape", "dims", 12),
          ("shape", "hsv", 3), ("camera", "position", 3), ("camera", "target", 3),
          ("camera", "up", 3), ("camera", "fov_y", None), ("light", "direction", 3),
          ("light", "colour", 3), ("light", "ambient", None), ("settings", "max_steps", None),
          ("settings", "hit_epsilon", None), ("settings", "max_distance", None),
          ("settings", "sky_top", 3)]


@st.composite
def scenes(draw):
    scene = Scene(draw(st.lists(shapes(), min_size=1, max_size=5)),
                  camera=Camera(position=(draw(st.floats(-12, 12)), draw(st.floats(1, 12)), -10.0),
                                fov_y=draw(st.floats(1.0, 178.9))),
                  light=Light(direction=(0.5, -0.707, draw(st.floats(-1, 1)))),
                  settings=RenderSettings(max_steps=draw(st.integers(1, 500))))
    for owner, attr, length in draw(st.lists(st.sampled_from(FIELDS), max_size=3)):
        obj = {"shape": draw(st.sampled_from(scene.shapes)), "camera": scene.camera,
               "light": scene.light, "settings": scene.settings}[owner]
        value = draw(WILD)
        if length is not None:
            items = list(getattr(obj, attr))
            items[draw(st.integers(0, length - 1))] = value
            value = tuple(items)
        setattr(obj, attr, value)
    return scene


def finite(values) -> bool:
    return all(np.isfinite(np.asarray(v, float)).all() for v in values)


@settings(max_examples=3000, deadline=None, suppress_health_check=list(HealthCheck))
@given(scenes())
def test_scene_values_are_refused_or_set_up(scene):
    try:
        scene.validate()
    except SceneError:
        event("refused")        # --hypothesis-show-statistics: about half refused, half set up
        return
    deferred_codegen.check_render_size(scene)          # at most 5 shapes: always drawable
    event("set up" + (" (deferred)" if deferred_codegen.deferred_geometry(scene) else ""))
    spheres = codegen.shape_spheres(scene)
    values = Renderer.uniform_values(scene, 64, 48, spheres)
    assert finite(v for v in values.values())
    records = codegen.pack_shapes(scene, spheres)
    assert np.isfinite(records).all()
    geometry = deferred_codegen.deferred_geometry(scene)
    if geometry is not None:
        boxes, spheres = geometry
        rects = deferred_codegen.impostor_rects(scene, 64, 48, spheres, boxes)
        assert np.isfinite(rects["primary"]).all()
        tiles = deferred_codegen.covered_tiles(rects["primary"], 64, 48)
        deferred_codegen.pass_bands(tiles, (0, 0, 64, 48), 64, 48, 2)
        capacity = deferred_codegen.deferred_capacity(len(scene.visible_shapes()))
        assert np.isfinite(deferred_codegen.pack_boxes(scene, boxes, capacity)).all()
    text = csvio.format_scenes({"f.png": scene}, include_camera=True)
    back = csvio.parse(text)["f.png"]
    assert back.shapes == scene.shapes and back.camera.position == tuple(scene.camera.position)


@settings(max_examples=2000, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.lists(st.one_of(st.text(max_size=12), st.sampled_from(
    ["1_0", "\u0661", "\uff15", "1e400", "-0", "nan", ".", "1e-400", "9" * 400])), min_size=3,
    max_size=3))
def test_fuzzed_number_cells_read_as_ascii_decimals_or_are_refused(cells):
    """Position cells of any text: read only when Python's float takes the ASCII decimal form
    and gives a value inside the world; everything else a SceneError."""
    scene = Scene([Shape.of(2)], name="f.png")
    header, row = csvio.format_scenes({"f.png": scene}).splitlines()
    fields = row.split(",")
    at = header.split(",").index("pos_x")
    quoted = ['"' + c.replace('"', '""') + '"' for c in cells]
    fields[at:at + 3] = quoted
    try:
        got = csvio.parse(header + "\n" + ",".join(fields) + "\n")["f.png"].shapes[0].position
    except SceneError:
        return
    for cell, v in zip(cells, got):
        text = cell.strip(" \t")
        assert text.isascii() and "_" not in text and float(text) == v and abs(v) <= WORLD_SIZE
