"""The marching-cubes triangle table, derived from first principles at first use.

Cube corner c sits at (c & 1, c >> 1 & 1, c >> 2 & 1); edge 4a + u + 2v runs along axis a from
the corner whose other two coordinates (in axis order) are (u, v). A configuration is the case
(bit c set: corner c is inside, value < 0) plus one bit per face (bit 2a + s: the face normal
to axis a at coordinate s) that matters only when the face is ambiguous (its inside corners are
diagonal): set when the two inside corners are joined across the face.

Derivation, per configuration:
1. On each face, the surface's curve enters and leaves through the cut edges. Walking the face's
   corners counter-clockwise seen from outside the cube, an *exit* is an edge from an inside to an
   outside corner, an *entry* the reverse; each segment runs from an exit to an entry, so the
   inside lies on its left. Two cuts give one segment; four cuts pair each exit with the entry
   just before it (inside corners kept apart) or just after it (inside corners joined).
2. A cut edge is an exit on one of its two faces and an entry on the other, so the segments
   chain into closed loops.
3. Each loop is triangulated (minimum total chord length). A chord between two cut edges of one
   face (possible only on a face with four cuts) could be drawn by the cell across that face as
   well, and an edge of the mesh must belong to exactly two triangles; so such a chord is allowed
   only to the cell below the face (the face is its side 1). Twelve loops of nine edges have no
   such triangulation: they get a fan around an extra vertex at their mean, "edge" 12.
4. Triangles are wound so that their normals point from the inside to the outside.

Two cells sharing a face see the same four values, so they make the same face decision and their
curves on it coincide: the mesh is closed, and every edge is used once in each direction.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

CORNERS = np.array([(c & 1, c >> 1 & 1, c >> 2 & 1) for c in range(8)])


def _corner(xyz) -> int:
    return int(xyz[0]) + 2 * int(xyz[1]) + 4 * int(xyz[2])


def edge_id(axis: int, lo) -> int:
    u, v = (int(lo[i]) for i in range(3) if i != axis)
    return 4 * axis + u + 2 * v


# edge -> (its lower corner, its upper corner, its axis)
EDGE_LO = np.empty(12, np.int64)
EDGE_HI = np.empty(12, np.int64)
EDGE_AXIS = np.empty(12, np.int64)
for _a in range(3):
    for _v in (0, 1):
        for _u in (0, 1):
            _lo = [0, 0, 0]
            _lo[[i for i in range(3) if i != _a][0]] = _u
            _lo[[i for i in range(3) if i != _a][1]] = _v
            _e = edge_id(_a, _lo)
            _hi = list(_lo)
            _hi[_a] = 1
            EDGE_LO[_e], EDGE_HI[_e], EDGE_AXIS[_e] = _corner(_lo), _corner(_hi), _a
EDGE_MID = (CORNERS[EDGE_LO] + CORNERS[EDGE_HI]) / 2.0


def _faces():
    """Per face 2a + s: its corners counter-clockwise seen from outside, and the edge from
    each corner to the next."""
    out = []
    for axis in range(3):
        p, q = [i for i in range(3) if i != axis]
        for side in (0, 1):
            ring = []
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                c = [0, 0, 0]
                c[axis], c[p], c[q] = side, a, b
                ring.append(np.array(c))
            normal = np.zeros(3)
            normal[axis] = 1 if side else -1
            turn = np.cross(ring[1] - ring[0], ring[2] - ring[1])
            if np.dot(turn, normal) < 0:
                ring = ring[::-1]
            edges = []
            for k in range(4):
                c0, c1 = ring[k], ring[(k + 1) % 4]
                along = int(np.flatnonzero(c0 != c1)[0])
                edges.append(edge_id(along, np.minimum(c0, c1)))
            out.append(([_corner(c) for c in ring], edges))
    return out


FACES = _faces()
# corners of face f in a fixed order (q0, q1, q2, q3 around it): the diagonals are (q0, q2), (q1, q3)
FACE_CORNERS = np.array([f[0] for f in FACES])
_FACES_OF_EDGE = [{f for f, (_, edges) in enumerate(FACES) if e in edges} for e in range(12)]


def ambiguous_faces(case: int) -> list[int]:
    inside = [(case >> c) & 1 for c in range(8)]
    out = []
    for f, (ring, _) in enumerate(FACES):
        s = [inside[c] for c in ring]
        if s[0] == s[2] and s[1] == s[3] and s[0] != s[1]:
            out.append(f)
    return out


def _segments(case: int, joined: set[int]) -> dict[int, int]:
    """exit edge -> entry edge, over all faces."""
    inside = [(case >> c) & 1 for c in range(8)]
    nxt = {}
    for f, (ring, edges) in enumerate(FACES):
        exits = [k for k in range(4) if inside[ring[k]] and not inside[ring[(k + 1) % 4]]]
        entries = [k for k in range(4) if not inside[ring[k]] and inside[ring[(k + 1) % 4]]]
        if len(exits) == 1:
            nxt[edges[exits[0]]] = edges[entries[0]]
        elif len(exits) == 2:
            step = 1 if f in joined else -1       # entry just after / just before the exit
            for k in exits:
                nxt[edges[k]] = edges[(k + step) % 4]
    return nxt


def _loops(nxt: dict[int, int]) -> list[list[int]]:
    seen, loops = set(), []
    for start in sorted(nxt):
        if start in seen:
            continue
        loop, e = [], start
        while e not in seen:
            seen.add(e)
            loop.append(e)
            e = nxt[e]
        if e != start:
            raise AssertionError("segments do not close into a loop")
        loops.append(loop)
    return loops


CENTRE = 12       # the extra vertex of a loop that needs one


# chord lengths between edge midpoints, and whether two edges share a side-0 face
_CHORD = np.linalg.norm(EDGE_MID[:, None] - EDGE_MID[None], axis=-1)
_SIDE0 = np.array([[any(f % 2 == 0 for f in _FACES_OF_EDGE[a] & _FACES_OF_EDGE[b])
                    for b in range(12)] for a in range(12)])


@lru_cache(maxsize=None)
def _triangulate(loop: tuple[int, ...]) -> list[tuple[int, int, int]]:
    """Minimum total chord length triangulation, chords across faces allowed only on side-1
    faces (see module doc); a fan around CENTRE where there is none."""
    n = len(loop)
    if n == 3:
        return [loop]
    chord = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            if (j - i) % n not in (0, 1, n - 1):
                chord[i, j] = np.inf if _SIDE0[loop[i], loop[j]] else _CHORD[loop[i], loop[j]]
    cost = np.zeros((n, n))
    best = np.full((n, n), -1)
    for span in range(2, n):
        for i in range(n - span):
            j = i + span
            k = np.arange(i + 1, j)
            c = cost[i, k] + cost[k, j] + chord[i, k] + chord[k, j]
            m = int(np.argmin(c))
            cost[i, j], best[i, j] = c[m], k[m]
    if not np.isfinite(cost[0, n - 1]):
        return [(loop[i], loop[(i + 1) % n], CENTRE) for i in range(n)]
    out = []

    def emit(i, j):
        if j - i < 2:
            return
        k = best[i, j]
        out.append((loop[i], loop[k], loop[j]))
        emit(i, k)
        emit(k, j)

    emit(0, n - 1)
    return out


def triangles(case: int, joined: set[int] = frozenset()) -> list[tuple[int, int, int]]:
    """Triangles (edge ids, wound outwards) of one configuration."""
    out = []
    for loop in _loops(_segments(case, set(joined))):
        # the loop runs counter-clockwise around the inside seen from outside the cube, which
        # makes its right-hand normal point into the solid: reverse it
        out += [(a, c, b) for a, b, c in _triangulate(tuple(loop))]
    return out


class Table:
    """Row 64 * case + face_bits (bits of unambiguous faces are ignored: every value of them
    holds the same triangles). count: triangles per row; edges: their edge ids (3 * max wide);
    centre: (rows, 12) the loop whose mean is vertex CENTRE, if any; ambiguous: (256,) the case
    has an ambiguous face; cut: (256, 12) which edges a case cuts."""

    def __init__(self, count, edges, centre, ambiguous, cut):
        self.count, self.edges, self.centre = count, edges, centre
        self.ambiguous, self.cut = ambiguous, cut


_FIELDS = ("count", "edges", "centre", "ambiguous", "cut")


@lru_cache(maxsize=1)
def table() -> Table:
    """The table, from a cache file beside this module when one was written from this very
    source (deriving it costs 0.09-0.13 s, a fifth of a whole default-resolution export; loading
    it 5 ms)."""
    import hashlib
    from pathlib import Path
    here = Path(__file__)
    digest = hashlib.sha256(here.read_bytes()).hexdigest()[:16]
    cache = here.parent / "__pycache__" / f"mc_table-{digest}.npz"
    try:
        with np.load(cache) as z:
            return Table(*(z[k] for k in _FIELDS))
    except (OSError, KeyError, ValueError):
        pass
    tb = _derive()
    try:
        from ..io_utils import atomic_path
        cache.parent.mkdir(exist_ok=True)
        with atomic_path(cache) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **{k: getattr(tb, k) for k in _FIELDS})
    except OSError:
        pass                           # a read-only install derives it once per process
    return tb


def _derive() -> Table:
    variants, row_variant = [], np.empty(256 * 64, np.int64)
    for case in range(256):
        amb = ambiguous_faces(case)
        first = len(variants)
        for m in range(1 << len(amb)):
            variants.append(triangles(case, frozenset(f for i, f in enumerate(amb) if m >> i & 1)))
        for bits in range(64):           # variant m holds bit i for the i-th ambiguous face
            m = sum(1 << i for i, f in enumerate(amb) if bits >> f & 1)
            row_variant[case * 64 + bits] = first + m
    width = 3 * max(len(t) for t in variants)
    v_count = np.array([len(t) for t in variants], np.int8)
    v_edges = np.zeros((len(variants), width), np.int8)
    v_centre = np.zeros((len(variants), 12), bool)
    for i, tris in enumerate(variants):
        if tris:
            flat = np.array(tris).reshape(-1)
            v_edges[i, :len(flat)] = flat
            if (flat == CENTRE).any():
                v_centre[i, flat[flat != CENTRE]] = True
    ambiguous = np.array([bool(ambiguous_faces(case)) for case in range(256)])
    inside = (np.arange(256)[:, None] >> np.arange(8)[None]) & 1
    cut = inside[:, EDGE_LO] != inside[:, EDGE_HI]
    return Table(v_count[row_variant], v_edges[row_variant], v_centre[row_variant], ambiguous, cut)
