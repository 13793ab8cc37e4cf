"""The Latent tab in the real editor window under Xvfb: encode the viewport's picture with
the shipped FactorVAE, drag a latent's slider, and the decoded image changes (helpers and the
Xvfb fixture: test_gui_editor)."""
from pathlib import Path

import numpy as np

from test_gui_editor import ROOT, display, drag, frames, run_scenario, save  # noqa: F401

THIS = Path(__file__).resolve()


def scenario_latent(app, out):
    from imgui_bundle import imgui

    from app.panels import latent_panel
    io, r = imgui.get_io(), {}
    yield from frames(3)
    r["torch_before"] = "torch" in __import__("sys").modules
    app.select_tab = "Latent"
    yield from frames(3)
    r["encode_button"] = "latent.encode_viewport" in app.rects
    yield from _click(io, app, "latent.encode_viewport")
    p = latent_panel.panel(app)
    r["error"] = p.error
    r["encoded"] = p.z is not None
    if p.z is None:
        save(out, r)
        return
    yield from frames(3)
    before = p.decoded.copy()
    r["labels"] = latent_panel.labels(p)
    z0 = list(p.z)
    # drag the first slider from its middle to the end farther from the picture's code
    (x0, y0), (x1, y1) = app.rects["latent.slider.0"]
    end = x0 + 2 if z0[0] > 0 else x1 - 2
    yield from drag(io, (x0 + 0.5 * (x1 - x0), (y0 + y1) / 2), (end, (y0 + y1) / 2))
    yield from frames(2)
    r["z_moved"] = [z0[0], p.z[0]]
    r["others_kept"] = p.z[1:] == z0[1:]
    r["changed"] = float(np.abs(p.decoded.astype(int) - before).mean())
    r["decodes"] = p.decodes
    r["last_ms"] = p.last_ms
    # the decode on its own, timed over 20 calls (what a slider move costs the frame)
    import time
    t = time.perf_counter()
    for _ in range(20):
        latent_panel.decode(app, p)
    r["decode_ms"] = (time.perf_counter() - t) / 20 * 1000
    save(out, r)


def _click(io, app, name):
    from test_gui_editor import centre, click
    yield from click(io, centre(app, name))


def test_latent_panel_encodes_and_a_slider_changes_the_decoded_image(display, tmp_path):
    r, _ = run_scenario("scenario_latent", display, tmp_path,
                        scene=ROOT / "examples" / "bottle.csv", timeout=120, module=THIS)
    assert not r["torch_before"]                  # torch loads with the tab's first encode
    assert r["encode_button"] and r["encoded"], r
    assert r["error"] is None
    assert len(r["labels"]) == 10
    assert abs(r["z_moved"][1] - r["z_moved"][0]) > 2.5 and abs(r["z_moved"][1]) == 3.0
    assert r["others_kept"]
    assert r["changed"] > 1.0 and r["decodes"] >= 2
    assert r["decode_ms"] < 30.0                  # the slider-to-image goal
