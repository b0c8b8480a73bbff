"""Even sampling of surfaces (3D triangle meshes) and outlines (2D polylines) into points.

Surfaces (``sample_surface``), distances in units of the spacing dx:

1. Feature lines: mesh edges whose dihedral angle exceeds ``feature_angle`` and the rim
   of an open surface are joined into chains that break at corners (where a line ends,
   branches or turns by more than ``feature_angle``). Each chain gets its corners and
   round(L / dx) even intervals, so sharp edges carry a regular row of samples.
2. A maximal Poisson-disk set at FIRST_DISTANCE from candidates LLOYD_STEP apart on the
   triangles and their edges: the feature rows first, the rest in random order, visited
   tile by tile (``poisson.local_random_order``).
3. LLOYD_ITERATIONS discrete Lloyd steps for the samples off the feature lines
   (``relax.lloyd``), which spread them towards a near-hexagonal arrangement.
4. Samples closer than MIN_DISTANCE are dropped (feature rows win), then every hole wider
   than FILL_DISTANCE is filled from candidates CANDIDATE_STEP apart. Hence no two
   samples are closer than MIN_DISTANCE and every surface point lies within
   FILL_DISTANCE + CANDIDATE_STEP / sqrt(2) of one, whatever the thickness of a part or
   the sharpness of its edges (the two faces of a plate thinner than MIN_DISTANCE share
   one sheet of samples).

Outlines (``sample_outline``): corners, even points along each piece between them, then
gaps filled from dense candidates, all kept LINE_DISTANCE apart.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .poisson import as3, local_random_order, poisson_disk
from .relax import lloyd

# distances in units of the spacing
FIRST_DISTANCE = 0.75  # first pass: sets the number of samples (about 1.15 per spacing^2)
LLOYD_ITERATIONS = 5
LLOYD_REACH = 1.0  # a candidate is given to its nearest sample within this distance
LLOYD_STEP = 0.25  # candidate spacing for the Lloyd iterations
MIN_DISTANCE = 0.6  # samples closer than this after relaxation are dropped
FILL_DISTANCE = 0.64  # holes wider than this are filled in the last pass
LINE_DISTANCE = 0.65  # 2D outlines: one pass at this distance
TILE = 8.0  # side of the cubes visited one after another
CANDIDATE_STEP = 0.15  # candidate spacing


# -- candidates on triangles -------------------------------------------------------------
@njit(cache=False)
def _triangle_frame(a, b, c):
    """Longest edge first: returns (origin, e1, e2, L, cx, cy), the triangle in its own
    frame being (0, 0), (L, 0), (cx, cy) with 0 <= cx <= L and cy >= 0."""
    lab = np.sum((b - a) ** 2)
    lbc = np.sum((c - b) ** 2)
    lca = np.sum((a - c) ** 2)
    if lbc >= lab and lbc >= lca:
        a, b, c = b, c, a
    elif lca >= lab and lca >= lbc:
        a, b, c = c, a, b
    e1 = b - a
    L = math.sqrt(np.sum(e1**2))
    e1 = e1 / L
    w = c - a
    cx = np.sum(w * e1)
    v = w - cx * e1
    cy = math.sqrt(np.sum(v**2))
    e2 = v / cy if cy > 0 else v
    return a, e1, e2, L, cx, cy


@njit(cache=False)
def _triangle_candidates(points, tris, step, jitter, out, out_tri, count_only):
    """Candidates on each triangle: a square grid of side ``step`` offset by ``jitter``
    (m, 2) in [0, 1) steps, clipped to the triangle. Returns how many (written to
    ``out``/``out_tri`` unless count_only)."""
    k = 0
    for t in range(tris.shape[0]):
        a = points[tris[t, 0]]
        b = points[tris[t, 1]]
        c = points[tris[t, 2]]
        o, e1, e2, L, cx, cy = _triangle_frame(a, b, c)
        if cy > 0:
            nu = int(math.ceil(L / step)) + 1
            nv = int(math.ceil(cy / step)) + 1
            for iu in range(nu):
                u = (iu + jitter[t, 0]) * step
                if u > L:
                    break
                # the triangle's height above u
                vmax = cy * (u / cx) if u < cx else (cy * (L - u) / (L - cx) if L > cx else cy)
                for iv in range(nv):
                    v = (iv + jitter[t, 1]) * step
                    if v > vmax:
                        break
                    if not count_only:
                        for d in range(3):
                            out[k, d] = o[d] + u * e1[d] + v * e2[d]
                        out_tri[k] = t
                    k += 1
    return k


def edge_points(points: np.ndarray, edges: np.ndarray, step: float, with_edge: bool = False):
    """Points every ``step`` [m] or closer along each edge (k, 2), its first end included
    (and, ``with_edge``, the edge of each)."""
    a, b = points[edges[:, 0]], points[edges[:, 1]]
    n = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / step).astype(np.int64))
    which = np.repeat(np.arange(len(edges)), n)
    first = np.concatenate([[0], np.cumsum(n)[:-1]])
    f = (np.arange(which.size) - first[which]) / n[which]
    out = a[which] + f[:, None] * (b - a)[which]
    return (out, which) if with_edge else out


def triangle_candidates(points: np.ndarray, tris: np.ndarray, step: float,
                        rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Dense candidates inside the triangles (see ``_triangle_candidates``; add
    ``edge_points`` for their edges): (n, 3) points [m] and the triangle of each."""
    pts = np.ascontiguousarray(points, dtype=np.float64)
    tris = np.ascontiguousarray(tris, dtype=np.int64)
    jitter = rng.random((tris.shape[0], 2))
    dummy = np.zeros((1, 3))
    n = _triangle_candidates(pts, tris, step, jitter, dummy, np.zeros(1, np.int64), True)
    out = np.empty((n, 3))
    out_tri = np.empty(n, np.int64)
    _triangle_candidates(pts, tris, step, jitter, out, out_tri, False)
    return out, out_tri


# -- feature lines ---------------------------------------------------------------------
def feature_chains(points: np.ndarray, edges: np.ndarray, feature_angle: float
                   ) -> list[tuple[np.ndarray, bool]]:
    """Split a set of line edges (k, 2) into chains of vertex indices that break where a
    line ends or branches (vertex degree != 2) or turns by more than ``feature_angle``
    [rad]. Returns (vertex indices in order, closed) per chain."""
    if edges.shape[0] == 0:
        return []
    nv = points.shape[0]
    degree = np.bincount(edges.ravel(), minlength=nv)
    # adjacency as CSR
    ends = np.concatenate([edges, edges[:, ::-1]])
    order = np.argsort(ends[:, 0], kind="stable")
    nbr_vertex = ends[order, 1]
    nbr_edge = np.concatenate([np.arange(len(edges))] * 2)[order]
    start = np.zeros(nv + 1, np.int64)
    np.cumsum(degree, out=start[1:])
    corner = degree != 2
    two = np.flatnonzero(degree == 2)
    if two.size:
        a = nbr_vertex[start[two]]
        b = nbr_vertex[start[two] + 1]
        d1 = points[two] - points[a]
        d2 = points[b] - points[two]
        d1 /= np.linalg.norm(d1, axis=1)[:, None]
        d2 /= np.linalg.norm(d2, axis=1)[:, None]
        corner[two] = np.sum(d1 * d2, axis=1) < math.cos(feature_angle)
    used = np.zeros(len(edges), bool)
    chains = []

    def walk(v0: int, e0: int, w: int) -> list[int]:
        chain = [v0]
        used[e0] = True
        v = w
        while True:
            chain.append(v)
            if corner[v] or v == v0:
                return chain
            nxt_e = -1
            for k in range(start[v], start[v + 1]):
                if not used[nbr_edge[k]]:
                    nxt_e, nxt_v = nbr_edge[k], nbr_vertex[k]
                    break
            if nxt_e < 0:
                return chain
            used[nxt_e] = True
            v = nxt_v

    for v0 in np.flatnonzero(corner & (degree > 0)):
        for k in range(start[v0], start[v0 + 1]):
            if not used[nbr_edge[k]]:
                chains.append((np.array(walk(int(v0), int(nbr_edge[k]), int(nbr_vertex[k]))),
                               False))
    # loops with no corner
    for e in np.flatnonzero(~used):
        if used[e]:
            continue
        v0, w = int(edges[e, 0]), int(edges[e, 1])
        c = walk(v0, int(e), w)
        chains.append((np.array(c), c[-1] == c[0]))
    return chains


def _along(points: np.ndarray, chain: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along the polyline ``points[chain]``."""
    p = points[chain]
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(seg) - 1)
    f = np.where(seg[k] > 0, (s - cum[k]) / np.where(seg[k] > 0, seg[k], 1.0), 0.0)
    return p[k] + f[:, None] * (p[k + 1] - p[k])


def chain_points(points: np.ndarray, chains, spacing: float, step: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(corners, even points, dense points) along the chains, each (n, 3) [m]: the chain
    ends, round(L / spacing) even intervals, and points every ``step``."""
    corners, even, dense = [], [], []
    for chain, closed in chains:
        p = points[chain]
        length = float(np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1)))
        if length <= 0:
            continue
        n = max(1, int(round(length / spacing)))
        s = np.arange(n + 1) * (length / n)
        if closed:
            even.append(_along(points, chain, s[:-1]))
        else:
            corners.append(p[[0, -1]])
            even.append(_along(points, chain, s[1:-1]))
        m = int(math.ceil(length / step))
        dense.append(_along(points, chain, np.arange(m + 1) * (length / m)))
    dim = points.shape[1]

    def cat(x):
        return np.concatenate(x) if x else np.zeros((0, dim))

    return cat(corners), cat(even), cat(dense)


def edge_table(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unique undirected edges (k, 2) of triangles (m, 3), how many triangles share each,
    and the edge of each triangle side (m, 3); side s joins corners s and s + 1."""
    directed = np.stack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]], axis=1)
    und = np.sort(directed.reshape(-1, 2), axis=1)
    edges, inverse, counts = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    return edges, counts, inverse.reshape(-1, 3)


def _normals(points: np.ndarray, tris: np.ndarray) -> np.ndarray:
    n = np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]])
    return n / np.linalg.norm(n, axis=1)[:, None]


def _edge_triangles(counts: np.ndarray, side_edge: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each edge shared by two triangles, the two (triangle * 3 + side) entries."""
    flat = side_edge.ravel()
    order = np.argsort(flat, kind="stable")
    first = np.zeros(counts.size + 1, np.int64)
    np.cumsum(counts, out=first[1:])
    two = np.flatnonzero(counts == 2)
    return two, np.stack([order[first[two]], order[first[two] + 1]], axis=1)


def feature_mask(points: np.ndarray, tris: np.ndarray, counts: np.ndarray,
                 side_edge: np.ndarray, feature_angle: float, oriented: bool) -> np.ndarray:
    """Which edges are features: on the rim (one triangle) or with a dihedral angle, the
    angle between the two triangles' normals, above ``feature_angle`` [rad] (for an
    inconsistently oriented mesh, the angle between the two planes)."""
    nrm = _normals(points, tris)
    two, sides = _edge_triangles(counts, side_edge)
    c = np.sum(nrm[sides[:, 0] // 3] * nrm[sides[:, 1] // 3], axis=1)
    if not oriented:
        c = np.abs(c)
    feature = counts == 1
    feature[two] = c < math.cos(feature_angle)
    return feature


def side_neighbours(tris: np.ndarray, counts: np.ndarray, side_edge: np.ndarray,
                    blocked: np.ndarray) -> np.ndarray:
    """(m, 3): the triangle across each side, or -1 on the rim and across ``blocked``
    edges."""
    nbr = np.full(tris.shape[0] * 3, -1, np.int64)
    two, sides = _edge_triangles(counts, side_edge)
    open_ = ~blocked[two]
    s0, s1 = sides[open_, 0], sides[open_, 1]
    nbr[s0] = s1 // 3
    nbr[s1] = s0 // 3
    return nbr.reshape(-1, 3)


def triangle_area(points: np.ndarray, tris: np.ndarray) -> float:
    """Total area of the triangles [m^2]."""
    e = np.cross(points[tris[:, 1]] - points[tris[:, 0]], points[tris[:, 2]] - points[tris[:, 0]])
    return 0.5 * float(np.sum(np.linalg.norm(e, axis=1)))


# -- the samplers ----------------------------------------------------------------------
def sample_surface(points: np.ndarray, tris: np.ndarray, spacing: float,
                   feature_angle: float = 30.0, oriented: bool = True, seed: int = 0
                   ) -> np.ndarray:
    """Sample a triangle surface (points (n, 3) [m], tris (m, 3)) at ``spacing`` [m].

    feature_angle [deg]: edges with a larger dihedral angle get a row of samples first
    (see the module docstring). Returns (k, 3) samples; deterministic for a given seed.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    tris = np.ascontiguousarray(tris, dtype=np.int64)
    rng = np.random.default_rng(seed)
    ang = math.radians(feature_angle)
    box = (points.min(axis=0), points.max(axis=0))
    edges, counts, side_edge = edge_table(tris)
    feature = feature_mask(points, tris, counts, side_edge, ang, oriented)
    corners, even, dense = chain_points(points, feature_chains(points, edges[feature], ang),
                                        spacing, CANDIDATE_STEP * spacing)
    n_first, n_line = len(corners) + len(even), len(corners) + len(even) + len(dense)
    area = triangle_area(points, tris)
    bound = int(2.0 * area / (MIN_DISTANCE * spacing) ** 2) + n_line + 64
    # 1. maximal Poisson-disk set at FIRST_DISTANCE from coarse candidates, features first
    coarse, coarse_tri = _candidates(points, tris, edges, side_edge, LLOYD_STEP * spacing, rng)
    cand = np.concatenate([corners, even, dense, coarse])
    order = np.concatenate([np.arange(n_first), n_first + local_random_order(
        cand[n_first:], TILE * spacing, rng, box)])
    kept = np.flatnonzero(poisson_disk(cand, FIRST_DISTANCE * spacing, order, max_kept=bound,
                                       box=box))
    # 2. Lloyd iterations for the samples off the feature lines
    nbr = side_neighbours(tris, counts, side_edge, feature)
    tri = np.concatenate([np.full(n_line, -1), coarse_tri])[kept]
    pos, _ = lloyd(cand[kept], tri, kept >= n_line, coarse, points, tris, nbr,
                   LLOYD_REACH * spacing, LLOYD_ITERATIONS)
    del cand, coarse, coarse_tri
    # 3. drop samples pushed together (feature lines win), fill holes from fine candidates
    line_first = np.argsort(kept >= n_line, kind="stable")
    pos = pos[poisson_disk(pos, MIN_DISTANCE * spacing, line_first, box=box)]
    fine, _ = _candidates(points, tris, edges, side_edge, CANDIDATE_STEP * spacing, rng)
    more = poisson_disk(fine, FILL_DISTANCE * spacing, forced=pos, max_kept=bound, box=box)
    return np.concatenate([pos, fine[more]])


def _candidates(points, tris, edges, side_edge, step, rng) -> tuple[np.ndarray, np.ndarray]:
    """Candidates every ``step`` [m] inside the triangles and along their edges, and the
    triangle of each."""
    face, face_tri = triangle_candidates(points, tris, step, rng)
    edge_tri = np.zeros(len(edges), np.int64)
    edge_tri[side_edge.ravel()] = np.repeat(np.arange(len(tris)), 3)
    along, along_edge = edge_points(points, edges, step, with_edge=True)
    return np.concatenate([face, along]), np.concatenate([face_tri, edge_tri[along_edge]])


def sample_outline(points: np.ndarray, segs: np.ndarray, spacing: float,
                   feature_angle: float = 30.0, seed: int = 0) -> np.ndarray:
    """Sample a 2D polyline (points (n, 2) [m], segments (m, 2)) at ``spacing`` [m]: its
    corners (turns sharper than ``feature_angle`` [deg], ends), points evenly spaced along
    each piece between them, then any gap filled from dense candidates, keeping samples
    ``LINE_DISTANCE * spacing`` apart. Returns (k, 2)."""
    rng = np.random.default_rng(seed)
    ang = math.radians(feature_angle)
    p3 = as3(points)
    chains = feature_chains(p3, np.asarray(segs, np.int64), ang)
    corners, even, dense = chain_points(p3, chains, spacing, CANDIDATE_STEP * spacing)
    cand = np.concatenate([corners, even, dense])
    n_first = len(corners) + len(even)
    order = np.concatenate([np.arange(n_first), n_first + rng.permutation(len(dense))])
    return cand[poisson_disk(cand, LINE_DISTANCE * spacing, order)][:, :2]
