"""Render settings: march steps, epsilon, shadows, AO, original look, light, background."""
from __future__ import annotations

import math

from imgui_bundle import imgui

from ..values import camera_problem, short, short_all


def draw(state, app) -> None:
    st, light = state.scene.settings, state.scene.light
    active = imgui.is_item_active
    # drag fields, not sliders: a click leaves a value as it is (a slider jumped to the click)
    changed, v = imgui.drag_int("march steps", st.max_steps, 2.0, 16, 1024)
    if changed:
        state.edit_settings("settings", continuous=active(), max_steps=int(v))
    changed, v = imgui.drag_float("hit epsilon", st.hit_epsilon, 0.0001, 1e-5, 0.05, "%.5f",
                                  imgui.SliderFlags_.logarithmic)
    if changed:
        state.edit_settings("settings", continuous=active(), hit_epsilon=short(v))
    changed, v = imgui.drag_float("max distance", st.max_distance, 5.0, 10.0, 2000.0, "%.0f")
    if changed:
        state.edit_settings("settings", continuous=active(), max_distance=short(v))
    changed, v = imgui.checkbox("soft shadows", st.shadows)
    if changed:
        state.edit_settings("settings", shadows=v)
    changed, v = imgui.checkbox("ambient occlusion", st.ambient_occlusion)
    if changed:
        state.edit_settings("settings", ambient_occlusion=v)
    changed, v = imgui.checkbox("original look (Lambert only)", st.original_look)
    if changed:
        state.edit_settings("settings", original_look=v)
    if imgui.is_item_hovered():
        imgui.set_tooltip("colour x dot(-light, normal), as the original SDFNet shaded")

    imgui.separator_text("Light")
    d = light.direction
    length = math.sqrt(sum(c * c for c in d)) or 1.0
    azimuth = math.degrees(math.atan2(d[0], d[2]))
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, -d[1] / length))))
    changed, (az, el) = _two("light az / el", azimuth, elevation)
    if changed:
        a, e = math.radians(az), math.radians(el)
        direction = (math.cos(e) * math.sin(a), -math.sin(e), math.cos(e) * math.cos(a))
        state.edit_settings("light", key="direction", continuous=active(),
                            direction=tuple(round(c, 6) for c in direction))
    changed, v = imgui.drag_float("ambient", light.ambient, 0.003, 0.0, 1.0)
    if changed:
        state.edit_settings("light", continuous=active(), ambient=short(v))
    changed, v = imgui.color_edit3("light colour", list(light.colour))
    if changed:
        state.edit_settings("light", continuous=active(), colour=short_all(v))

    imgui.separator_text("Background")
    changed, v = imgui.color_edit3("sky bottom", list(st.sky_bottom))
    if changed:
        state.edit_settings("settings", continuous=active(), sky_bottom=short_all(v))
    changed, v = imgui.color_edit3("sky top", list(st.sky_top))
    if changed:
        state.edit_settings("settings", continuous=active(), sky_top=short_all(v))

    imgui.separator_text("Camera")
    cam = state.view.camera
    changed, fov = imgui.drag_float("field of view", cam.fov_y, 0.3, 10.0, 120.0, "%.1f deg")
    if changed:
        from ..camera import copy_camera
        view = copy_camera(cam, fov_y=short(fov))
        problem = camera_problem(view)      # typed nan or 500: the CSV's camera rule
        if problem:
            state.status = f"not applied: {problem}"
        else:
            state.view.camera = view
    if imgui.button("Store view as the scene camera"):
        from ..camera import copy_camera
        state.edit_settings("camera", position=cam.position, target=cam.target, fov_y=cam.fov_y)
    if imgui.is_item_hovered():
        imgui.set_tooltip("The scene camera is saved in the CSV (cam_* columns)")
    if app.viewport.error:
        imgui.push_style_color(imgui.Col_.text, (1.0, 0.4, 0.4, 1.0))
        imgui.text_wrapped("Shader error (showing the last good shader):\n" + app.viewport.error[:600])
        imgui.pop_style_color()


def _two(label, a, b):
    changed, v = imgui.drag_float2(label, [a, b], 1.0, -180.0, 180.0, "%.0f")
    v = [v[0], max(-89.0, min(89.0, v[1]))]
    return changed, v
