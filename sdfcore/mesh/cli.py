"""`sdfnet export`: a scene CSV to a mesh (OBJ/PLY/STL/GLB), a point cloud or an occupancy grid."""
from __future__ import annotations

import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser(
        "export", help="mesh a scene CSV: OBJ/PLY/STL/GLB with colours and a quality report",
        description="Narrow-band marching cubes (or dual contouring with --sharp) straight from "
                    "the scene's SDF; welded, watertight for closed scenes, vertex colours, SDF "
                    "normals. Prints a quality summary (Hausdorff, Chamfer-L1 against the SDF).")
    p.add_argument("scene", help="scene CSV (the original SDFNet columns)")
    p.add_argument("-o", "--output", required=True,
                   help="OUT.obj|.ply|.stl|.glb (mesh), OUT.ply with --points, OUT.npy (occupancy)")
    p.add_argument("--image", help="which image of a multi-image CSV: filename or 0-based index")
    size = p.add_mutually_exclusive_group()
    size.add_argument("--resolution", type=int,
                      help="cells along the longest side of the bounds (default 128)")
    size.add_argument("--voxel", type=float, help="voxel edge in world units")
    p.add_argument("--triangles", type=int, help="decimate to at most this many triangles")
    p.add_argument("--sharp", action="store_true",
                   help="dual contouring: sharp edges and corners (may be non-manifold where "
                        "two sheets meet in one voxel)")
    p.add_argument("--bounds", type=float, nargs=6, metavar=("X0", "Y0", "Z0", "X1", "Y1", "Z1"),
                   help="mesh inside this box instead of the shapes' own bounds (needed for "
                        "unbounded scenes)")
    p.add_argument("--report", nargs="?", const="", metavar="PATH",
                   help="write the quality report as JSON (default OUT.report.json)")
    p.add_argument("--no-distances", action="store_true",
                   help="skip the Hausdorff / Chamfer measurement against the SDF (about a "
                        "quarter of a large export's time); topology is still checked")
    p.add_argument("--points", type=int, metavar="N",
                   help="write N surface points with normals and colours (PLY) instead of a mesh")
    p.add_argument("--legacy-subtract", action="store_true",
                   help="read operation 2 as the original's reversed subtract")
    p.set_defaults(func=cmd_export)


def _summary(r: dict) -> str:
    timing = (f"voxel {r['voxel']:.4g}, {r['method']}, {r['time_s']['total']:.2f} s "
              f"(+{r['time_s']['startup']:.2f} s loading libraries)")
    lines = [f"{r['path']}: {r['triangles']} triangles, {r['vertices']} vertices, "
             f"{'watertight' if r['watertight'] else 'NOT watertight'}, "
             f"winding {'consistent' if r['winding_consistent'] else 'INCONSISTENT'}"]
    if "hausdorff" in r:
        lines.append(f"  vs SDF: Hausdorff {r['hausdorff']:.3g} ({r['hausdorff_voxels']:.2f} "
                     f"voxels), Chamfer-L1 {r['chamfer_l1']:.3g}; {timing}")
    else:
        lines.append(f"  vs SDF: not measured: {'; '.join(r.get('unmeasured', []))}; {timing}")
    dec = r.get("decimation")
    if dec and "cost_hausdorff" in dec:
        lines.append(f"  decimation {dec['triangles_before']} -> {r['triangles']} triangles cost "
                     f"{dec['cost_hausdorff']:+.3g} Hausdorff, {dec['cost_chamfer_l1']:+.3g} "
                     "Chamfer-L1")
    return "\n".join(lines)


def cmd_export(args) -> int:
    from ..csvio import read_scene
    from ..jobs import Cancelled, TextProgress
    from . import export_mesh, write_occupancy, write_point_cloud
    scene = read_scene(args.scene, args.image, legacy_subtract=args.legacy_subtract)
    out = Path(args.output)
    bounds = (args.bounds[:3], args.bounds[3:]) if args.bounds else None
    progress = TextProgress(f"export {out.name}")
    try:
        if args.points is not None and out.suffix.lower() != ".ply":
            raise ValueError(f"--points writes a point cloud as .ply, not {out.name} (an "
                             "occupancy grid is -o NAME.npy without --points)")
        if out.suffix.lower() == ".npy":
            r = write_occupancy(scene, out, resolution=args.resolution or 64, voxel=args.voxel,
                                bounds=bounds, progress=progress)
            print(f"{out}: occupancy {r['shape']}, voxel {r['voxel']:.4g}, "
                  f"{100 * r['inside_fraction']:.1f}% inside (box in {out}.json)")
            return 0
        if args.points is not None:
            r = write_point_cloud(scene, out, points=args.points, resolution=args.resolution,
                                  voxel=args.voxel, bounds=bounds, progress=progress)
            print(f"{out}: {r['points']} surface points with normals and colours")
            return 0
        report_path = None
        if args.report is not None:
            report_path = Path(args.report) if args.report else out.with_suffix(".report.json")
        r = export_mesh(scene, out, resolution=args.resolution, voxel=args.voxel,
                        triangles=args.triangles, sharp=args.sharp, bounds=bounds,
                        report_path=report_path, progress=progress,
                        measure=not args.no_distances)
    except (ValueError, Cancelled) as e:     # SceneError is a ValueError
        sys.stderr.write("\n")
        print(f"sdfnet export: {e}", file=sys.stderr)
        return 2
    print(_summary(r))
    if report_path is not None:
        print(f"  report: {report_path}")
    return 0
