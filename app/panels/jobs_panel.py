"""Background jobs: progress bars, cancel buttons, results."""
from __future__ import annotations

from imgui_bundle import imgui

from . import mark


def draw(state, app) -> None:
    jobs = state.jobs.jobs
    if not jobs:
        imgui.text_disabled("No jobs yet. File > Render image, Export mesh, Load image and the "
                            "Dataset tab run here without blocking the editor.")
        return
    for k, job in enumerate(reversed(jobs)):
        imgui.push_id(k)
        imgui.text(f"{job.name}  [{job.status}]  {job.seconds:.1f} s")
        stoppable = job.active and job.stop is not None
        imgui.progress_bar(job.fraction, (-(130 if stoppable else 70) if job.active else -1, 0),
                           job.message[:60] or f"{job.fraction:.0%}")
        if stoppable:
            imgui.same_line()
            if imgui.button("Stop"):
                job.stop.set()
            mark(app, f"jobs.stop.{k}")
            if imgui.is_item_hovered():
                imgui.set_tooltip("finish now and keep the best result so far")
        if job.active:
            imgui.same_line()
            if imgui.button("Cancel"):
                job.cancel()
            if stoppable and imgui.is_item_hovered():
                imgui.set_tooltip("stop and discard the result")
        if job.error:
            imgui.push_style_color(imgui.Col_.text, (1.0, 0.45, 0.45, 1.0))
            imgui.text_wrapped(job.error)
            imgui.pop_style_color()
        summary = getattr(job, "summary", None)
        if summary:
            imgui.text_wrapped(summary)
        imgui.separator()
        imgui.pop_id()
    if imgui.button("Clear finished"):
        state.jobs.clear_finished()
