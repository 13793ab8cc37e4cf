"""Scene structure -> GLSL source, as pure strings (testable without GL).

The generated shader holds only the library functions the scene uses (and what they call) and
one unrolled call per visible shape; every number lives in a uniform block, so a parameter
edit is an upload and only a change of structure (``Scene.structure_key``) recompiles.
"""
from __future__ import annotations

import math
import re
from functools import lru_cache
from importlib import resources

import numpy as np

from . import primitives as prims
from .scene import BLEND_SCALE, EMPTY, OP_FUNCTIONS, Op, Scene, Shape, blend_reach

GLSL_VERSION = "#version 330 core\n"
FLOATS_PER_SHAPE = 36         # mat4 inv, vec4 dims[3], vec4 col (rgb, k), vec4 bound (centre, r)
CULL_MARGIN = 0.25            # world units: within it of a shape, culling changes nothing


_FUNC_START = re.compile(r"^(?:float|vec[234]|mat[234]|int|bool)\s+(\w+)\s*\(", re.M)
_SWIZZLE = "xyzw"


_INCLUDE = re.compile(r'^#include "([\w.]+\.glsl)"\s*$', re.M)


def shader_text(name: str, _including: tuple = ()) -> str:
    """A file of shaders/, with its `#include "other.glsl"` lines (ours; GLSL has none) expanded;
    an include cycle is a ValueError naming it, not a recursion without end."""
    if name in _including:
        raise ValueError("shaders: include cycle " + " -> ".join(_including + (name,)))
    text = resources.files("shaders").joinpath(name).read_text()
    return _INCLUDE.sub(lambda m: shader_text(m.group(1), _including + (name,)).rstrip("\n"), text)


VERTEX_SOURCE = GLSL_VERSION + shader_text("fullscreen.vert")


@lru_cache(maxsize=None)
def library() -> tuple[tuple[str, str], ...]:
    """(name, source) of every top-level function in primitives.glsl and ops.glsl, in order."""
    chunks = []
    for file in ("primitives.glsl", "ops.glsl"):
        text = shader_text(file)
        for m in _FUNC_START.finditer(text):
            end = _matching_brace(text, text.index("{", m.start()))
            if end < 0:
                raise ValueError(f"{file}: function {m.group(1)} has unbalanced braces")
            # keep the comment block right above the function with it
            start = m.start()
            lines_before = text[:start].split("\n")
            comment = []
            for line in reversed(lines_before[:-1]):
                if line.startswith("//"):
                    comment.insert(0, line)
                else:
                    break
            body = "\n".join(comment + [text[start:end + 1]])
            chunks.append((m.group(1), body))
    return tuple(chunks)


def _matching_brace(text: str, open_at: int) -> int:
    depth = 0
    for i in range(open_at, len(text)):
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                return i
    return -1


def library_names() -> set[str]:
    return {name for name, _ in library()}


def select(names: set[str]) -> str:
    """Source of the named functions plus everything they call, in library order."""
    chunks = library()
    known = {n for n, _ in chunks}
    wanted, todo = set(), list(names)
    while todo:
        n = todo.pop()
        if n in wanted:
            continue
        if n not in known:
            raise KeyError(f"GLSL library has no function {n}")
        wanted.add(n)
        for name, body in chunks:
            if name == n:
                for ident in re.findall(r"\b(\w+)\s*\(", body.split("{", 1)[1]):
                    if ident in known and ident not in wanted:
                        todo.append(ident)
    return "\n\n".join(body for name, body in chunks if name in wanted) + "\n"


def shapes_block(count: int) -> str:
    """The Shapes uniform block's declaration: `count` records as pack_shapes packs them."""
    return ("struct ShapeData { mat4 inv; vec4 dims[3]; vec4 col; vec4 bound; };\n"
            f"layout(std140) uniform Shapes {{ ShapeData u_shapes[{count}]; }};\n")


def _slot(i: int, slot_index: int) -> str:
    return f"u_shapes[{i}].dims[{slot_index // 4}].{_SWIZZLE[slot_index % 4]}"


def _shape_code(i: int, s: Shape, with_colour: bool, cull: bool) -> str:
    p = s.primitive
    op = Op(int(s.op))
    args = ", ".join(["q"] + [_slot(i, sl.index) for sl in p.slots])
    k = f"u_shapes[{i}].col.w"
    cull = cull and math.isfinite(s.bounding_sphere()[1])
    exact = f"q = (u_shapes[{i}].inv * vec4(p, 1.0)).xyz; d = {p.fn}({args});"
    fold = [f"r = {OP_FUNCTIONS[op]}(acc, d, {k});", "acc = r.x;"]
    if with_colour:
        fold.append(f"col = mix(col, u_shapes[{i}].col.rgb, r.y);")
        fold.append(f"if (r.y > 0.5) id = {float(i):.1f};")
    head = f"    // {i}: {p.name}, {op.name.lower()}"
    if not cull:
        return "\n    ".join([head, exact] + fold)
    lines = [head, f"    bd = length(p - u_shapes[{i}].bound.xyz) - u_shapes[{i}].bound.w;"]
    if op == Op.UNION:
        # Beyond margin + k the bounding sphere is a cheap lower bound that neither reads as a
        # hit nor changes a smooth blend (smin(a, b, k) = min(a, b) when |a - b| > k).
        lines.append(f"    if (bd > {CULL_MARGIN} + {k}) d = bd; else {{ {exact} }}")
    elif op == Op.INTERSECT:
        # smax is monotone and at least bd there, so the fold stays a lower bound and no hit
        lines.append(f"    if (bd > {CULL_MARGIN}) d = bd; else {{ {exact} }}")
    elif op == Op.SUBTRACT:
        # -d enters negated, so no lower bound may stand in: skip only where provably unchanged
        return "\n".join(lines + [f"    if (bd < {k} - acc) {{ {exact} " + " ".join(fold) + " }"])
    return "\n".join(lines + ["    " + " ".join(fold)])


def scene_map(scene: Scene, cull: bool = True) -> str:
    """The uniform block and the scene's mapD(p) and mapDC(p, out id) functions.

    Culling (see _shape_code and union_groups) replaces a shape far from p by its bounding
    sphere's distance: every value stays a lower bound of the true distance, nothing changes
    within CULL_MARGIN of the surface, so hits, normals and colours are those of the exact fold.
    The legacy reversed subtract negates the accumulator, which would turn a lower bound into an
    upper one, so a scene that uses it is never culled.
    """
    shapes = scene.visible_shapes()
    cull = cull and all(s.op != Op.SUBTRACT_REVERSED for s in shapes)
    n = len(shapes)
    out = []
    if n:
        out.append(shapes_block(n))
    groups = union_groups(scene) if cull else []
    if groups:
        out.append(f"uniform vec4 u_group_sphere[{len(groups)}];\n"
                   f"uniform float u_group_k[{len(groups)}];\n")
    first_of = {g[0]: gi for gi, g in enumerate(groups)}
    last_of = {g[-1] for g in groups}
    decl = "    float acc = %.1f; vec3 q; float d; float bd; float gd; vec2 r;" % EMPTY

    def fold(with_colour: bool) -> str:
        lines = []
        for i, s in enumerate(shapes):
            if i in first_of:
                g = first_of[i]
                # all members lie inside the group's sphere: far from it, min(acc, gd) minus what
                # their smooth blends can take off (k/4 each; u_group_k holds the sum of k)
                lines.append(f"    // group {g}: shapes {groups[g][0]}..{groups[g][-1]}\n"
                             f"    gd = length(p - u_group_sphere[{g}].xyz) - u_group_sphere[{g}].w;\n"
                             f"    if (gd > {CULL_MARGIN} + u_group_k[{g}]) acc = min(acc, gd - 0.25 * u_group_k[{g}]);\n"
                             "    else {")
            lines.append(_shape_code(i, s, with_colour, cull))
            if i in last_of:
                lines.append("    }")
        return "\n".join(lines)

    out.append("float mapD(vec3 p) {\n" + decl + "\n" + fold(False) + "\n    return acc;\n}\n")
    out.append("vec4 mapDC(vec3 p, out float id) {\n" + decl
               + "\n    vec3 col = vec3(1.0); id = -1.0;\n" + fold(True)
               + "\n    return vec4(acc, col);\n}\n")
    return "\n".join(out)


GROUP_SIZE = 8


def union_groups(scene: Scene) -> list[list[int]]:
    """Runs of 2..GROUP_SIZE consecutive bounded union shapes, each run under one sphere.

    A run of unions is a plain min (smooth min) chain, so its members can be summarised
    by one enclosing sphere without touching the order, and so without changing any blend.
    """
    groups, run = [], []
    for i, s in enumerate(scene.visible_shapes()):
        if s.op == Op.UNION and math.isfinite(s.bounding_sphere()[1]):
            run.append(i)
            if len(run) == GROUP_SIZE:
                groups.append(run)
                run = []
        else:
            if len(run) >= 2:
                groups.append(run)
            run = []
    if len(run) >= 2:
        groups.append(run)
    return groups


def pack_groups(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Enclosing sphere (centre, radius) and summed smoothing width k of each union group."""
    shapes = scene.visible_shapes()
    groups = union_groups(scene)
    spheres = np.zeros((max(len(groups), 1), 4), np.float32)
    ks = np.zeros(max(len(groups), 1), np.float32)
    for g, members in enumerate(groups):
        bs = [shapes[i].bounding_sphere() for i in members]
        centre = np.mean([c for c, _ in bs], axis=0)
        spheres[g, :3] = centre
        spheres[g, 3] = max(float(np.linalg.norm(c - centre)) + r for c, r in bs)
        ks[g] = sum(shapes[i].blend for i in members) * BLEND_SCALE
    return spheres, ks


def used_functions(scene: Scene) -> set[str]:
    shapes = scene.visible_shapes()
    return {s.primitive.fn for s in shapes} | {OP_FUNCTIONS[Op(int(s.op))] for s in shapes}


def fragment_source(scene: Scene, cull: bool = True) -> str:
    return (GLSL_VERSION + "precision highp float;\n\n" + select(used_functions(scene)) + "\n"
            + scene_map(scene, cull) + "\n" + shader_text("raymarch.glsl"))


def probe_source(scene: Scene) -> str:
    """A fragment shader that evaluates the scene at points stored in a float texture."""
    return (GLSL_VERSION + "precision highp float;\n\n" + select(used_functions(scene)) + "\n"
            + scene_map(scene, cull=False) + "\n" + shader_text("probe.glsl"))


def pack_shapes(scene: Scene, spheres=None, capacity: int | None = None, transforms=None) -> np.ndarray:
    """The uniform block's contents, float32 (capacity, by default max(n, 1), 36), std140
    order, for the whole scene at once. `spheres`: shape_spheres; `transforms`: the visible
    shapes' rotations (n, 3, 3) and positions (n, 3), where already computed
    (deferred_codegen.local_boxes)."""
    shapes = scene.visible_shapes()
    n = len(shapes)
    spheres = spheres or shape_spheres(scene)
    if transforms is None:
        transforms = (np.array([s.rotation_matrix() for s in shapes], float).reshape(-1, 3, 3),
                      np.array([s.position for s in shapes], float).reshape(-1, 3))
    rot, pos = transforms
    out = np.zeros((capacity or max(n, 1), FLOATS_PER_SHAPE), np.float32)
    if not n:
        return out
    out[:n] = pack_records(rot, pos, [s.dims for s in shapes], [s.rgb for s in shapes],
                           [s.blend * BLEND_SCALE for s in shapes], [c for c, _ in spheres],
                           [r for _, r in spheres])
    return out


def pack_records(rot, pos, dims, rgb, k, centres, radii) -> np.ndarray:
    """Shape records (n, 36) float32 from per-shape arrays: rotations (n, 3, 3), positions,
    dims (n, 12), colours, smoothing widths k, bounding spheres (centres (n, 3), radii; inf
    for unbounded). The one packer of the record ``shapes_block`` declares."""
    rot, pos = np.asarray(rot, float), np.asarray(pos, float)
    n = len(rot)
    out = np.zeros((n, FLOATS_PER_SHAPE), np.float32)
    inv = np.zeros((n, 4, 4))
    inv[:, :3, :3] = rot.transpose(0, 2, 1)
    inv[:, :3, 3] = -np.einsum("nji,nj->ni", rot, pos)
    inv[:, 3, 3] = 1.0
    out[:, 0:16] = inv.transpose(0, 2, 1).reshape(n, 16)      # GLSL matrices are column-major
    out[:, 16:28] = dims
    out[:, 28:31] = rgb
    out[:, 31] = k
    out[:, 32:35] = centres
    radii = np.asarray(radii, float)
    out[:, 35] = np.where(np.isfinite(radii), radii, 1e30)
    return out


def shape_spheres(scene: Scene) -> list[tuple[np.ndarray, float]]:
    """Each visible shape's bounding sphere: computed once a frame and passed around."""
    return [s.bounding_sphere() for s in scene.visible_shapes()]


def scene_bound(scene: Scene, spheres=None) -> tuple[float, float, float, float]:
    """A sphere (x, y, z, r) holding every surface the scene can have; r = 0 when unbounded.

    Subtracted shapes only remove and are left out; every other shape's bounding sphere is
    included. Smooth unions can bulge past their shapes (``scene.blend_reach``), and the hit
    test reaches a little further, so the radius is padded by that reach plus CULL_MARGIN.
    """
    spheres = [b for s, b in zip(scene.visible_shapes(), spheres or shape_spheres(scene))
               if s.op != Op.SUBTRACT]
    if not spheres or any(not math.isfinite(r) for _, r in spheres):
        return (0.0, 0.0, 0.0, 0.0)
    lo = np.min([c - r for c, r in spheres], axis=0)
    hi = np.max([c + r for c, r in spheres], axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(c - centre)) + r for c, r in spheres)
    pad = blend_reach(scene.visible_shapes()) + CULL_MARGIN
    return (*(float(v) for v in centre), radius + pad)


def step_scale(scene: Scene) -> float:
    """Under-relax the march where some distance in the scene is not exact."""
    inexact = any(s.primitive.kind != "exact" or s.blend > 0 for s in scene.visible_shapes())
    return 0.85 if inexact else 1.0


# --- the interpreter: one shader for every scene (the baseline bench/render.py measures) ------

def interpreter_source(max_shapes: int) -> str:
    """A fragment shader that loops over shapes and switches on their index at run time.

    Built from the same library and table as the specialised shader; it exists so that the
    specialisation's gain is measured rather than assumed.
    """
    cases = []
    for p in prims.PRIMITIVES:
        args = ", ".join(["q"] + [f"dm[{sl.index}]" for sl in p.slots])
        cases.append(f"        case {p.index}: d = {p.fn}({args}); break;")
    ops = "\n".join(f"        case {int(op)}: r = {fn}(acc, d, k); break;" for op, fn in OP_FUNCTIONS.items())
    switches = (f"#define MAX_SHAPES {max_shapes}\n#define EMPTY {EMPTY:.1f}\n\n"
                "float primitiveDistance(int index, vec3 q, float dm[12]) {\n"
                "    float d = EMPTY;\n    switch (index) {\n" + "\n".join(cases)
                + "\n    }\n    return d;\n}\n\n"
                "vec2 fold(float acc, float d, int op, float k) {\n"
                "    vec2 r = vec2(acc, 0.0);\n    switch (op) {\n" + ops
                + "\n    }\n    return r;\n}\n")
    names = {p.fn for p in prims.PRIMITIVES} | set(OP_FUNCTIONS.values())
    return (GLSL_VERSION + "precision highp float;\n\n" + select(names) + "\n" + switches
            + shader_text("interpreter.glsl") + "\n" + shader_text("raymarch.glsl"))


def pack_interpreter(scene: Scene, max_shapes: int) -> np.ndarray:
    """Uniform block for interpreter_source: like pack_shapes, the last vec4 = (index, op)."""
    data = np.zeros((max_shapes, FLOATS_PER_SHAPE), np.float32)
    packed = pack_shapes(scene)
    shapes = scene.visible_shapes()
    data[:len(shapes)] = packed[:len(shapes)]
    for i, s in enumerate(shapes):
        data[i, 32:36] = (s.index, int(s.op), 0, 0)
    return data
