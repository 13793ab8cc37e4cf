"""Write a dataset folder: images, dataset.csv, random_seed.txt, manifest.json; shards; resume.

Layout (the original's, plus the manifest and the shard book-keeping)::

    OUT/images/shape_<k>.png      one per image, written atomically (temp file + rename)
    OUT/masks/shape_<k>.png       with options.masks: visible shape index + 1, 0 = background
    OUT/dataset.csv               Table 1 columns + blend (+ camera columns), rows ordered by k
    OUT/random_seed.txt           "Seed: N"
    OUT/bottle_vars.csv           bottles preset: BottleVars.csv's columns
    OUT/manifest.json             every option, versions, counts; "complete": true comes last
    OUT/shards/part-<i>-of-<n>.csv  each shard's rows, written when that shard is done

A file named ``images/shape_<k>.png`` is complete (it appears only by rename), so a rerun of
the same command skips it and renders the rest. ``dataset.csv`` and ``"complete": true``
appear only once every image exists; until then the manifest says ``"complete": false``.
Shard i of n holds images [i*size//n, (i+1)*size//n); image k always sits at tile
k % tiles of its atlas, so its bytes do not depend on sharding, batching or resuming.
"""
from __future__ import annotations

import errno
import hashlib
import json
import os
import platform
import tempfile
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Optional

import numpy as np

from ..io_utils import atomic_write_text
from ..jobs import check, no_progress
from .options import DatasetOptions
from .png import png_bytes
from .sampling import fixed_camera, image_name, sample_scene

MANIFEST = "manifest.json"
FORMAT_VERSION = 1


class DatasetError(ValueError):
    """A dataset folder that cannot be used as asked (other options, missing images...)."""


# --- shards -------------------------------------------------------------------------------------
def parse_shard(text: str | tuple | None) -> tuple[int, int]:
    if text is None:
        return 0, 1
    if isinstance(text, tuple):
        i, n = text
    else:
        try:
            i, n = (int(v) for v in str(text).split("/"))
        except ValueError:
            raise ValueError(f"shard must look like i/n (e.g. 0/4), got '{text}'") from None
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"shard {i}/{n}: need n >= 1 and 0 <= i < n")
    return int(i), int(n)


def shard_range(size: int, shard: tuple[int, int]) -> range:
    i, n = shard
    return range(i * size // n, (i + 1) * size // n)


# --- versions and manifest ----------------------------------------------------------------------
def library_digest() -> str:
    """Hash of what the pixels depend on besides the options: primitive table and shaders."""
    from .. import codegen, primitives
    h = hashlib.sha256(json.dumps(primitives.table_rows(), sort_keys=True, default=str).encode())
    for name in ("primitives.glsl", "ops.glsl", "raymarch.glsl"):
        h.update(codegen.shader_text(name).encode())
    from . import batch_render, png
    for module in (batch_render, png):      # the slot programs and the PNG encoder
        h.update(Path(module.__file__).read_bytes())
    return h.hexdigest()


def versions(ctx=None) -> dict:
    import moderngl
    import PIL
    from .. import __version__
    v = {"sdfnet": __version__, "format": FORMAT_VERSION, "python": platform.python_version(),
         "numpy": np.__version__, "pillow": PIL.__version__, "moderngl": moderngl.__version__,
         "zlib": zlib.ZLIB_RUNTIME_VERSION,
         "library_sha256": library_digest()}
    if ctx is not None:
        v["gl_renderer"] = ctx.info.get("GL_RENDERER", "")
        v["gl_version"] = ctx.info.get("GL_VERSION", "")
    return v


def read_manifest(out_dir) -> Optional[dict]:
    path = Path(out_dir) / MANIFEST
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise DatasetError(f"{path} is not a valid manifest ({e}); use another output folder")


def load_options(out_dir) -> DatasetOptions:
    m = read_manifest(out_dir)
    if m is None:
        raise DatasetError(f"{out_dir} has no {MANIFEST}: not a generated dataset")
    return DatasetOptions.from_dict(m["options"])


def _prepare(options: DatasetOptions, out: Path, ctx) -> DatasetOptions:
    """Create or re-open OUT; adopt a resumed run's seed; refuse a folder made otherwise."""
    if out.exists() and not out.is_dir():
        raise DatasetError(f"output path {out} exists and is not a folder")
    try:
        (out / "images").mkdir(parents=True, exist_ok=True)
        if options.masks:
            (out / "masks").mkdir(exist_ok=True)
        (out / "shards").mkdir(exist_ok=True)
        # a probe of this process's own: shards of one run prepare the folder at once, and a
        # shared name let one shard delete another's probe (a FileNotFoundError in a Ray task)
        fd, probe = tempfile.mkstemp(prefix=".write_test.", dir=out)
        os.write(fd, b"ok")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise OSError(e.errno, f"cannot write the dataset to {out}: {e.strerror or e}") from e
    old = read_manifest(out)
    if old is not None:
        if options.seed is None:
            options = options.replace(seed=old["options"].get("seed"))
        # an option added after that dataset was made is absent from its manifest: at its
        # default it changes nothing, so the folder still resumes
        mine = options.to_dict()
        theirs = {**DatasetOptions().to_dict(), **old["options"]}
        diff = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
        if diff:
            raise DatasetError(f"{out} holds a dataset made with other options (differs in: "
                               f"{', '.join(diff)}); choose another output folder")
        lib = versions()["library_sha256"]
        if old.get("versions", {}).get("library_sha256") != lib:
            raise DatasetError(f"{out} was made with another primitive table or shader library; "
                               "its images would not match: choose another output folder")
        return options
    if any(e.name.endswith(".png") for e in os.scandir(out / "images")):
        raise DatasetError(f"{out}/images holds images but {out} has no {MANIFEST}: they were not "
                           "made by this generator (or with these options); choose another "
                           "output folder")
    options = options.resolved()
    manifest = {"complete": False, "options": options.to_dict(), "versions": versions(ctx),
                "counts": {"images": options.size}}
    _write_json(out / MANIFEST, manifest)
    return options


def _write_json(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


# --- images -------------------------------------------------------------------------------------
def write_atomic(path: Path, data: bytes) -> None:
    """Temp file + rename: `path` appears whole or not at all (no fsync: a crash of the
    process, not of the machine, is what resume guards against)."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except OSError as e:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        if e.errno == errno.ENOSPC:
            raise OSError(e.errno, f"disk full while writing {path}; the dataset is incomplete "
                          "(its manifest says so): free space and run the same command again "
                          "to resume") from e
        raise


def _png_complete(path: Path) -> bool:
    try:
        with open(path, "rb") as f:
            f.seek(-12, os.SEEK_END)
            return f.read(12)[4:8] == b"IEND"
    except OSError:
        return False


def done_images(out: Path, ks: range, masks: bool) -> set[int]:
    names = {e.name for e in os.scandir(out / "images")}
    mask_names = {e.name for e in os.scandir(out / "masks")} if masks else None
    done = set()
    for k in ks:
        n = image_name(k)
        if n in names and (mask_names is None or n in mask_names):
            done.add(k)
    return done


# --- the generator ------------------------------------------------------------------------------
def generate(options: DatasetOptions, out_dir, *, shard=None, progress=None, cancel=None,
             workers: int = 2, renderer=None, batch: int | None = None) -> dict:
    """Generate (or resume) the dataset, or one shard of it; returns the manifest.

    `progress(fraction, message)` and `cancel.is_set()` as in sdfcore.jobs; a cancelled or
    failed run leaves finished images in place and the manifest marked incomplete. `batch`
    caps the images per draw (default: a full atlas); it changes no byte of the output.
    """
    from .batch_render import BatchRenderer, atlas_grid
    options.validate()
    shard = parse_shard(shard)
    progress = progress or no_progress
    out = Path(out_dir)
    br = renderer or BatchRenderer()
    options = _prepare(options, out, br.ctx)
    w, h = options.resolution
    cols, rows = atlas_grid(w, h)
    per_atlas = cols * rows
    key = program_key(options)
    ks = shard_range(options.size, shard)
    done = done_images(out, ks, options.masks)
    # a file cut short by a dying filesystem is re-rendered (rename makes this rare)
    done = {k for k in done if _png_complete(out / "images" / image_name(k))}
    todo = [k for k in ks if k not in done]
    total = max(1, len(todo))
    progress(0.0, f"{len(done)} of {len(ks)} images already there")
    written = 0
    csv_text: dict[int, str] = {}       # CSV rows of the images sampled in this run
    # A pipeline: while llvmpipe renders batch i on its threads, this thread samples and
    # prepares batch i+1 and the pool encodes and writes batch i-1's PNGs.
    inflight = None
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        pending = []
        try:
            for chunk in [*_atlas_chunks(todo, per_atlas, batch or per_atlas), None]:
                ready = None
                if chunk is not None:
                    check(cancel)
                    scenes = [sample_scene(options, k) for k in chunk]
                    csv_text.update(csv_rows(options, dict(zip(chunk, scenes)))[1])
                    ready = (chunk, br.prepare(scenes, [k % per_atlas for k in chunk], w, h,
                                               key, options.masks))
                if inflight is not None:
                    done_chunk, pass_ = inflight
                    inflight = None
                    images, ids = br.collect(pass_)
                    for f in pending:       # at most one batch of encodes in flight
                        f.result()
                    pending = [pool.submit(_save, out, k, images[j],
                                           ids[j] if ids is not None else None,
                                           options.png_compression)
                               for j, k in enumerate(done_chunk)]
                    written += len(done_chunk)
                    progress(written / total * 0.98, f"{len(done) + written} of {len(ks)} images")
                if ready is not None:
                    br.submit(ready[1])
                    inflight = ready
            for f in pending:
                f.result()
        finally:
            if inflight is not None:
                br.discard(inflight[1])
    check(cancel)
    _write_part(options, out, shard, csv_text)
    progress(0.99, "writing dataset.csv")
    manifest = finalize(out) if _all_parts(out, shard[1]) else read_manifest(out)
    progress(1.0, "done")
    return manifest


def _atlas_chunks(todo: list[int], per_atlas: int, most: int):
    """The images still to do, grouped by atlas block k // per_atlas (one pass each)."""
    chunk: list[int] = []
    for k in todo:
        if chunk and (k // per_atlas != chunk[0] // per_atlas or len(chunk) >= most):
            yield chunk
            chunk = []
        chunk.append(k)
    if chunk:
        yield chunk


def _save(out: Path, k: int, image, ids, level: int) -> None:
    name = image_name(k)
    if ids is not None:
        write_atomic(out / "masks" / name, png_bytes(ids, level))
    write_atomic(out / "images" / name, png_bytes(image, level))


def program_key(options: DatasetOptions):
    """The dataset's slot-program family: every image comes from the same programs."""
    from .batch_render import TYPE_BLOCKS, SlotProgramKey
    ops = tuple(sorted(set(options.operations) | {0}))
    return SlotProgramKey(tuple(options.shapes), ops, options.max_shapes, TYPE_BLOCKS)


def include_camera(options: DatasetOptions) -> bool:
    from ..scene import Camera
    # face_shapes moves each image's camera target: the CSV must carry it to re-render
    return (options.vary_camera or options.face_shapes
            or fixed_camera(options) != Camera(fov_y=60.0))


def csv_rows(options: DatasetOptions, scenes: dict) -> tuple[str, dict[int, str]]:
    """The CSV header and each image's rows (newline-terminated), from its sampled scene."""
    from ..csvio import format_scenes
    text = format_scenes({image_name(k): sc for k, sc in scenes.items()},
                         include_camera=include_camera(options))
    header, _, body = text.partition("\n")
    lines = body.splitlines(keepends=True)
    rows, at = {}, 0
    for k, sc in scenes.items():
        rows[k] = "".join(lines[at:at + len(sc.shapes)])
        at += len(sc.shapes)
    return header, rows


def format_rows(options: DatasetOptions, ks, known: dict[int, str] | None = None) -> str:
    """dataset.csv's text for images ks; `known` holds rows already formatted (by k)."""
    known = known or {}
    ks = list(ks)
    if not ks:
        return ""
    missing = [k for k in ks if k not in known]
    header, rows = csv_rows(options, {ks[0]: sample_scene(options, ks[0])})
    for start in range(0, len(missing), 4096):      # sampled in slices: bounded memory
        rows.update(csv_rows(options, {k: sample_scene(options, k)
                                       for k in missing[start:start + 4096]})[1])
    return header + "\n" + "".join(known[k] if k in known else rows[k] for k in ks)


def _part_path(out: Path, shard) -> Path:
    return out / "shards" / f"part-{shard[0]}-of-{shard[1]}.csv"


def _write_part(options, out: Path, shard, known: dict[int, str] | None = None) -> None:
    text = format_rows(options, shard_range(options.size, shard), known)
    write_atomic(_part_path(out, shard), text.encode())


def _all_parts(out: Path, n: int) -> bool:
    return all(_part_path(out, (i, n)).exists() for i in range(n))


def finalize(out_dir) -> dict:
    """Assemble dataset.csv from the shard parts once every image exists; mark complete last."""
    out = Path(out_dir)
    manifest = read_manifest(out)
    if manifest is None:
        raise DatasetError(f"{out} has no {MANIFEST}")
    options = DatasetOptions.from_dict(manifest["options"])
    done = done_images(out, range(options.size), options.masks)
    missing = [k for k in range(options.size) if k not in done]
    if missing:
        raise DatasetError(f"{out} lacks {len(missing)} image(s) (first: {image_name(missing[0])}); "
                           "run the missing shards, or the same command again, to finish it")
    parts = sorted(out.glob("shards/part-*-of-*.csv"))
    by_n: dict[int, list[Path]] = {}
    for p in parts:
        i, n = (int(v) for v in p.stem.split("-")[1::2])
        by_n.setdefault(n, []).append(p)
    texts = None
    for n, ps in by_n.items():
        if len(ps) == n:
            ps.sort(key=lambda p: int(p.stem.split("-")[1]))
            texts = [p.read_text() for p in ps]
            break
    if texts is None:       # shards of mixed splits: rows are pure functions of k anyway
        texts = [format_rows(options, range(options.size))]
    header, body = None, []
    for t in texts:
        if not t:
            continue
        first, _, rest = t.partition("\n")
        if header is None:
            header = first
        elif first != header:
            raise DatasetError(f"{out}: shard parts disagree on the CSV header")
        body.append(rest)
    csv_text = header + "\n" + "".join(body)
    write_atomic(out / "dataset.csv", csv_text.encode())
    atomic_write_text(out / "random_seed.txt", f"Seed: {options.seed}\n")
    if options.preset == "bottles":
        from .bottles import bottle_vars_csv
        write_atomic(out / "bottle_vars.csv", bottle_vars_csv(options).encode())
    digest = hashlib.sha256()
    for k in range(options.size):
        digest.update(hashlib.sha256((out / "images" / image_name(k)).read_bytes()).digest())
    manifest["counts"] = {"images": options.size, "rows": csv_text.count("\n") - 1}
    manifest["sha256"] = {"dataset.csv": hashlib.sha256(csv_text.encode()).hexdigest(),
                          "images": digest.hexdigest()}
    manifest["complete"] = True
    _write_json(out / MANIFEST, manifest)
    return manifest
