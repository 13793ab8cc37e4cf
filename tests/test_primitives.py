"""The primitive table is complete and consistent with the GLSL library and its torch twin, and
every primitive renders under the default camera with its defaults."""
from __future__ import annotations

import inspect
import json
import math
import re

import numpy as np
import pytest

from sdfcore import codegen
from sdfcore import primitives as prims
from sdfcore import sdf_torch
from sdfcore.scene import Scene, SceneError, Shape

ORIGINAL_DATASET_SHAPES = (0, 1, 2, 3, 5, 6, 9, 10, 11, 13, 14, 15, 17, 22, 23, 25, 26)
IDS = [f"{p.index}-{p.name}" for p in prims.PRIMITIVES]


def test_indices_unique_and_complete():
    indices = [p.index for p in prims.PRIMITIVES]
    assert len(indices) == len(set(indices))
    assert set(range(31)) <= set(indices)
    assert len(prims.PRIMITIVES) >= 47
    assert sorted(indices) == list(range(len(indices))), "new primitives continue from 31 without gaps"
    assert len({p.name.lower() for p in prims.PRIMITIVES}) == len(indices)


def test_original_names_and_fixed_spellings():
    assert prims.get(1).name == "Frustum" and prims.get(1).legacy_name == "Frustrum"
    assert prims.get(2).name == "Sphere" and prims.get(2).legacy_name == "Shpere"
    assert prims.BY_NAME["shpere"] is prims.get(2)
    assert prims.get(1).fn == prims.get(16).fn == "sdCappedCone"
    assert [prims.get(i).name for i in (29, 30)] == ["Fractal", "Tesseract"]


def test_dataset_shapes_have_generator_ranges():
    assert prims.DATASET_SHAPES == ORIGINAL_DATASET_SHAPES
    for i in ORIGINAL_DATASET_SHAPES:
        p = prims.get(i)
        assert all(s.gen is not None for s in p.slots), p.name
        for s in p.slots:
            assert s.gen[0] <= s.gen[1]
    # spot checks against the original generator's Random.Range bounds
    assert prims.get(2).slots[0].gen == (2, 4)
    assert prims.get(26).slots[0].gen == (3, 12)
    assert [s.gen for s in prims.get(11).slots][1] == (0, 3)
    assert {i for i, p in prims.BY_INDEX.items() if p.gen_center is not None} == {6, 22, 26}
    # the offset moves the shape's box centre to the origin (Cone, Pyramid: exactly)
    for i in (6, 26):
        p = prims.get(i)
        lo, hi = p.bounds(p.defaults())
        centre = (np.asarray(lo) + np.asarray(hi)) / 2 + np.asarray(p.gen_center(p.defaults()))
        assert np.allclose(centre, 0.0), p.name


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_row_is_consistent(p):
    assert p.kind in ("exact", "bound", "unsigned")
    keys = [s.key for s in p.slots]
    assert len(keys) == len(set(keys)) and all(k in prims.SLOT_KEYS for k in keys)
    for s in p.slots:
        assert s.label and s.lo <= s.default <= s.hi, (p.name, s)
    Scene(shapes=[Shape.of(p.index)]).validate()
    lo, hi = p.bounds(p.defaults())
    assert all(a <= b for a, b in zip(lo, hi))
    assert p.bounded == all(math.isfinite(v) for v in (*lo, *hi))


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_function_exists_in_glsl_and_torch_with_the_slots_as_arguments(p):
    assert p.fn in codegen.library_names()
    source = dict(codegen.library())[p.fn]
    header = re.search(r"^float\s+" + p.fn + r"\s*\(([^)]*)\)", source, re.M)
    assert header, p.fn
    glsl_args = [a.strip() for a in header.group(1).split(",")]
    assert glsl_args[0].startswith("vec3 ") and all(a.startswith("float ") for a in glsl_args[1:])
    assert len(glsl_args) == 1 + len(p.slots), p.fn
    torch_fn = getattr(sdf_torch, p.fn)
    assert len(inspect.signature(torch_fn).parameters) == 1 + len(p.slots), p.fn


def test_radius_slots_reject_non_positive_values():
    with pytest.raises(SceneError, match="radius"):
        Scene(shapes=[Shape.of(2, slots={"a": 0.0})]).validate()
    with pytest.raises(SceneError, match="iterations"):
        Scene(shapes=[Shape.of(29, slots={"a": 40.0})]).validate()


def test_table_rows_are_plain_data():
    rows = json.loads(json.dumps(prims.table_rows()))
    assert len(rows) == len(prims.PRIMITIVES)
    tess = next(r for r in rows if r["index"] == 30)
    assert [s["label"] for s in tess["slots"]] == ["outer half-size", "inner half-size", "edge radius"]


def test_iterations_are_bounded_loops():
    """Fractal loops must have a constant bound: huge iteration counts cost no more than 12."""
    import torch
    pts = torch.zeros((4, 3), dtype=torch.float64) + 0.3
    a = sdf_torch.sdFractal(pts, torch.tensor(12.0, dtype=torch.float64),
                            torch.tensor(2.0, dtype=torch.float64), torch.tensor(2.0, dtype=torch.float64))
    b = sdf_torch.sdFractal(pts, torch.tensor(1e6, dtype=torch.float64),
                            torch.tensor(2.0, dtype=torch.float64), torch.tensor(2.0, dtype=torch.float64))
    assert torch.equal(a, b)
    source = dict(codegen.library())["sdFractal"]
    assert "i < 12" in source and "break" in source


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=IDS)
def test_renders_with_defaults_under_default_camera(renderer, p):
    res = renderer.render(Scene(shapes=[Shape.of(p.index)]), 128, 128)
    cover = res.mask.mean()
    assert cover > 0.005, f"{p.name} covers {cover:.4f} of the image"
    if p.bounded:
        assert cover < 0.6, f"{p.name} fills {cover:.2f} of the image"
        border = np.concatenate([res.mask[0], res.mask[-1], res.mask[:, 0], res.mask[:, -1]])
        assert not border.any(), f"{p.name} is cut by the image border"
        # the hit pixels' shape id is this shape
        assert np.all(res.shape_id[res.mask] == 0)


def test_docs_hold_the_current_table():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "primitives.md").read_text()
    table = text.split("<!-- table:start -->\n", 1)[1].split("<!-- table:end -->", 1)[0]
    assert table == prims.markdown_table(), "regenerate with: python -m sdfcore.primitives"


def _random_dims(p, rng):
    """Dimensions inside the generator's ranges (defaults where a slot has none)."""
    dims = p.defaults()
    for s in p.slots:
        if s.gen is not None and not s.whole:
            dims[s.index] = float(rng.uniform(*sorted(s.gen)))
    return dims


@pytest.mark.parametrize("p", prims.PRIMITIVES, ids=lambda p: p.name)
def test_length_slots_scale_the_distance_field(p):
    """Scaling a shape's length slots by f scales its field by f (d_f(f x) = f d(x)): the
    table's lengths are what the gizmo's scale, the search's size moves and the scale
    ambiguity multiply. A fixed-size type (a built-in unit size) is the one it fails for."""
    import torch
    from sdfcore.evaluate import primitive_distance
    rng = np.random.default_rng(p.index)
    pts = torch.tensor(rng.uniform(-4, 4, (3000, 3)))
    d = torch.tensor(_random_dims(p, rng) if p.dataset else p.defaults(), dtype=torch.float64)
    f = 1.7
    ds = d.clone()
    for s in p.slots:
        if s.length:
            ds[s.index] *= f
    err = (primitive_distance(p.index, pts * f, ds) - f * primitive_distance(p.index, pts, d)).abs().max()
    if p.fixed_size:
        assert err > 0.05
    else:
        assert err < 1e-9


def _rotation(axis: int, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    i, j = [x for x in range(3) if x != axis]
    m = np.eye(3)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


@pytest.mark.parametrize("p", [p for p in prims.PRIMITIVES if p.symmetry != ("group", "identity")],
                         ids=lambda p: p.name)
def test_the_tables_symmetries_leave_the_field_unchanged(p):
    """Every rotation the table calls a symmetry maps the solid onto itself (at dimensions
    from the generator's ranges), and a quarter turn about an axis that is not one does not
    (so a group cannot be larger than the truth without a test failing)."""
    import torch
    from sdfcore.evaluate import primitive_distance
    from sdfcore.learn.encoding import symmetry
    rng = np.random.default_rng(100 + p.index)
    d = torch.tensor(_random_dims(p, rng), dtype=torch.float64)
    pts = rng.uniform(-3, 3, (3000, 3))

    def field(x):
        return primitive_distance(p.index, torch.tensor(x), d)
    base = field(pts)
    kind = symmetry(p.index)
    if kind[0] == "full":
        mats = [_rotation(0, 0.7) @ _rotation(1, 1.3)]
    elif kind[0] == "axis":
        mats = [_rotation(kind[1], a) for a in (0.4, 2.0, 4.1)]
        if kind[2]:
            mats.append(_rotation((kind[1] + 1) % 3, math.pi))
    else:
        mats = kind[1]
    for m in mats:
        # the solid turned by m: its field at x is the field at m^T x
        assert (field(pts @ m) - base).abs().max() < 1e-5     # the formulas' float constants (0.866025)
    if kind[0] != "full":
        axis = kind[1] if kind[0] == "axis" else None
        others = [a for a in range(3) if a != axis]
        groups = [m.round(6).tolist() for m in (mats if kind[0] == "group" else [])]
        off = [_rotation(a, 1.1) for a in others if _rotation(a, 1.1).round(6).tolist() not in groups]
        assert any((field(pts @ m) - base).abs().max() > 1e-3 for m in off)
