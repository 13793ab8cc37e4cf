"""The inspector: everything about the selected shape, with the table's labels and ranges."""
from __future__ import annotations

import colorsys

from imgui_bundle import imgui

from sdfcore import primitives as prims
from sdfcore.scene import OP_NAMES, Op

from ..values import short, short_all
from . import mark

KIND_WARNINGS = {
    "bound": ("Distance is a bound, not exact: the viewport marches with smaller steps, soft "
              "shadows and blends are approximate, and a mesh narrow band may need a finer voxel."),
    "unsigned": ("Distance is unsigned (no inside): it renders as a thin surface, cannot be "
                 "subtracted or intersected meaningfully, and meshing gives a double-walled shell."),
}
WARNING = (1.0, 0.75, 0.25, 1.0)
DRAG_PIXELS = 300.0          # a drag this long spans a field's whole shown range


def _continuous() -> bool:
    return imgui.is_item_active()


def draw(state, app) -> None:
    s = state.selected
    if s is None:
        imgui.text_disabled("Nothing selected. Click a shape in the viewport or the outliner.")
        return
    i = state.selection
    p = s.primitive
    imgui.text(f"Shape {i}: {p.name}")
    group = state.selected_indices
    if len(group) > 1:
        imgui.text_wrapped(f"{len(group)} shapes selected ({', '.join(map(str, group))}): the "
                           f"gizmo moves, turns and scales them together; the fields below "
                           f"edit shape {i}.")
    # shape index: name and index
    imgui.set_next_item_width(-1)
    if imgui.begin_combo("##primitive", f"{p.name} ({p.index})"):
        for q in sorted(prims.PRIMITIVES, key=lambda q: q.index):
            if imgui.selectable(f"{q.name} ({q.index})", q.index == p.index)[0] and q.index != p.index:
                state.change_primitive(i, q.index)
        imgui.end_combo()
    if p.kind in KIND_WARNINGS:
        imgui.push_style_color(imgui.Col_.text, WARNING)
        imgui.text_wrapped(f"{p.kind.upper()}: {KIND_WARNINGS[p.kind]}")
        imgui.pop_style_color()
    if p.note:
        imgui.text_wrapped(p.note)

    changed, name = imgui.input_text("name", s.name)
    if changed:
        state.edit_shape(i, key="name", continuous=True, name=name)

    imgui.separator_text("Transform")
    changed, pos = imgui.drag_float3("position", list(s.position), 0.02, -1000.0, 1000.0, "%.3f")
    mark(app, "inspector.position")
    if changed:
        state.edit_shape(i, key="position", continuous=_continuous(), position=short_all(pos))
    changed, rot = imgui.drag_float3("rotation", list(s.rotation), 0.5, -360.0, 360.0, "%.1f deg")
    mark(app, "inspector.rotation")
    if changed:
        # the user's own angles are kept (never re-derived from a matrix here)
        state.edit_shape(i, key="rotation", continuous=_continuous(), rotation=short_all(rot))
    if imgui.is_item_hovered():
        imgui.set_tooltip("Euler degrees, applied Z then X then Y (as Unity)")

    imgui.separator_text("Dimensions")
    for slot in p.slots:
        value = s.dims[slot.index]
        hi = slot.hi if slot.hi < prims.BIG else max(10.0, value * 2)
        lo = slot.lo if slot.lo > -prims.BIG else min(-10.0, value * 2)
        # a drag field, not a slider: a click leaves the value as it is (a slider jumped to
        # where it was clicked, 1.5 -> 4.87), a drag changes it by the distance moved
        changed, v = imgui.drag_float(f"{slot.label} ({slot.key})", value, (hi - lo) / DRAG_PIXELS,
                                      lo, hi, "%.3f")
        mark(app, f"inspector.dim.{slot.key}")
        if changed:
            # in range as the file requires; nan passes min/max and is refused by edit_shape
            state.set_dim(i, slot.index, min(max(short(v), slot.lo), slot.hi),
                          continuous=_continuous())
        if imgui.is_item_hovered():
            rng = f"valid [{slot.lo:g}, {slot.hi:g}]"
            if slot.gen:
                rng += f"; original generator [{slot.gen[0]:g}, {slot.gen[1]:g}]"
            imgui.set_tooltip(rng + "; drag, or Ctrl+click / double-click to type a value")

    imgui.separator_text("Combination")
    ops = [Op.UNION, Op.INTERSECT, Op.SUBTRACT] + ([Op.SUBTRACT_REVERSED] if s.op == Op.SUBTRACT_REVERSED else [])
    current = ops.index(Op(int(s.op)))
    changed, k = imgui.combo("operation", current, [OP_NAMES[o] for o in ops])
    if changed:
        state.edit_shape(i, key="op", op=ops[k])
    changed, blend = imgui.drag_float("blend", s.blend, 1.0 / DRAG_PIXELS, 0.0, 1.0, "%.3f")
    mark(app, "inspector.blend")
    if changed:
        state.edit_shape(i, key="blend", continuous=_continuous(),
                         blend=min(max(short(blend), 0.0), 1.0))
    if imgui.is_item_hovered():
        imgui.set_tooltip("Smooth blend of distance and colour with everything before this shape")

    imgui.separator_text("Colour")
    changed, rgb = imgui.color_edit3("colour", list(s.rgb))
    if changed:
        hsv = colorsys.rgb_to_hsv(*[min(max(c, 0.0), 1.0) for c in rgb])
        state.edit_shape(i, key="colour", continuous=_continuous(), hsv=short_all(hsv))
    changed, hsv = imgui.drag_float3("h s v", list(s.hsv), 1.0 / DRAG_PIXELS, 0.0, 1.0, "%.3f")
    if changed:
        state.edit_shape(i, key="colour", continuous=_continuous(),
                         hsv=tuple(min(max(short(c), 0.0), 1.0) for c in hsv))
    changed, vis = imgui.checkbox("visible", s.visible)
    if changed:
        state.toggle_visible(i)
