"""`sdfnet export` at its limits, run as a user runs it (the installed entry point, a process of
its own): memory predicted and refused before the work, stale temporaries of killed exports
cleaned up, a mesh kept when its quality report cannot be made, --points checked
(issue 13 items 4, 6, 10, 14)."""
from __future__ import annotations

import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BOTTLE = ROOT / "examples" / "bottle.csv"
HEADER = ("filename,shape,operation,a,b,c,d,e,f,g,h,i,j,k,l,hue,sat,val,rot_x,rot_y,rot_z,"
          "pos_x,pos_y,pos_z,blend\n")


def sdfnet(*args, env=None, **kw):
    """The console script beside this Python (what `pip install` puts on PATH)."""
    script = Path(sys.executable).with_name("sdfnet")
    command = [str(script)] if script.exists() else [sys.executable, "-m", "sdfcore.cli"]
    return subprocess.run(command + [str(a) for a in args], capture_output=True, text=True,
                          cwd=ROOT, timeout=300, env={**os.environ, **(env or {})}, **kw)


# --- item 4: memory ----------------------------------------------------------------------------
def test_an_export_too_big_for_memory_is_refused_with_the_resolution_that_fits(tmp_path):
    out = tmp_path / "big.glb"
    limit = {"SDFNET_MEMORY_LIMIT_MB": "320"}
    r = sdfnet("export", BOTTLE, "-o", out, "--resolution", 2048, env=limit)
    assert r.returncode == 2, r.stderr
    message = r.stderr.strip().splitlines()[-1]
    assert "needs about" in message and "320 MB is free" in message, message
    fits = int(message.rsplit("--resolution ", 1)[1].rstrip(")"))
    assert 150 <= fits <= 600, message
    assert not out.exists() and not list(tmp_path.iterdir())
    # the resolution it names does fit: the export runs under the same limit, and its peak
    # resident memory stays below it
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    r = sdfnet("export", BOTTLE, "-o", out, "--resolution", fits, env=limit)
    assert r.returncode == 0, r.stderr
    peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    assert peak_kb <= 320 * 1024 or peak_kb == before, (peak_kb, fits)
    assert out.stat().st_size > 1_000_000


def test_the_stated_resolution_range_is_the_checked_one(tmp_path):
    limit = {"SDFNET_MEMORY_LIMIT_MB": "200"}
    r = sdfnet("export", BOTTLE, "-o", tmp_path / "a.obj", "--resolution", 4096, env=limit)
    # 4096 is inside the range: refused for memory (with a resolution that fits), not range
    assert r.returncode == 2 and "needs about" in r.stderr and "cells" not in r.stderr, r.stderr
    r = sdfnet("export", BOTTLE, "-o", tmp_path / "a.obj", "--resolution", 4097, env=limit)
    assert r.returncode == 2 and "outside [4, 4096]" in r.stderr, r.stderr
    r = sdfnet("export", BOTTLE, "-o", tmp_path / "a.npy", "--resolution", 2048, env=limit)
    assert r.returncode == 2 and "occupancy grid" in r.stderr and "--resolution" in r.stderr
    assert not list(tmp_path.iterdir())


# --- item 6: stale temporaries ---------------------------------------------------------------
def _dead_pid() -> int:
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def test_a_killed_export_leaves_a_named_temporary_that_the_next_export_removes(tmp_path):
    out = tmp_path / "m.obj"
    script = Path(sys.executable).with_name("sdfnet")
    big = subprocess.Popen([str(script), "export", str(ROOT / "examples" / "showcase.csv"),
                            "-o", str(out), "--resolution", "512"], cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = []
    try:
        deadline = time.monotonic() + 240
        while not partial and big.poll() is None and time.monotonic() < deadline:
            partial = list(tmp_path.glob(".m.obj.sdfnet-export-*.partial"))
            time.sleep(0.01)
    finally:
        big.send_signal(signal.SIGKILL)
        big.wait()
    assert partial, "the export finished before its write could be interrupted"
    assert partial[0].exists() and not out.exists()
    assert f"sdfnet-export-{big.pid}-" in partial[0].name       # says what and whose it is
    r = sdfnet("export", BOTTLE, "-o", out, "--resolution", 32)
    assert r.returncode == 0, r.stderr
    assert not partial[0].exists() and out.exists()


def test_only_stale_temporaries_of_the_same_target_are_removed(tmp_path):
    out = tmp_path / "m.stl"
    dead = tmp_path / f".m.stl.sdfnet-export-{_dead_pid()}-x1.partial"
    live = tmp_path / f".m.stl.sdfnet-export-{os.getpid()}-x2.partial"     # still writing
    old = tmp_path / ".m.stl.abc123.tmp.stl"             # the pattern before the label
    fresh = tmp_path / ".m.stl.def456.tmp.stl"
    other = tmp_path / f".n.stl.sdfnet-export-{_dead_pid()}-x3.partial"    # another target
    for f in (dead, live, old, fresh, other):
        f.write_bytes(b"x" * 1000)
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    r = sdfnet("export", BOTTLE, "-o", out, "--resolution", 32)
    assert r.returncode == 0, r.stderr
    assert not dead.exists() and not old.exists()
    assert live.exists() and fresh.exists() and other.exists()


# --- item 10: the report never costs the mesh ----------------------------------------------------
@pytest.mark.parametrize("case", ["infinite cone in bounds", "voxel larger than the scene"])
def test_a_report_that_cannot_be_made_keeps_the_mesh_and_says_why(tmp_path, case):
    out, report = tmp_path / "m.obj", tmp_path / "m.json"
    if case == "infinite cone in bounds":
        scene = tmp_path / "cone.csv"
        scene.write_text(HEADER + "cone,7,0,0.5,0.866,0,0,0,0,0,0,0,0,0,0,0,1,1,0,0,0,0,0,0,0\n")
        args = [scene, "--bounds", -2, -2, -2, 2, 2, 2]
    else:
        args = [BOTTLE, "--voxel", 100]
    r = sdfnet("export", *args, "-o", out, "--report", report)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 0 and "Traceback" not in r.stderr
    rep = json.loads(report.read_text())
    assert rep["triangles"] > 0
    if "hausdorff" not in rep:
        assert rep["unmeasured"] and "not measured" in r.stdout, r.stdout


# --- item 14: --points -------------------------------------------------------------------------
@pytest.mark.parametrize("args,words", [
    (["--points", 0, "-o", "c.ply"], "point count must be positive"),
    (["--points", -3, "-o", "c.ply"], "point count must be positive"),
    (["--points", 100, "-o", "c.npy"], "--points writes a point cloud as .ply"),
])
def test_points_options_that_cannot_be_honoured_are_refused(tmp_path, args, words):
    args = [a if not str(a).endswith((".ply", ".npy")) else tmp_path / a for a in args]
    r = sdfnet("export", BOTTLE, *args)
    assert r.returncode == 2 and words in r.stderr, (r.returncode, r.stderr)
    assert not list(tmp_path.iterdir())


def test_points_write_a_point_cloud(tmp_path):
    r = sdfnet("export", BOTTLE, "--points", 500, "-o", tmp_path / "c.ply", "--resolution", 48)
    assert r.returncode == 0, r.stderr
    assert "500 surface points" in r.stdout
